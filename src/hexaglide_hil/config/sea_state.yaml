# Parameters of the `sea_state` node (hexaglide_hil.sea.sea_state_node): wave-motion setpoints for the controller.
# Start: ros2 run hexaglide_hil sea_state --ros-args --params-file config/sea_state.yaml
# (the node's embedded defaults are these values; docs/sea_states.md explains every key).
# Time values are MODEL-scale seconds; sea parameters (Hs, Tp, H, T, depth, reference_point_offset) are FULL scale
# and are Froude scaled by 1:scale. "0" means "automatic / not set" where noted (ROS parameters cannot be null).
sea_state:
  ros__parameters:
    source: jonswap            # motion_law | regular | jonswap | csv | identification
    preset: ""                 # optional config/sea_states/<name>.yaml: its keys replace the defaults below;
                               # parameters given with non-default values still win over the preset
    rate_hz: 100.0             # publish rate of /hexaglide/setpoint/trajectory and /pose [Hz]
    preview_horizon_s: 0.2     # future points in each trajectory message, up to this far ahead [s] (0: none):
                               # the controller rides out a late message on them
    preview_step_s: 0.01       # spacing of the future points [s]
    frame_id: hexaglide_base
    publish_pose: true         # also publish geometry_msgs/PoseStamped on /hexaglide/setpoint/pose
    duration: 600.0            # [s] motion length; <= 0: endless (motion_law only)
    ramp_time: 5.0             # cosine ramp-in [s]
    ramp_out_time: -1.0        # cosine ramp-out [s] at the end (< 0: same as ramp_time)
    offset: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # mean pose about robot.home_pose [m, m, m, rad, rad, rad]
    autostart: true            # false: hold the start pose until the service /hexaglide/sea_state/start is called
    wait_for_subscribers: true # start the motion clock only once a subscriber listens to the trajectory topic
    start_delay: 0.0           # [s] extra wait (holding the start pose) before the motion clock starts
    exit_when_done: false      # exit (code 0) once a finite motion has been published to its end
    robot_config: ""           # robot model file ("" = hexaglide.yaml)
    check_dt: 0.01             # [s] sample step of the whole-motion feasibility check before start
    limit_fraction: 0.9        # usable fraction of the slider velocity/acceleration limits
    slider_velocity_limit: 0.0      # [m/s] override of the robot model's limit (0: robot model)
    slider_acceleration_limit: 0.0  # [m/s^2] override (0: robot model)
    controller_config: controller.yaml  # limits as the controller commands them (limit_scale, overrides); "": robot model
    diagnostics_period: 1.0    # [s]
    process_nice: -5           # nice value of the process: the setpoint path runs ahead of observers (docs/controller.md)
    refusal_linger_s: 3.0      # [s] keep publishing the ERROR diagnostic this long before exiting (code 2)
    # --- waves (regular, jonswap)
    scale: 75.0                # Froude length scale 1:scale (full -> model); 1:75 maps Tp 10 s to 1.15 s
    rao: raos/spar_oc3_illustrative.yaml
    reference_point_offset: [0.0, 0.0, 10.0]  # [m, full scale] RAO reference point (SWL) -> point the TCP represents (tower base)
    motion_law:
      name: law1               # law1, law2, law2_constant_yaw (Table 2-3), mov_x ... mov_gamma (Table 4-1)
      frequency: 0.7           # [Hz]
      amplitude: 0.0           # [m or rad] of the moving coordinate (0: thesis value)
    regular:
      height: 6.0              # H [m] full scale (crest to trough)
      period: 10.0             # T [s] full scale
      phase: 0.0               # [rad]
      depth: 320.0             # [m] full scale (0: deep water)
    jonswap:
      hs: 6.0                  # [m] full scale
      tp: 10.0                 # [s] full scale
      gamma: 0.0               # peak shape (0: IEC 61400-3 default from Tp/sqrt(Hs) -> 2.87 here)
      seed: 1                  # random phases
      depth: 320.0             # [m] full scale (OC3 site; 0: deep water)
      f_min: 0.0               # [Hz] full scale (0: 0.5/Tp)
      f_max: 0.0               # [Hz] full scale (0: 3/Tp)
      n_components: 0          # (0: enough that the record does not repeat within the duration)
    csv:
      file: ""                 # CSV with header t,x,y,z,roll,pitch,yaw [+ dx..dyaw, ddx..ddyaw]
      angle_unit: rad          # rad | deg
      smoothing_window: 0.05   # [s] Savitzky-Golay window for derivatives not given in the file
      scale: 1.0               # 1: the file is model scale; n > 1: full scale, Froude scaled 1:n
    identification:            # the excitation for `identify` (docs/identification.md)
      design: ""               # design file, e.g. identification/excitation.yaml ("": design at start-up from the seed)
      seed: 1                  # seed of the design at start-up
      period: 10.0             # [s] period of the Fourier series (design at start-up)
      per_dof: 3               # harmonics per pose coordinate (design at start-up)
      force_limit: 1000.0      # [N] drives.yaml drives.max_force; the design keeps 70 % of it
