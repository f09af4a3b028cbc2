"""The GTSP data model: validation, tour costs and tour checks."""

from __future__ import annotations

import numpy as np
import pytest
from gtsp_solver.errors import GtspError, InfeasibleError
from gtsp_solver.instance import GtspInstance

PTS = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [0.0, 4.0]])


def test_empty_cluster_is_infeasible() -> None:
    with pytest.raises(InfeasibleError, match="cluster 1 is empty"):
        GtspInstance(clusters=(np.array([0]), np.array([], dtype=int)), coords=PTS)


def test_node_in_two_clusters_is_rejected() -> None:
    with pytest.raises(GtspError, match="shares"):
        GtspInstance(clusters=(np.array([0, 1]), np.array([1, 2])), coords=PTS)


def test_needs_exactly_one_cost_source() -> None:
    with pytest.raises(GtspError, match="exactly one"):
        GtspInstance(clusters=(np.array([0]),))


def test_closed_and_open_tour_costs() -> None:
    clusters = tuple(np.array([k]) for k in range(4))
    closed = GtspInstance(clusters=clusters, coords=PTS)
    opened = GtspInstance(clusters=clusters, coords=PTS, closed=False)
    assert closed.tour_cost([0, 1, 2, 3]) == pytest.approx(14.0)
    assert opened.tour_cost([0, 1, 2, 3]) == pytest.approx(10.0)


def test_check_tour_rejects_a_repeated_cluster() -> None:
    instance = GtspInstance(clusters=(np.array([0, 1]), np.array([2, 3])), coords=PTS)
    instance.check_tour([1, 2])
    with pytest.raises(GtspError, match="exactly once"):
        instance.check_tour([0, 1])


def test_check_tour_requires_the_start_first() -> None:
    instance = GtspInstance(clusters=(np.array([0, 1]), np.array([2, 3])), coords=PTS, start=2)
    with pytest.raises(GtspError, match="start node 2"):
        instance.check_tour([0, 2])
