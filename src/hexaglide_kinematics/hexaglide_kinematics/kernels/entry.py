"""The kernels Python calls: each loops one per-pose kernel over a batch of rows.

Inputs are C-contiguous float64 arrays of shape (n, 6) (poses, twists, accelerations, slider vectors, wrenches);
an input with a single row is used for every pose (broadcast). Outputs are preallocated by the caller. A single
pose is a batch of one, so the real-time path and the batch path run the same compiled code.
"""
from __future__ import annotations

import numpy as np

from ..jit import kernel
from . import dynamics as kd
from . import fk as kf
from . import geometry as kgeo
from . import limits as kl
from .layout import W_BX, W_DISC, W_EX, W_LAM, W_LAMD, W_LAMDD


@kernel(inline=True)
def _row(a: np.ndarray, i: int):
    return a[i] if a.shape[0] > 1 else a[0]


@kernel
def ik(kc: np.ndarray, poses: np.ndarray, ws: np.ndarray, lam: np.ndarray) -> None:
    """Slider positions (eq. 2.8); NaN where a leg cannot reach."""
    for n in range(poses.shape[0]):
        kgeo.pose_ik(kc, poses[n], ws[0])
        for i in range(6):
            lam[n, i] = ws[0, i, W_LAM]


@kernel
def chain_state(kc: np.ndarray, poses: np.ndarray, ws: np.ndarray, rot: np.ndarray, lam: np.ndarray, e: np.ndarray,
                b: np.ndarray, disc: np.ndarray) -> None:
    """Per-chain geometry (R row-major (n, 9), lambda, e = l n, b = R b', discriminant) of every pose."""
    for n in range(poses.shape[0]):
        R = kgeo.pose_ik(kc, poses[n], ws[0])
        for k in range(9):
            rot[n, k] = R[k]
        for i in range(6):
            lam[n, i] = ws[0, i, W_LAM]
            disc[n, i] = ws[0, i, W_DISC]
            for k in range(3):
                e[n, i, k] = ws[0, i, W_EX + k]
                b[n, i, k] = ws[0, i, W_BX + k]


@kernel
def jacobian_inv(kc: np.ndarray, poses: np.ndarray, ws: np.ndarray, jinv: np.ndarray) -> None:
    """J^-1 (n, 6, 6) (eq. 2.17)."""
    for n in range(poses.shape[0]):
        kgeo.pose_ik(kc, poses[n], ws[0])
        kgeo.jinv_rows(kc, ws[0], jinv[n])


@kernel
def slider_velocity(kc: np.ndarray, poses: np.ndarray, twists: np.ndarray, ws: np.ndarray, lamd: np.ndarray) -> None:
    """Slider velocities lambda-dot (eq. 2.18)."""
    for n in range(poses.shape[0]):
        slider_velocity1(kc, poses[n], _row(twists, n), ws, lamd[n])


@kernel
def slider_acceleration(kc: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray, ws: np.ndarray,
                        lamdd: np.ndarray) -> None:
    """Slider accelerations lambda-ddot (eq. 2.19)."""
    for n in range(poses.shape[0]):
        slider_acceleration1(kc, poses[n], _row(twists, n), _row(accels, n), ws, lamdd[n])


@kernel
def slider_state(kc: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray, ws: np.ndarray,
                 out: np.ndarray) -> None:
    """lambda, lambda-dot, lambda-ddot (n, 3, 6) (eq. 2.8, 2.18, 2.19)."""
    for n in range(poses.shape[0]):
        kgeo.pose_ik(kc, poses[n], ws[0])
        kgeo.chains_rates(kc, ws[0], _row(twists, n), _row(accels, n), True)
        for i in range(6):
            out[n, 0, i] = ws[0, i, W_LAM]
            out[n, 1, i] = ws[0, i, W_LAMD]
            out[n, 2, i] = ws[0, i, W_LAMDD]


@kernel
def tau_full(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray,
             wrenches: np.ndarray, ws: np.ndarray, tau: np.ndarray) -> None:
    """Actuating forces of the full rigid-body model."""
    for n in range(poses.shape[0]):
        kd.tau_full(kc, kg, poses[n], _row(twists, n), _row(accels, n), _row(wrenches, n), ws, tau[n])


@kernel
def tau_merlet(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray,
               wrenches: np.ndarray, ws: np.ndarray, tau: np.ndarray) -> None:
    """Actuating forces of Merlet's model (eq. 3.29)."""
    for n in range(poses.shape[0]):
        kd.tau_merlet(kc, kg, poses[n], _row(twists, n), _row(accels, n), _row(wrenches, n), ws, tau[n])


@kernel
def id_detail(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray,
              wrenches: np.ndarray, ws: np.ndarray, tau: np.ndarray, rail_force: np.ndarray, rail_torque: np.ndarray,
              f_u: np.ndarray, f_u_norm: np.ndarray, f_b: np.ndarray, f_b_norm: np.ndarray, axial: np.ndarray) -> None:
    """Full model with the slider constraint reactions and joint forces (thesis 4.5-4.6)."""
    for n in range(poses.shape[0]):
        kd.id_detail(kc, kg, poses[n], _row(twists, n), _row(accels, n), _row(wrenches, n), ws, tau[n],
                     rail_force[n], rail_torque[n], f_u[n], f_u_norm[n], f_b[n], f_b_norm[n], axial[n])


@kernel
def affine_terms(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, twists: np.ndarray, wrenches: np.ndarray,
                 ws: np.ndarray, A: np.ndarray, b: np.ndarray) -> None:
    """tau = A S-dd + b of the full model: A (n, 6, 6), b (n, 6)."""
    for n in range(poses.shape[0]):
        kd.affine_terms(kc, kg, poses[n], _row(twists, n), _row(wrenches, n), ws, A[n], b[n])


@kernel
def forward_dynamics(kc: np.ndarray, kg: np.ndarray, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                     wrenches: np.ndarray, guesses: np.ndarray, tol: float, max_iter: int, ws: np.ndarray,
                     lamdd: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray) -> int:
    """Forward dynamics of every slider state; returns how many had no FK solution."""
    failed = 0
    for n in range(lam.shape[0]):
        if not kd.forward_dynamics(kc, kg, lam[n], _row(lamd, n), _row(tau, n), _row(wrenches, n),
                                   _row(guesses, n), tol, max_iter, ws, lamdd[n], poses[n], twists[n], accels[n]):
            failed += 1
    return failed


@kernel
def twist_from_sliders(kc: np.ndarray, poses: np.ndarray, lamd: np.ndarray, ws: np.ndarray, out: np.ndarray) -> None:
    """Platform twists S-d = J lamd."""
    for n in range(poses.shape[0]):
        kd.twist_from_sliders(kc, poses[n], _row(lamd, n), ws, out[n])


@kernel
def accel_from_sliders(kc: np.ndarray, poses: np.ndarray, twists: np.ndarray, lamdd: np.ndarray, ws: np.ndarray,
                       out: np.ndarray) -> None:
    """Platform accelerations S-dd = J (lamdd - d(J^-1)/dt S-d)."""
    for n in range(poses.shape[0]):
        kd.accel_from_sliders(kc, poses[n], _row(twists, n), _row(lamdd, n), ws, out[n])


@kernel
def energy(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, twists: np.ndarray, ws: np.ndarray, ke: np.ndarray,
           pe: np.ndarray) -> None:
    """Kinetic and potential energy (n,) of the full model."""
    for n in range(poses.shape[0]):
        ke[n], pe[n] = kd.energy(kc, kg, poses[n], _row(twists, n), ws)


@kernel
def balance_wrench(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray,
                   aero: np.ndarray, platform_frame: bool, out: np.ndarray) -> None:
    """Wrench a 6-axis balance between platform and payload measures, base or platform frame."""
    for n in range(poses.shape[0]):
        kd.balance_wrench(kc, kg, poses[n], _row(twists, n), _row(accels, n), _row(aero, n), platform_frame, out[n])


@kernel
def fk(kc: np.ndarray, lam: np.ndarray, guesses: np.ndarray, tol: float, max_iter: int, ws: np.ndarray,
       poses: np.ndarray, converged: np.ndarray, residual: np.ndarray) -> int:
    """Forward kinematics of every slider vector; returns the largest iteration count."""
    most = 0
    for n in range(lam.shape[0]):
        it, res = kf.fk_pose(kc, lam[n], _row(guesses, n), tol, max_iter, ws, poses[n])
        converged[n] = res <= tol
        residual[n] = res
        most = max(most, it)
    return most


@kernel
def limit_values(kc: np.ndarray, poses: np.ndarray, ws: np.ndarray, values: np.ndarray) -> None:
    """Raw limit quantities (n, NVALUES) of every pose."""
    for n in range(poses.shape[0]):
        kl.limit_values(kc, poses[n], ws, values[n])


@kernel
def limit_margins(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, stroke_margin: float, ws: np.ndarray,
                  values: np.ndarray, margins: np.ndarray, ok: np.ndarray) -> int:
    """Limit margins (n, NMARGINS) and the verdict (n,) of every pose; returns how many violate a limit."""
    bad = 0
    for n in range(poses.shape[0]):
        ok[n] = kl.limit_margins(kc, kg, poses[n], stroke_margin, ws, values[n], margins[n])
        if not ok[n]:
            bad += 1
    return bad


# ----------------------------------------------------------------------------- single pose (1-D rows)
# The per-pose kernels of dynamics.py, fk.py and limits.py take 1-D rows and are called directly; these three
# give the kinematic maps of one pose the same form.

@kernel
def ik1(kc: np.ndarray, pose: np.ndarray, ws: np.ndarray, lam: np.ndarray) -> None:
    """Slider positions of one pose."""
    kgeo.pose_ik(kc, pose, ws[0])
    for i in range(6):
        lam[i] = ws[0, i, W_LAM]


@kernel
def slider_velocity1(kc: np.ndarray, pose: np.ndarray, twist: np.ndarray, ws: np.ndarray, lamd: np.ndarray) -> None:
    """Slider velocities of one pose."""
    kgeo.pose_ik(kc, pose, ws[0])
    kgeo.chains_rates(kc, ws[0], twist, twist, False)
    for i in range(6):
        lamd[i] = ws[0, i, W_LAMD]


@kernel
def slider_acceleration1(kc: np.ndarray, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray, ws: np.ndarray,
                         lamdd: np.ndarray) -> None:
    """Slider accelerations of one pose."""
    kgeo.pose_ik(kc, pose, ws[0])
    kgeo.chains_rates(kc, ws[0], twist, accel, True)
    for i in range(6):
        lamdd[i] = ws[0, i, W_LAMDD]
