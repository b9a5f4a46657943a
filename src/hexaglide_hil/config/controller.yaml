# HIL motion controller (hexaglide_hil.control.controller / controller_node). ros__parameters of the `controller` node;
# every key can be overridden with `--ros-args -p key:=value` (nested keys as `supervisor.stall_timeout`).
# Units SI. Slider limits come from config/hexaglide.yaml (limits.slider_*_max) unless overridden here.
controller:
  ros__parameters:
    robot_config: hexaglide.yaml     # robot model (geometry, limits, masses incl. the payload of Table 4-5)
    drive_config: drives.yaml        # CANopen bus, drives, SYNC period (cycle.period, default 4 ms)
    include_payload: true            # the feedforward includes the payload (wind-turbine model on the balance)
    feedforward: full                # none | merlet (massless legs) | full (legs + sliders, thesis Ch. 3)
    velocity_feedforward: true       # commanded slider velocity sent as the drives' velocity offset (0x60B1)
    command_lead: 0.0035             # [s] known loop delay: the setpoint is sampled this far ahead: one SYNC
                                     # (4 ms) minus the servo's residual lag (0.5 ms on the mock drives' plant,
                                     # tests/test_controller_plant.py); calibrate on the rig (bench_controller)
    feedback_delay: 0.004            # [s] age of the slider feedback (TPDO sampled at the previous SYNC)
    soft_start_scale: 0.1            # soft start / resume: this fraction of the a/j limits (3 m/s^2, 150 m/s^3)
    soft_start_velocity_scale: 0.3   # ... and this fraction of the velocity limit (the offset rides on the setpoint)
    park_scale: 0.1                  # soft park on shutdown
    park_pose: []                    # [x, y, z, roll, pitch, yaw]; [] = home pose of hexaglide.yaml
    synchronization: time            # ruckig synchronization: time | phase | none
    limit_scale: 1.0                 # commanded v/a/j limits = limit_scale x the robot limits (<= 1)
    velocity_limit: []               # optional per-slider overrides [m/s] (6 values, <= robot limits)
    acceleration_limit: []           # [m/s^2]
    jerk_limit: []                   # [m/s^3]
    belt_stiffness: 1.0e+6           # [N/m] the controller's model of the belt for compliance compensation: the
                                     # motor side leads the carriage by F_ff / k (0 = off). Not a copy of the
                                     # simulated belt (drives.yaml mock.belt.stiffness is the mock plant's truth,
                                     # which `identify` must find): on the rig this comes from `identify`.
    feedforward_midpoint: true       # velocity/force offsets taken at the middle of the interpolated SYNC period
    transition_dynamics_every: 1     # off the setpoint (soft start, stop, park): FK + dynamics every N cycles
    process_nice: -5                 # nice value of the adapter process: the setpoint path runs ahead of observers
                                     # (recorder, viewers) on a busy machine; needs CAP_SYS_NICE (docs/controller.md)
    publish_rate: 50.0               # [Hz] state, command, feedforward, tracking error, platform pose/command,
                                     # joint_states (the core's records arrive every cycle; these are decimated)
    cycle_topics: false              # true: sliders/state and sliders/command carry every cycle's record (250 Hz,
                                     # each stamped with its cycle time; identification data, session_identification)
    marker_rate: 10.0                # [Hz] /hexaglide/markers
    diagnostics_rate: 2.0            # [Hz] /diagnostics
    auto_home: false                 # home and arm at start-up without service calls (demo / bring-up)
    auto_arm: false
    boot_retry_period: 1.0           # [s] retry the drive boot until the drives answer
    park_timeout: 15.0               # [s] soft park on shutdown gives up after this long (then halts)
    supervisor:
      frame_id: hexaglide_base       # setpoints in any other frame are rejected
      stall_timeout: 0.1             # [s] without a valid setpoint -> jerk-limited stop and hold
      max_extrapolation: 0.05        # [s] a setpoint is extrapolated at most this far past its last point
      max_future: 0.5                # [s] stamps further ahead of the controller clock are rejected
      max_step: 0.01                 # [m] largest slider jump between consecutive valid setpoints
      follow_factor: 1.25            # setpoint slider v/a above factor x limit: rejected (below: clamped)
      workspace_check_every: 5       # robot.check of commanded poses off the setpoint every N cycles
      workspace_check_points: 0      # robot.check on this many points of each message (first, last, between; 0 = all)
      limit_tolerance: 1.0e-6        # relative tolerance of the final command limit check
      min_message_interval: 0.0      # [s] skip a message this soon after the last one while the last one's preview
                                     # still covers the next cycles (0 = validate every message)
