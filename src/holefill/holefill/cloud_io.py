"""One reader for every point cloud format holefill accepts, and a PLY writer.

Formats: PLY (ascii, binary little/big endian), PCD (ascii, binary, binary_compressed),
XYZ/TXT/CSV/PTS text, E57 (pye57), LAS/LAZ (laspy), NPY. Every failure raises
:class:`CloudFormatError` naming the file and the problem.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from holefill.errors import CloudFormatError

__all__ = ["SUPPORTED_SUFFIXES", "PointCloud", "read_cloud", "read_points", "write_ply"]

SUPPORTED_SUFFIXES = (".ply", ".pcd", ".xyz", ".txt", ".csv", ".pts", ".e57", ".las", ".laz", ".npy")


@dataclass(frozen=True)
class PointCloud:
    """Points in metres (N, 3, float64) with optional per-point fields of length N."""

    points_m: npt.NDArray[np.float64]
    fields: dict[str, npt.NDArray[np.generic]] = field(default_factory=dict)
    source: str = ""
    dropped_invalid: int = 0

    def __len__(self) -> int:
        return len(self.points_m)


def read_points(path: str | Path) -> npt.NDArray[np.float64]:
    """Only the (N, 3) float64 coordinates of a cloud file."""
    return read_cloud(path).points_m


def read_cloud(path: str | Path, *, allow_empty: bool = False) -> PointCloud:
    """Read a cloud file by its suffix; non-finite points are dropped and counted."""
    file = Path(path)
    if not file.exists():
        raise CloudFormatError(f"{file}: no such file")
    if not file.is_file():
        raise CloudFormatError(f"{file}: not a regular file")
    suffix = file.suffix.lower()
    reader = _READERS.get(suffix)
    if reader is None:
        raise CloudFormatError(
            f"{file}: unknown cloud format {suffix or '(no suffix)'!r}; "
            f"supported: {', '.join(SUPPORTED_SUFFIXES)}"
        )
    try:
        points, fields = reader(file)
    except CloudFormatError:
        raise
    except (ValueError, KeyError, IndexError, OSError, UnicodeDecodeError, RuntimeError) as exc:
        raise CloudFormatError(f"{file}: cannot parse as {suffix[1:].upper()}: {exc}") from exc
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    fields = {name: np.asarray(values).reshape(-1) for name, values in fields.items()}
    for name, values in fields.items():
        if len(values) != len(points):
            raise CloudFormatError(f"{file}: field {name!r} has {len(values)} values for {len(points)} points")
    valid = np.isfinite(points).all(axis=1)
    dropped = int((~valid).sum())
    if dropped:
        points = points[valid]
        fields = {name: values[valid] for name, values in fields.items()}
    if len(points) == 0 and not allow_empty:
        detail = f" ({dropped} non-finite points dropped)" if dropped else ""
        raise CloudFormatError(f"{file}: the cloud has no valid points{detail}")
    return PointCloud(points_m=points, fields=fields, source=str(file), dropped_invalid=dropped)


# --------------------------------------------------------------------------- PLY

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_PLY_NAMES = {np.dtype(v).str[1:]: k for k, v in reversed(list(_PLY_TYPES.items()))}


def _split_header(data: bytes, end_marker: bytes, file: Path) -> tuple[list[str], int]:
    end = data.find(end_marker)
    if end < 0:
        raise CloudFormatError(f"{file}: header has no {end_marker.decode().strip()!r} line")
    body_start = data.index(b"\n", end) + 1
    header = data[:body_start].decode("ascii", errors="strict")
    return [line.strip() for line in header.splitlines() if line.strip()], body_start


def _read_ply(file: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    data = file.read_bytes()
    if not data.startswith(b"ply"):
        raise CloudFormatError(f"{file}: not a PLY file (no 'ply' magic)")
    lines, body_start = _split_header(data, b"end_header", file)
    fmt = ""
    elements: list[tuple[str, int, list[tuple[str, str, str | None]]]] = []
    for line in lines[1:]:
        words = line.split()
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property":
            if not elements:
                raise CloudFormatError(f"{file}: property before any element")
            if words[1] == "list":
                elements[-1][2].append((words[4], _PLY_TYPES[words[3]], _PLY_TYPES[words[2]]))
            else:
                elements[-1][2].append((words[2], _PLY_TYPES[words[1]], None))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise CloudFormatError(f"{file}: unsupported PLY format {fmt!r}")
    vertex = next((e for e in elements if e[0] == "vertex"), None)
    if vertex is None:
        raise CloudFormatError(f"{file}: PLY has no vertex element")
    before = elements[: elements.index(vertex)]
    if any(count for _, count, _ in before):
        raise CloudFormatError(f"{file}: PLY elements before 'vertex' are not supported")
    name_set = [p[0] for p in vertex[2]]
    if any(p[2] is not None for p in vertex[2]):
        raise CloudFormatError(f"{file}: list properties in the vertex element are not supported")
    for axis in "xyz":
        if axis not in name_set:
            raise CloudFormatError(f"{file}: PLY vertex element has no {axis!r} property")
    count = vertex[1]
    if fmt == "ascii":
        text = data[body_start:].decode("ascii").split("\n", count)[:count]
        table = np.loadtxt(text, ndmin=2) if count else np.empty((0, len(name_set)))
        if table.shape[0] != count:
            raise CloudFormatError(f"{file}: PLY declares {count} vertices, found {table.shape[0]}")
        columns = {name: table[:, i].astype(dtype) for i, (name, dtype, _) in enumerate(vertex[2])}
    else:
        order = "<" if fmt == "binary_little_endian" else ">"
        dtype = np.dtype([(name, order + t) for name, t, _ in vertex[2]])
        needed = dtype.itemsize * count
        if len(data) - body_start < needed:
            raise CloudFormatError(
                f"{file}: PLY is truncated: {len(data) - body_start} bytes of vertex data, need {needed}"
            )
        table = np.frombuffer(data, dtype=dtype, count=count, offset=body_start)
        columns = {name: table[name].astype(table.dtype[name].newbyteorder("=")) for name in name_set}
    points = np.column_stack([columns.pop(axis).astype(np.float64) for axis in "xyz"])
    return points, columns


def write_ply(
    path: str | Path,
    points_m: npt.ArrayLike,
    fields: Mapping[str, npt.ArrayLike] | None = None,
) -> None:
    """Write a binary little-endian PLY: double x, y, z plus one property per extra field."""
    xyz = np.asarray(points_m, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise CloudFormatError(f"{path}: points must be N x 3, got shape {xyz.shape}")
    extras = {name: np.asarray(values) for name, values in (fields or {}).items()}
    columns = [("x", np.dtype("<f8")), ("y", np.dtype("<f8")), ("z", np.dtype("<f8"))]
    for name, values in extras.items():
        if values.shape != (len(xyz),):
            raise CloudFormatError(f"{path}: field {name!r} has shape {values.shape}, expected ({len(xyz)},)")
        kind = values.dtype.newbyteorder("<")
        if kind.str[1:] not in _PLY_NAMES:
            raise CloudFormatError(f"{path}: field {name!r} of dtype {values.dtype} has no PLY type")
        columns.append((name, kind))
    table = np.empty(len(xyz), dtype=np.dtype(columns))
    table["x"], table["y"], table["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    for name, values in extras.items():
        table[name] = values
    header = ["ply", "format binary_little_endian 1.0", "comment written by holefill", f"element vertex {len(xyz)}"]
    header += [f"property {_PLY_NAMES[dtype.str[1:]]} {name}" for name, dtype in columns]
    header.append("end_header")
    with open(path, "wb") as out:
        out.write(("\n".join(header) + "\n").encode("ascii"))
        out.write(table.tobytes())


# --------------------------------------------------------------------------- PCD

_PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4",
              ("I", 8): "i8", ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8"}


def lzf_decompress(data: bytes, expected_size: int) -> bytes:
    """Decompress an LZF block (the codec of PCD ``binary_compressed``)."""
    out = bytearray(expected_size)
    i = o = 0
    n = len(data)
    while i < n:
        ctrl = data[i]
        i += 1
        if ctrl < 32:
            length = ctrl + 1
            if i + length > n or o + length > expected_size:
                raise CloudFormatError("LZF literal run overruns the buffer")
            out[o : o + length] = data[i : i + length]
            i += length
            o += length
            continue
        length = ctrl >> 5
        if length == 7:
            length += data[i]
            i += 1
        length += 2
        ref = o - ((ctrl & 0x1F) << 8) - data[i] - 1
        i += 1
        if ref < 0 or o + length > expected_size:
            raise CloudFormatError("LZF back reference out of range")
        if ref + length <= o:
            out[o : o + length] = out[ref : ref + length]
        else:
            for k in range(length):
                out[o + k] = out[ref + k]
        o += length
    if o != expected_size:
        raise CloudFormatError(f"LZF data gives {o} bytes, header says {expected_size}")
    return bytes(out)


def _read_pcd(file: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    raw = file.read_bytes()
    match = re.search(rb"^DATA[ \t]+(\S+)[^\n]*\n", raw, flags=re.MULTILINE)
    if match is None or not raw.lstrip().startswith((b"#", b"VERSION", b"FIELDS")):
        raise CloudFormatError(f"{file}: not a PCD file (no header with a DATA line)")
    header: dict[str, list[str]] = {}
    for line in raw[: match.start()].decode("ascii").splitlines():
        words = line.split()
        if words and not words[0].startswith("#"):
            header[words[0].upper()] = words[1:]
    mode = match.group(1).decode("ascii").lower()
    body = raw[match.end() :]
    names = header.get("FIELDS") or header.get("COLUMNS")
    if not names:
        raise CloudFormatError(f"{file}: PCD header has no FIELDS line")
    sizes = [int(s) for s in header.get("SIZE", ["4"] * len(names))]
    types = header.get("TYPE", ["F"] * len(names))
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(names))]
    if not (len(sizes) == len(types) == len(counts) == len(names)):
        raise CloudFormatError(f"{file}: PCD FIELDS, SIZE, TYPE and COUNT disagree in length")
    width = int(header.get("WIDTH", ["0"])[0])
    height = int(header.get("HEIGHT", ["1"])[0])
    n_points = int(header.get("POINTS", [str(width * height)])[0])
    columns: list[tuple[str, str, int]] = []
    for name, size, kind, count in zip(names, sizes, types, counts, strict=True):
        code = _PCD_TYPES.get((kind.upper(), size))
        if code is None:
            raise CloudFormatError(f"{file}: PCD field {name!r} has unsupported TYPE {kind} SIZE {size}")
        columns.append((name, code, count))
    if mode == "ascii":
        lines = body.decode("ascii").split("\n")
        table = np.loadtxt([ln for ln in lines if ln.strip()][:n_points], ndmin=2, dtype=np.float64)
        if table.shape[0] != n_points:
            raise CloudFormatError(f"{file}: PCD declares {n_points} points, found {table.shape[0]}")
        values: dict[str, np.ndarray] = {}
        col = 0
        for name, code, count in columns:
            values[name] = table[:, col : col + count].astype(code).squeeze(axis=1) if count == 1 else table[:, col : col + count].astype(code)
            col += count
    elif mode == "binary":
        dtype = np.dtype([(n, "<" + c, (k,)) if k > 1 else (n, "<" + c) for n, c, k in columns])
        if len(body) < dtype.itemsize * n_points:
            raise CloudFormatError(f"{file}: PCD binary data is truncated")
        table = np.frombuffer(body, dtype=dtype, count=n_points)
        values = {name: table[name].copy() for name, _, _ in columns}
    elif mode == "binary_compressed":
        if len(body) < 8:
            raise CloudFormatError(f"{file}: PCD compressed data is truncated")
        packed, unpacked = np.frombuffer(body[:8], dtype="<u4")
        if len(body) < 8 + int(packed):
            raise CloudFormatError(f"{file}: PCD compressed data is truncated")
        flat = lzf_decompress(body[8 : 8 + int(packed)], int(unpacked))
        values = {}
        offset = 0
        for name, code, count in columns:
            dtype = np.dtype("<" + code)
            size = dtype.itemsize * count * n_points
            if offset + size > len(flat):
                raise CloudFormatError(f"{file}: PCD compressed data is shorter than its fields")
            block = np.frombuffer(flat, dtype=dtype, count=count * n_points, offset=offset)
            values[name] = block.reshape(n_points, count).squeeze(axis=1) if count == 1 else block.reshape(n_points, count)
            offset += size
    else:
        raise CloudFormatError(f"{file}: unsupported PCD DATA mode {mode!r}")
    for axis in "xyz":
        if axis not in values:
            raise CloudFormatError(f"{file}: PCD has no {axis!r} field (fields: {names})")
    points = np.column_stack([values.pop(axis).astype(np.float64) for axis in "xyz"])
    fields = {name: v for name, v in values.items() if v.ndim == 1 and name != "_"}
    return points, fields


# --------------------------------------------------------------------------- text, E57, LAS, NPY

def _read_text(file: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    with open(file, encoding="utf-8") as stream:
        lines = [ln for ln in stream if ln.strip() and not ln.lstrip().startswith(("#", "//"))]
    if lines and re.fullmatch(r"\s*\d+\s*", lines[0]):
        lines = lines[1:]
    if lines and re.search(r"[A-Za-z]", lines[0]) and not re.fullmatch(r"[\s\d.eE+\-,;]+", lines[0]):
        lines = lines[1:]
    if not lines:
        return np.empty((0, 3)), {}
    delimiter = "," if "," in lines[0] else (";" if ";" in lines[0] else None)
    table = np.loadtxt(lines, delimiter=delimiter, ndmin=2, dtype=np.float64)
    if table.shape[1] < 3:
        raise CloudFormatError(f"{file}: text cloud needs at least 3 columns, found {table.shape[1]}")
    extra = table[:, 3:]
    fields: dict[str, np.ndarray] = {}
    if extra.shape[1] in (1, 4):
        fields["intensity"] = extra[:, 0].astype(np.float32)
        extra = extra[:, 1:]
    if extra.shape[1] == 3:
        fields.update({c: extra[:, i].astype(np.uint8) for i, c in enumerate(("r", "g", "b"))})
    return table[:, :3], fields


def _read_e57(file: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    import pye57

    try:
        e57 = pye57.E57(str(file))
    except Exception as exc:  # pye57 raises bare libE57 exceptions
        raise CloudFormatError(f"{file}: cannot open as E57: {exc}") from exc
    parts, intensity, scans = [], [], []
    for index in range(e57.scan_count):
        scan = e57.read_scan(index, intensity=True, transform=True, ignore_missing_fields=True)
        xyz = np.column_stack([scan["cartesianX"], scan["cartesianY"], scan["cartesianZ"]])
        parts.append(xyz)
        scans.append(np.full(len(xyz), index, dtype=np.uint16))
        if "intensity" in scan:
            intensity.append(np.asarray(scan["intensity"], dtype=np.float32))
    if not parts:
        return np.empty((0, 3)), {}
    fields = {"scan": np.concatenate(scans)}
    if len(intensity) == len(parts):
        fields["intensity"] = np.concatenate(intensity)
    return np.vstack(parts), fields


def _read_las(file: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    import laspy

    try:
        las = laspy.read(str(file))
    except laspy.errors.LaspyException as exc:
        raise CloudFormatError(f"{file}: cannot read as LAS/LAZ: {exc}") from exc
    points = np.column_stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)])
    fields = {"intensity": np.asarray(las.intensity, dtype=np.float32)}
    if "classification" in las.point_format.dimension_names:
        fields["classification"] = np.asarray(las.classification, dtype=np.uint8)
    return points, fields


def _read_npy(file: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    array = np.load(file, allow_pickle=False)
    if array.dtype.names:
        for axis in "xyz":
            if axis not in array.dtype.names:
                raise CloudFormatError(f"{file}: structured NPY has no {axis!r} field")
        flat = array.reshape(-1)
        points = np.column_stack([flat[axis] for axis in "xyz"])
        return points, {n: flat[n] for n in array.dtype.names if n not in "xyz" and flat[n].ndim == 1}
    if array.ndim != 2 or array.shape[1] < 3:
        raise CloudFormatError(f"{file}: NPY must be N x 3 (or more columns), got shape {array.shape}")
    fields = {f"column{i}": array[:, i] for i in range(3, array.shape[1])}
    return array[:, :3], fields


_READERS = {
    ".ply": _read_ply, ".pcd": _read_pcd, ".xyz": _read_text, ".txt": _read_text,
    ".csv": _read_text, ".pts": _read_text, ".e57": _read_e57, ".las": _read_las,
    ".laz": _read_las, ".npy": _read_npy,
}
