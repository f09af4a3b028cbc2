"""A PX4-style software-in-the-loop quadrotor with a simulated onboard LiDAR.

Run it with ``uav_sitl`` (see ``uav_sitl --help``) or in-process with
:class:`uav_sim_bridge.sitl.simulator.Sitl` (a context manager). In brief:

- MAVLink 2 over UDP as PX4 SITL instance 0: the vehicle sends from 14580 to 14540 (companion,
  offboard API) and from 18570 to 14550 (GCS) and answers whoever talks to it
  (``--ports REMOTE[:LOCAL],...``). System 1, component 1, autopilot PX4, type quadrotor.
- Frames (:mod:`.frames`): the map is ENU; the MAVLink local NED origin is the spawn point
  (``--spawn X,Y,Z`` map ENU, default the ``spawn`` of ``scene.json`` beside ``--mesh``);
  GLOBAL_POSITION_INT uses PX4's projection around ``--home LAT,LON,ALT_M``. The body origin
  (and the LiDAR) rests 0.1 m above the floor, so a landed vehicle reports local z = -0.1 m.
- Time: everything runs on a sim clock paced at ``--speed-factor`` (0: unpaced). Flight
  timeouts (COM_OF_LOSS_T, auto-disarm, failsafe delays) are sim time, so at speed factor F a
  companion must send setpoints at least every COM_OF_LOSS_T / F wall seconds; MAVLink
  mission-protocol retries are wall time. ``time_boot_ms`` is sim time; ROS stamps are
  ``epoch + sim time`` and SYSTEM_TIME carries the same mapping; ``/clock`` is published.
- ROS 2 output (:mod:`.ros_output`): ``uav/lidar/points`` (PointCloud2, frame ``lidar`` =
  body FLU, x y z intensity ring, stamp = scan time) and ``uav/ground_truth/odometry``
  (map ENU, child ``base_link``, one message at every scan stamp too), STREAM_QOS.
- Exit codes of ``uav_sitl``: 0 clean stop, 1 crash or loop failure, 2 bad input.
"""
