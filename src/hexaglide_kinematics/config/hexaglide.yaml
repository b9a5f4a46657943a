# Hexaglide 6-PUS robot model: geometry, limits and mass model. Single source of truth for every package.
# Units SI; base frame hexaglide_base = thesis O-xyz (x along the rails, z up), platform frame = thesis C-x'y'z'.
# Chains are numbered in thesis order; slider position lambda_i [m] is 0 at the home pose of Table 2-2.
name: hexaglide_prototype

geometry:
  # Thesis Table 2-2: A_i = slider position on its rail at lambda = 0 (the U-joint centre A_i0 coincides with A_i at
  # home, thesis 2.3), B_i = spherical-joint centre at the home pose, both in the base frame [m].
  A:
    - [-0.72394, -0.40574, 0.07400]
    - [ 1.42874, -0.57501, 0.19799]
    - [-0.91109, -0.13999, 0.00000]
    - [-0.91109,  0.13999, 0.00000]
    - [ 1.42874,  0.57501, 0.19799]
    - [-0.72394,  0.40574, 0.07400]
  B:
    - [ 0.34400, -0.07283, 0.56103]
    - [-0.03169, -0.34850, 0.81105]
    - [ 0.19389, -0.12800, 0.75803]
    - [ 0.19389,  0.12800, 0.75803]
    - [-0.03169,  0.34850, 0.81105]
    - [ 0.34400,  0.07283, 0.56103]
  tcp_home: [0.0, 0.0, 0.98]       # Table 2-2, C (TCP); home orientation is zero (thesis 4.1)
  # Unit vector of each rail (thesis u_i, eq. 2.5). The Hexaglide's rails are all parallel to x; general directions
  # are allowed (IK eq. 2.8 is generalised to lambda = d.u + h sqrt(l^2 - |d|^2 + (d.u)^2)).
  rail_directions:
    - [1.0, 0.0, 0.0]
    - [1.0, 0.0, 0.0]
    - [1.0, 0.0, 0.0]
    - [1.0, 0.0, 0.0]
    - [1.0, 0.0, 0.0]
    - [1.0, 0.0, 0.0]
  # Leg lengths l_i and assembly branches h_i (eq. 2.8) are derived at load so that lambda = 0 at home.
  # Position of the carriage's guide reference point relative to the U-joint centre, in the rail frame
  # (x along the rail, z up). Not given in the thesis: ASSUMPTION, a belt-axis carriage of this size (Festo DGE-40-ZR
  # class) has its guide about 60 mm below the joint head. Only the slider constraint torques T_A (thesis 4.6)
  # depend on it.
  carriage_reference_offset: [0.0, 0.0, -0.06]

limits:
  # Slider stroke [m] about lambda = 0 (the rig's usable rail travel; the thesis gives none). It contains the
  # Table 2-3 laws and the sea states at model scale, but NOT the whole Table 4-1 study: mov. x (+-0.5 m) at the
  # workspace edges needs lambda up to +1.41 m on chains 1/6 (see the design study's stroke table).
  slider_min: [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0]
  slider_max: [ 1.0,  1.0,  1.0,  1.0,  1.0,  1.0]
  slider_margin: 0.02                # safety supervisor keeps this far from the stroke ends [m]
  # Per-slider motion limits (toothed-belt axis class, e.g. Festo DGE-ZR: up to 5 m/s, 50 m/s^2 by datasheet;
  # derated here). Motion law 1 (x = 0.5 sin(2 pi 0.7 t)) needs ~2.2 m/s and ~9.7 m/s^2 at the sliders.
  slider_velocity_max: 3.5           # [m/s]
  slider_acceleration_max: 30.0      # [m/s^2]
  slider_jerk_max: 1500.0            # [m/s^3]
  # Passive joints (thesis 4.4.1): both ends use the Fig. 4-6c arrangement (U-joint on a revolute joint). The
  # angle limited is the misalignment of the leg from its home direction in the joint's base (slider frame for
  # the U-joint, platform frame for the spherical-equivalent joint). Gimbal U-joints: ~50 deg (thesis 4.4.1).
  ujoint_max_angle_deg: 50.0
  platform_joint_max_angle_deg: 50.0
  # Minimum distance between leg axes: two leg radii (legs ~30 mm diameter incl. heads) plus 10 mm clearance.
  min_leg_distance: 0.04
  # Upper bound of the condition number of the inverse Jacobian J^-1 (2.17): beyond it the pose is near-singular.
  max_jacobian_condition: 200.0

gravity: [0.0, 0.0, -9.81]

mass_set: prototype    # thesis Tables 4-2 .. 4-5 (detailed CAD model)
masses:
  sliders: [8.01, 7.40, 7.80, 7.80, 7.40, 8.01]          # Table 4-4, belt-unit carriage + bearing box + U-joint head [kg]
  legs:
    mass: [2.15, 2.67, 2.31, 2.31, 2.67, 2.15]           # Table 4-2 [kg]
    inertia_com:                                         # Table 4-2, about the leg COM, z along the leg [kg m^2]
      - [0.36, 0.36, 3.7e-4]
      - [0.74, 0.74, 4.8e-4]
      - [0.46, 0.46, 4.1e-4]
      - [0.46, 0.46, 4.1e-4]
      - [0.74, 0.74, 4.8e-4]
      - [0.36, 0.36, 3.7e-4]
    # COM position along the leg, as a fraction of the length from the slider joint. Not in the thesis:
    # ASSUMPTION 0.5, the leg is a bar with identical joint heads at both ends (thesis 4.5).
    com_fraction: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
  platform:
    mass: 35.84                                          # Table 4-3 (platform + bearing cases + balance) [kg]
    inertia_com: [[1.36, 0, 0], [0, 0.88, 0], [0, 0, 0.71]]   # Table 4-3, about the COM, platform axes [kg m^2]
    # COM relative to the TCP in the platform frame [m]. NOT in the thesis: ASSUMPTION, the centroid of the six
    # bearing cases (at B_i) and the balance (at the TCP), equally weighted: (sum B_i' + 0) / 7.
    com_offset_from_tcp: [0.1446, 0.0, -0.2314]
  payload:
    # Table 4-5 wind-generator prototype, mounted on the balance at the TCP (thesis Fig. 4-10).
    - name: tower
      shape: cylinder        # solid cylinder, axis along the given body axis
      mass: 7.0
      radius: 0.05
      length: 1.7
      axis: z
      center: [0.0, 0.0, 0.85]        # COM in the platform frame: tower stands on the TCP [m]
    - name: rotor
      shape: disk            # thin disk, normal along the given axis (the rotor shaft, along the wind)
      mass: 3.0
      radius: 1.0
      axis: x
      # ASSUMPTION: the disk is attached at the tower top, its centre 0.1 m upwind of the tower axis (Table 4-5's
      # 0.1 m offset), wind blowing along +x.
      center: [-0.1, 0.0, 1.7]
