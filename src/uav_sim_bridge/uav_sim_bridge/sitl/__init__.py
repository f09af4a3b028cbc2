"""A PX4-style software-in-the-loop quadrotor with a simulated onboard LiDAR."""
