"""Generalized travelling salesman solver: GTSP-LIB reader/writer, a memetic heuristic with
numba local search, and the viewpoint tour of the holefill pipeline (``holefill solve``)."""

from gtsp_solver.errors import GtspError, InfeasibleError, TsplibFormatError
from gtsp_solver.instance import GtspInstance, Tour
from gtsp_solver.solver import SolverConfig, SolveResult, solve
from gtsp_solver.tsplib import read_gtsp, write_gtsp

__all__ = [
    "GtspError",
    "GtspInstance",
    "InfeasibleError",
    "SolveResult",
    "SolverConfig",
    "Tour",
    "TsplibFormatError",
    "read_gtsp",
    "solve",
    "write_gtsp",
]
