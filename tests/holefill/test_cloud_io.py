"""The shared cloud reader: every format, round trips, and clear errors for bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from holefill.cloud_io import lzf_decompress, read_cloud, write_ply
from holefill.errors import CloudFormatError

RNG = np.random.default_rng(7)
POINTS = RNG.normal(size=(50, 3)) * 3 + 1e5  # large offsets must survive


def test_ply_binary_round_trip_keeps_fields(tmp_path: Path) -> None:
    station = RNG.integers(0, 9, 50).astype(np.uint16)
    intensity = RNG.random(50).astype(np.float32)
    write_ply(tmp_path / "c.ply", POINTS, {"station": station, "intensity": intensity})
    cloud = read_cloud(tmp_path / "c.ply")
    np.testing.assert_array_equal(cloud.points_m, POINTS)
    np.testing.assert_array_equal(cloud.fields["station"], station)
    np.testing.assert_array_equal(cloud.fields["intensity"], intensity)


def test_ply_ascii_with_faces_after_vertices(tmp_path: Path) -> None:
    text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n" \
           "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
    (tmp_path / "a.ply").write_text(text)
    assert read_cloud(tmp_path / "a.ply").points_m.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]


def _pcd_header(mode: str, n: int) -> bytes:
    return (f"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
            f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {mode}\n").encode()


def test_pcd_ascii_and_binary(tmp_path: Path) -> None:
    table = np.column_stack([POINTS[:5] - 1e5, np.arange(5)]).astype(np.float32)
    (tmp_path / "a.pcd").write_bytes(_pcd_header("ascii", 5) + "\n".join(" ".join(map(str, r)) for r in table).encode())
    (tmp_path / "b.pcd").write_bytes(_pcd_header("binary", 5) + table.tobytes())
    for name in ("a.pcd", "b.pcd"):
        cloud = read_cloud(tmp_path / name)
        np.testing.assert_allclose(cloud.points_m, table[:, :3], rtol=1e-6)
        np.testing.assert_array_equal(cloud.fields["intensity"], table[:, 3])


def _lzf_literals(data: bytes) -> bytes:
    """A valid LZF stream made only of literal runs (what a compressor may emit)."""
    out = bytearray()
    for start in range(0, len(data), 32):
        chunk = data[start : start + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


def test_pcd_binary_compressed_field_major_layout(tmp_path: Path) -> None:
    n = 7
    columns = [np.arange(n, dtype=np.float32) + k for k in range(4)]
    flat = b"".join(c.tobytes() for c in columns)
    packed = _lzf_literals(flat)
    body = np.array([len(packed), len(flat)], dtype="<u4").tobytes() + packed
    (tmp_path / "c.pcd").write_bytes(_pcd_header("binary_compressed", n) + body)
    cloud = read_cloud(tmp_path / "c.pcd")
    np.testing.assert_array_equal(cloud.points_m[:, 1], columns[1])
    np.testing.assert_array_equal(cloud.fields["intensity"], columns[3])


def test_lzf_back_reference_with_overlap() -> None:
    # literal "ab", then a back reference of length 6 at distance 2: "abababab"
    stream = bytes([1]) + b"ab" + bytes([(4 << 5) | 0, 1])
    assert lzf_decompress(stream, 8) == b"abababab"


def test_text_npy_and_nan_points_dropped(tmp_path: Path) -> None:
    (tmp_path / "c.xyz").write_text("1 2 3 0.5\n4 5 6 0.7\nnan 0 0 0.1\n")
    cloud = read_cloud(tmp_path / "c.xyz")
    assert cloud.points_m.tolist() == [[1, 2, 3], [4, 5, 6]] and cloud.dropped_invalid == 1
    np.save(tmp_path / "c.npy", POINTS)
    np.testing.assert_array_equal(read_cloud(tmp_path / "c.npy").points_m, POINTS)


def test_las_round_trip(tmp_path: Path) -> None:
    import laspy

    header = laspy.LasHeader(point_format=3, version="1.2")
    header.scales = np.array([0.001, 0.001, 0.001])
    header.offsets = POINTS.min(axis=0)
    las = laspy.LasData(header)
    las.x, las.y, las.z = POINTS[:, 0], POINTS[:, 1], POINTS[:, 2]
    las.write(tmp_path / "c.las")
    np.testing.assert_allclose(read_cloud(tmp_path / "c.las").points_m, POINTS, atol=1e-3)


def test_real_scans_from_shared_data(shared_data: Path) -> None:
    room = read_cloud(shared_data / "scans" / "room_scan1.pcd")
    assert len(room) == 112586
    office = read_cloud(shared_data / "scans" / "office1.pcd")
    assert len(office) == 254456 and office.dropped_invalid == 640 * 480 - 254456
    bunny = read_cloud(shared_data / "scans" / "bunnyDouble.e57")
    assert len(bunny) == 30571


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("missing.ply", None, "no such file"),
        ("garbage.ply", b"\x00\x01garbage" * 10, "not a PLY file"),
        ("garbage.pcd", b"hello world\n", "not a PCD file"),
        ("short.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\n"
                      b"property float y\nproperty float z\nend_header\n\x00\x00", "truncated"),
        ("words.xyz", b"a b c\nd e f\n", "cannot parse"),
        ("empty.xyz", b"", "no valid points"),
        ("cloud.abc", b"1 2 3", "unknown cloud format"),
        ("garbage.e57", b"not an e57 file at all", "E57"),
    ],
)
def test_bad_files_raise_clear_errors_naming_the_file(tmp_path: Path, name: str, content: bytes | None, message: str) -> None:
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(CloudFormatError, match=message) as info:
        read_cloud(path)
    assert name in str(info.value)
