# Simulated HIL session for the identification proof on the mock (docs/identification.md):
#   hil_session --config session_identification.yaml --note "identification excitation"
# The mock plant gets a payload, friction and a belt of its own (mock_params.overrides, merged over drives.yaml for
# the mock drives only); the controller runs config/controller.yaml + hexaglide.yaml, so it compensates the wrong
# payload until the identified overlay is applied (controller_params from `identify`'s overlay).
session:
  mode: prescribed
  duration: 60.0
  sea_state_config: ""
  record: true
  bags_dir: bags
  startup_timeout: 60.0
  settle_time: 7.0                   # the excitation's 5 s cosine ramp-in (soft start), then statistics
  drive_overrides: ""
  controller_params:
    cycle_topics: true               # sliders/state + sliders/command: every cycle's record (250 Hz, cycle stamps)
    # ride through setpoint-delivery stalls of a loaded machine on the excitation's exact preview (below) instead of
    # a jerk-limited stop + soft start (each one a force transient in the data, or a following-error fault)
    supervisor.stall_timeout: 0.3
  mock_params:
    realtime_priority: 30
    sync_samples: true               # balance/wrench + mock/joint_states: every SYNC's plant state, stamped with
                                     # the time it stands for (identify works on the SYNC-rate data)
    # the mock's true plant: payload (config/identification/mock_truth.yaml), carriage friction [N/(m/s)], [N]
    # per slider, belt stiffness [N/m] (drives.yaml: 30 N/(m/s), 25 N, 1e6 N/m, the controller's belt_stiffness)
    overrides: "{mock: {robot_config: identification/mock_truth.yaml, belt: {stiffness: 7.0e+5},
      friction: {viscous: [40.0, 44.0, 48.0, 52.0, 56.0, 60.0], coulomb: [30.0, 33.0, 36.0, 39.0, 42.0, 45.0]}}}"
  sea_state_params:
    source: identification
    identification.design: identification/excitation.yaml
    ramp_time: 5.0
    preview_horizon_s: 0.4           # > stall_timeout: every message covers the next 0.4 s of the known excitation
    rate_hz: 50.0                    # half the adapter's validation work of the default 100 Hz
