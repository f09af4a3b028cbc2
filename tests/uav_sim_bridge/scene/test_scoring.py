"""Hole scoring on synthetic truths (round holes in a floor, a one-sample strip), loops placed by hand."""

from __future__ import annotations

import numpy as np
import pytest
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.scoring import inscribed_widths_m, score_holes
from uav_sim_bridge.scene.truth import Hole, Truth


def _ring(centre: tuple[float, float], radius: float, count: int) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, count, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), np.zeros(count)])


def _disc(centre: tuple[float, float], radius: float, spacing: float) -> np.ndarray:
    g = np.arange(-radius, radius + 1e-9, spacing)
    xy = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    xy = xy[np.linalg.norm(xy, axis=1) < radius]
    return np.column_stack([xy + centre, np.zeros(len(xy))])


@pytest.fixture
def truth() -> Truth:
    """Hole 0: r = 0.5 m at (0, 0); hole 1: r = 0.3 m at (3, 0), unreachable; hole 2: tiny."""
    specs = [((0.0, 0.0), 0.5, True), ((3.0, 0.0), 0.3, False), ((0.0, 3.0), 0.04, True)]
    samples, sample_hole, boundary, boundary_hole, holes = [], [], [], [], []
    for k, (c, r, reach) in enumerate(specs):
        s = _disc(c, r, 0.02)
        b = _ring(c, r + 0.02, max(int(2 * np.pi * r / 0.02), 8))
        samples.append(s)
        sample_hole.append(np.full(len(s), k))
        boundary.append(b)
        boundary_hole.append(np.full(len(b), k))
        holes.append(Hole(k, float(np.pi * r * r), float(np.pi * r * r) if reach else 0.0, reach, len(s), len(b), (c[0], c[1], 0.0)))
    pts = np.vstack(samples)
    return Truth(
        samples_m=pts, sample_normals=np.tile([0.0, 0.0, 1.0], (len(pts), 1)), sample_area_m2=np.full(len(pts), 4e-4),
        sample_hole=np.concatenate(sample_hole), sample_reachable=np.ones(len(pts), bool),
        boundary_m=np.vstack(boundary), boundary_hole=np.concatenate(boundary_hole), holes=tuple(holes), summary={},
    )


def test_one_right_loop_and_one_false_loop(truth: Truth) -> None:
    loops = [_ring((0.0, 0.0), 0.52, 40), _ring((8.0, 8.0), 0.5, 40)]
    s = score_holes(truth, loops, tolerance_m=0.05, min_area_m2=0.01)
    assert s.eligible_holes == 2  # the tiny hole is below min_area_m2
    assert (s.found_holes, s.correct_loops, s.loops) == (1, 1, 2)
    assert s.recall == pytest.approx(0.5)
    assert s.precision == pytest.approx(0.5)
    assert s.f1 == pytest.approx(0.5)
    assert s.boundary_precision == pytest.approx(0.5)
    n0 = int(np.sum(truth.boundary_hole == 0))
    n1 = int(np.sum(truth.boundary_hole == 1))
    assert s.boundary_recall == pytest.approx(n0 / (n0 + n1))


def test_a_loop_covering_a_third_of_the_boundary_does_not_find_the_hole(truth: Truth) -> None:
    arc = _ring((0.0, 0.0), 0.52, 60)[:20]
    s = score_holes(truth, [arc], tolerance_m=0.05)
    assert s.found_holes == 0
    assert s.matches[0].coverage == pytest.approx(1 / 3, abs=0.05)
    assert s.correct_loops == 1  # its points do lie on a truth hole


def test_reachable_only_drops_the_unreachable_hole(truth: Truth) -> None:
    loops = [_ring((0.0, 0.0), 0.52, 40)]
    s = score_holes(truth, loops, tolerance_m=0.05, reachable_only=True)
    assert s.eligible_holes == 1 and s.recall == 1.0 and s.f1 == 1.0


def test_no_loops_scores_zero(truth: Truth) -> None:
    s = score_holes(truth, [], tolerance_m=0.05)
    assert (s.recall, s.precision, s.f1, s.boundary_recall) == (0.0, 0.0, 0.0, 0.0)


def test_inscribed_width_of_a_round_hole_is_its_diameter(truth: Truth) -> None:
    widths = inscribed_widths_m(truth)
    # samples fill r, boundary samples sit one spacing (0.02) outside: the edge is at r + 0.01
    assert widths[0] == pytest.approx(2 * 0.51, abs=0.01)
    assert widths[1] == pytest.approx(2 * 0.31, abs=0.01)


def _strip_truth() -> Truth:
    """Hole 0: a strip one sample (0.02 m) wide and 1 m long; hole 1: a 0.2 m square."""
    x = np.arange(0.0, 1.0, 0.02)
    strip = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    step = np.array([0.0, 0.02, 0.0])
    strip_edge = np.vstack([strip + step, strip - step])
    g = np.arange(0.0, 0.2, 0.02)
    square = np.column_stack([g.repeat(len(g)) + 3.0, np.tile(g, len(g)), np.zeros(len(g) ** 2)])
    ring = np.vstack([np.column_stack([g + 3.0, np.full_like(g, y), np.zeros_like(g)]) for y in (-0.02, 0.2)]
                     + [np.column_stack([np.full_like(g, x0), g, np.zeros_like(g)]) for x0 in (2.98, 3.2)])
    samples = np.vstack([strip, square])
    holes = (Hole(0, 0.02, 0.02, True, len(strip), len(strip_edge), (0.5, 0.0, 0.0)),
             Hole(1, 0.04, 0.04, True, len(square), len(ring), (3.1, 0.1, 0.0)))
    return Truth(
        samples_m=samples, sample_normals=np.tile([0.0, 0.0, 1.0], (len(samples), 1)),
        sample_area_m2=np.full(len(samples), 4e-4),
        sample_hole=np.repeat([0, 1], [len(strip), len(square)]), sample_reachable=np.ones(len(samples), bool),
        boundary_m=np.vstack([strip_edge, ring]), boundary_hole=np.repeat([0, 1], [len(strip_edge), len(ring)]),
        holes=holes, summary={},
    )


def test_a_strip_one_sample_wide_is_one_spacing_wide() -> None:
    widths = inscribed_widths_m(_strip_truth())
    assert widths[0] == pytest.approx(0.02, abs=1e-9)
    assert widths[1] == pytest.approx(0.2, abs=0.02)


def test_min_width_drops_the_strip_but_keeps_the_square() -> None:
    truth = _strip_truth()
    assert score_holes(truth, [], tolerance_m=0.05, min_area_m2=0.0).eligible_holes == 2
    narrow = score_holes(truth, [], tolerance_m=0.05, min_area_m2=0.0, min_width_m=0.05)
    assert narrow.eligible_holes == 1 and narrow.matches[0].hole_id == 1
    assert narrow.as_dict()["min_width_m"] == 0.05


def test_negative_min_width_is_rejected(truth: Truth) -> None:
    with pytest.raises(SceneError, match="min_width_m"):
        score_holes(truth, [], min_width_m=-0.1)
