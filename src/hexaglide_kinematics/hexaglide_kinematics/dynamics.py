"""Inverse and forward dynamics of the Hexaglide (thesis Chapter 3), vectorized over batches.

Two models:

* ``merlet``: the thesis' Newton-Euler model after Merlet (eq. 3.1-3.29): massless sliders, legs reduced to the
  normal inertial force f_Ni = -3 J_i / l_i^2 gamma_NBi (3.21) at B_i, platform + payload as one rigid body.
  As printed, (3.8) writes the leg force as tau_i (n_i.u_i) n_i and the moment arm as n_i x b_i; the power balance
  and eq. 2.17 require tau_i / (n_i.u_i) and b_i x n_i, which is what is implemented: sigma = (J^-1)^T tau.
* ``full``: rigid-body model with slider masses on their rails, legs as rigid bodies (mass, inertia about the COM,
  COM along the leg) between the U-joint at the slider and the spherical-equivalent joint at the platform, the
  platform + payload, gravity, and an optional external wrench at the TCP. Both leg joints are the Fig. 4-6c
  arrangement (U-joint on a revolute), so they transmit no moment and the axisymmetric leg carries no spin: its
  angular velocity is omega_l = e x e-dot / l^2. Newton-Euler per body; the six axial leg forces follow from the
  platform's equations (a 6x6 solve with the columns [n_i; b_i x n_i] of J_p^-T).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .kinematics import FKError, chain_state, jacobian_inv_from_state, point_kinematics, slider_rates
from .rotations import cross

if TYPE_CHECKING:  # pragma: no cover
    from .model import RigidBody, RobotModel


@dataclass
class DynamicsResult:
    tau: np.ndarray                   # (..., 6) actuating force along each rail [N]
    rail_force: np.ndarray            # (..., 6, 2) slider constraint reaction [F_Ay, F_Az] in the rail frame [N] (4.5)
    rail_torque: np.ndarray           # (..., 6, 3) slider constraint torque [T_Ax, T_Ay, T_Az] [N m] (4.6)
    ujoint_force: np.ndarray          # (..., 6, 3) force of the leg on the slider at the U-joint, base frame [N]
    ujoint_force_norm: np.ndarray     # (..., 6) |UA_i|
    platform_joint_force: np.ndarray  # (..., 6, 3) force of the platform on the leg at B_i, base frame [N]
    platform_joint_force_norm: np.ndarray  # (..., 6) |UB_i|
    leg_axial_force: np.ndarray       # (..., 6) axial part of the platform-joint force along n_i [N] (> 0: tension)


@dataclass
class ForwardResult:
    lamdd: np.ndarray   # (..., 6)
    pose: np.ndarray    # (..., 6) from FK
    twist: np.ndarray   # (..., 6)
    accel: np.ndarray   # (..., 6)


def _as_wrench(wrench: np.ndarray | None, shape: tuple) -> np.ndarray:
    if wrench is None:
        return np.zeros(shape + (6,))
    return np.broadcast_to(np.asarray(wrench, dtype=float), shape + (6,))


def body_required_wrench(body: "RigidBody", R: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                         g: np.ndarray) -> np.ndarray:
    """Wrench about the TCP that must act on a rigid body (besides gravity) for the given motion (eq. 3.10-3.15).

    F = m (a_G - g), M = I_G w-dot + w x I_G w + r x F, with r = R GC'... = TCP -> COM and
    a_G = a + w-dot x r + w x (w x r) (eq. 3.11). This is T_1 X-dd + T_2 of eq. 3.14.
    """
    w, wd, acc = twist[..., 3:6], accel[..., 3:6], accel[..., 0:3]
    r = np.einsum("...ij,j->...i", R, body.com)
    I_G = np.einsum("...ij,jk,...lk->...il", R, body.inertia, R)
    a_G = acc + cross(wd, r) + cross(w, cross(w, r))
    F = body.mass * (a_G - g)
    M = (np.einsum("...ij,...j->...i", I_G, wd) + cross(w, np.einsum("...ij,...j->...i", I_G, w)) + cross(r, F))
    return np.concatenate([F, M], axis=-1)


def inverse_dynamics_full(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                          wrench: np.ndarray | None = None) -> DynamicsResult:
    """Full rigid-body inverse dynamics (see module docstring); slider constraint reactions of thesis 4.5-4.6."""
    pose = np.asarray(pose, dtype=float)
    twist = np.broadcast_to(np.asarray(twist, dtype=float), pose.shape)
    accel = np.broadcast_to(np.asarray(accel, dtype=float), pose.shape)
    batch = pose.shape[:-1]
    cs = chain_state(model, pose)
    lamd, lamdd, edot, eddot = slider_rates(model, cs, twist, accel)
    g = model.gravity
    u = model.u
    l2 = (model.leg_length ** 2)[:, None]
    s = model.leg_com_fraction[:, None]
    ml = model.leg_mass[:, None]

    # Legs: Newton-Euler about the U-joint centre A_i0 gives the force normal to the leg at B_i.
    a_c = lamdd[..., None] * u + s * eddot                       # leg COM acceleration
    wl_dot = cross(cs.e, eddot) / l2                             # leg angular acceleration (no spin)
    leg_load = ml * (a_c - g)
    M_A = model.leg_inertia_perp[:, None] * wl_dot + cross(s * cs.e, leg_load)
    fB_perp = cross(M_A, cs.e) / l2                              # force of the platform on the leg, normal part

    # Platform + payload: required wrench minus external wrench and the legs' normal forces -> axial leg forces.
    w_req = body_required_wrench(model.moving_body, cs.R, twist, accel, g)
    w_ext = _as_wrench(wrench, batch)
    rhs = (w_ext - w_req
           - np.concatenate([fB_perp.sum(axis=-2), cross(cs.b, fB_perp).sum(axis=-2)], axis=-1))
    cols = np.concatenate([cs.n, cross(cs.b, cs.n)], axis=-1)    # (..., 6 chains, 6)
    t = np.linalg.solve(np.swapaxes(cols, -1, -2), rhs[..., None])[..., 0]
    fB = fB_perp + t[..., None] * cs.n                           # platform -> leg at B_i
    fA = leg_load - fB                                           # slider -> leg at A_i0
    ms = model.slider_mass
    tau = ms * (lamdd - np.einsum("ik,k->i", u, g)) + np.einsum("...ik,ik->...i", fA, u)

    fU = -fA                                                     # leg -> slider
    F_rail = (ms * lamdd - tau)[..., None] * u - fU - ms[:, None] * g
    rail_force = np.einsum("iak,...ik->...ia", model.rail_frame[:, 1:3, :], F_rail)
    T_rail = cross(np.broadcast_to(model.carriage_offset, fU.shape), fU)
    rail_torque = np.einsum("iak,...ik->...ia", model.rail_frame, T_rail)
    return DynamicsResult(tau=tau, rail_force=rail_force, rail_torque=rail_torque, ujoint_force=fU,
                          ujoint_force_norm=np.linalg.norm(fU, axis=-1), platform_joint_force=fB,
                          platform_joint_force_norm=np.linalg.norm(fB, axis=-1), leg_axial_force=t)


def merlet_leg_inertia(model: "RobotModel") -> np.ndarray:
    """J_i of eq. 3.1/3.21: leg moment of inertia about its platform-joint end B_i (Table 3-1), from the COM inertia
    by the parallel-axis theorem."""
    d = (1.0 - model.leg_com_fraction) * model.leg_length
    return model.leg_inertia_perp + model.leg_mass * d * d


def inverse_dynamics_merlet(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                            wrench: np.ndarray | None = None) -> np.ndarray:
    """tau = J^T (T_1 - V_1) X-dd + J^T (T_2 - V_2) (eq. 3.29) with the external wrench sigma (3.6) subtracted."""
    pose = np.asarray(pose, dtype=float)
    twist = np.broadcast_to(np.asarray(twist, dtype=float), pose.shape)
    accel = np.broadcast_to(np.asarray(accel, dtype=float), pose.shape)
    batch = pose.shape[:-1]
    cs = chain_state(model, pose)
    w_req = body_required_wrench(model.moving_body, cs.R, twist, accel, model.gravity)   # T_1 X-dd + T_2
    _, aB = point_kinematics(cs, twist, accel)                                           # (3.16)
    gamma_N = aB - np.einsum("...ik,...ik->...i", aB, cs.n)[..., None] * cs.n            # (3.19)
    fN = -(3.0 * merlet_leg_inertia(model) / model.leg_length ** 2)[:, None] * gamma_N   # (3.21)
    sigma_N = np.concatenate([fN.sum(axis=-2), cross(cs.b, fN).sum(axis=-2)], axis=-1)   # (3.22) = V_1 X-dd + V_2
    Jinv = jacobian_inv_from_state(model, cs)
    rhs = w_req - sigma_N - _as_wrench(wrench, batch)
    return np.linalg.solve(np.swapaxes(Jinv, -1, -2), rhs[..., None])[..., 0]


def affine_terms(model: "RobotModel", pose: np.ndarray, twist: np.ndarray | None = None,
                 wrench: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """tau = A S-dd + b of the full model (tau is affine in the platform acceleration): A (..., 6, 6), b (..., 6)."""
    pose = np.asarray(pose, dtype=float)
    twist = np.zeros_like(pose) if twist is None else np.broadcast_to(np.asarray(twist, dtype=float), pose.shape)
    acc = np.concatenate([np.zeros((1, 6)), np.eye(6)])                          # (7, 6)
    P = np.broadcast_to(pose[..., None, :], pose.shape[:-1] + (7, 6))
    T = np.broadcast_to(twist[..., None, :], P.shape)
    Acc = np.broadcast_to(acc, P.shape)
    W = None if wrench is None else np.broadcast_to(np.asarray(wrench, dtype=float)[..., None, :], P.shape)
    tau = inverse_dynamics_full(model, P, T, Acc, W).tau                          # (..., 7, 6)
    b = tau[..., 0, :]
    A = np.swapaxes(tau[..., 1:, :] - b[..., None, :], -1, -2)
    return A, b


def forward_dynamics(model: "RobotModel", lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                     wrench: np.ndarray | None = None, guess: np.ndarray | None = None) -> ForwardResult:
    """lamdd from (lam, lamd, tau, wrench): FK for the pose, S-d = J lamd, S-dd = A^-1 (tau - b), lamdd by IK (2.19).

    This is the forward dynamic problem of eq. 3.28, solved on the full model.
    """
    res = model.fk_solve(lam, guess)
    if not np.all(res.converged):
        raise FKError("forward dynamics: forward kinematics did not converge", res)
    pose = res.pose
    Jinv = model.jacobian_inv(pose)
    twist = np.linalg.solve(Jinv, np.asarray(lamd, dtype=float)[..., None])[..., 0]
    A, b = affine_terms(model, pose, twist, wrench)
    accel = np.linalg.solve(A, (np.asarray(tau, dtype=float) - b)[..., None])[..., 0]
    lamdd = model.ik_acceleration(pose, twist, accel)
    return ForwardResult(lamdd=lamdd, pose=pose, twist=twist, accel=accel)


def energy(model: "RobotModel", pose: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy of the full model (sliders, legs, platform + payload) [J]."""
    pose = np.asarray(pose, dtype=float)
    twist = np.broadcast_to(np.asarray(twist, dtype=float), pose.shape)
    cs = chain_state(model, pose)
    lamd, _, edot, _ = slider_rates(model, cs, twist, np.zeros_like(twist))
    g = model.gravity
    s = model.leg_com_fraction[:, None]
    v_c = lamd[..., None] * model.u + s * edot
    w_l = cross(cs.e, edot) / (model.leg_length ** 2)[:, None]
    body = model.moving_body
    r = np.einsum("...ij,j->...i", cs.R, body.com)
    w = twist[..., 3:6]
    v_G = twist[..., 0:3] + cross(w, r)
    I_G = np.einsum("...ij,jk,...lk->...il", cs.R, body.inertia, cs.R)
    ke = (0.5 * np.sum(model.slider_mass * lamd ** 2, axis=-1)
          + 0.5 * np.sum(model.leg_mass * np.einsum("...ik,...ik->...i", v_c, v_c), axis=-1)
          + 0.5 * np.sum(model.leg_inertia_perp * np.einsum("...ik,...ik->...i", w_l, w_l), axis=-1)
          + 0.5 * body.mass * np.einsum("...k,...k->...", v_G, v_G)
          + 0.5 * np.einsum("...i,...ij,...j->...", w, I_G, w))
    A0 = model.a + cs.lam[..., None] * model.u
    c = A0 + s * cs.e
    G = pose[..., 0:3] + r
    pe = -(np.sum(model.slider_mass * (A0 @ g), axis=-1) + np.sum(model.leg_mass * (c @ g), axis=-1)
           + body.mass * (G @ g))
    return ke, pe


def balance_wrench(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                   aero_wrench: np.ndarray | None = None, frame: str = "base") -> np.ndarray:
    """Wrench (about the TCP) the payload exerts on the platform through a balance mounted at the TCP."""
    pose = np.asarray(pose, dtype=float)
    twist = np.broadcast_to(np.asarray(twist, dtype=float), pose.shape)
    accel = np.broadcast_to(np.asarray(accel, dtype=float), pose.shape)
    from .rotations import rpy_to_matrix
    R = rpy_to_matrix(pose[..., 3:6])
    w = _as_wrench(aero_wrench, pose.shape[:-1]) - body_required_wrench(model.payload, R, twist, accel,
                                                                        model.gravity)
    if frame == "base":
        return w
    if frame == "platform":
        Rt = np.swapaxes(R, -1, -2)
        return np.concatenate([np.einsum("...ij,...j->...i", Rt, w[..., 0:3]),
                               np.einsum("...ij,...j->...i", Rt, w[..., 3:6])], axis=-1)
    raise ValueError(f"frame: expected 'base' or 'platform', got {frame!r}")
