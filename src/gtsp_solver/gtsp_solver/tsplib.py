"""TSPLIB / GTSP-LIB reader and writer following the TSPLIB 95 distance rules exactly.

Coordinate types EUC_2D, EUC_3D, CEIL_2D, MAN_2D, MAN_3D, MAX_2D, MAX_3D, GEO and ATT are
turned into an integer cost matrix with the TSPLIB formulas (Reinelt 1995, section 2); EXPLICIT
weights are read in every TSPLIB matrix format. ``GTSP_SET_SECTION`` gives the clusters; a plain
TSP file gives one cluster per node.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gtsp_solver.errors import GtspError, TsplibFormatError
from gtsp_solver.instance import GtspInstance

__all__ = ["EXPLICIT_FORMATS", "TsplibHeader", "coords_to_matrix", "read_gtsp", "write_gtsp"]

#: Edge weight formats of EXPLICIT instances.
EXPLICIT_FORMATS = (
    "FULL_MATRIX", "UPPER_ROW", "LOWER_ROW", "UPPER_DIAG_ROW", "LOWER_DIAG_ROW",
    "UPPER_COL", "LOWER_COL", "UPPER_DIAG_COL", "LOWER_DIAG_COL",
)
_COORD_TYPES = ("EUC_2D", "EUC_3D", "CEIL_2D", "MAN_2D", "MAN_3D", "MAX_2D", "MAX_3D",
                "GEO", "ATT")
_SECTIONS = ("NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "GTSP_SET_SECTION",
             "DISPLAY_DATA_SECTION", "FIXED_EDGES_SECTION", "DEPOT_SECTION", "DEMAND_SECTION",
             "TOUR_SECTION")
_GEO_PI = 3.141592
_GEO_RADIUS_KM = 6378.388


@dataclass(frozen=True)
class TsplibHeader:
    """The specification part of a TSPLIB file that matters for costs."""

    name: str
    problem_type: str
    dimension: int
    edge_weight_type: str
    edge_weight_format: str


def _nint(x: np.ndarray) -> np.ndarray:
    """TSPLIB ``nint``: ``(int)(x + 0.5)`` for the non-negative distances it is applied to."""
    return np.floor(x + 0.5)


def _geo_radians(x: np.ndarray) -> np.ndarray:
    """TSPLIB GEO: DDD.MM degrees-minutes to radians, degrees truncated as in ``(int) x``."""
    deg = np.trunc(x)
    minutes = x - deg
    return _GEO_PI * (deg + 5.0 * minutes / 3.0) / 180.0


def coords_to_matrix(coords: np.ndarray, edge_weight_type: str) -> np.ndarray:
    """Integer-valued (float64) n x n cost matrix of ``coords`` by the TSPLIB rule named."""
    kind = edge_weight_type.upper()
    xyz = np.asarray(coords, dtype=np.float64)
    if kind == "GEO":
        lat = _geo_radians(xyz[:, 0])
        lon = _geo_radians(xyz[:, 1])
        q1 = np.cos(lon[:, None] - lon[None, :])
        q2 = np.cos(lat[:, None] - lat[None, :])
        q3 = np.cos(lat[:, None] + lat[None, :])
        arg = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
        matrix = np.trunc(_GEO_RADIUS_KM * np.arccos(arg) + 1.0)
        np.fill_diagonal(matrix, 0.0)
        return matrix
    dims = 3 if kind.endswith("_3D") else 2
    if xyz.shape[1] < dims:
        raise TsplibFormatError(f"{kind} needs {dims} coordinates per node")
    diff = xyz[:, None, :dims] - xyz[None, :, :dims]
    if kind in ("EUC_2D", "EUC_3D"):
        return _nint(np.sqrt((diff**2).sum(axis=2)))
    if kind == "CEIL_2D":
        return np.ceil(np.sqrt((diff**2).sum(axis=2)))
    if kind in ("MAN_2D", "MAN_3D"):
        return _nint(np.abs(diff).sum(axis=2))
    if kind in ("MAX_2D", "MAX_3D"):
        return np.max(_nint(np.abs(diff)), axis=2)
    if kind == "ATT":
        r = np.sqrt((diff**2).sum(axis=2) / 10.0)
        t = _nint(r)
        return np.where(t < r, t + 1.0, t)
    raise TsplibFormatError(f"unsupported EDGE_WEIGHT_TYPE {edge_weight_type}")


def _explicit_matrix(values: np.ndarray, n: int, fmt: str) -> np.ndarray:
    """Fill an n x n matrix from the EXPLICIT values in TSPLIB format ``fmt``."""
    if fmt == "FULL_MATRIX":
        if values.size < n * n:
            raise TsplibFormatError(f"FULL_MATRIX needs {n * n} values, got {values.size}")
        return values[: n * n].reshape(n, n).copy()
    diag = "DIAG" in fmt
    # Row-wise upper == column-wise lower and vice versa, so map all to two cases.
    upper_rows = fmt in ("UPPER_ROW", "UPPER_DIAG_ROW", "LOWER_COL", "LOWER_DIAG_COL")
    idx_i, idx_j = np.triu_indices(n, k=0 if diag else 1) if upper_rows else \
        np.tril_indices(n, k=0 if diag else -1)
    if values.size < idx_i.size:
        raise TsplibFormatError(f"{fmt} needs {idx_i.size} values, got {values.size}")
    matrix = np.zeros((n, n), dtype=np.float64)
    matrix[idx_i, idx_j] = values[: idx_i.size]
    matrix[idx_j, idx_i] = values[: idx_i.size]
    return matrix


def _split(text: str) -> tuple[dict[str, str], dict[str, list[str]]]:
    """Header keywords and the numeric tokens of each data section."""
    header: dict[str, str] = {}
    sections: dict[str, list[str]] = {}
    current: list[str] | None = None
    for raw in text.splitlines():
        line = raw.strip()
        if not line:
            continue
        first = line.split(None, 1)[0].rstrip(":")
        if line[0].isalpha() or line[0] == "_":
            if first == "EOF":
                break
            if first in _SECTIONS:
                current = sections.setdefault(first, [])
                rest = line[len(first):].lstrip(" :")
                if rest:
                    current.extend(rest.split())
                continue
            current = None
            if ":" in line:
                key, value = line.split(":", 1)
            else:
                parts = line.split(None, 1)
                key, value = parts[0], parts[1] if len(parts) > 1 else ""
            header[key.strip().upper()] = value.strip()
            continue
        if current is None:
            raise TsplibFormatError(f"data outside a section: {line[:40]!r}")
        current.extend(line.split())
    return header, sections


def read_gtsp(path: str | os.PathLike[str]) -> GtspInstance:
    """Read a GTSP-LIB (``TYPE: GTSP|AGTSP``) or plain TSPLIB (``TSP|ATSP``) file."""
    file = Path(path)
    try:
        text = file.read_text(encoding="latin-1")
    except OSError as exc:
        raise TsplibFormatError(f"{file}: cannot read: {exc.strerror}") from exc
    try:
        return _parse(text, file.stem)
    except (ValueError, IndexError, GtspError) as exc:
        raise TsplibFormatError(f"{file}: {exc}") from exc


def _parse(text: str, default_name: str) -> GtspInstance:
    header, sections = _split(text)
    if "DIMENSION" not in header:
        raise TsplibFormatError("no DIMENSION")
    n = int(header["DIMENSION"])
    if n <= 0:
        raise TsplibFormatError(f"DIMENSION must be positive, got {n}")
    kind = header.get("EDGE_WEIGHT_TYPE", "").split()[0].upper() if header.get(
        "EDGE_WEIGHT_TYPE") else ""
    if kind == "EXPLICIT":
        fmt = header.get("EDGE_WEIGHT_FORMAT", "FULL_MATRIX").split()[0].upper()
        if fmt not in EXPLICIT_FORMATS:
            raise TsplibFormatError(f"unsupported EDGE_WEIGHT_FORMAT {fmt}")
        if "EDGE_WEIGHT_SECTION" not in sections:
            raise TsplibFormatError("EXPLICIT weights but no EDGE_WEIGHT_SECTION")
        values = np.array(sections["EDGE_WEIGHT_SECTION"], dtype=np.float64)
        matrix = _explicit_matrix(values, n, fmt)
    elif kind in _COORD_TYPES:
        if "NODE_COORD_SECTION" not in sections:
            raise TsplibFormatError(f"{kind} weights but no NODE_COORD_SECTION")
        tokens = sections["NODE_COORD_SECTION"]
        per = 4 if kind.endswith("_3D") else 3
        if len(tokens) < n * per:
            raise TsplibFormatError(f"NODE_COORD_SECTION has {len(tokens)} values, "
                                    f"needs {n * per}")
        table = np.array(tokens[: n * per], dtype=np.float64).reshape(n, per)
        ids = table[:, 0].astype(np.int64)
        if not np.array_equal(np.sort(ids), np.arange(1, n + 1)):
            raise TsplibFormatError("NODE_COORD_SECTION node ids are not 1..DIMENSION")
        coords = np.empty((n, per - 1), dtype=np.float64)
        coords[ids - 1] = table[:, 1:]
        matrix = coords_to_matrix(coords, kind)
    else:
        raise TsplibFormatError(f"unsupported EDGE_WEIGHT_TYPE {kind or '(missing)'}")
    clusters = _read_sets(sections.get("GTSP_SET_SECTION"), header, n)
    return GtspInstance(clusters=clusters, cost_matrix=matrix,
                        name=header.get("NAME", default_name).strip(), integral=True)


def _read_sets(tokens: list[str] | None, header: dict[str, str], n: int) -> tuple[np.ndarray, ...]:
    """Clusters from ``GTSP_SET_SECTION`` (``id v1 v2 ... -1``), or singletons for plain TSP."""
    if tokens is None:
        if "GTSP_SETS" in header:
            raise TsplibFormatError("GTSP_SETS given but no GTSP_SET_SECTION")
        return tuple(np.array([v], dtype=np.int64) for v in range(n))
    values = [int(tok) for tok in tokens]
    by_id: dict[int, list[int]] = {}
    k = 0
    while k < len(values):
        set_id = values[k]
        k += 1
        members: list[int] = []
        while k < len(values) and values[k] != -1:
            members.append(values[k] - 1)
            k += 1
        if k >= len(values):
            raise TsplibFormatError(f"set {set_id} is not terminated by -1")
        k += 1
        if set_id in by_id:
            raise TsplibFormatError(f"set {set_id} appears twice")
        by_id[set_id] = members
    expected = int(header.get("GTSP_SETS", len(by_id)))
    if len(by_id) != expected:
        raise TsplibFormatError(f"GTSP_SETS is {expected} but {len(by_id)} sets are listed")
    return tuple(np.array(by_id[key], dtype=np.int64) for key in sorted(by_id))


def _fmt(value: float, integral: bool) -> str:
    return str(int(value)) if integral else repr(float(value))


def write_gtsp(path: str | os.PathLike[str], instance: GtspInstance, *,
               comment: str = "") -> None:
    """Write ``instance`` as GTSP-LIB with EXPLICIT FULL_MATRIX weights (exact round trip)."""
    if instance.cost_matrix is not None:
        matrix = instance.cost_matrix
    else:
        coords = instance.coords
        matrix = np.sqrt(((coords[:, None, :] - coords[None, :, :]) ** 2).sum(axis=2))  # type: ignore[index]
    if not np.isfinite(matrix).all():
        raise GtspError("TSPLIB cannot express unreachable (infinite) edges")
    integral = bool(np.array_equal(matrix, np.round(matrix)))
    n = matrix.shape[0]
    kind = "GTSP" if instance.symmetric else "AGTSP"
    lines = [f"NAME : {instance.name or Path(path).stem}", f"TYPE : {kind}"]
    if comment:
        lines.append(f"COMMENT : {comment}")
    lines += [f"DIMENSION : {n}", f"GTSP_SETS : {instance.n_clusters}",
              "EDGE_WEIGHT_TYPE : EXPLICIT", "EDGE_WEIGHT_FORMAT : FULL_MATRIX",
              "EDGE_WEIGHT_SECTION"]
    lines += [" ".join(_fmt(v, integral) for v in row) for row in matrix]
    lines.append("GTSP_SET_SECTION")
    for k, members in enumerate(instance.clusters):
        lines.append(" ".join([str(k + 1), *(str(int(v) + 1) for v in members), "-1"]))
    lines.append("EOF")
    Path(path).write_text("\n".join(lines) + "\n", encoding="ascii")
