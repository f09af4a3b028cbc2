"""TSPLIB / GTSP-LIB reading and writing, with the TSPLIB 95 distance rules."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from gtsp_solver.errors import TsplibFormatError
from gtsp_solver.instance import GtspInstance
from gtsp_solver.tsplib import EXPLICIT_FORMATS, coords_to_matrix, read_gtsp, write_gtsp

KNOWN_TOURS = json.loads((Path(__file__).parent / "known_tours.json").read_text())


@pytest.mark.parametrize("name", sorted(KNOWN_TOURS))
def test_known_tour_costs_reproduce_best_known(gtsplib: Path, name: str) -> None:
    instance = read_gtsp(gtsplib / f"{name}.gtsp")
    tour = [v - 1 for v in KNOWN_TOURS[name]["tour"]]
    instance.check_tour(tour)
    assert instance.tour_cost(tour) == KNOWN_TOURS[name]["best_known"]


def test_euc_2d_rounds_to_nearest_integer() -> None:
    coords = np.array([[0.0, 0.0], [3.0, 4.4], [0.0, 2.5], [0.0, 2.49]])
    matrix = coords_to_matrix(coords, "EUC_2D")
    assert matrix[0, 1] == 5.0  # 5.325
    assert matrix[0, 2] == 3.0  # 2.5 rounds up
    assert matrix[0, 3] == 2.0


def test_ceil_2d_rounds_up() -> None:
    matrix = coords_to_matrix(np.array([[0.0, 0.0], [3.0, 4.01]]), "CEIL_2D")
    assert matrix[0, 1] == 6.0


def test_att_pseudo_euclidean() -> None:
    # r = sqrt(d^2 / 10); t = nint(r); the distance is t + 1 when t < r, else t
    matrix = coords_to_matrix(np.array([[0.0, 0.0], [100.0, 0.0], [9.0, 3.0], [10.0, 0.0]]),
                              "ATT")
    assert matrix[0, 1] == 32.0  # r = 31.62, t = 32
    assert matrix[0, 2] == 3.0  # r = 3 exactly
    assert matrix[0, 3] == 4.0  # r = 3.16, t = 3 < r


def test_geo_uses_truncated_degrees_and_tsplib_radius() -> None:
    # 1 degree of latitude on the TSPLIB sphere: 6378.388 * pi/180 ~ 111.3 km -> int(+1) = 112
    matrix = coords_to_matrix(np.array([[10.0, 20.0], [11.0, 20.0]]), "GEO")
    assert matrix[0, 1] == 112.0
    # 10.30 is 10 degrees 30 minutes = 10.5 degrees: half a degree -> 56 km
    matrix = coords_to_matrix(np.array([[10.0, 20.0], [10.30, 20.0]]), "GEO")
    assert matrix[0, 1] == 56.0


def _explicit_text(fmt: str, matrix: np.ndarray) -> str:
    n = matrix.shape[0]
    rows = {
        "FULL_MATRIX": [matrix[i, j] for i in range(n) for j in range(n)],
        "UPPER_ROW": [matrix[i, j] for i in range(n) for j in range(i + 1, n)],
        "LOWER_ROW": [matrix[i, j] for i in range(n) for j in range(i)],
        "UPPER_DIAG_ROW": [matrix[i, j] for i in range(n) for j in range(i, n)],
        "LOWER_DIAG_ROW": [matrix[i, j] for i in range(n) for j in range(i + 1)],
        "UPPER_COL": [matrix[i, j] for j in range(n) for i in range(j)],
        "LOWER_COL": [matrix[i, j] for j in range(n) for i in range(j + 1, n)],
        "UPPER_DIAG_COL": [matrix[i, j] for j in range(n) for i in range(j + 1)],
        "LOWER_DIAG_COL": [matrix[i, j] for j in range(n) for i in range(j, n)],
    }[fmt]
    values = " ".join(str(int(v)) for v in rows)
    return (f"NAME: t\nTYPE: GTSP\nDIMENSION: {n}\nGTSP_SETS: 2\nEDGE_WEIGHT_TYPE: EXPLICIT\n"
            f"EDGE_WEIGHT_FORMAT: {fmt}\nEDGE_WEIGHT_SECTION\n{values}\n"
            "GTSP_SET_SECTION\n1 1 2 -1\n2 3 4 -1\nEOF\n")


@pytest.mark.parametrize("fmt", EXPLICIT_FORMATS)
def test_explicit_formats_decode_the_same_matrix(tmp_path: Path, fmt: str) -> None:
    rng = np.random.default_rng(3)
    half = rng.integers(1, 50, size=(4, 4)).astype(np.float64)
    matrix = np.triu(half, 1) + np.triu(half, 1).T
    file = tmp_path / "t.gtsp"
    file.write_text(_explicit_text(fmt, matrix))
    instance = read_gtsp(file)
    np.testing.assert_array_equal(instance.cost_matrix, matrix)
    assert [c.tolist() for c in instance.clusters] == [[0, 1], [2, 3]]


def test_round_trip_asymmetric_integer(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    matrix = rng.integers(0, 1000, size=(6, 6)).astype(np.float64)
    original = GtspInstance(clusters=(np.array([0, 3]), np.array([1, 2, 5]), np.array([4])),
                            cost_matrix=matrix, name="rt", integral=True)
    write_gtsp(tmp_path / "rt.gtsp", original)
    back = read_gtsp(tmp_path / "rt.gtsp")
    np.testing.assert_array_equal(back.cost_matrix, matrix)
    assert [c.tolist() for c in back.clusters] == [[0, 3], [1, 2, 5], [4]]
    assert back.name == "rt" and not back.symmetric


def test_round_trip_float_coordinates(tmp_path: Path) -> None:
    pts = np.random.default_rng(2).random((5, 3))
    original = GtspInstance(clusters=(np.array([0, 1]), np.array([2, 3, 4])), coords=pts)
    write_gtsp(tmp_path / "f.gtsp", original)
    back = read_gtsp(tmp_path / "f.gtsp")
    np.testing.assert_allclose(back.cost_matrix,
                               np.linalg.norm(pts[:, None] - pts[None], axis=2), rtol=1e-15)


def test_plain_tsp_file_gives_one_cluster_per_node(tmp_path: Path) -> None:
    file = tmp_path / "sq.tsp"
    file.write_text("NAME : sq\nTYPE : TSP\nDIMENSION : 4\nEDGE_WEIGHT_TYPE : EUC_2D\n"
                    "NODE_COORD_SECTION\n1 0 0\n2 10 0\n3 10 10\n4 0 10\nEOF\n")
    instance = read_gtsp(file)
    assert instance.n_clusters == 4
    assert instance.tour_cost([0, 1, 2, 3]) == 40.0


def test_header_without_colon_is_accepted(tmp_path: Path) -> None:
    file = tmp_path / "a.gtsp"
    file.write_text("NAME : a\nTYPE  AGTSP\nDIMENSION : 2\nGTSP_SETS : 2\n"
                    "EDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\n"
                    "EDGE_WEIGHT_SECTION\n0 5\n7 0\nGTSP_SET_SECTION\n1 1 -1\n2 2 -1\nEOF\n")
    assert read_gtsp(file).tour_cost([0, 1]) == 12.0


def test_unterminated_set_is_a_format_error(tmp_path: Path) -> None:
    file = tmp_path / "bad.gtsp"
    file.write_text("NAME : b\nTYPE : GTSP\nDIMENSION : 2\nGTSP_SETS : 1\n"
                    "EDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n1 0 0\n2 1 1\n"
                    "GTSP_SET_SECTION\n1 1 2\nEOF\n")
    with pytest.raises(TsplibFormatError, match="not terminated"):
        read_gtsp(file)


def test_missing_file_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(TsplibFormatError, match=r"missing\.gtsp"):
        read_gtsp(tmp_path / "missing.gtsp")
