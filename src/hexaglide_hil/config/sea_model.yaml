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
    process_nice: -5            # nice value of the process: the setpoint path runs ahead of observers (docs/controller.md)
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
      filter_hz: 5.0            # 2nd-order Butterworth low-pass of the compensated aero wrench [Hz] (a number or 6
                                # per DoF; 0: off). Needed: without it the loop is unstable at high frequency (the
                                # compensation interpolates the 50 Hz command stream); its group delay (45 ms) is
                                # added to the compensated delay. docs/sea_model.md "Stability of the closed loop"
      max_force: 30.0           # compensated aero force beyond this is clipped (diagnostic count) [N]
      max_moment: 60.0          # ... and moment [N m]
      max_step_force: 5.0       # spike gate: a compensated sample this far [N] from the last accepted one and from the
      max_step_moment: 8.0      # sample before is held ([N m]; 0: off); counted in aero_spikes (docs/sea_model.md)
      wrench_topic: /hexaglide/balance/wrench
    compensation:
      inertial: true            # subtract robot.balance_wrench(commanded state) from the balance wrench
      command_topic: /hexaglide/platform/command   # controller's commanded state (MultiDOFJointTrajectory, 1 point)
      command_timeout: 0.2      # no command within this of a wrench sample's stamp -> own setpoint history [s]
      match_timeout: 0.03       # a wrench sample waits up to this for the command at its stamp [s]
      servo_lag: auto           # auto: the command of t_w - L, L the MEASURED timing of the balance against the
                                # command stream (inertial content aligned; the pose lag until measured); or seconds
      payload_overlay: ""       # identified payload YAML (mass, com, inertia; docs/sea_model.md): "" = robot config
      timing_window: 4.0        # [s] window of the balance-timing estimate (updated once a second)
      timing_max: 0.1           # [s] largest balance timing searched
      tracking_tolerance: 0.003     # measured vs commanded pose beyond this [m] (or the next [rad]): the rig is not
      tracking_tolerance_rot: 0.005 # tracking its command -> the last tracked aero input is held (see docs)
      measured_pose_topic: /hexaglide/platform/pose  # measured platform pose (loop-delay estimate)
    prediction:
      horizon: 0.1              # span of the future points in each message [s]
      points: 6                 # points per message (the first at t + delay)
      delay_mode: auto          # auto (measured: rig lag behind the published stream from the balance timing +
                                # wrench delay to the model + half the wrench interval + filter delay) | fixed | off
      delay_fixed: 0.02         # [s] fixed value / start value of auto
      delay_max: 0.2            # [s] bound of the compensated delay
      delay_offset: -0.010      # [s] added to the measured delay: the prediction holds the aero input over its
                                # horizon, which leaves the rig's pitch under-damped by ~4-7 % std at the in-phase
                                # delay; -10 ms calibrated against the offline truth (numpy loop, rig and session
                                # timing: pitch std +1.5 / -1.3 % at -12 ms, -3.9 / -6.6 % at 0); docs/sea_model.md
      blend_time: 0.2           # [s] continuity across messages: each message starts where the previous one says the
                                # rig is (pose, velocity, acceleration) and blends into the fresh prediction over this
                                # time; 0: off (each message a fresh prediction: the controller turns the steps
                                # between them into acceleration impulses; docs/sea_model.md "Continuity")
      delay_slew: 0.005         # [s/s] rate limit of changes of the prediction delay (a step dD is a pose step v dD)
      aero_extrapolation: false # prediction extrapolates the aero input with its slope (better pitch fidelity, less
      extrapolation_hz: 1.0     # delay margin: docs/sea_model.md); low-pass of that slope [Hz]
    limits:
      max_offset: [0.40, 0.30, 0.15, 0.26, 0.26, 0.26]   # clamp box about mean_pose [m, m, m, rad, rad, rad]
      divergence_factor: 2.0    # model beyond factor * max_offset (or NaN) -> safe stop
      safe_stop_brake: 0.5      # [s] shortest brake from the current motion to rest (quintic, jerk-limited), then
      stop_jerk: [2.0, 5.0]     # [m/s^3, rad/s^3] jerk and
      stop_accel: [2.0, 2.0]    # [m/s^2, rad/s^2] acceleration bounds of that brake (it lengthens, up to 4 x
                                # safe_stop_brake, until within)
      safe_stop_hold: 0.3       # [s] hold at rest, then
      safe_stop_time: 4.0       # [s] quintic ramp to mean_pose
    stabilization:
      # linear damping the EMULATOR adds, fraction of critical per DoF (surge .. yaw). The lateral DoFs (sway, roll,
      # yaw: no wave or thrust excitation in head seas) carry 0.3-0.4 % of their own and are the ones a compensation
      # or timing error destabilizes; 2 % there gives the default loop its 2x margins (docs/sea_model.md). Not
      # added in the offline truth (sea_model --offline).
      damping_ratio: [0.0, 0.02, 0.0, 0.02, 0.0, 0.02]
    supervisor:
      # runtime protection of the closed loop (hexaglide_hil.sea.loop_supervisor, docs/sea_model.md "Supervisor")
      enabled: true
      min_damping: 0.01         # net linear damping ratio a DoF is given back (or its own, where that is less)
      max_damping: 0.15         # most damping the supervisor may add to a DoF
      damping_rate: 0.02        # [1/s] rise of the added damping ratio
      engage: 0.003             # first added when the loop takes more than this
      release_margin: 0.01      # released once the DoF decays with this much to spare
      source_margin: 0.005      # the aero input is the source: it supplies this much more than the DoF dissipates
      growth: 4.0               # ... and the DoF's band energy grew x this in each of the last two spans of
      growth_span: 2.0          # this many averaging windows, not decelerating (sustain): damping engages
      sustain: 0.6
      growth_stop: 16.0         # growing x this with the damping at max_damping -> jerk-limited stop
      window_periods: 3.0       # energy-flow averaging window in natural periods of the DoF
      max_window: 15.0          # [s] cap of that window
      settle_time: 10.0         # [s] after the wave and aero ramp-ins before the energy watch decides
      min_amplitude: [0.002, 0.004]   # [m, rad] model scale: a DoF moving less is not judged (the balance noise
                                      # drives the lightly damped lateral modes to ~1 mm / 3-5 mrad)
      force_warn: 0.6           # predicted peak slider force / max force beyond this -> WARN
      force_stop: 0.75          # ... beyond this -> jerk-limited stop (before the drives' force clamp)
      force_limit: 0.0          # [N] slider force clamp; 0 = config/drives.yaml drives.max_force
      force_check_every: 2      # inverse dynamics of every N-th published setpoint
      delay_margin_check: true  # loop analysis at start; WARN when the measured loop delay exceeds half its limit
