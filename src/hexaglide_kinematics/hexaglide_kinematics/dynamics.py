"""Inverse and forward dynamics of the Hexaglide (thesis Chapter 3) as functions of (model, data, arrays).

Two models (kernels/dynamics.py):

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

from dataclasses import dataclass

import numpy as np

from .batching import ZERO_ROW, c_array, count, inputs
from .data import Data
from .kernels import dynamics as KD
from .kernels import entry as K
from .kinematics import FKError, FKResult
from .model import RobotModel

ONE = (6,)
F64 = np.float64
ZERO6 = ZERO_ROW[0]                 # the per-pose kernels' "no wrench"; an input, never written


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


def inverse_dynamics(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                     wrench: np.ndarray | None = None, kind: str = "full") -> np.ndarray:
    """Actuating forces tau (..., 6) [N] along the rails; ``kind`` = "full" or "merlet" (eq. 3.29)."""
    if kind == "full":
        one, fn = KD.tau_full, K.tau_full
    elif kind == "merlet":
        one, fn = KD.tau_merlet, K.tau_merlet
    else:
        raise ValueError(f"model: expected 'full' or 'merlet', got {kind!r}")
    p, t, a = np.asarray(pose, F64), np.asarray(twist, F64), np.asarray(accel, F64)
    w = ZERO6 if wrench is None else np.asarray(wrench, F64)
    if p.shape == ONE and t.shape == ONE and a.shape == ONE and w.shape == ONE:
        out = np.empty(6)
        try:
            one(model.chain_table, model.const_table, p, t, a, w, data.ws, out)
        except TypeError:                    # an unusual array after warmup() (kinematics.py)
            one(model.chain_table, model.const_table, c_array(p), c_array(t), c_array(a), c_array(w), data.ws, out)
        return out
    shape, (p, t, a, w) = inputs(p, t, a, wrench)
    out = np.empty((count(shape), 6))
    fn(model.chain_table, model.const_table, p, t, a, w, data.ws, out)
    return out.reshape(shape)


def inverse_dynamics_detail(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                            wrench: np.ndarray | None = None) -> DynamicsResult:
    """Full model: tau plus the slider constraint reactions (4.5-4.6) and the joint forces."""
    shape, (p, t, a, w) = inputs(pose, twist, accel, wrench)
    n, lead = count(shape), shape[:-1]
    tau, rf, rt = np.empty((n, 6)), np.empty((n, 6, 2)), np.empty((n, 6, 3))
    fu, fb = np.empty((n, 6, 3)), np.empty((n, 6, 3))
    fun, fbn, ax = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    K.id_detail(model.chain_table, model.const_table, p, t, a, w, data.ws, tau, rf, rt, fu, fun, fb, fbn, ax)
    return DynamicsResult(tau=tau.reshape(shape), rail_force=rf.reshape(lead + (6, 2)),
                          rail_torque=rt.reshape(lead + (6, 3)), ujoint_force=fu.reshape(lead + (6, 3)),
                          ujoint_force_norm=fun.reshape(shape), platform_joint_force=fb.reshape(lead + (6, 3)),
                          platform_joint_force_norm=fbn.reshape(shape), leg_axial_force=ax.reshape(shape))


def affine_terms(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray | None = None,
                 wrench: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """tau = A S-dd + b of the full model (tau is affine in the platform acceleration): A (..., 6, 6), b (..., 6)."""
    shape, (p, t, w) = inputs(pose, twist, wrench)          # twist None: at rest (the zero row)
    n = count(shape)
    A, b = np.empty((n, 6, 6)), np.empty((n, 6))
    K.affine_terms(model.chain_table, model.const_table, p, t, w, data.ws, A, b)
    return A.reshape(shape + (6,)), b.reshape(shape)


def forward_dynamics(model: RobotModel, data: Data, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                     wrench: np.ndarray | None = None, guess: np.ndarray | None = None, *, tol: float = 1e-12,
                     max_iter: int = 30) -> ForwardResult:
    """lamdd from (lam, lamd, tau, wrench): FK for the pose, S-d = J lamd, S-dd = A^-1 (tau - b), lamdd by 2.19 —
    the forward dynamic problem of eq. 3.28 on the full model. Raises FKError where FK does not converge."""
    g = model.home_pose if guess is None else guess
    shape, (q, qd, f, w, gs) = inputs(lam, lamd, tau, wrench, g)
    n = count(shape)
    lamdd, pose, twist, accel = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    failed = K.forward_dynamics(model.chain_table, model.const_table, q, qd, f, w, gs, float(tol), int(max_iter),
                                data.ws, lamdd, pose, twist, accel)
    if failed:
        res = FKResult(pose.reshape(shape), np.zeros(shape[:-1], dtype=bool), max_iter, np.full(shape[:-1], np.nan))
        raise FKError(f"forward dynamics: forward kinematics did not converge for {failed} of {n} slider states", res)
    return ForwardResult(lamdd=lamdd.reshape(shape), pose=pose.reshape(shape), twist=twist.reshape(shape),
                         accel=accel.reshape(shape))


def energy(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy (...,) of the full model (sliders, legs, platform + payload) [J]."""
    shape, (p, t) = inputs(pose, twist)
    n = count(shape)
    ke, pe = np.empty(n), np.empty(n)
    K.energy(model.chain_table, model.const_table, p, t, data.ws, ke, pe)
    return ke.reshape(shape[:-1]), pe.reshape(shape[:-1])


def balance_wrench(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                   aero_wrench: np.ndarray | None = None, frame: str = "base") -> np.ndarray:
    """Wrench (about the TCP) the payload exerts on the platform through a balance at the TCP: aerodynamic wrench
    on the payload minus the payload's inertial and weight wrench (eq. 3.10 for the payload), "base" or
    "platform" frame."""
    if frame not in ("base", "platform"):
        raise ValueError(f"frame: expected 'base' or 'platform', got {frame!r}")
    p, t, a = np.asarray(pose, F64), np.asarray(twist, F64), np.asarray(accel, F64)
    w = ZERO6 if aero_wrench is None else np.asarray(aero_wrench, F64)
    if p.shape == ONE and t.shape == ONE and a.shape == ONE and w.shape == ONE:
        out = np.empty(6)
        try:
            KD.balance_wrench(model.chain_table, model.const_table, p, t, a, w, frame == "platform", out)
        except TypeError:
            KD.balance_wrench(model.chain_table, model.const_table, c_array(p), c_array(t), c_array(a), c_array(w),
                              frame == "platform", out)
        return out
    shape, (p, t, a, w) = inputs(p, t, a, aero_wrench)
    out = np.empty((count(shape), 6))
    K.balance_wrench(model.chain_table, model.const_table, p, t, a, w, frame == "platform", out)
    return out.reshape(shape)
