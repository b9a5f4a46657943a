"""Inertial compensation of the balance wrench (no ROS).

The 6-axis balance between platform (TCP) and payload measures the aerodynamic load *and* the inertial and weight
wrench of the model above it. The physics core gives that second part for a platform state,
``robot.balance_wrench(pose, twist, accel)`` (= - payload inertial and weight wrench, about the TCP, base frame;
docs/CONTRACTS.md), so

    aero = measured - robot.balance_wrench(pose_c, twist_c, accel_c)

with the *commanded* platform state at the wrench sample's time (the controller's /hexaglide/platform/command, or,
when that is missing, the sea model's own setpoint history shifted by the measured loop delay).

The payload either comes from the robot config (``robot.balance_wrench``) or from an identified overlay
(:class:`RigidPayload`, ``compensation.payload_overlay``): mass, centre of mass and inertia (docs/sea_model.md).
The time shift between a balance sample and the command the rig executed when it was taken is *measured*
(:class:`WrenchTimingEstimator`: the shift that best removes the inertial content of the balance signal).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.configio import ConfigError, Section, load_yaml

__all__ = ["StateHistory", "InertialCompensator", "RigidPayload", "load_payload_overlay", "WrenchTimingEstimator",
           "payload_mass_matrix", "inertial_loop_gain"]


class StateHistory:
    """Time-stamped platform states (pose, twist, accel), linearly interpolated at a query time."""

    def __init__(self, span: float = 2.0):
        self.span = span
        self._t: deque = deque()
        self._s: deque = deque()

    def __len__(self) -> int:
        return len(self._t)

    def clear(self) -> None:
        self._t.clear()
        self._s.clear()

    def add(self, t: float, pose, twist, accel) -> None:
        if self._t and t <= self._t[-1]:
            if t == self._t[-1]:
                self._s[-1] = np.concatenate([pose, twist, accel]).astype(float)
            return  # time going backwards: ignored
        self._t.append(float(t))
        self._s.append(np.concatenate([pose, twist, accel]).astype(float))
        while self._t and self._t[0] < t - self.span:
            self._t.popleft()
            self._s.popleft()

    @property
    def latest_time(self) -> float | None:
        return self._t[-1] if self._t else None

    def at(self, t: float, tolerance: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(pose, twist, accel) at ``t``; None if ``t`` lies more than ``tolerance`` outside the stored span."""
        if not self._t or t < self._t[0] - tolerance or t > self._t[-1] + tolerance:
            return None
        ts = np.fromiter(self._t, float, len(self._t))
        i = int(np.searchsorted(ts, t))
        if i <= 0:
            s = self._s[0]
        elif i >= len(ts):
            s = self._s[-1]
        else:
            w = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
            s = self._s[i - 1] * (1 - w) + self._s[i] * w
        return s[0:6].copy(), s[6:12].copy(), s[12:18].copy()


class IntervalAccel:
    """Accelerations of a sampled command stream as the mean over each sample interval: the twist difference
    (v_k - v_k-1) / (t_k - t_k-1), filed at the interval's midpoint and interpolated linearly (extrapolated at most
    ``max_gap`` beyond the last midpoint).

    Why: the controller's ``platform/command`` is one cycle's record every 20 ms. A one-cycle acceleration impulse
    (a late SYNC cycle makes the generator catch up: measured -5.5 rad/s^2 in pitch for one 4 ms cycle) is then
    either missed or, when sampled, taken for 20 ms of acceleration by the interpolation: the compensation
    subtracted 112 N m the balance never saw, and the clipped aero input kicked the loop into divergence. The
    velocity difference counts the impulse's area once, as the balance (behind the servo) sees it.
    """

    def __init__(self, span: float = 2.0, max_gap: float = 0.05):
        self.span, self.max_gap = span, max_gap
        self._t: deque = deque()
        self._a: deque = deque()
        self._prev: tuple[float, np.ndarray] | None = None

    def clear(self) -> None:
        self._t.clear()
        self._a.clear()
        self._prev = None

    def add(self, t: float, twist) -> None:
        tw = np.asarray(twist, dtype=float)
        prev = self._prev
        if prev is not None and t <= prev[0]:
            return
        self._prev = (float(t), tw.copy())
        if prev is None or t - prev[0] > self.max_gap:
            return
        self._t.append(0.5 * (t + prev[0]))
        self._a.append((tw - prev[1]) / (t - prev[0]))
        while self._t and self._t[0] < t - self.span:
            self._t.popleft()
            self._a.popleft()

    def at(self, t: float) -> np.ndarray | None:
        """Mean-interval acceleration (6,) at ``t``; None outside the stored span (+ ``max_gap``)."""
        n = len(self._t)
        if n == 0 or t < self._t[0] - self.max_gap or t > self._t[-1] + self.max_gap:
            return None
        if n == 1:
            return self._a[0].copy()
        if t >= self._t[-1]:          # beyond the last midpoint: the trend of the last two
            t0, t1, a0, a1 = self._t[-2], self._t[-1], self._a[-2], self._a[-1]
        elif t <= self._t[0]:
            return self._a[0].copy()
        else:
            ts = np.fromiter(self._t, float, n)
            i = int(np.searchsorted(ts, t))
            t0, t1, a0, a1 = ts[i - 1], ts[i], self._a[i - 1], self._a[i]
        w = (t - t0) / (t1 - t0)
        return a0 * (1.0 - w) + a1 * w


class InertialCompensator:
    """Removes the payload's inertial and weight wrench from balance samples."""

    def __init__(self, payload_wrench: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]):
        """``payload_wrench(pose, twist, accel)`` is ``robot.balance_wrench`` of the physics core."""
        self.payload_wrench = payload_wrench

    @classmethod
    def from_robot(cls, robot) -> "InertialCompensator":
        return cls(lambda p, tw, a: robot.balance_wrench(p, tw, a))

    @classmethod
    def from_payload(cls, payload: "RigidPayload") -> "InertialCompensator":
        """With an identified payload (overlay) instead of the robot config's."""
        return cls(payload.balance_wrench)

    def inertial(self, pose, twist, accel) -> np.ndarray:
        return np.asarray(self.payload_wrench(np.asarray(pose, float), np.asarray(twist, float),
                                              np.asarray(accel, float)), dtype=float)

    def compensate(self, measured, pose, twist, accel) -> np.ndarray:
        """Aerodynamic wrench = measured balance wrench - inertial/weight wrench at the given platform state."""
        return np.asarray(measured, dtype=float) - self.inertial(pose, twist, accel)


def payload_mass_matrix(payload_wrench: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                        pose: np.ndarray) -> np.ndarray:
    """6x6 generalized mass of the payload about the TCP (base frame): ``-d balance_wrench / d accel`` at ``pose``."""
    pose = np.asarray(pose, dtype=float)
    z = np.zeros(6)
    w0 = np.asarray(payload_wrench(pose, z, z), dtype=float)
    m = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1.0
        m[:, j] = -(np.asarray(payload_wrench(pose, z, e), dtype=float) - w0)
    return m


def inertial_loop_gain(payload_mass: np.ndarray, floater_inertia: np.ndarray, scale: float) -> float:
    """Gain of the algebraic loop force -> model acceleration -> setpoint acceleration -> balance inertia.

    A relative compensation error e of the payload's inertial wrench re-enters the model as
    ``e (M + A)^-1 M_payload`` (full scale); this returns the spectral radius of ``(M + A)^-1 M_payload,full``
    (Froude: mass n^3, first moment n^4, inertia n^5). Above ~1 the loop is only stable because the compensation is
    accurate and the aero input is low-pass filtered.
    """
    n = float(scale)
    mp = np.array(payload_mass, dtype=float)
    mp[:3, :3] *= n ** 3
    mp[:3, 3:] *= n ** 4
    mp[3:, :3] *= n ** 4
    mp[3:, 3:] *= n ** 5
    return float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(floater_inertia, mp)))))


# ----------------------------------------------------------------------------------------------- payload
@dataclass(frozen=True)
class RigidPayload:
    """The payload above the balance as one rigid body: mass [kg], centre of mass ``com`` (3,) [m] from the TCP in
    the platform frame, inertia ``inertia`` (3, 3) [kg m^2] about the COM in platform axes, gravity (3,) [m/s^2]."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray
    source: str = ""

    def balance_wrench(self, pose, twist, accel) -> np.ndarray:
        """(..., 6) wrench the payload exerts on the platform about the TCP, base frame (no aerodynamic load):
        ``-(F, M)`` with ``F = m (a_G - g)``, ``a_G = a + w-dot x r + w x (w x r)``,
        ``M = I_w w-dot + w x I_w w + r x F``, ``r = R c``, ``I_w = R I R^T`` (docs/physics.md, eq. 3.10-3.15 for one
        body: the same as ``robot.balance_wrench``)."""
        pose = np.asarray(pose, dtype=float)
        twist = np.asarray(twist, dtype=float)
        accel = np.asarray(accel, dtype=float)
        R = rot.rpy_to_matrix(pose[..., 3:6])
        r = R @ self.com
        w = twist[..., 3:6]
        dw = accel[..., 3:6]
        cross = rot.cross                       # np.cross costs ~50 us a call on (3,) vectors
        a_g = accel[..., 0:3] + cross(dw, r) + cross(w, cross(w, r))
        f = self.mass * (a_g - self.gravity)
        i_w = R @ self.inertia @ np.swapaxes(R, -1, -2)
        iw = (i_w @ w[..., None])[..., 0]
        m = (i_w @ dw[..., None])[..., 0] + cross(w, iw) + cross(r, f)
        return -np.concatenate([f, m], axis=-1)

    def mass_matrix(self) -> np.ndarray:
        """6x6 generalized mass about the TCP at zero rotation (= payload_mass_matrix of balance_wrench)."""
        c = self.com
        sk = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
        out = np.zeros((6, 6))
        out[:3, :3] = self.mass * np.eye(3)
        out[:3, 3:] = -self.mass * sk
        out[3:, :3] = self.mass * sk
        out[3:, 3:] = self.inertia + self.mass * (c @ c * np.eye(3) - np.outer(c, c))
        return out

    def scaled(self, factor: float) -> "RigidPayload":
        """Every inertial parameter (mass, first moment, inertia) x ``factor``, the COM unchanged (studies, tests:
        a payload compensation error eps = factor - 1)."""
        return RigidPayload(self.mass * factor, self.com.copy(), self.inertia * factor, self.gravity.copy(),
                            f"{self.source} x {factor:g}")

    def describe(self) -> str:
        i = self.inertia
        return (f"{self.mass:.4g} kg, COM [{self.com[0]:.4g}, {self.com[1]:.4g}, {self.com[2]:.4g}] m, inertia at COM "
                f"[{i[0, 0]:.4g}, {i[1, 1]:.4g}, {i[2, 2]:.4g}] kg m^2 ({self.source})")

    @classmethod
    def from_wrench_function(cls, balance_wrench: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                             z: float = 1.0, source: str = "robot config") -> "RigidPayload":
        """The rigid-body parameters behind a balance-wrench function (e.g. ``robot.balance_wrench`` of the physics
        core), probed at zero rotation: mass and COM from the response to accelerations, inertia about the COM from
        the angular-acceleration response, gravity from the wrench at rest."""
        pose = np.array([0.0, 0.0, z, 0.0, 0.0, 0.0])
        zero = np.zeros(6)
        mp = payload_mass_matrix(balance_wrench, pose)
        m = float(mp[0, 0])
        if not m > 0:
            raise ValueError(f"RigidPayload: the balance wrench function implies a mass of {m} kg")
        sk = mp[3:, :3] / m
        com = np.array([sk[2, 1], sk[0, 2], sk[1, 0]])
        inertia = mp[3:, 3:] - m * (com @ com * np.eye(3) - np.outer(com, com))
        g = -np.asarray(balance_wrench(pose, zero, zero), dtype=float)[0:3] / m
        return cls(m, com, 0.5 * (inertia + inertia.T), -g, source)

    @classmethod
    def from_robot(cls, robot) -> "RigidPayload":
        """The robot config's payload (config/hexaglide.yaml masses.payload), through the public API."""
        return cls.from_wrench_function(lambda p, tw, a: robot.balance_wrench(p, tw, a),
                                        float(np.asarray(robot.home_pose)[2]), "robot config")


def load_payload_overlay(name: str, gravity: np.ndarray | None = None) -> RigidPayload:
    """An identified payload from a YAML overlay (docs/sea_model.md "Identified payload overlay"); errors name the key.

    Accepted layouts under the top-level key ``payload`` (or ``identified_payload``):

    * ``mass`` [kg], ``com`` [x, y, z] [m] from the TCP in the platform frame, ``inertia`` about the COM in
      platform axes: [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] or a 3x3 list [kg m^2]; optional ``inertia_about: tcp`` when
      the tensor is given about the TCP;
    * ``pi``: the 10 inertial parameters of the regressor about the TCP, [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy,
      Iyz, Izz] (inertia about the TCP).

    The result must be physically consistent (mass > 0, inertia at the COM positive definite, triangle inequalities).
    """
    data, path = load_yaml(name)
    key = "payload" if "payload" in data else "identified_payload" if "identified_payload" in data else None
    if key is None:
        raise ConfigError(f"{path.name}: payload: expected a mapping with the identified payload (mass, com, inertia)")
    sec = Section(data, path.name).section(key)
    g = np.array([0.0, 0.0, -9.80665]) if gravity is None else np.asarray(gravity, dtype=float)
    if sec.has("pi"):
        pi = np.array(sec.vector("pi", 10))
        m = float(pi[0])
        if not m > 0:
            raise sec.fail("pi", "10 numbers [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz] with m > 0", pi.tolist())
        com = pi[1:4] / m
        i_tcp = np.array([[pi[4], pi[5], pi[6]], [pi[5], pi[7], pi[8]], [pi[6], pi[8], pi[9]]])
        inertia = i_tcp - m * (com @ com * np.eye(3) - np.outer(com, com))
        where = sec.key("pi")
    else:
        m = sec.number("mass", min=0.0, min_exclusive=True)
        com = np.array(sec.vector("com", 3))
        raw = sec.raw("inertia")
        if isinstance(raw, list) and len(raw) == 3 and all(isinstance(r, list) for r in raw):
            inertia = np.array(sec.matrix("inertia", 3, 3))
            if not np.allclose(inertia, inertia.T, rtol=1e-9, atol=1e-12):
                raise sec.fail("inertia", "a symmetric 3x3 matrix [kg m^2]", raw)
        else:
            v = sec.vector("inertia", 6)
            inertia = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
        about = sec.string("inertia_about", "com", choices=["com", "tcp"])
        if about == "tcp":
            inertia = inertia - m * (com @ com * np.eye(3) - np.outer(com, com))
        where = sec.key("inertia")
    ev = np.linalg.eigvalsh(inertia)
    if not (np.all(ev > 0) and ev[0] + ev[1] >= ev[2] * (1 - 1e-9)):
        raise ConfigError(f"{path.name}: {where}: expected a physically consistent inertia (positive definite at the "
                          f"COM, principal moments satisfying the triangle inequality), got principal moments "
                          f"{np.round(ev, 6).tolist()} kg m^2 at the COM")
    return RigidPayload(float(m), com, inertia, g, f"overlay {path.name}")


# ----------------------------------------------------------------------------------------------- timing
class WrenchTimingEstimator:
    """Time shift L between balance samples and the inertial wrench of a reference state stream: the balance sample
    stamped t measures the payload's inertia and weight at the reference state of t - L.

    Measured, not assumed: L minimizes the normalized variance of ``w(t) - W_ref(t - L)`` over a sliding window
    (grid ``step``, parabolic refinement) on the channels whose reference signal is above ``min_signal`` and that
    carry no rotor load, in the platform frame (default Fy, Fz, Mz: the thrust acts along the rotor axis x and its
    moment about y, the rotor torque about x; their dependence on the velocity, the aerodynamic damping, would
    otherwise bias L; in the base frame a pitched rotor's thrust leaks into Fz). With the controller's command
    stream as reference, L is
    the shift the compensation must use; with the sea model's own published stream it is the rig's lag behind the
    published setpoints (servo + balance - command lead), the part of the loop delay the prediction needs.
    """

    def __init__(self, payload_wrench: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                 min_lag: float = -0.02, max_lag: float = 0.1, window: float = 4.0, step: float = 0.001,
                 channels: tuple[int, ...] = (1, 2, 5), min_signal: tuple[float, float] = (0.05, 0.02),
                 max_residual: float = 0.3):
        self.payload_wrench = payload_wrench
        self.min_lag, self.max_lag, self.window, self.step = min_lag, max_lag, window, step
        self.channels = tuple(channels)
        self.min_signal = min_signal          # std of the reference signal [N], [N m] for a channel to count
        self.max_residual = max_residual      # residual variance / signal variance at the best lag
        self._ref_t: deque = deque()
        self._ref_w: deque = deque()
        self._w_t: deque = deque()
        self._w: deque = deque()
        self.lag: float | None = None
        self.residual: float = float("nan")
        self.used_channels: tuple[int, ...] = ()

    def add_reference(self, t: float, pose, twist, accel) -> None:
        """File a reference state; its inertial wrench is evaluated in :meth:`update`, batched (per sample it
        cost about as much as the rest of a sea-model tick)."""
        if self._ref_t and t <= self._ref_t[-1]:
            return
        self._ref_t.append(float(t))
        self._ref_w.append(np.concatenate([np.asarray(pose, float)[:6], np.asarray(twist, float)[:6],
                                           np.asarray(accel, float)[:6]]))
        while self._ref_t and self._ref_t[0] < t - self.window - self.max_lag - 1.0:
            self._ref_t.popleft()
            self._ref_w.popleft()

    def add_wrench(self, t: float, w) -> None:
        w = np.asarray(w, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)) or (self._w_t and t <= self._w_t[-1]):
            return
        self._w_t.append(float(t))
        self._w.append(w)
        while self._w_t and self._w_t[0] < t - self.window:
            self._w_t.popleft()
            self._w.popleft()

    def clear(self) -> None:
        for d in (self._ref_t, self._ref_w, self._w_t, self._w):
            d.clear()

    def update(self) -> float | None:
        """Re-estimate L from the window; keeps (and returns) the last value when the data do not determine it."""
        if len(self._ref_t) < 10 or len(self._w_t) < 20:
            return self.lag
        tr = np.fromiter(self._ref_t, float, len(self._ref_t))
        st = np.array(self._ref_w)
        wr = np.concatenate([np.asarray(self.payload_wrench(st[:, 0:6], st[:, 6:12], st[:, 12:18]), dtype=float),
                             st[:, 3:6]], axis=1)
        tw = np.fromiter(self._w_t, float, len(self._w_t))
        ww = np.array(self._w)
        keep = (tw - self.max_lag >= tr[0]) & (tw - self.min_lag <= tr[-1])
        tw, ww = tw[keep], ww[keep]
        if tw.size < 20:
            return self.lag
        # into the platform frame: the balance sample with the reference orientation at its stamp (the rotation
        # changes little over the lags searched), the reference wrench with its own
        rpy_w = np.stack([np.interp(tw, tr, wr[:, 6 + i]) for i in range(3)], axis=1)
        rt_w = np.swapaxes(rot.rpy_to_matrix(rpy_w), -1, -2)
        ww = np.concatenate([np.einsum("nij,nj->ni", rt_w, ww[:, 0:3]), np.einsum("nij,nj->ni", rt_w, ww[:, 3:6])],
                            axis=1)
        rt_r = np.swapaxes(rot.rpy_to_matrix(wr[:, 6:9]), -1, -2)
        wr = np.concatenate([np.einsum("nij,nj->ni", rt_r, wr[:, 0:3]), np.einsum("nij,nj->ni", rt_r, wr[:, 3:6])],
                            axis=1)
        use = []
        for j in self.channels:
            floor = self.min_signal[0] if j < 3 else self.min_signal[1]
            if np.std(np.interp(tw, tr, wr[:, j])) > floor:
                use.append(j)
        if not use:
            return self.lag
        lags = np.arange(self.min_lag, self.max_lag + 0.5 * self.step, self.step)
        cost = np.zeros(lags.size)
        for j in use:
            ref = np.interp(tw[None, :] - lags[:, None], tr, wr[:, j])          # (lags, samples)
            var_sig = np.var(ref, axis=1).mean()
            r = ww[None, :, j] - ref
            cost += np.var(r, axis=1) / var_sig
        cost /= len(use)
        i = int(np.argmin(cost))
        self.residual = float(cost[i])
        self.used_channels = tuple(use)
        if i == 0 or i == lags.size - 1 or self.residual > self.max_residual:
            return self.lag
        c0, c1, c2 = cost[i - 1], cost[i], cost[i + 1]
        den = c0 - 2 * c1 + c2
        frac = 0.5 * (c0 - c2) / den if den > 0 else 0.0
        self.lag = float(lags[i] + max(-0.5, min(0.5, frac)) * self.step)
        return self.lag
