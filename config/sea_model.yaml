# Parameters of the `sea_model` node (hexaglide_hil.sea.sea_model_node): the HIL floating-platform model that turns
# waves + the measured aerodynamic wrench into rig setpoints. docs/sea_model.md explains every key.
# Start: ros2 run hexaglide_hil sea_model --ros-args --params-file config/sea_model.yaml
# (the node reads this file as its defaults, parameter `config_file`; --ros-args -p key:=value overrides).
# Time values are MODEL-scale seconds unless marked "full scale"; sea parameters are full scale.
sea_model:
  ros__parameters:
    floater: floaters/oc4_deepcwind.yaml   # full-scale floater parameters (sources inside)
    scale: 75.0                 # Froude length scale 1:scale
    rate: 200.0                 # fixed model step rate [Hz] (>= 200), real time
    publish_rate: 100.0         # setpoint rate on /hexaglide/setpoint/trajectory [Hz]
    radiation: true             # radiation memory (state-space fit); false: A_inf only
    mean_pose: [0.0, 0.0, 0.98, 0.0, 0.0, 0.0]   # rig pose representing the floater at rest [m, rad] (robot home)
    frame_id: hexaglide_base
    robot_config: ""            # "" = config/hexaglide.yaml (payload for the inertial compensation, robot.check)
    workspace_check: true       # validate the clamp box with robot.check at start (3^6 grid, shrunk until all pass)
    workspace_check_every: 5    # and robot.check (batched) of the published points every N-th message + on box clamp
    diagnostics_period: 1.0     # [s]
    waves:
      kind: jonswap             # none | regular | jonswap
      height: 4.0               # regular H [m] full scale
      period: 10.0              # regular T [s] full scale
      hs: 4.0                   # JONSWAP Hs [m] full scale
      tp: 10.0                  # JONSWAP Tp [s] full scale
      gamma: 0.0                # 0 = IEC 61400-3 default from Tp / sqrt(Hs)
      seed: 1
      components: 200
      f_min: 0.02               # [Hz] full scale
      f_max: 0.40               # [Hz] full scale
      ramp_time: 100.0          # cosine ramp-in [s] full scale
    aero:
      enabled: true             # feed the measured (compensated) aerodynamic wrench into the model
      gain: 1.0
      ramp_time: 20.0           # cosine ramp-in of the aero wrench from its first accepted sample [s] (no thrust step)
      timeout: 0.25             # wrench older than this -> aero input 0 and a WARN diagnostic [s]
      filter_hz: 1.5            # 2nd-order Butterworth low-pass of the compensated aero wrench [Hz] (0: off); its
                                # group delay is added to the compensated delay (see docs: inertial loop gain)
      max_force: 30.0           # compensated aero force beyond this is clipped (diagnostic count) [N]
      max_moment: 60.0          # ... and moment [N m]
      wrench_topic: /hexaglide/balance/wrench
    compensation:
      inertial: true            # subtract robot.balance_wrench(commanded state) from the balance wrench
      command_topic: /hexaglide/platform/command   # controller's commanded state (MultiDOFJointTrajectory, 1 point)
      command_timeout: 0.2      # no command within this of a wrench sample's stamp -> own setpoint history [s]
      match_timeout: 0.03       # a wrench sample waits up to this for the command at its stamp [s]
      servo_lag: auto           # auto: use the command of t_w - (measured lag of the platform pose behind the command)
      tracking_tolerance: 0.003     # measured vs commanded pose beyond this [m] (or the next [rad]): the rig is not
      tracking_tolerance_rot: 0.005 # tracking its command -> the last tracked aero input is held (see docs)
      measured_pose_topic: /hexaglide/platform/pose  # measured platform pose (loop-delay estimate)
    prediction:
      horizon: 0.1              # span of the future points in each message [s]
      points: 6                 # points per message (the first at t + delay)
      delay_mode: auto          # auto (measured loop delay) | fixed | off
      delay_fixed: 0.02         # [s] fixed value / start value of auto
      delay_max: 0.2            # [s] bound of the compensated delay
    limits:
      max_offset: [0.40, 0.30, 0.15, 0.26, 0.26, 0.26]   # clamp box about mean_pose [m, m, m, rad, rad, rad]
      divergence_factor: 2.0    # model beyond factor * max_offset (or NaN) -> safe stop
      safe_stop_hold: 0.3       # [s] hold, then
      safe_stop_time: 4.0       # [s] quintic ramp to mean_pose
