"""Parameters of the ``controller`` node: name, default, description, range (config/controller.yaml overrides the
defaults; ``-p`` / ``--params-file`` override both). ``CONTROLLER_KEYS`` go to the real-time core as the
controller's configuration (:class:`hexaglide_hil.control.controller_config.ControllerConfig`); the rest belong to the
adapter. Only ``feedforward`` can change at runtime; everything else is read-only once the node runs.
"""
from __future__ import annotations

from hexaglide_kinematics.ros_node import PROCESS_NICE, PROCESS_NICE_PARAM_DOC, Param

from .controller_config import ControllerConfig
from .setpoints import FEEDFORWARD_MODES
from .supervisor import SupervisorConfig

_C, _S = ControllerConfig(), SupervisorConfig()     # the defaults have one source: the config dataclasses

CONTROLLER_PARAMS = (
    Param("robot_config", _C.robot_config, "robot model: geometry, limits, masses incl. the payload"),
    Param("include_payload", _C.include_payload, "the feedforward includes the payload (turbine model on the balance)"),
    Param("feedforward", _C.feedforward, "inverse dynamics of the force feedforward (thesis Ch. 3)",
          choices=FEEDFORWARD_MODES, read_only=False),
    Param("velocity_feedforward", _C.velocity_feedforward,
          "commanded slider velocity sent as the drives' velocity offset 0x60B1"),
    Param("command_lead", _C.command_lead, "[s] the setpoint is sampled this far ahead: the known command loop delay",
          (0.0, 0.5)),
    Param("feedback_delay", _C.feedback_delay,
          "[s] age of the slider feedback (TPDO of the previous SYNC)", (0.0, 0.5)),
    Param("soft_start_scale", _C.soft_start_scale,
          "fraction of the acceleration and jerk limits used by soft start and resume", (0.01, 1.0)),
    Param("soft_start_velocity_scale", _C.soft_start_velocity_scale,
          "fraction of the velocity limit for the soft start's offset (it rides on the moving setpoint)", (0.01, 1.0)),
    Param("park_scale", _C.park_scale, "fraction of the v/a/j limits used by the soft park", (0.01, 1.0)),
    Param("park_pose", [], "[m, rad] x, y, z, roll, pitch, yaw of the park pose ([] = home pose)"),
    Param("synchronization", _C.synchronization,
          "ruckig synchronization of the six sliders", choices=("time", "phase", "none")),
    Param("limit_scale", _C.limit_scale, "commanded v/a/j limits = limit_scale x the robot limits", (0.01, 1.0)),
    Param("velocity_limit", [], "[m/s] per-slider velocity limits (6 values <= robot limits; [] = robot)"),
    Param("acceleration_limit", [], "[m/s^2] per-slider acceleration limits ([] = robot)"),
    Param("jerk_limit", [], "[m/s^3] per-slider jerk limits ([] = robot)"),
    Param("belt_stiffness", _C.belt_stiffness, "[N/m] belt compliance compensation, motor side leads by F/k (0 = off)",
          (0.0, 1.0e9)),
    Param("feedforward_midpoint", _C.feedforward_midpoint,
          "velocity/force offsets at the middle of the interpolated SYNC period"),
    Param("transition_dynamics_every", _C.transition_dynamics_every,
          "off the setpoint: FK + inverse dynamics every N cycles", (1, 100)),
    Param("supervisor.frame_id", _S.frame_id, "setpoints in any other frame are rejected"),
    Param("supervisor.stall_timeout", _S.stall_timeout, "[s] without a valid setpoint -> jerk-limited stop and hold",
          (0.001, 10.0)),
    Param("supervisor.max_extrapolation", _S.max_extrapolation,
          "[s] a setpoint is extrapolated at most this far past its last point",
          (0.0, 1.0)),
    Param("supervisor.max_future", _S.max_future, "[s] stamps further ahead of the controller clock are rejected",
          (0.0, 10.0)),
    Param("supervisor.max_step", _S.max_step,
          "[m] largest slider jump between consecutive valid setpoints", (1e-6, 1.0)),
    Param("supervisor.follow_factor", _S.follow_factor,
          "setpoint slider v/a above factor x limit are rejected (below: clamped)",
          (1.0, 10.0)),
    Param("supervisor.workspace_check_every", _S.workspace_check_every,
          "robot.check of commanded poses off the setpoint every N cycles",
          (1, 1000)),
    Param("supervisor.workspace_check_points", _S.workspace_check_points,
          "robot.check on this many points of each message (0 = every point)",
          (0, 1000)),
    Param("supervisor.limit_tolerance", _S.limit_tolerance,
          "relative tolerance of the final command limit check", (0.0, 0.1)),
    Param("supervisor.min_message_interval", _S.min_message_interval,
          "[s] a message this soon after the last one is skipped while the last one's preview covers the next "
          "cycles (0 = validate every message)", (0.0, 1.0)),
)
CONTROLLER_KEYS = tuple(p.name for p in CONTROLLER_PARAMS)

NODE_PARAMS = (
    Param(PROCESS_NICE, -5, PROCESS_NICE_PARAM_DOC, (-20, 19)),
    Param("drive_config", "drives.yaml", "CANopen bus, drives, SYNC period (cycle.period)"),
    Param("drive_overrides", "", "YAML mapping deep-merged over drives.yaml, e.g. '{cycle: {period: 0.01}}'"),
    Param("bus_interface", "", "CAN interface override: socketcan | udp_multicast | remote ('' = drives.yaml)"),
    Param("bus_channel", "", "CAN channel override ('' = drives.yaml)"),
    Param("bus_port", 0, "hub TCP port (remote) or multicast UDP port (udp_multicast); 0 = drives.yaml", (0, 65535)),
    Param("publish_rate", 50.0, "[Hz] state, command, feedforward, tracking error, platform pose, joint_states, TF",
          (0.1, 250.0)),
    Param("cycle_topics", False, "sliders/state and sliders/command carry EVERY cycle's record (stamped with its cycle "
          "time) instead of the publish_rate decimation (identification data at the SYNC rate)"),
    Param("marker_rate", 10.0, "[Hz] markers", (0.0, 100.0)),
    Param("diagnostics_rate", 2.0, "[Hz] /diagnostics", (0.1, 50.0)),
    Param("auto_home", False, "home at start-up without a service call"),
    Param("auto_arm", False, "arm at start-up without a service call (after homing)"),
    Param("boot_retry_period", 1.0, "[s] retry the drive boot until the drives answer", (0.1, 60.0)),
    Param("park_timeout", 15.0, "[s] soft park on shutdown gives up after this long (then halts)", (0.5, 300.0)),
    Param("core_timeout", 1.0, "[s] the real-time core parks and stops when this node is silent this long",
          (0.1, 60.0)),
    Param("service_timeout", 30.0, "[s] a service answers 'no answer from the core' after this long", (1.0, 600.0)),
    Param("frame_prefix", "", "prefix of the TF frames of this rig (two rigs on one DDS domain)"),
    Param("setpoint_publishers", ["sea_state", "sea_model", "replay"],
          "nodes allowed to publish setpoints (a name, or /namespace/name); while any other node publishes on the "
          "setpoint topics every setpoint is refused (DDS gives no publisher per message here); ['*'] = any"),
)
