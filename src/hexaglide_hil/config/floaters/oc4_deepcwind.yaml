# OC4-DeepCwind semi-submersible carrying the NREL 5-MW turbine, FULL SCALE, SI units.
# Reference point: on the platform centreline at the still water line (SWL); earth axes = rig base axes
# (x downwind along the rails, z up). The rig's TCP represents this point (scaled 1:scale; rotations equal).
#
# Provenance legend used below:
#   [PUB]  published ("OC4-DeepCwind semi-submersible (OC4 definition as
#          quoted on the NREL forum)"; primary source: A. Robertson et al., "Definition of the Semisubmersible
#          Floating System for Phase II of OC4", NREL/TP-5000-60601, 2014).
#   [OC4*] value of the OC4 definition / NREL 5-MW definition (J. Jonkman et al., NREL/TP-500-38060, 2009) quoted
#          from memory by the sea-model engineer; not from a checked source, verify before relying on it.
#   [EST]  estimate by the sea-model engineer, derivation given next to the number. Not published data.
# Check of the assembled model (tests/test_seamodel_floater.py prints them): uncoupled natural frequencies
# surge 0.0093 Hz, heave 0.0583 Hz, pitch 0.0369 Hz vs published 0.0093 / 0.0578 / 0.0373 Hz [PUB].
name: oc4_deepcwind
source: >-
  OC4-DeepCwind (Robertson et al. 2014, NREL/TP-5000-60601) (OC4 definition); rotor-nacelle and tower
  masses of the NREL 5-MW (Jonkman et al. 2009); hydrodynamic tables are ILLUSTRATIVE long-wave/Haskind estimates.

environment:
  rho_water: 1025.0        # [kg/m^3] (OC4 definition)
  gravity: 9.80665         # [m/s^2]
  water_depth: 200.0       # [m] [OC4*]; the estimates below assume deep water

mass_properties:
  # Rigid-body mass matrix about the SWL reference point is assembled from these components (parallel-axis
  # theorem; M15 = m z_G, M24 = -m z_G couple surge-pitch and sway-roll).
  components:
    - name: platform
      mass: 1.3473e+7                            # [PUB]
      com: [0.0, 0.0, -13.46]                   # [OC4*] platform COM below SWL
      inertia_com: [6.827e+9, 6.827e+9, 1.226e+10] # roll, pitch [PUB]; yaw [OC4*]
    - name: tower
      mass: 2.49718e+5                           # [OC4*] OC4 tower (10 m .. 87.6 m above SWL)
      com: [0.0, 0.0, 43.4]                     # [OC4*]
      inertia_com: [1.2531e+8, 1.2531e+8, 1.56e+6] # [EST] slender tube: m L^2/12 (L = 77.6 m); yaw m r^2, r = 2.5 m
    - name: rotor_nacelle_assembly
      mass: 3.5e+5                               # [OC4*] NREL 5-MW rotor 110 t + nacelle 240 t
      com: [0.0, 0.0, 90.0]                     # [EST] lumped at hub height 90 m [OC4*]
      inertia_com: [3.54e+7, 2.0e+7, 2.0e+7]       # [EST] x: rotor inertia about the shaft [OC4*]; y, z: ~half of it

added_mass_inf:
  # Infinite-frequency added mass A_inf [kg, kg m^2]. surge/heave/pitch [PUB] (A11, A33, A55; the OC4 definition does not
  # say whether these are A(inf) or A(0); used as A_inf). sway = surge, roll = pitch by the 3-fold symmetry.
  # yaw [EST]: A66 = A11 * R_c^2, all surge added mass placed at the offset-column radius R_c = 28.87 m [OC4*].
  # Off-diagonal added mass (A15 ...) not available: 0.
  diagonal: [6.49e+6, 6.49e+6, 1.47e+7, 7.21e+9, 7.21e+9, 5.41e+9]

hydrostatic:
  # Hydrostatic restoring without the gravity term: C33, C44 = C55 [PUB]; the full-system -m g z_G term is added to
  # roll and pitch at load from mass_properties (the OC4 definition: "add the full-system -m g z_CG term for pitch").
  diagonal: [0.0, 0.0, 3.836e+6, -3.776e+8, -3.776e+8, 0.0]
  add_gravity_restoring: true

mooring:
  # Linearized mooring stiffness at the undisplaced position: K11, K33, K55 [PUB]; K22 = K11, K44 = K55 by symmetry;
  # K66 [OC4*] (~1.17e+8 N m/rad). Couplings (K15, ...) not available: 0.
  diagonal: [7.08e+4, 7.08e+4, 1.91e+4, 8.73e+7, 8.73e+7, 1.17e+8]

damping_linear:
  # Additional linear damping [N s/m, N m s/rad]. No OC4 values in the OC4 definition used here: [EST] placeholder adopting the
  # OC3-Hywind additional linear damping [PUB for OC3, OpenFAST r-test 5MW_OC3Spar HydroDyn] (surge/sway 1e+5, heave 1.3e+5, yaw 1.3e+7),
  # plus a small roll/pitch value (0.2 % of critical) so that small-amplitude pitch motions decay.
  diagonal: [1.0e+5, 1.0e+5, 1.3e+5, 2.0e+7, 2.0e+7, 1.3e+7]

damping_quadratic:
  # Quadratic (viscous drag) damping [N s^2/m^2, N m s^2/rad^2], [EST]: 0.5 rho Cd A with
  #   surge/sway: Cd 0.6 on the submerged projected area of the columns (~1066 m^2) -> 3.28e+5
  #   heave:      Cd 4.8 on the three heave plates (D = 24 m, 1357 m^2) [Cd, D: OC4*] -> 3.34e+6
  #   roll/pitch: the heave-plate drag at the columns' lever arms, 0.5 rho Cd A_plate sum |x_c|^3 -> 3.35e+10
  #   yaw: 0
  diagonal: [3.28e+5, 3.28e+5, 3.34e+6, 3.35e+10, 3.35e+10, 0.0]

excitation:
  # Wave excitation force per unit wave amplitude, heading 0 (waves travel along +x), eta = Re(e^{i w t}) at the
  # reference point: F_j = Re(amplitude_j e^{i phase_j} e^{i w t}) [N/m, N m/m]. ILLUSTRATIVE [EST]: long-wave
  # (G. I. Taylor inertia + Froude-Krylov) estimates, hexaglide_hil.sea.floater.estimate_long_wave_tables() with the
  # parameters under `estimate` (a unit test regenerates the tables from them):
  #   rho_v  = rho * 13917 m^3 displaced volume [OC4*];  a11, c33 [PUB];
  #   i_wp   = water-plane moment of inertia about y: 3 columns r = 6 m at R = 28.87 m + centre column r = 3.25 m
  #            [OC4* geometry], 1.4451e+5 m^4 (consistent with C55_hs = -3.776e+8: rho g I_wp + rho g V z_B gives
  #            z_B = -13.1 m, the OC4 centre of buoyancy is -13.15 m);
  #   d_surge, d_heave = effective depths of the surge force and of the dynamic pressure on the heave plates,
  #            z_surge = lever arm of the surge force for pitch: engineering guesses.
  # Sway, roll, yaw: 0 at heading 0.
  estimate: {rho: 1025.0, g: 9.80665, rho_v: 1.4264925e+7, a11: 6.49e+6, c33: 3.836e+6, i_wp: 1.4451e+5,
             d_surge: 20.0, d_heave: 15.0, z_surge: -13.0}
  omega: [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1, 1.05, 1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.4, 1.45, 1.5, 1.55, 1.6, 1.65, 1.7, 1.75, 1.8, 1.85, 1.9, 1.95, 2, 2.05, 2.1, 2.15, 2.2, 2.25, 2.3, 2.35, 2.4, 2.45, 2.5, 2.55, 2.6, 2.65, 2.7, 2.75, 2.8, 2.85, 2.9, 2.95, 3]
  dofs:
    surge:
      amplitude: [51623, 2.0336e+05, 4.4604e+05, 7.6516e+05, 1.1419e+06, 1.5547e+06, 1.9804e+06, 2.3962e+06, 2.7809e+06, 3.1163e+06, 3.3878e+06, 3.5856e+06, 3.7045e+06, 3.7438e+06, 3.7071e+06, 3.6012e+06, 3.4358e+06, 3.2224e+06, 2.9731e+06, 2.7003e+06, 2.4155e+06, 2.1291e+06, 1.8499e+06, 1.5851e+06, 1.3397e+06, 1.1173e+06, 9.1955e+05, 7.471e+05, 5.993e+05, 4.7473e+05, 3.7141e+05, 2.8703e+05, 2.1915e+05, 1.6531e+05, 1.2322e+05, 90772, 66086, 47555, 33827, 23786, 16535, 11365, 7723, 5189.3, 3447.9, 2265.4, 1472, 945.87, 601.11, 377.82, 234.88, 144.42, 87.838, 52.844, 31.447, 18.511, 10.779, 6.2096, 3.5386, 1.995]
      phase: [1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708]
    heave:
      amplitude: [3.8214e+06, 3.7778e+06, 3.7062e+06, 3.6083e+06, 3.4863e+06, 3.3427e+06, 3.1806e+06, 3.0033e+06, 2.8142e+06, 2.617e+06, 2.4151e+06, 2.2117e+06, 2.0101e+06, 1.8129e+06, 1.6226e+06, 1.4412e+06, 1.2704e+06, 1.1112e+06, 9.6463e+05, 8.3098e+05, 7.104e+05, 6.0269e+05, 5.0741e+05, 4.2394e+05, 3.5151e+05, 2.8922e+05, 2.3617e+05, 1.9137e+05, 1.5389e+05, 1.2281e+05, 97260, 76438, 59616, 46142, 35441, 27014, 20434, 15339, 11427, 8447.6, 6197.5, 4512.1, 3260, 2337.4, 1663.2, 1174.4, 822.93, 572.26, 394.92, 270.45, 183.81, 123.97, 82.972, 55.111, 36.326, 23.762, 15.425, 9.9366, 6.3523, 4.03]
      phase: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    pitch:
      amplitude: [3.0221e+05, 1.1849e+06, 2.5785e+06, 4.3738e+06, 6.4316e+06, 8.5946e+06, 1.0701e+07, 1.2596e+07, 1.4147e+07, 1.5248e+07, 1.5832e+07, 1.5868e+07, 1.5365e+07, 1.4368e+07, 1.2948e+07, 1.1198e+07, 9.2241e+06, 7.1346e+06, 5.0341e+06, 3.016e+06, 1.1579e+06, 4.8121e+05, 1.8626e+06, 2.9667e+06, 3.7915e+06, 4.3498e+06, 4.6658e+06, 4.7714e+06, 4.703e+06, 4.4984e+06, 4.1944e+06, 3.8245e+06, 3.4183e+06, 3.0001e+06, 2.5891e+06, 2.1997e+06, 1.8414e+06, 1.52e+06, 1.2381e+06, 9.9557e+05, 7.9074e+05, 6.2061e+05, 4.8149e+05, 3.6938e+05, 2.8029e+05, 2.1044e+05, 1.5635e+05, 1.1498e+05, 83719, 60359, 43098, 30482, 21357, 14826, 10199, 6952.8, 4697.7, 3146.1, 2088.6, 1374.6]
      phase: [-1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, -1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708, 1.5708]

radiation:
  # Radiation damping B_ij(w) [N s/m, N m s/rad, N s/rad], ILLUSTRATIVE [EST]: from the excitation estimate above by
  # the Haskind relation (deep water): B11 = k w |X1|^2/(4 rho g^2), B33 = k w |X3|^2/(2 rho g^2),
  # B55 = k w |X5|^2/(4 rho g^2), B15 = k w Re(X1 X5*)/(4 rho g^2); B22 = B11, B44 = B55, B24 = -B15.
  # No yaw radiation. Each entry is fitted by a state-space model (hexaglide_hil.sea.radiation: impulse-invariant
  # Kung / Hankel-SVD realization of K(t) = (2/pi) int B cos(w t) dw) to a normalized RMS kernel error below
  # fit_tolerance (docs/sea_model.md reports the achieved errors).
  fit_tolerance: 0.02
  max_order: 10
  omega: [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1, 1.05, 1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.4, 1.45, 1.5, 1.55, 1.6, 1.65, 1.7, 1.75, 1.8, 1.85, 1.9, 1.95, 2, 2.05, 2.1, 2.15, 2.2, 2.25, 2.3, 2.35, 2.4, 2.45, 2.5, 2.55, 2.6, 2.65, 2.7, 2.75, 2.8, 2.85, 2.9, 2.95, 3]
  entries:
    - dofs: [surge, surge]
      b: [0.086151, 10.695, 173.65, 1211.3, 5269.4, 16878, 43488, 95036, 1.8225e+05, 3.1393e+05, 4.9383e+05, 7.1819e+05, 9.7468e+05, 1.2433e+06, 1.4993e+06, 1.7172e+06, 1.8749e+06, 1.9577e+06, 1.96e+06, 1.8857e+06, 1.7467e+06, 1.5603e+06, 1.3461e+06, 1.1228e+06, 9.0659e+05, 7.0923e+05, 5.3803e+05, 3.9609e+05, 2.8317e+05, 1.9671e+05, 1.3285e+05, 87273, 55792, 34722, 21046, 12427, 7151.3, 4011.6, 2194.2, 1170.6, 609.18, 309.34, 153.3, 74.155, 35.02, 16.149, 7.2721, 3.1985, 1.3742, 0.57683, 0.23657, 0.09481, 0.037133, 0.014214, 0.0053186, 0.0019454, 0.00069564, 0.0002432, 8.3137e-05, 2.779e-05]
    - dofs: [sway, sway]
      b: [0.086151, 10.695, 173.65, 1211.3, 5269.4, 16878, 43488, 95036, 1.8225e+05, 3.1393e+05, 4.9383e+05, 7.1819e+05, 9.7468e+05, 1.2433e+06, 1.4993e+06, 1.7172e+06, 1.8749e+06, 1.9577e+06, 1.96e+06, 1.8857e+06, 1.7467e+06, 1.5603e+06, 1.3461e+06, 1.1228e+06, 9.0659e+05, 7.0923e+05, 5.3803e+05, 3.9609e+05, 2.8317e+05, 1.9671e+05, 1.3285e+05, 87273, 55792, 34722, 21046, 12427, 7151.3, 4011.6, 2194.2, 1170.6, 609.18, 309.34, 153.3, 74.155, 35.02, 16.149, 7.2721, 3.1985, 1.3742, 0.57683, 0.23657, 0.09481, 0.037133, 0.014214, 0.0053186, 0.0019454, 0.00069564, 0.0002432, 8.3137e-05, 2.779e-05]
    - dofs: [heave, heave]
      b: [944.13, 7381.7, 23979, 53875, 98226, 1.5604e+05, 2.2433e+05, 2.9857e+05, 3.7329e+05, 4.428e+05, 5.0192e+05, 5.4652e+05, 5.7393e+05, 5.8309e+05, 5.7452e+05, 5.5008e+05, 5.1263e+05, 4.6561e+05, 4.1264e+05, 3.5717e+05, 3.0218e+05, 2.5006e+05, 2.0253e+05, 1.6064e+05, 1.2482e+05, 95057, 70978, 51979, 37344, 26329, 18220, 12378, 8257.7, 5410.2, 3481.8, 2201.3, 1367.5, 834.76, 500.79, 295.29, 171.15, 97.521, 54.631, 30.09, 16.297, 8.6793, 4.5458, 2.3416, 1.1863, 0.59114, 0.28975, 0.13971, 0.066265, 0.030921, 0.014194, 0.0064109, 0.0028488, 0.0012455, 0.00053582, 0.00022681]
    - dofs: [roll, roll]
      b: [2.9525, 363.11, 5803.2, 39579, 1.6715e+05, 5.1579e+05, 1.2697e+06, 2.6261e+06, 4.7163e+06, 7.516e+06, 1.0784e+07, 1.4065e+07, 1.6768e+07, 1.8312e+07, 1.8291e+07, 1.6604e+07, 1.3513e+07, 9.5966e+06, 5.619e+06, 2.3524e+06, 4.0142e+05, 79709, 1.3645e+06, 3.9331e+06, 7.2611e+06, 1.075e+07, 1.3852e+07, 1.6156e+07, 1.7438e+07, 1.7662e+07, 1.6943e+07, 1.5494e+07, 1.3574e+07, 1.1436e+07, 9.2913e+06, 7.2978e+06, 5.5522e+06, 4.0984e+06, 2.9393e+06, 2.0506e+06, 1.3931e+06, 9.2247e+05, 5.9585e+05, 3.7573e+05, 2.3144e+05, 1.3934e+05, 82044, 47267, 26656, 14722, 7965, 4223.3, 2195.3, 1119, 559.46, 274.44, 132.12, 62.43, 28.963, 13.194]
    - dofs: [pitch, pitch]
      b: [2.9525, 363.11, 5803.2, 39579, 1.6715e+05, 5.1579e+05, 1.2697e+06, 2.6261e+06, 4.7163e+06, 7.516e+06, 1.0784e+07, 1.4065e+07, 1.6768e+07, 1.8312e+07, 1.8291e+07, 1.6604e+07, 1.3513e+07, 9.5966e+06, 5.619e+06, 2.3524e+06, 4.0142e+05, 79709, 1.3645e+06, 3.9331e+06, 7.2611e+06, 1.075e+07, 1.3852e+07, 1.6156e+07, 1.7438e+07, 1.7662e+07, 1.6943e+07, 1.5494e+07, 1.3574e+07, 1.1436e+07, 9.2913e+06, 7.2978e+06, 5.5522e+06, 4.0984e+06, 2.9393e+06, 2.0506e+06, 1.3931e+06, 9.2247e+05, 5.9585e+05, 3.7573e+05, 2.3144e+05, 1.3934e+05, 82044, 47267, 26656, 14722, 7965, 4223.3, 2195.3, 1119, 559.46, 274.44, 132.12, 62.43, 28.963, 13.194]
    - dofs: [surge, pitch]
      b: [-0.50434, -62.317, -1003.9, -6924, -29678, -93303, -2.3498e+05, -4.9957e+05, -9.2711e+05, -1.5361e+06, -2.3077e+06, -3.1783e+06, -4.0427e+06, -4.7716e+06, -5.2368e+06, -5.3397e+06, -5.0334e+06, -4.3344e+06, -3.3186e+06, -2.1061e+06, -8.3735e+05, 3.5267e+05, 1.3553e+06, 2.1015e+06, 2.5657e+06, 2.7612e+06, 2.7299e+06, 2.5296e+06, 2.2222e+06, 1.864e+06, 1.5003e+06, 1.1629e+06, 8.7026e+05, 6.3014e+05, 4.422e+05, 3.0115e+05, 1.9926e+05, 1.2822e+05, 80309, 48993, 29132, 16892, 9557.4, 5278.4, 2846.9, 1500.1, 772.42, 388.82, 191.39, 92.151, 43.409, 20.01, 9.0287, 3.9882, 1.725, 0.73068, 0.30316, 0.12322, 0.04907, 0.019148]
    - dofs: [sway, roll]
      b: [0.50434, 62.317, 1003.9, 6924, 29678, 93303, 2.3498e+05, 4.9957e+05, 9.2711e+05, 1.5361e+06, 2.3077e+06, 3.1783e+06, 4.0427e+06, 4.7716e+06, 5.2368e+06, 5.3397e+06, 5.0334e+06, 4.3344e+06, 3.3186e+06, 2.1061e+06, 8.3735e+05, -3.5267e+05, -1.3553e+06, -2.1015e+06, -2.5657e+06, -2.7612e+06, -2.7299e+06, -2.5296e+06, -2.2222e+06, -1.864e+06, -1.5003e+06, -1.1629e+06, -8.7026e+05, -6.3014e+05, -4.422e+05, -3.0115e+05, -1.9926e+05, -1.2822e+05, -80309, -48993, -29132, -16892, -9557.4, -5278.4, -2846.9, -1500.1, -772.42, -388.82, -191.39, -92.151, -43.409, -20.01, -9.0287, -3.9882, -1.725, -0.73068, -0.30316, -0.12322, -0.04907, -0.019148]
