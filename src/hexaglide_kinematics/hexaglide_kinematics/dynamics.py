"""Inverse and forward dynamics of the Hexaglide (thesis Chapter 3).

Two models:

* ``merlet``: the thesis' Newton-Euler model after Merlet (eq. 3.1-3.29): massless sliders, legs reduced to the
  normal inertial force f_Ni = -3 J_i / l_i^2 gamma_NBi (3.21) at B_i with J_i the leg inertia about B_i
  (Table 3-1), platform + payload as one rigid body. As printed, (3.8) writes the leg force as tau_i (n_i.u_i) n_i
  and the moment arm as n_i x b_i; eq. 2.17 and the power balance require tau_i / (n_i.u_i) and b_i x n_i, which
  is what is implemented: sigma = (J^-1)^T tau (eq. 3.7).
* ``full``: rigid-body model with slider masses on their rails, legs as rigid bodies (mass, inertia about the COM,
  COM along the leg) between the U-joint at the slider and the spherical-equivalent joint at the platform, the
  platform + payload, gravity and an optional external wrench at the TCP. Both leg joints are the Fig. 4-6c
  arrangement (U-joint on a revolute), so they transmit no moment and the axisymmetric leg carries no spin
  (omega_l = e x e-dot / l^2). Newton-Euler per body; the six axial leg forces follow from the platform's
  equations, a 6x6 solve with the columns [n_i; b_i x n_i] (J_p^-T of eq. 2.15).

Wrenches are (force [N], moment about the TCP [N m]) in the base frame, applied *to the platform* by the
environment.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import kernels as K
from .kinematics import FKError, is_single, scalar_pose, soa_pose, soa_vec

if TYPE_CHECKING:  # pragma: no cover
    from .model import RobotModel


@dataclass
class DynamicsResult:
    tau: np.ndarray                   # (..., 6) actuating force along each rail [N]
    rail_force: np.ndarray            # (..., 6, 2) slider constraint reaction [F_Ay, F_Az], rail frame [N] (4.5)
    rail_torque: np.ndarray           # (..., 6, 3) slider constraint torque [T_Ax, T_Ay, T_Az], rail frame [N m] (4.6)
    ujoint_force: np.ndarray          # (..., 6, 3) force of the leg on the slider at the U-joint, base frame [N]
    ujoint_force_norm: np.ndarray     # (..., 6) |UA_i|
    platform_joint_force: np.ndarray  # (..., 6, 3) force of the platform on the leg at B_i, base frame [N]
    platform_joint_force_norm: np.ndarray  # (..., 6) |UB_i|
    leg_axial_force: np.ndarray       # (..., 6) component of that force along n_i [N] (> 0 pulls the leg to B_i)


@dataclass
class ForwardResult:
    lamdd: np.ndarray   # (..., 6)
    pose: np.ndarray    # (..., 6) from FK
    twist: np.ndarray   # (..., 6)
    accel: np.ndarray   # (..., 6)


def _broadcast(pose, twist, accel, wrench=None):
    arrs = [np.asarray(x, dtype=float) for x in (pose, twist, accel)]
    if wrench is not None:
        arrs.append(np.asarray(wrench, dtype=float))
    shape = np.broadcast_shapes(*(a.shape for a in arrs))
    out = [np.broadcast_to(a, shape) for a in arrs]
    if wrench is None:
        out.append(None)
    return out


def _cross(a: tuple, b: tuple) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _full_soa(model: "RobotModel", pose, twist, accel, wrench):
    """Shared batch evaluation of the full model; returns the SoA intermediates."""
    R, p = soa_pose(pose)
    tw, ac = soa_vec(twist), soa_vec(accel)
    cc = model.chain_const
    g = model.gravity_tuple
    with np.errstate(invalid="ignore"):
        lam, e, b, _ = K.chain_ik(R, p, cc, np.sqrt)
    lamd, lamdd, _, eddot = K.chain_rates(e, b, cc, tw, ac)
    fBp, L = K.leg_normal_force(e, eddot, lamdd, cc, model.leg_const, g)
    n = tuple(x / cc[9] for x in e)
    bn, bf = _cross(b, n), _cross(b, fBp)
    W = K.body_wrench(R, tw, ac, model.moving_body_tuple, g)
    wext = soa_vec(wrench) if wrench is not None else (0.0,) * 6
    sums = fBp + bf
    rhs = np.stack([wext[k] - W[k] - sums[k].sum(axis=-1, keepdims=True) for k in range(6)], axis=-2)
    P = np.stack(n + bn, axis=-2)                                # rows: components, columns: chains
    t = np.linalg.solve(P, rhs)[..., 0]
    fA = tuple(L[k] - fBp[k] - t * n[k] for k in range(3))       # slider -> leg at A_i0
    ux, uy, uz = cc[6], cc[7], cc[8]
    tau = model.slider_mass * (lamdd - model.gravity_along_rail) + fA[0] * ux + fA[1] * uy + fA[2] * uz
    return tau, lamdd, fA, fBp, t, n


def inverse_dynamics_full(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                          wrench: np.ndarray | None = None) -> DynamicsResult:
    """Full rigid-body inverse dynamics with the slider constraint reactions of thesis 4.5-4.6."""
    pose, twist, accel, wrench = _broadcast(pose, twist, accel, wrench)
    tau, lamdd, fA, fBp, t, n = _full_soa(model, pose, twist, accel, wrench)
    fU = -np.stack(fA, axis=-1)                                  # leg -> slider
    fB = np.stack([fBp[k] + t * n[k] for k in range(3)], axis=-1)
    u = model.u
    ms = model.slider_mass
    F_rail = (ms * lamdd - tau)[..., None] * u - fU - ms[:, None] * model.gravity
    rail_force = np.einsum("iak,...ik->...ia", model.rail_frame[:, 1:3, :], F_rail)
    off = np.broadcast_to(model.carriage_offset, fU.shape)
    T_rail = np.cross(off, fU)                                   # moment balance about the carriage reference
    rail_torque = np.einsum("iak,...ik->...ia", model.rail_frame, T_rail)
    return DynamicsResult(tau=tau, rail_force=rail_force, rail_torque=rail_torque, ujoint_force=fU,
                          ujoint_force_norm=np.linalg.norm(fU, axis=-1), platform_joint_force=fB,
                          platform_joint_force_norm=np.linalg.norm(fB, axis=-1), leg_axial_force=t)


def tau_full(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
             wrench: np.ndarray | None = None) -> np.ndarray:
    """Actuating forces of the full model; a single pose runs the Python-float path of the kernels."""
    pose = np.asarray(pose, dtype=float)
    if is_single(pose) and np.shape(twist) == (6,) and np.shape(accel) == (6,) \
            and (wrench is None or np.shape(wrench) == (6,)):
        return _tau_full_scalar(model, pose, twist, accel, wrench)
    pose, twist, accel, wrench = _broadcast(pose, twist, accel, wrench)
    return _full_soa(model, pose, twist, accel, wrench)[0]


def _tau_full_scalar(model: "RobotModel", pose, twist, accel, wrench) -> np.ndarray:
    R, p = scalar_pose(pose)
    tw = tuple(np.asarray(twist, dtype=float).tolist())
    ac = tuple(np.asarray(accel, dtype=float).tolist())
    g = model.gravity_tuple
    chain_ik, chain_rates, leg_force, sqrt = K.chain_ik, K.chain_rates, K.leg_normal_force, K.safe_sqrt
    rows = ([], [], [], [], [], [])          # the 6x6 matrix [n_i; b_i x n_i] by rows (components)
    keep = []
    Fx = Fy = Fz = Mx = My = Mz = 0.0        # sums of the legs' normal forces and their moments about the TCP
    for c, lc in zip(model.chain_const_scalar, model.leg_const_scalar):
        _, e, b, _ = chain_ik(R, p, c, sqrt)
        _, lamdd, _, eddot = chain_rates(e, b, c, tw, ac)
        (fx, fy, fz), L = leg_force(e, eddot, lamdd, c, lc, g)
        bx, by, bz = b
        inv_l = 1.0 / c[9]
        nx, ny, nz = e[0] * inv_l, e[1] * inv_l, e[2] * inv_l
        rows[0].append(nx)
        rows[1].append(ny)
        rows[2].append(nz)
        rows[3].append(by * nz - bz * ny)
        rows[4].append(bz * nx - bx * nz)
        rows[5].append(bx * ny - by * nx)
        Fx += fx
        Fy += fy
        Fz += fz
        Mx += by * fz - bz * fy
        My += bz * fx - bx * fz
        Mz += bx * fy - by * fx
        keep.append((nx, ny, nz, fx, fy, fz, L, lamdd))
    W = K.body_wrench(R, tw, ac, model.moving_body_tuple, g)
    we = (0.0,) * 6 if wrench is None else np.asarray(wrench, dtype=float).tolist()
    rhs = [we[0] - W[0] - Fx, we[1] - W[1] - Fy, we[2] - W[2] - Fz,
           we[3] - W[3] - Mx, we[4] - W[4] - My, we[5] - W[5] - Mz]
    try:
        t = K.solve6(rows, rhs)
    except ZeroDivisionError:
        return np.full(6, math.nan)
    out = []
    for (nx, ny, nz, fx, fy, fz, L, lamdd), ti, c, ms, gu in zip(keep, t, model.chain_const_scalar,
                                                                 model.slider_mass_list, model.gravity_along_rail_list):
        out.append(ms * (lamdd - gu) + (L[0] - fx - ti * nx) * c[6] + (L[1] - fy - ti * ny) * c[7]
                   + (L[2] - fz - ti * nz) * c[8])
    return np.array(out)


def merlet_leg_inertia(model: "RobotModel") -> np.ndarray:
    """J_i of eq. 3.1/3.21: leg inertia about its platform-joint end B_i (Table 3-1), by the parallel-axis theorem."""
    d = (1.0 - model.leg_com_fraction) * model.leg_length
    return model.leg_inertia_perp + model.leg_mass * d * d


def inverse_dynamics_merlet(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                            wrench: np.ndarray | None = None) -> np.ndarray:
    """tau = J^T (T_1 - V_1) X-dd + J^T (T_2 - V_2) (eq. 3.29), the external wrench sigma (3.6) subtracted."""
    pose, twist, accel, wrench = _broadcast(pose, twist, accel, wrench)
    R, p = soa_pose(pose)
    tw, ac = soa_vec(twist), soa_vec(accel)
    cc = model.chain_const
    with np.errstate(invalid="ignore"):
        _, e, b, _ = K.chain_ik(R, p, cc, np.sqrt)
    _, lamdd, _, eddot = K.chain_rates(e, b, cc, tw, ac)
    aB = tuple(eddot[k] + lamdd * cc[6 + k] for k in range(3))                 # (3.16)
    n = tuple(x / cc[9] for x in e)
    an = aB[0] * n[0] + aB[1] * n[1] + aB[2] * n[2]
    k_leg = -3.0 * merlet_leg_inertia(model) / model.leg_length ** 2
    fN = tuple(k_leg * (aB[k] - an * n[k]) for k in range(3))                  # (3.19), (3.21)
    sigma_N = fN + _cross(b, fN)                                               # (3.22)-(3.25)
    W = K.body_wrench(R, tw, ac, model.moving_body_tuple, model.gravity_tuple)  # T_1 X-dd + T_2 (3.14)
    rhs = np.stack([W[k][..., 0] - sigma_N[k].sum(axis=-1) for k in range(6)], axis=-1)
    if wrench is not None:
        rhs = rhs - wrench
    JinvT = np.stack(K.jinv_row(e, b, cc), axis=-2)                            # (J^-1)^T
    return np.linalg.solve(JinvT, rhs[..., None])[..., 0]


def affine_terms(model: "RobotModel", pose: np.ndarray, twist: np.ndarray | None = None,
                 wrench: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """tau = A S-dd + b of the full model (tau is affine in the platform acceleration): A (..., 6, 6), b (..., 6)."""
    pose = np.asarray(pose, dtype=float)
    twist = np.zeros_like(pose) if twist is None else np.broadcast_to(np.asarray(twist, dtype=float), pose.shape)
    acc = np.concatenate([np.zeros((1, 6)), np.eye(6)])                          # (7, 6)
    P = np.broadcast_to(pose[..., None, :], pose.shape[:-1] + (7, 6))
    T = np.broadcast_to(twist[..., None, :], P.shape)
    W = None if wrench is None else np.broadcast_to(np.asarray(wrench, dtype=float)[..., None, :], P.shape)
    tau = _full_soa(model, P, T, np.broadcast_to(acc, P.shape), W)[0]           # (..., 7, 6)
    b = tau[..., 0, :]
    return np.swapaxes(tau[..., 1:, :] - b[..., None, :], -1, -2), b


def forward_dynamics(model: "RobotModel", lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                     wrench: np.ndarray | None = None, guess: np.ndarray | None = None) -> ForwardResult:
    """lamdd from (lam, lamd, tau, wrench): FK for the pose, S-d = J lamd, S-dd = A^-1 (tau - b), lamdd by 2.19.

    The forward dynamic problem of eq. 3.28, solved on the full model.
    """
    res = model.fk_solve(lam, guess)
    if not np.all(res.converged):
        raise FKError("forward dynamics: forward kinematics did not converge", res)
    pose = res.pose
    twist = model.twist_from_sliders(pose, lamd)
    A, b = affine_terms(model, pose, twist, wrench)
    accel = np.linalg.solve(A, (np.asarray(tau, dtype=float) - b)[..., None])[..., 0]
    lamdd = model.ik_acceleration(pose, twist, accel)
    return ForwardResult(lamdd=lamdd, pose=pose, twist=twist, accel=accel)


def energy(model: "RobotModel", pose: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy of the full model (sliders, legs, platform + payload) [J]."""
    pose, twist, _, _ = _broadcast(pose, twist, np.zeros(6))
    R, p = soa_pose(pose)
    tw = soa_vec(twist)
    cc = model.chain_const
    with np.errstate(invalid="ignore"):
        lam, e, b, _ = K.chain_ik(R, p, cc, np.sqrt)
    lamd, _, edot, _ = K.chain_rates(e, b, cc, tw, (0.0,) * 6)
    s = model.leg_com_fraction
    v_c = tuple(lamd * cc[6 + k] + s * edot[k] for k in range(3))
    w_l = _cross(e, edot)
    l2 = model.leg_length ** 2
    body = model.moving_body
    r = K.rot_apply(R, *body.com)
    w = tw[3:6]
    v_G = tuple(tw[k] + c for k, c in enumerate(_cross(w, r)))
    wb = np.stack(K.rot_apply_t(R, *w), axis=-1)[..., 0, :]
    sq = lambda v: v[0] * v[0] + v[1] * v[1] + v[2] * v[2]  # noqa: E731
    ke = (0.5 * np.sum(model.slider_mass * lamd ** 2 + model.leg_mass * sq(v_c)
                       + model.leg_inertia_perp * sq(w_l) / l2 ** 2, axis=-1)
          + 0.5 * body.mass * sq(v_G)[..., 0] + 0.5 * np.einsum("...i,ij,...j->...", wb, body.inertia, wb))
    g = model.gravity
    A0 = tuple(cc[k] + lam * cc[6 + k] for k in range(3))
    c = tuple(A0[k] + s * e[k] for k in range(3))
    pe = -(np.sum(sum(g[k] * (model.slider_mass * A0[k] + model.leg_mass * c[k]) for k in range(3)), axis=-1)
           + body.mass * sum(g[k] * (p[k] + r[k]) for k in range(3))[..., 0])
    return ke, pe


def balance_wrench(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                   aero_wrench: np.ndarray | None = None, frame: str = "base") -> np.ndarray:
    """Wrench (about the TCP) the payload exerts on the platform through a balance at the TCP:
    aerodynamic wrench on the payload minus the payload's inertial and weight wrench (eq. 3.10 for the payload)."""
    if frame not in ("base", "platform"):
        raise ValueError(f"frame: expected 'base' or 'platform', got {frame!r}")
    pose, twist, accel, aero = _broadcast(pose, twist, accel, aero_wrench)
    R, _ = soa_pose(pose)
    W = K.body_wrench(R, soa_vec(twist), soa_vec(accel), model.payload_tuple, model.gravity_tuple)
    w = -np.concatenate([np.asarray(x) for x in W], axis=-1)
    if aero is not None:
        w = w + aero
    if frame == "platform":
        f = K.rot_apply_t(R, w[..., 0:1], w[..., 1:2], w[..., 2:3])
        m = K.rot_apply_t(R, w[..., 3:4], w[..., 4:5], w[..., 5:6])
        w = np.concatenate(f + m, axis=-1)
    return w
