import math

import numpy as np
import pytest
from scan_area_planner.rectangles import Rectangle
from scan_area_planner.scan_region import RegionLimits, ray_intervals, region_contains, sample_region_boundary

RECT = Rectangle(
    center_m=np.array([10.0, 3.75, 1.5]),
    u_axis=np.array([0.0, -1.0, 0.0]),
    v_axis=np.array([0.0, 0.0, 1.0]),
    normal=np.array([-1.0, 0.0, 0.0]),
    half_width_m=0.75,
    half_height_m=0.5,
)
LIMITS = RegionLimits(d_min_m=1.0, d_max_m=3.0, min_incidence_deg=30.0)


def test_on_axis_interval_is_analytic():
    t_in, t_out = ray_intervals(RECT, np.array([[0.0, 0.0, 1.0]]), LIMITS)
    r = math.hypot(0.75, 0.5)
    assert t_in[0] == pytest.approx(max(1.0, r * math.tan(math.radians(30.0))), abs=1e-9)
    assert t_out[0] == pytest.approx(math.sqrt(9.0 - r * r), abs=1e-9)


def test_incidence_bounds_the_inner_surface_when_it_dominates():
    steep = RegionLimits(d_min_m=0.2, d_max_m=3.0, min_incidence_deg=60.0)
    t_in, _ = ray_intervals(RECT, np.array([[0.0, 0.0, 1.0]]), steep)
    assert t_in[0] == pytest.approx(math.hypot(0.75, 0.5) * math.tan(math.radians(60.0)))


def test_region_membership_matches_the_definition():
    pts = np.array([
        [8.5, 3.75, 1.5],   # 1.5 m in front: inside
        [9.5, 3.75, 1.5],   # 0.5 m: closer than d_min
        [6.9, 3.75, 1.5],   # 3.1 m: beyond d_max
        [11.5, 3.75, 1.5],  # behind the wall
        [8.8, 6.5, 1.5],    # far to the side: grazing incidence
    ])
    assert region_contains(RECT, pts, LIMITS).tolist() == [True, False, False, False, False]


def test_boundary_samples_lie_in_the_region_on_its_inner_and_outer_surfaces():
    samples = sample_region_boundary(RECT, LIMITS, spacing_m=0.5, margin_m=0.02)
    assert len(samples) > 20
    assert region_contains(RECT, samples, LIMITS).all()
    local = RECT.to_local(samples)
    far = np.sqrt((np.abs(local[:, 0]) + 0.75) ** 2 + (np.abs(local[:, 1]) + 0.5) ** 2 + local[:, 2] ** 2)
    assert np.isclose(far, 3.0 - 0.02, atol=0.05).sum() > len(samples) / 2
    assert (far < 2.5).any()


def test_region_is_empty_when_the_rectangle_outgrows_d_max():
    small = RegionLimits(d_min_m=0.2, d_max_m=0.8, min_incidence_deg=30.0)
    assert len(sample_region_boundary(RECT, small, spacing_m=0.3)) == 0
