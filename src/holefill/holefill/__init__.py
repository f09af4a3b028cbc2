"""holefill: close the gaps in laser scans of buildings with a drone.

This package holds what every stage shares: cloud file I/O, PointCloud2 conversion, QoS
profiles, validated parameter tables, the node entry helper, the ``holefill`` CLI and the ROS
test harness.
"""

from holefill.errors import CloudFormatError, ConfigError, HolefillError, MessageError

__all__ = ["CloudFormatError", "ConfigError", "HolefillError", "MessageError", "__version__"]

__version__ = "0.1.0"
