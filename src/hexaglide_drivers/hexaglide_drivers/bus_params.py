"""ROS parameters of every node on the drives' CAN bus (canopen_driver, mock_drives): which drive configuration,
and the transport overrides of it."""
from __future__ import annotations

from hexaglide_kinematics.ros_node import Param

BUS_PARAMS = (
    Param("config", "", "drive configuration file (default: the installed config/drives.yaml)"),
    Param("interface", "", "CAN interface override: socketcan | udp_multicast | remote | virtual ('' = drives.yaml)"),
    Param("channel", "", "CAN channel override ('' = drives.yaml)"),
    Param("port", 0, "hub TCP port (remote) or multicast UDP port (udp_multicast); 0 = drives.yaml", (0, 65535)),
    Param("overrides", "", "YAML mapping deep-merged over drives.yaml, e.g. '{cycle: {period: 0.01}}'"),
)
