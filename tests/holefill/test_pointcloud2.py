"""PointCloud2 <-> numpy: layouts, endianness, padding, organized clouds, errors."""

from __future__ import annotations

import array

import numpy as np
import pytest
from holefill.errors import MessageError
from holefill.pointcloud2 import (
    pointcloud2_to_arrays,
    pointcloud2_to_structured,
    structured_to_pointcloud2,
    to_pointcloud2,
)
from holefill.stamps import from_time_msg
from sensor_msgs.msg import PointCloud2, PointField


def _manual_cloud(values: np.ndarray, fields: list[PointField], point_step: int, big: bool, height: int = 1) -> PointCloud2:
    msg = PointCloud2()
    msg.height, msg.width = height, len(values) // height
    msg.fields = fields
    msg.is_bigendian = big
    msg.point_step = point_step
    msg.row_step = point_step * msg.width
    msg.data = array.array("B", values.tobytes())
    return msg


def test_round_trip_keeps_points_and_extra_field_dtypes() -> None:
    rng = np.random.default_rng(0)
    points = rng.normal(size=(1000, 3)) * 10
    hole_id = rng.integers(-5, 50, size=1000).astype(np.int32)
    order = np.arange(1000, dtype=np.uint16)
    msg = to_pointcloud2(points, frame_id="map", stamp_ns=1_500_000_000_123, fields={"hole_id": hole_id, "order": order})
    assert [f.name for f in msg.fields] == ["x", "y", "z", "hole_id", "order"]
    assert msg.fields[0].datatype == PointField.FLOAT32
    assert from_time_msg(msg.header.stamp) == 1_500_000_000_123
    back, extras = pointcloud2_to_arrays(msg)
    np.testing.assert_allclose(back, points.astype(np.float32), rtol=0, atol=0)
    assert extras["hole_id"].dtype == np.int32 and np.array_equal(extras["hole_id"], hole_id)
    assert extras["order"].dtype == np.uint16 and np.array_equal(extras["order"], order)


def test_reads_big_endian_padded_layout_with_float64_and_count() -> None:
    dtype = np.dtype({"names": ["x", "y", "z", "rgb4"], "formats": [">f8", ">f8", ">f8", (">u1", (4,))],
                      "offsets": [0, 8, 16, 28], "itemsize": 40})
    values = np.zeros(3, dtype=dtype)
    values["x"], values["y"], values["z"] = [1, 2, 3], [4, 5, 6], [7, 8, 9]
    values["rgb4"] = [[1, 2, 3, 4]] * 3
    fields = [PointField(name="x", offset=0, datatype=PointField.FLOAT64, count=1),
              PointField(name="y", offset=8, datatype=PointField.FLOAT64, count=1),
              PointField(name="z", offset=16, datatype=PointField.FLOAT64, count=1),
              PointField(name="rgb4", offset=28, datatype=PointField.UINT8, count=4)]
    cloud = pointcloud2_to_structured(_manual_cloud(values, fields, 40, big=True))
    assert cloud["x"].tolist() == [1, 2, 3] and cloud["z"].tolist() == [7, 8, 9]
    assert cloud["rgb4"][2].tolist() == [1, 2, 3, 4]


def test_organized_cloud_keeps_shape_and_drops_nans_on_request() -> None:
    grid = np.zeros((4, 5), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4")])
    grid["x"] = np.arange(20).reshape(4, 5)
    grid["x"][1, 2] = np.nan
    msg = structured_to_pointcloud2(grid)
    assert (msg.height, msg.width, msg.is_dense) == (4, 5, False)
    assert pointcloud2_to_structured(msg).shape == (4, 5)
    points, fields = pointcloud2_to_arrays(msg)
    assert len(points) == 19 and len(fields["intensity"]) == 19
    assert len(pointcloud2_to_arrays(msg, skip_invalid=False)[0]) == 20


def test_missing_xyz_field_is_a_clear_error() -> None:
    values = np.zeros(2, dtype=[("a", "<f4")])
    msg = structured_to_pointcloud2(values)
    with pytest.raises(MessageError, match="no x, y, z field"):
        pointcloud2_to_arrays(msg)


def test_truncated_data_is_a_clear_error() -> None:
    msg = to_pointcloud2(np.zeros((10, 3)))
    msg.data = msg.data[:-4]
    with pytest.raises(MessageError, match="bytes, expected"):
        pointcloud2_to_structured(msg)


def test_field_overrunning_point_step_is_rejected() -> None:
    msg = to_pointcloud2(np.zeros((2, 3)))
    msg.point_step = 8
    msg.row_step = 16
    with pytest.raises(MessageError, match="overruns"):
        pointcloud2_to_structured(msg)


def test_wrong_point_shape_is_rejected() -> None:
    with pytest.raises(MessageError, match="N x 3"):
        to_pointcloud2(np.zeros((4, 2)))
