"""Column layout of the constant model tables and of the workspace the kernels use (plain integers, no numba).

``RobotModel.chain_table`` is (6, NCHAIN): one row of constants per chain. ``RobotModel.const_table`` is (NCONST,).
``Data.ws`` is (4, 6, NWORK): ws[0] one row per chain of intermediates (W_* columns), ws[1] and ws[2] two 6 x 13
systems (6 unknowns, up to 7 right-hand sides), ws[3] scratch rows.
The kernels compile these numbers in, so every file here is part of the compiled-kernel source (jit.py stamps it).
"""

# --------------------------------------------------------------------- chain table (thesis Table 2-1 notation)
AX, AY, AZ = 0, 1, 2                # A_i: slider position at lambda = 0, base frame
BPX, BPY, BPZ = 3, 4, 5             # b'_i = C B_i, platform frame
UX, UY, UZ = 6, 7, 8                # rail unit vector u_i
LEN, LEN2, BRANCH = 9, 10, 11       # l_i, l_i^2, h_i = +-1 (eq. 2.8)
LEG_M, LEG_J, LEG_S = 12, 13, 14    # leg mass, inertia about the COM perpendicular to the leg, COM fraction
MERLET_K = 15                       # -3 J_i / l_i^2 with J_i about B_i (eq. 3.21)
SL_M, G_U = 16, 17                  # slider mass, g . u_i
HX, HY, HZ = 18, 19, 20             # leg direction n_i at home
LAM_MIN, LAM_MAX = 21, 22           # stroke
RF = 23                             # rail frame rows u_i, e_y', e_z' (9 entries, row-major)
CO = 32                             # carriage reference offset from the U-joint centre, base frame (3)
INV_LEN, INV_LEN2 = 35, 36          # 1 / l_i, 1 / l_i^2 (multiplications instead of divisions in the kernels)
NCHAIN = 37

# --------------------------------------------------------------------- constant vector
GX, GY, GZ = 0, 1, 2                # gravity
BODY = 3                            # platform + payload: m, c (3, platform frame), Ixx Ixy Ixz Iyy Iyz Izz
PAYLOAD = 13                        # payload alone, same layout
SLIDER_MARGIN = 23
UJ_MAX, PJ_MAX = 24, 25             # passive-joint limits [rad]
MIN_LEG_DIST, MAX_COND = 26, 27
NCONST = 28

# --------------------------------------------------------------------- workspace ws[0] (per chain)
W_LAM, W_EX, W_EY, W_EZ = 0, 1, 2, 3        # lambda, e = A_i0 B_i = l n (eq. 2.16)
W_BX, W_BY, W_BZ, W_DISC = 4, 5, 6, 7       # b = R b', discriminant of eq. 2.8 (< 0: no reach)
W_LAMD, W_LAMDD = 8, 9                      # slider velocity, acceleration (eq. 2.18, 2.19)
W_EDX, W_EDY, W_EDZ = 10, 11, 12            # e-dot
W_EDDX, W_EDDY, W_EDDZ = 13, 14, 15         # e-ddot
W_FX, W_FY, W_FZ = 16, 17, 18               # force of the platform on the leg normal to it at B_i
W_LX, W_LY, W_LZ = 19, 20, 21               # leg load m_l (a_c - g)
W_NX, W_NY, W_NZ = 22, 23, 24               # leg unit vector n_i
W_Q = 25                                    # 7 columns: tau part without the axial leg force (affine terms)
W_IEU = 32                                  # 1 / (e . u)
NWORK = 33                                  # columns of every ws[k]

# --------------------------------------------------------------------- limit values and margins per pose
# values: lambda (6), discriminant (6), U-joint angle (6), platform-joint angle (6), leg distances (15), cond (1)
V_LAM, V_DISC, V_UJ, V_PJ, V_DIST, V_COND, NVALUES = 0, 6, 12, 18, 24, 39, 40
# margins (>= 0 inside), in the order of limits.MARGIN_NAMES
M_REACH, M_LOW, M_HIGH, M_UJ, M_PJ, M_DIST, M_COND, NMARGINS = 0, 6, 12, 18, 24, 30, 45, 46
