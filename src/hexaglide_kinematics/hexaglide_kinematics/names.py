"""Names shared by every package: frames (REP-103), joints, the default namespace and the topic names.

Topic names are relative: every node lives in the namespace ``/hexaglide`` unless ``__ns:=`` remaps it, so two rigs
can share one DDS domain. ``/diagnostics``, ``/tf`` and ``/tf_static`` stay absolute, as ROS tools expect them;
frames then carry a per-rig prefix (node parameter ``frame_prefix``).
"""
from __future__ import annotations

DEFAULT_NAMESPACE = "hexaglide"

BASE_FRAME = "hexaglide_base"                 # thesis O-xyz: x along the rails, z up
PLATFORM_FRAME = "hexaglide_platform"         # thesis C-x'y'z' at the TCP
PLATFORM_REFERENCE_FRAME = "hexaglide_platform_reference"   # the commanded TCP pose the measurement should match
PLATFORM_JOINT = "hexaglide_platform"         # the single "joint" of the setpoint trajectories
SLIDER_NAMES = tuple(f"slider_{i + 1}" for i in range(6))

# topics (relative to the node namespace)
SETPOINT_TRAJECTORY = "setpoint/trajectory"   # trajectory_msgs/MultiDOFJointTrajectory
SETPOINT_POSE = "setpoint/pose"               # geometry_msgs/PoseStamped
ESTOP = "estop"                               # std_msgs/Bool
JOINT_STATES = "joint_states"                 # sensor_msgs/JointState, measured sliders
ROBOT_DESCRIPTION = "robot_description"       # std_msgs/String, latched
PLATFORM_POSE = "platform/pose"               # geometry_msgs/PoseStamped, FK of the measured sliders
PLATFORM_COMMAND = "platform/command"         # trajectory_msgs/MultiDOFJointTrajectory, 1 point
SLIDERS_STATE = "sliders/state"               # sensor_msgs/JointState
SLIDERS_COMMAND = "sliders/command"           # sensor_msgs/JointState
SLIDERS_FEEDFORWARD = "sliders/feedforward"   # sensor_msgs/JointState (effort)
TRACKING_ERROR = "tracking_error"             # geometry_msgs/PoseStamped in PLATFORM_REFERENCE_FRAME
CONTROLLER_STATE = "controller/state"         # std_msgs/String "<state>: <reason>", latched
MARKERS = "markers"                           # visualization_msgs/MarkerArray
BALANCE_WRENCH = "balance/wrench"             # geometry_msgs/WrenchStamped
DIAGNOSTICS = "/diagnostics"
TF, TF_STATIC = "/tf", "/tf_static"


def qualified(name: str, namespace: str = DEFAULT_NAMESPACE) -> str:
    """The absolute name of a relative topic in ``namespace`` (for tools that are not in the namespace)."""
    if name.startswith("/"):
        return name
    return f"/{namespace.strip('/')}/{name}" if namespace.strip("/") else f"/{name}"
