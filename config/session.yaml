# Simulated HIL session (hexaglide_hil.bringup.hil_session, executable `hil_session`): which processes, how long, what to report.
session:
  mode: prescribed                   # prescribed: sea_state waves | closed_loop: sea_model driven by the balance
  duration: 60.0                     # [s] of motion after the soft start
  sea_state_config: ""               # "" = the sea_state node's default (embedded JONSWAP sea state)
  record: true                       # start the recorder (when hexaglide_hil.recording.recorder_node is installed)
  bags_dir: bags                     # recorder output directory (relative to the working directory)
  startup_timeout: 60.0              # [s] for drive boot, homing and arming
  settle_time: 3.0                   # [s] soft start before statistics are collected
  # YAML mapping merged over drives.yaml for the mock drives AND the controller's master. The rig's default SYNC
  # period is 4 ms (drives.yaml). The SIMULATED session runs five Python processes (hub, mock drives with the coupled
  # forward dynamics, controller, recorder, sea state) on the same 2-core machine; measured here, at 4 ms they starve
  # each other (heartbeats silent > 0.5 s, drive fault within seconds), at 10 ms the session tracks to the end. So the
  # simulated session uses a 10 ms SYNC and tolerant heartbeat/TPDO timeouts. On the real rig (socketcan) set it to "".
  drive_overrides: "{cycle: {period: 0.01, max_missed_tpdo: 30}, drives: {heartbeat_period: 0.5, master_heartbeat_timeout: 2.0}, master: {heartbeat_period: 0.2, sdo_timeout: 2.0, state_timeout: 20.0, boot_timeout: 20.0}, mock: {sync_timeout: 1.5}}"
  controller_params: {}              # extra controller parameters (key: value)
  mock_params: {}                    # extra mock_drives parameters
  sea_state_params: {}               # extra sea_state / sea_model parameters
