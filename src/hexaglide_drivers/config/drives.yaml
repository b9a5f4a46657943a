# Six toothed-belt servo axes of the Hexaglide on one CANopen bus (CiA 301 + CiA 402 drive profile).
# Read by hexaglide_drivers.config.load_drive_config (validated; errors name the key). Per-axis values are a scalar
# (same for all six) or a list of six in slider order slider_1 .. slider_6.
# Sources are marked like config/actuators/*.yaml:
#   datasheet   - from a manufacturer document named next to it
#   placeholder - order of magnitude for the size class, NOT checked against a datasheet here; replace from the
#                 real axis / motor / drive documents when commissioning the rig.

bus:
  interface: socketcan       # socketcan (the rig, can0) | udp_multicast (simulation, only inside a private network
                             # namespace: hil_session and the tests make one) | remote (python-can-remote hub, the
                             # fallback without namespaces, see can_hub) | virtual (in-process, unit tests)
  channel: can0              # socketcan: netdev; udp_multicast: group (239.x.x.x); remote: hub channel label
  host: 127.0.0.1            # remote only: the hub always listens on loopback
  port: 43113                # udp_multicast: UDP port of the group; remote: hub TCP port
  bitrate: 1000000           # [bit/s] classic CAN; socketcan: must match `ip link set can0 type can bitrate ...`
  max_load: 0.60             # refuse to start when the worst-case cyclic load exceeds this fraction of the bitrate

cycle:
  period: 0.004              # SYNC period [s] owned by DriveMaster.run (0x60C2 interpolation period)
  mode: csp                  # csp (CiA 402 mode 8, default) | ip (mode 7, linear interpolation, 0x60C1:01)
  deadline_tolerance: 0.25   # a cycle whose SYNC leaves later than this fraction of the period counts as missed
  spin_margin: 0.0001        # [s] sleep until this long before the wake-up, then spin (SCHED_FIFO wakes on time;
                             # every 0.1 ms spun costs 2.5 % of a core at 250 Hz)
  initial_lead: 0.25         # feedback + cycle_fn + RPDOs start this fraction of a period before the SYNC deadline;
  max_lead: 0.5              # the lead then adapts to the p99 of that work + 0.1 ms, at most max_lead x period
  max_missed_tpdo: 5         # consecutive cycles without a TPDO from a drive -> fault (synchronized halt)
  realtime_priority: 20      # >0: SCHED_FIFO with this priority for the cycle thread (the only thread that touches
                             # the bus while the cycle runs; needs CAP_SYS_NICE, else a warning and normal scheduling)
  cpu_affinity: []           # CPUs the real-time core may run on ([] = any)
  lock_memory: true          # mlockall: no page faults in the cycle (needs CAP_IPC_LOCK or a large RLIMIT_MEMLOCK)
  gil_switch_interval: 0.0005  # [s] sys.setswitchinterval while run() is active (another thread holds the GIL at most
                             # this long when the cycle thread wakes; Python's default is 5 ms)

master:
  node_id: 127               # the master's own heartbeat producer id (the drives consume it, 0x1016)
  heartbeat_period: 0.1      # [s] master heartbeat (the drives' consumer time is drives.master_heartbeat_timeout)
  boot_timeout: 5.0          # [s] wait for all boot-up messages after NMT reset
  sdo_timeout: 0.5           # [s] per SDO transfer
  state_timeout: 2.0         # [s] for enable / disable / recover / homing steps

drives:
  node_ids: [1, 2, 3, 4, 5, 6]
  eds: hexaglide_drive.eds           # EDS or DCF of each drive: one name for all six or a list of six. A name is looked
                                     # up in config/ (e.g. drive_profiles/ip_user_units.eds), then in the package data;
                                     # a DCF's ParameterValues are written before the master's own parameters
  identity:                          # expected 0x1018 per drive (a number, a list of six, or null = not checked);
    vendor: eds                      #   eds = the VendorNumber / ProductNumber / RevisionNumber of the drive's EDS
    product: eds
    revision: eds
    serial: null                     #   e.g. [0x48470001, ...] to pin each node to its drive
  error_control: auto                # auto (heartbeat when the drive has 0x1017, else node guarding) | heartbeat | guarding
  heartbeat_period: 0.2              # [s] 0x1017 producer time written to every drive (while cycling, a dead drive
                                     # is caught sooner by cycle.max_missed_tpdo)
  heartbeat_loss_factor: 2.5         # drive lost after this many heartbeat periods of silence (<= 3)
  master_heartbeat_timeout: 0.5      # [s] 0x1016:01 consumer time written to the drives (master lost -> 0x6007)
  quick_stop_option: 6               # 0x605A 0..8: 6 = quick-stop ramp, stay in QUICK STOP ACTIVE (recover -> enable);
                                     # a drive that refuses it gets the nearest option it accepts (e.g. 2)
  fault_reaction_option: 2           # 0x605E 0..4 (2 = quick-stop ramp, then FAULT); null = the drive's own
  abort_connection_option: 3         # 0x6007 0..3 on a lost master heartbeat / life guarding / SYNC (3 = quick stop)
  quick_stop_deceleration: 20.0      # [m/s^2] 0x6085
  following_error_window: 0.015      # [m] 0x6065
  max_force: 1000.0                  # [N] torque-offset feedforward is clamped to this (axis max feed force)
  # 0x607F max velocity and 0x607D software position limits derive from the robot config (one source per limit):
  # max_velocity = limits.slider_velocity_max, position_min/max = the stroke -/+ half the supervisor margin
  # (+-0.99 m for +-1.0 m, margin 0.02 m). Set them here only to differ; the load checks they stay between the
  # commanded range and the stroke ends, and not below the velocity limit.
  robot_config: hexaglide.yaml
  max_command_step_factor: 1.5       # a position command step > factor * max_velocity * period halts all six

scaling:
  # The master scales with what each drive reports - encoder 0x608F, gear 0x6091, rated torque 0x6076 and its
  # position units (factor group 0x6093/94/97 or feed constant 0x6092) - and warns where that differs from the
  # values below; the mock drives are built from the values below. Only feed_constant (metres) and sign are
  # the master's own.
  feed_constant: 0.125       # [m/rev] EGC-120-TB class (placeholder, as config/actuators/festo_egc_120_tb_kf.yaml)
  counts_per_rev: 131072     # encoder increments per motor revolution (17-bit single-turn of a multi-turn absolute)
  gear_ratio: 3.0            # motor revolutions per pulley revolution (planetary gearbox i = 3; 3000 min^-1 = 2.08 m/s)
  sign: [1, 1, 1, 1, 1, 1]   # +1: drive positive direction = +lambda (+x along the rail)
  offset: [1000000, 1000000, 1000000, 1000000, 1000000, 1000000]   # encoder increments at lambda = 0 (absolute
                             # encoder; converted to the drive's position units by the master)
  rated_torque: 4.77         # [N m] 0x6076 of the motor (1.5 kW / 3000 min^-1 AC servo class: 1500 W / 314 rad/s)

homing:
  method: absolute           # absolute (multi-turn encoder + scaling.offset, no motion) | drive (0x6098 homing mode)
  drive_method: 37           # 0x6098 when method = drive (35/37: current position = home offset 0x607C)
  search_speed: 0.02         # [m/s] 0x6099:01
  zero_speed: 0.005          # [m/s] 0x6099:02
  acceleration: 0.5          # [m/s^2] 0x609A
  max_abs_error: 0.002       # [m] absolute: every axis must read lambda within [position_min, position_max] +- this

pdo:
  # Mapped objects by name: target_position, ip_data, controlword, torque_offset, velocity_offset, position_actual,
  # statusword, torque_actual, velocity_actual, following_error_actual, error_code, mode_display.
  # Default: RPDO1 8 bytes + RPDO2 4 bytes (velocity offset), TPDO1 8 bytes -> 56 % of 1 Mbit/s at 250 Hz.
  rpdo:
    - [target_position, torque_offset, controlword]
    - [velocity_offset]
  tpdo:
    - [position_actual, statusword, torque_actual]

# ----------------------------------------------------------------------------------------------------------------
# Mock drives (hexaglide_drivers.mock_node): the drive firmware behaviour and the plant behind each drive.
# ----------------------------------------------------------------------------------------------------------------
mock:
  mechanism: full            # full: six carriages coupled through the forward dynamics of config/hexaglide.yaml
                             # rigid: each carriage a free mass (slider mass only; unit tests without the mechanism)
  robot_config: hexaglide.yaml
  substep: 0.001             # [s] max integration sub-step (semi-implicit Euler); the SYNC period is split evenly;
                             # every sub-step evaluates the exact forward dynamics of the full model (compiled kernel,
                             # docs/physics.md; the former mechanism_refresh shortcut is gone, the key is ignored)
  sync_timeout: 0.1          # [s] floor of the SYNC window watchdog: no SYNC for max(1.5 x 0x1006, this) while
                             # OPERATION ENABLED in CSP/IP -> EMCY 0x8700 + the 0x6007 reaction (0x1006 = 0: off)
  following_error_timeout: 0.01  # [s] 0x6066: following error beyond 0x6065 for this long -> fault 0x8611
  initial_lambda: 0.0        # [m] slider positions at start (scalar or six values)
  servo:
    # Drive loops (cascade as in CiA 402 CSP): position P -> velocity PI -> force (current) limit; the velocity
    # offset 0x60B1 adds to the velocity demand, the torque offset 0x60B2 to the force demand. Sample time = substep.
    position_gain: 40.0      # [1/s] Kv (belt axes with heavy loads: 20 .. 60 1/s)
    velocity_gain: 30000.0   # [N/(m/s)] velocity-loop P gain on the motor-side velocity (tuned on this plant: crossover
                             # ~ Kp / M_eff = 30000 / 200 kg ~ 150 rad/s; lower gains limit-cycle against the belt mode)
    velocity_integral_time: 0.04   # [s] Ti of the velocity-loop PI
    force_limit: 1000.0      # [N] min(motor peak 3 x 4.77 N m x i 3 x 2 pi / 0.125 m = 2157 N, belt max feed force 1000 N
                             # placeholder of the EGC-120-TB class)
    velocity_feedforward: 0.0  # internal velocity feedforward from the target increments (0..1); the master sends 0x60B1
  motor:
    rotor_inertia: 2.3e-4    # [kg m^2] motor + gearbox input, 1.5 kW low/medium-inertia servo (placeholder; 1.5e-4 .. 6e-4)
    pulley_inertia: 3.0e-4   # [kg m^2] drive pulley + coupling + share of the belt, at the pulley (placeholder)
    viscous: 2.0             # [N/(m/s)] motor-side bearing damping at the slider (placeholder)
  belt:
    stiffness: 1.0e+6        # [N/m] effective belt stiffness at mid stroke, steel-cord AT belt of a size-120 axis
                             # (placeholder: c_spec (1/L1 + 1/L2), c_spec ~ 5e5 N per unit strain, L1 = L2 = 1 m)
    damping: 400.0           # [N/(m/s)] belt internal damping (placeholder, ~3 % of critical against the carriage)
  friction:
    viscous: 30.0            # [N/(m/s)] carriage guide + seals (placeholder)
    coulomb: 25.0            # [N] breakaway of a size-120 belt axis (placeholder, from ~0.5 N m no-load torque at the pulley)
    velocity_epsilon: 0.005  # [m/s] Coulomb friction smoothed with tanh(v / epsilon)
  encoder_offset: [1000000, 1000000, 1000000, 1000000, 1000000, 1000000]  # raw increments at lambda = 0 (the rig)
