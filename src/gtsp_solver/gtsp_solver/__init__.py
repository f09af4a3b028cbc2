"""Generalized travelling salesman solver (GTSP-LIB reader/writer, a memetic/ALNS heuristic with numba hot loops) that orders one viewpoint per cluster.."""
