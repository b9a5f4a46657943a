# Simulated HIL session (hexaglide_hil.bringup.hil_session, executable `hil_session`): which processes, how long, what to report.
session:
  mode: prescribed                   # prescribed: sea_state waves | closed_loop: sea_model driven by the balance
  duration: 60.0                     # [s] of motion after the soft start
  sea_state_config: ""               # "" = the sea_state node's default (embedded JONSWAP sea state)
  record: true                       # start the recorder (when hexaglide_hil.recording.recorder_node is installed)
  bags_dir: bags                     # recorder output directory (relative to the working directory)
  startup_timeout: 60.0              # [s] for drive boot, homing and arming
  settle_time: 3.0                   # [s] soft start before statistics are collected
  # YAML mapping merged over drives.yaml for the mock drives AND the controller's master: "" runs the rig's
  # cycle (drives.yaml: 4 ms SYNC, the rig's heartbeat and TPDO timeouts) in simulation too.
  drive_overrides: ""
  controller_params: {}              # extra controller parameters (key: value)
  mock_params: {realtime_priority: 30}   # extra mock_drives parameters (SCHED_FIFO for the drives' firmware thread)
  sea_state_params: {}               # extra sea_state / sea_model parameters
  replay_nice: -5                    # nice value of the re-drive's replay (--replay): on the setpoint path, as the
                                     # controller's and sea_state's process_nice (docs/controller.md)
