"""Every detector parameter in one frozen, validated dataclass (thesis ch. 3, Bendels et al. 2006)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from holefill.errors import ConfigError

__all__ = ["DetectorConfig", "ResolvedScale"]


@dataclass(frozen=True)
class DetectorConfig:
    """Parameters of :func:`hole_detector.pipeline.detect_holes`; lengths in metres.

    ``epsilon_m`` and ``min_hole_radius_m`` are derived from the measured point spacing (median
    nearest-neighbour distance) when left ``None``; the chosen values are reported in the result.

    "Measured" below: hole F1 of ``uav_sim_bridge.scene.scoring`` on the church scene, seeds 0-4,
    holes of at least pi r_min^2, as mean / worst seed, changing that one field from these
    defaults (which give 0.813 / 0.786); the fields above chain_closure_perimeters were measured
    without chain closure (those defaults gave 0.782 / 0.757).
    """

    #: K of the K-nearest-neighbour part of the neighbourhood (eq. 3.1).
    k_neighbours: int = 20
    #: Radius of the epsilon-ball part of the neighbourhood (eq. 3.1); None: factor x spacing.
    epsilon_m: float | None = None
    #: epsilon_m = epsilon_spacing_factor x measured spacing when epsilon_m is None.
    epsilon_spacing_factor: float = 2.0
    #: Cap on the epsilon-ball size per point (dense regions), >= k_neighbours.
    max_ball_neighbours: int = 48
    #: Neighbours (nearest first) of the local normals that sheet separation compares; 0 turns
    #: it off (the paper's neighbourhood). Beyond the paper: edges between two parallel sheets
    #: (both faces of a thin board) are removed before the criteria (see sheet_separation).
    #: Measured: 0 gives 0.746 / 0.658.
    sheet_normal_neighbours: int = 8
    #: Sheets are parallel when their local normals' |cosine| is at least this.
    sheet_parallel_cosine: float = 0.5
    #: A neighbour is on another sheet when it lies off the point's plane, and the point off its
    #: plane, by more than this fraction of their distance.
    sheet_offset_fraction: float = 0.3
    #: sigma of the Gaussian weights of eq. 3.5-3.7 as a multiple of r_p. The paper's 1/3, with
    #: g = exp(-d^2/sigma^2), puts nearly all weight on the nearest neighbour: interior points of a
    #: jittered grid then score Pi_mu 0.4-0.8 and Pi_Boundary ~1; sigma = r_p separates them.
    #: Measured: 1/3 gives 0.632 / 0.583.
    gaussian_sigma_factor: float = 1.0
    #: Weight of the angle criterion (eq. 3.10).
    weight_angle: float = 0.5
    #: Weight of the half-disc criterion (eq. 3.10).
    weight_halfdisc: float = 0.3
    #: Weight of the shape criterion (eq. 3.10); the three weights sum to 1.
    weight_shape: float = 0.2
    #: Boundary probability a point needs to become a boundary candidate (sec. 3.3).
    probability_threshold: float = 0.5
    #: Coherence test (sec. 3.3.1): "both" gap-bounding neighbours must be candidates (the paper),
    #: or "either" of them (keeps boundaries whose band has single missing points). With "both",
    #: a gap-bounding neighbour one row inside a jittered band drops the point, and the sweeps
    #: unravel whole bands. Measured: "both" 0.244 / 0.159 (one sweep only: 0.380 / 0.328), no
    #: coherence at all 0.756 / 0.741 ("either" removes spurious loops).
    coherence_rule: str = "either"
    #: Neighbours (nearest first) used by the coherence angular-gap test (sec. 3.3.1); 0: all.
    coherence_neighbours: int = 0
    #: Upper bound on coherence sweeps (sec. 3.3.1).
    max_coherence_iterations: int = 200
    #: Candidate edges heavier than this are left out of the spanning graph (eq. 3.11). It admits
    #: the bridge edges (eq. 3.13 gives a 6-spacing edge about 4, plus at most 1 from eq. 3.12).
    max_edge_weight: float = 6.0
    #: Boundary points closer than this multiple of the spacing are joined by a spanning-graph
    #: edge even when they are not neighbours (beyond the paper; 0: the paper's graph). It
    #: bridges the short runs of missed boundary points where a hole meets a crease, so the band
    #: still closes a loop. Measured: 0 gives 0.698 / 0.623, 8 gives 0.776 / 0.757.
    bridge_spacing_factor: float = 6.0
    #: Loops kept per spanning-graph component: 1 is the paper's (the longest); 0 keeps every
    #: admissible loop sharing at most loop_overlap_fraction of its points with longer ones.
    #: Neighbouring holes (the floor between two pews and the pew faces) share one boundary
    #: component. Measured: 1 gives 0.705 / 0.634.
    max_loops_per_component: int = 0
    #: Largest share of a loop's points that may already belong to a longer kept loop.
    loop_overlap_fraction: float = 0.2
    #: Beyond the paper: the longest path of a spanning-forest component is closed by the segment
    #: between its ends when it is at least this many smallest-hole perimeters (2 pi r_min) long,
    #: bends at least r_min away from that segment and shares at most loop_overlap_fraction of its
    #: points with the loops kept after the outer-border test (which it then passes too); 0 turns
    #: it off. Rings whose band has gaps (the floor between pews, where the shadow edge on the pew
    #: faces is missed) have no closing edge, so the MSG gives them no loop. Shorter open chains
    #: are mostly crease outlines (column tops against a wall, about 1.3 m of U, 1.5 perimeters).
    #: Measured: 0 gives 0.782 / 0.757, 2 gives 0.804 / 0.760, 3 gives 0.811 / 0.782, 5 gives
    #: 0.811 / 0.786 (4: 0.813 / 0.786).
    chain_closure_perimeters: float = 4.0
    #: Smallest hole radius reported, sets e = 2 pi r / d (eq. 3.14); None: factor x spacing.
    min_hole_radius_m: float | None = None
    #: min_hole_radius_m = min_hole_spacing_factor x measured spacing when min_hole_radius_m is None.
    min_hole_spacing_factor: float = 4.0
    #: Narrowest hole the detector resolves, reported with the result for scorers (it filters
    #: nothing); None: min_hole_width_spacing_factor x measured spacing.
    min_hole_width_m: float | None = None
    #: A gap narrower than about two spacings d cannot be told from the sampling itself: a
    #: jittered or scan-line sampling at median nearest-neighbour distance d leaves empty discs
    #: 1.4-2 d wide between neighbours anyway, and every point on the edge of a narrower gap has
    #: neighbours across it inside its epsilon ball (2 d by default), so its angular gap and
    #: half-disc offset are those of an interior point.
    min_hole_width_spacing_factor: float = 2.0
    #: Drop loops whose empty side faces outwards (the outer border of an open surface).
    exclude_outer_boundaries: bool = True
    #: A loop is an outer border when the mean cosine between its points' empty side and their
    #: direction to its centroid (both on the tangent plane) is below this. An outer border is
    #: near -1; holes spanning several surfaces give mixed signs. Measured: 0 gives
    #: 0.756 / 0.725, no outer-border test 0.787 / 0.768 (it drops the loop around a missing
    #: table top, which looks like the outer border of a disc), -0.6 keeps a plate's border out.
    outer_boundary_cosine: float = -0.6
    #: Points closer than this are one point (duplicate removal before the neighbourhood).
    duplicate_tolerance_m: float = 1e-7

    def __post_init__(self) -> None:
        if self.k_neighbours < 3:
            raise ConfigError(f"k_neighbours must be >= 3, got {self.k_neighbours}")
        if self.epsilon_m is not None and not (self.epsilon_m > 0.0 and math.isfinite(self.epsilon_m)):
            raise ConfigError(f"epsilon_m must be positive and finite or None, got {self.epsilon_m}")
        if not self.epsilon_spacing_factor > 0.0:
            raise ConfigError(f"epsilon_spacing_factor must be > 0, got {self.epsilon_spacing_factor}")
        if self.max_ball_neighbours < self.k_neighbours:
            raise ConfigError(
                f"max_ball_neighbours ({self.max_ball_neighbours}) must be >= k_neighbours "
                f"({self.k_neighbours})"
            )
        if self.sheet_normal_neighbours < 0 or 0 < self.sheet_normal_neighbours < 2:
            raise ConfigError(f"sheet_normal_neighbours must be 0 or >= 2, got {self.sheet_normal_neighbours}")
        if not 0.0 <= self.sheet_parallel_cosine <= 1.0:
            raise ConfigError(f"sheet_parallel_cosine must be in [0, 1], got {self.sheet_parallel_cosine}")
        if not 0.0 <= self.sheet_offset_fraction <= 1.0:
            raise ConfigError(f"sheet_offset_fraction must be in [0, 1], got {self.sheet_offset_fraction}")
        if not self.gaussian_sigma_factor > 0.0:
            raise ConfigError(f"gaussian_sigma_factor must be > 0, got {self.gaussian_sigma_factor}")
        weights = (self.weight_angle, self.weight_halfdisc, self.weight_shape)
        if any(w < 0.0 for w in weights) or abs(sum(weights) - 1.0) > 1e-6:
            raise ConfigError(f"criterion weights must be >= 0 and sum to 1, got {weights}")
        if not 0.0 <= self.probability_threshold <= 1.0:
            raise ConfigError(f"probability_threshold must be in [0, 1], got {self.probability_threshold}")
        if self.coherence_neighbours < 0 or self.coherence_neighbours == 1:
            raise ConfigError(f"coherence_neighbours must be 0 or >= 2, got {self.coherence_neighbours}")
        if self.coherence_rule not in ("both", "either"):
            raise ConfigError(f"coherence_rule must be 'both' or 'either', got {self.coherence_rule!r}")
        if self.max_loops_per_component < 0:
            raise ConfigError(f"max_loops_per_component must be >= 0, got {self.max_loops_per_component}")
        if not (self.chain_closure_perimeters >= 0.0 and math.isfinite(self.chain_closure_perimeters)):
            raise ConfigError(
                f"chain_closure_perimeters must be >= 0 and finite, got {self.chain_closure_perimeters}"
            )
        if not 0.0 <= self.loop_overlap_fraction <= 1.0:
            raise ConfigError(f"loop_overlap_fraction must be in [0, 1], got {self.loop_overlap_fraction}")
        if self.max_coherence_iterations < 0:
            raise ConfigError(f"max_coherence_iterations must be >= 0, got {self.max_coherence_iterations}")
        if not (self.bridge_spacing_factor >= 0.0 and math.isfinite(self.bridge_spacing_factor)):
            raise ConfigError(f"bridge_spacing_factor must be >= 0 and finite, got {self.bridge_spacing_factor}")
        if not self.max_edge_weight > 0.0:
            raise ConfigError(f"max_edge_weight must be > 0, got {self.max_edge_weight}")
        if self.min_hole_radius_m is not None and not (
            self.min_hole_radius_m > 0.0 and math.isfinite(self.min_hole_radius_m)
        ):
            raise ConfigError(f"min_hole_radius_m must be positive and finite or None, got {self.min_hole_radius_m}")
        if not -1.0 <= self.outer_boundary_cosine <= 1.0:
            raise ConfigError(f"outer_boundary_cosine must be in [-1, 1], got {self.outer_boundary_cosine}")
        if self.min_hole_width_m is not None and not (self.min_hole_width_m > 0.0 and math.isfinite(self.min_hole_width_m)):
            raise ConfigError(f"min_hole_width_m must be positive and finite or None, got {self.min_hole_width_m}")
        if not (self.min_hole_width_spacing_factor > 0.0 and math.isfinite(self.min_hole_width_spacing_factor)):
            raise ConfigError(
                f"min_hole_width_spacing_factor must be positive and finite, got {self.min_hole_width_spacing_factor}"
            )
        if not self.min_hole_spacing_factor > 0.0:
            raise ConfigError(f"min_hole_spacing_factor must be > 0, got {self.min_hole_spacing_factor}")
        if not self.duplicate_tolerance_m >= 0.0:
            raise ConfigError(f"duplicate_tolerance_m must be >= 0, got {self.duplicate_tolerance_m}")


@dataclass(frozen=True)
class ResolvedScale:
    """Length scales chosen for one cloud: given values or those derived from its spacing."""

    spacing_m: float
    epsilon_m: float
    epsilon_derived: bool
    min_hole_radius_m: float
    min_hole_radius_derived: bool
    min_hole_width_m: float
    min_hole_width_derived: bool
