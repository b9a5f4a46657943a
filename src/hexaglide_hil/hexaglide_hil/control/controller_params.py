"""Parameters of the ``controller`` node: name, default, description, range (config/controller.yaml overrides the
defaults; ``-p`` / ``--params-file`` override both). ``CONTROLLER_KEYS`` go to the real-time core as the
controller's configuration (:class:`hexaglide_hil.control.controller.ControllerConfig`); the rest belong to the
adapter. Only ``feedforward`` can change at runtime; everything else is read-only once the node runs.
"""
from __future__ import annotations

from hexaglide_kinematics.ros_node import Param

from .setpoints import FEEDFORWARD_MODES

CONTROLLER_PARAMS = (
    Param("robot_config", "hexaglide.yaml", "robot model: geometry, limits, masses incl. the payload"),
    Param("include_payload", True, "the feedforward includes the payload (turbine model on the balance)"),
    Param("feedforward", "full", "inverse dynamics of the force feedforward (thesis Ch. 3)",
          choices=FEEDFORWARD_MODES, read_only=False),
    Param("velocity_feedforward", True, "commanded slider velocity sent as the drives' velocity offset 0x60B1"),
    Param("command_lead", 0.0035, "[s] the setpoint is sampled this far ahead: the known command loop delay",
          (0.0, 0.5)),
    Param("feedback_delay", 0.004, "[s] age of the slider feedback (TPDO of the previous SYNC)", (0.0, 0.5)),
    Param("soft_start_scale", 0.3, "fraction of the v/a/j limits used by soft start and resume", (0.01, 1.0)),
    Param("park_scale", 0.3, "fraction of the v/a/j limits used by the soft park", (0.01, 1.0)),
    Param("park_pose", [], "[m, rad] x, y, z, roll, pitch, yaw of the park pose ([] = home pose)"),
    Param("synchronization", "time", "ruckig synchronization of the six sliders", choices=("time", "phase", "none")),
    Param("limit_scale", 1.0, "commanded v/a/j limits = limit_scale x the robot limits", (0.01, 1.0)),
    Param("velocity_limit", [], "[m/s] per-slider velocity limits (6 values <= robot limits; [] = robot)"),
    Param("acceleration_limit", [], "[m/s^2] per-slider acceleration limits ([] = robot)"),
    Param("jerk_limit", [], "[m/s^3] per-slider jerk limits ([] = robot)"),
    Param("belt_stiffness", 0.0, "[N/m] belt compliance compensation, motor side leads by F/k (0 = off)",
          (0.0, 1.0e9)),
    Param("feedforward_midpoint", True, "velocity/force offsets at the middle of the interpolated SYNC period"),
    Param("transition_dynamics_every", 1, "off the setpoint: FK + inverse dynamics every N cycles", (1, 100)),
    Param("supervisor.frame_id", "hexaglide_base", "setpoints in any other frame are rejected"),
    Param("supervisor.stall_timeout", 0.1, "[s] without a valid setpoint -> jerk-limited stop and hold",
          (0.001, 10.0)),
    Param("supervisor.max_extrapolation", 0.05, "[s] a setpoint is extrapolated at most this far past its last point",
          (0.0, 1.0)),
    Param("supervisor.max_future", 0.5, "[s] stamps further ahead of the controller clock are rejected",
          (0.0, 10.0)),
    Param("supervisor.max_step", 0.01, "[m] largest slider jump between consecutive valid setpoints", (1e-6, 1.0)),
    Param("supervisor.follow_factor", 1.25, "setpoint slider v/a above factor x limit are rejected (below: clamped)",
          (1.0, 10.0)),
    Param("supervisor.workspace_check_every", 5, "robot.check of commanded poses off the setpoint every N cycles",
          (1, 1000)),
    Param("supervisor.workspace_check_points", 0, "robot.check on this many points of each message (0 = every point)",
          (0, 1000)),
    Param("supervisor.limit_tolerance", 1.0e-6, "relative tolerance of the final command limit check", (0.0, 0.1)),
    Param("supervisor.min_message_interval", 0.0,
          "[s] a message this soon after the last one is skipped while the last one's preview covers the next "
          "cycles (0 = validate every message)", (0.0, 1.0)),
)
CONTROLLER_KEYS = tuple(p.name for p in CONTROLLER_PARAMS)

NODE_PARAMS = (
    Param("drive_config", "drives.yaml", "CANopen bus, drives, SYNC period (cycle.period)"),
    Param("drive_overrides", "", "YAML mapping deep-merged over drives.yaml, e.g. '{cycle: {period: 0.01}}'"),
    Param("bus_interface", "", "CAN interface override: socketcan | udp_multicast | remote ('' = drives.yaml)"),
    Param("bus_channel", "", "CAN channel override ('' = drives.yaml)"),
    Param("bus_port", 0, "hub TCP port (remote) or multicast UDP port (udp_multicast); 0 = drives.yaml", (0, 65535)),
    Param("publish_rate", 50.0, "[Hz] state, command, feedforward, tracking error, platform pose, joint_states, TF",
          (0.1, 250.0)),
    Param("marker_rate", 10.0, "[Hz] markers", (0.0, 100.0)),
    Param("diagnostics_rate", 2.0, "[Hz] /diagnostics", (0.1, 50.0)),
    Param("auto_home", False, "home at start-up without a service call"),
    Param("auto_arm", False, "arm at start-up without a service call (after homing)"),
    Param("boot_retry_period", 1.0, "[s] retry the drive boot until the drives answer", (0.1, 60.0)),
    Param("park_timeout", 15.0, "[s] soft park on shutdown gives up after this long (then halts)", (0.5, 300.0)),
    Param("core_timeout", 1.0, "[s] the real-time core parks and stops when this node is silent this long",
          (0.1, 60.0)),
    Param("service_timeout", 30.0, "[s] a service answers 'no answer from the core' after this long", (1.0, 600.0)),
    Param("setpoint_publishers", [], "allow-list of node names whose setpoints are accepted ([] = any publisher)"),
    Param("frame_prefix", "", "prefix of the TF frames of this rig (two rigs on one DDS domain)"),
)
