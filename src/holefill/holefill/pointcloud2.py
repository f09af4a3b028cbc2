"""``sensor_msgs/PointCloud2`` <-> numpy, written once for every node.

Reads any field layout (offsets, padding, ``count > 1``, either endianness, organized clouds
with NaNs) into a native structured array without per-point Python; writes float32 x, y, z
(what RViz expects) plus any extra per-point fields such as ``hole_id``.
"""

from __future__ import annotations

import array
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from holefill.errors import MessageError
from holefill.stamps import to_time_msg

__all__ = [
    "pointcloud2_to_arrays",
    "pointcloud2_to_structured",
    "structured_to_pointcloud2",
    "to_pointcloud2",
]

_DATATYPE_TO_DTYPE: dict[int, np.dtype] = {
    PointField.INT8: np.dtype(np.int8),
    PointField.UINT8: np.dtype(np.uint8),
    PointField.INT16: np.dtype(np.int16),
    PointField.UINT16: np.dtype(np.uint16),
    PointField.INT32: np.dtype(np.int32),
    PointField.UINT32: np.dtype(np.uint32),
    PointField.FLOAT32: np.dtype(np.float32),
    PointField.FLOAT64: np.dtype(np.float64),
}
_DTYPE_TO_DATATYPE = {dtype: code for code, dtype in _DATATYPE_TO_DTYPE.items()}
_XYZ = ("x", "y", "z")


def _message_dtype(msg: PointCloud2) -> np.dtype:
    """The structured dtype of one point as the message lays it out (offsets, padding)."""
    if msg.point_step <= 0:
        raise MessageError(f"PointCloud2 point_step must be positive, got {msg.point_step}")
    byte_order = ">" if msg.is_bigendian else "<"
    names: list[str] = []
    formats: list[np.dtype | tuple[np.dtype, tuple[int]]] = []
    offsets: list[int] = []
    for field in msg.fields:
        base = _DATATYPE_TO_DTYPE.get(field.datatype)
        if base is None:
            raise MessageError(f"PointCloud2 field {field.name!r} has unknown datatype {field.datatype}")
        if field.name in names:
            raise MessageError(f"PointCloud2 field {field.name!r} appears twice")
        count = max(int(field.count), 1)
        if field.offset + base.itemsize * count > msg.point_step:
            raise MessageError(
                f"PointCloud2 field {field.name!r} at offset {field.offset} overruns "
                f"point_step {msg.point_step}"
            )
        dtype = base.newbyteorder(byte_order)
        names.append(field.name)
        formats.append(dtype if count == 1 else (dtype, (count,)))
        offsets.append(int(field.offset))
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": msg.point_step}
    )


def pointcloud2_to_structured(msg: PointCloud2) -> npt.NDArray[np.void]:
    """All points as a packed native-endian structured array, shape (height, width) or (N,)."""
    dtype = _message_dtype(msg)
    height, width = int(msg.height), int(msg.width)
    n_points = height * width
    if msg.row_step < width * msg.point_step:
        raise MessageError(f"PointCloud2 row_step {msg.row_step} < width * point_step")
    data = np.frombuffer(msg.data, dtype=np.uint8)
    if len(data) < height * msg.row_step:
        raise MessageError(
            f"PointCloud2 carries {len(data)} bytes, expected {height * msg.row_step} "
            f"({height} rows of {msg.row_step})"
        )
    rows = data[: height * msg.row_step].reshape(height, msg.row_step)[:, : width * msg.point_step]
    raw = np.ascontiguousarray(rows).view(dtype).reshape(height, width)
    native = np.dtype([(name, dtype.fields[name][0].newbyteorder("=")) for name in dtype.names or ()])
    out = np.empty(raw.shape, dtype=native)
    for name in native.names or ():
        out[name] = raw[name]
    return out.reshape(n_points) if height == 1 else out


def pointcloud2_to_arrays(
    msg: PointCloud2, *, skip_invalid: bool = True
) -> tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[np.generic]]]:
    """Points (N, 3) float64 and the other fields as 1-D arrays; non-finite points dropped."""
    cloud = pointcloud2_to_structured(msg).reshape(-1)
    names = cloud.dtype.names or ()
    missing = [axis for axis in _XYZ if axis not in names]
    if missing:
        raise MessageError(f"PointCloud2 has no {', '.join(missing)} field (fields: {list(names)})")
    points = np.column_stack([cloud[axis].astype(np.float64) for axis in _XYZ])
    fields = {name: cloud[name] for name in names if name not in _XYZ}
    if skip_invalid:
        valid = np.isfinite(points).all(axis=1)
        if not valid.all():
            points = points[valid]
            fields = {name: values[valid] for name, values in fields.items()}
    return points, fields


def structured_to_pointcloud2(
    cloud: npt.NDArray[np.void],
    *,
    frame_id: str = "map",
    stamp_ns: int = 0,
    is_dense: bool | None = None,
) -> PointCloud2:
    """A PointCloud2 laying out a structured array (N,) or (H, W) field by field, no padding."""
    if cloud.dtype.names is None:
        raise MessageError("structured_to_pointcloud2 needs a structured array")
    fields: list[PointField] = []
    offset = 0
    packed_names = []
    for name in cloud.dtype.names:
        field_dtype = cloud.dtype.fields[name][0]
        base, shape = field_dtype.base, field_dtype.shape
        code = _DTYPE_TO_DATATYPE.get(base.newbyteorder("="))
        if code is None:
            raise MessageError(f"field {name!r} has dtype {base} that PointCloud2 cannot carry")
        count = int(np.prod(shape)) if shape else 1
        fields.append(PointField(name=name, offset=offset, datatype=code, count=count))
        packed_names.append((name, base.newbyteorder("<"), shape) if shape else (name, base.newbyteorder("<")))
        offset += base.itemsize * count
    packed = np.empty(cloud.shape, dtype=np.dtype(packed_names))
    for name in cloud.dtype.names:
        packed[name] = cloud[name]
    height, width = (1, cloud.shape[0]) if cloud.ndim == 1 else cloud.shape
    msg = PointCloud2()
    msg.header = Header(frame_id=frame_id, stamp=to_time_msg(stamp_ns))
    msg.height, msg.width = int(height), int(width)
    msg.fields = fields
    msg.is_bigendian = False
    msg.point_step = offset
    msg.row_step = offset * int(width)
    if is_dense is None:
        xyz = [name for name in _XYZ if name in cloud.dtype.names]
        is_dense = bool(all(np.isfinite(cloud[name]).all() for name in xyz))
    msg.is_dense = is_dense
    msg.data = array.array("B", packed.tobytes())
    return msg


def to_pointcloud2(
    points_m: npt.ArrayLike,
    *,
    frame_id: str = "map",
    stamp_ns: int = 0,
    fields: Mapping[str, npt.ArrayLike] | None = None,
) -> PointCloud2:
    """A PointCloud2 of float32 x, y, z (N, 3) plus extra 1-D per-point fields (dtype kept)."""
    xyz = np.asarray(points_m, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise MessageError(f"points must be N x 3, got shape {xyz.shape}")
    extras = {name: np.asarray(values) for name, values in (fields or {}).items()}
    for name, values in extras.items():
        if name in _XYZ:
            raise MessageError(f"extra field {name!r} clashes with x, y, z")
        if values.shape != (len(xyz),):
            raise MessageError(f"field {name!r} has shape {values.shape}, expected ({len(xyz)},)")
    dtype = np.dtype([(axis, np.float32) for axis in _XYZ] + [(n, v.dtype) for n, v in extras.items()])
    cloud = np.empty(len(xyz), dtype=dtype)
    for column, axis in enumerate(_XYZ):
        cloud[axis] = xyz[:, column]
    for name, values in extras.items():
        cloud[name] = values
    return structured_to_pointcloud2(cloud, frame_id=frame_id, stamp_ns=stamp_ns)
