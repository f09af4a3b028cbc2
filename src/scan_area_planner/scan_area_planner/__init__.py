"""Scan area planning (thesis ch. 4 plus visibility and clearance).

Per hole a RANSAC plane, the bounding rectangle split to the sensor footprint, the region
satisfying d_min, d_max and the incidence limit, sampled on its boundary into viewpoint
clusters that are checked for clearance, free space, field of view and line of sight.
"""

from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.errors import AreasFormatError, PlannerError
from scan_area_planner.pipeline import (
    Cluster,
    HoleInput,
    Infeasible,
    ScanPlan,
    Viewpoint,
    occupancy_for,
    plan_scan_areas,
)

__all__ = [
    "AreasFormatError",
    "Cluster",
    "HoleInput",
    "Infeasible",
    "PlannerConfig",
    "PlannerError",
    "ScanPlan",
    "SensorModel",
    "Viewpoint",
    "occupancy_for",
    "plan_scan_areas",
]
