# Chapter-4 design study (thesis 4.1-4.5), read by `design_study` (hexaglide_kinematics.design_study).
# Every value can be overridden on the command line; see `design_study --help` and docs/design_study.md.
# Defaults are the thesis' values (Table 4-1, sec. 4.1-4.2); none is tuned toward any expected result.
design_study:
  mass_set: prototype               # prototype = Tables 4-2..4-5 (hexaglide.yaml), rough = Table 3-2 (hexaglide_rough.yaml)
  robot_config: null                # or a robot YAML; overrides mass_set
  payload: true                     # include the wind-turbine prototype (Table 4-5) on the platform
  workspace:                        # WSd in the y-z plane, about the home TCP height z_TCP,0
    y_half: 0.30                    # L_Wsd,y / 2 [m]   (y in [-0.30, +0.30])
    z_half: 0.25                    # L_Wsd,z / 2 [m]   (z in z_TCP,0 +- 0.25)
    grid: [17, 17]                  # points along y, z (thesis: 17 x 17)
  orientation_offsets_deg: [-15.0, 0.0, 15.0]
  frequency: 0.7                    # f [Hz] (eq. 4.1)
  amplitudes:                       # eq. 4.1 / Table 4-1
    x: 0.5                          # [m]
    y: 0.3                          # [m]  = L_Wsd,y / 2
    z: 0.25                         # [m]  = L_Wsd,z / 2
    angle_deg: 15.0                 # alpha, beta, gamma [deg]
  laws: all                         # 1..6 or mov_x, mov_y, mov_z, mov_alpha, mov_beta, mov_gamma
  periods: 2                        # simulated periods (thesis: two)
  samples_per_period: 64            # per period; maxima change < 0.2 % from 64 to 128 (docs/design_study.md, --convergence)
  chunk_poses: 100000               # poses per call of the physics core (memory bound)
  jobs: 2                           # worker processes (the target machine has 2 cores; use 1 on a busy machine)
  actuator: actuators/festo_egc_80_tb_kf.yaml
  exclude_limit_violations: false   # true: cases violating a limit are left out of the maxima
