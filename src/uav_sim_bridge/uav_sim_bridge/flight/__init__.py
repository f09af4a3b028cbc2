"""Collision-free paths, time-parametrized trajectories, the MAVLink bridge and MCAP recording."""
