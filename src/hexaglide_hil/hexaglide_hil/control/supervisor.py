"""Safety supervisor of the HIL controller: setpoint validation, per-cycle limit checks, gating.

Independent of ruckig (which does not enforce position limits): every setpoint message is validated before it
can become the controller's target, every cycle's target and command are checked against the slider stroke
(with margin), the passive-joint ranges, the leg clearance and the Jacobian conditioning (``robot.check``,
hexaglide_kinematics.limits) and the per-slider velocity/acceleration/jerk limits, and a braking-distance
check stops the sliders before they could run past the stroke ends.

Pure numpy, no ROS. The controller (:mod:`hexaglide_hil.control.controller`) decides *what* to do with a verdict (hold
the last valid target, jerk-limited stop); this module decides *whether* something is acceptable and says why.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from hexaglide_kinematics.configio import Section
from hexaglide_kinematics.names import BASE_FRAME

from .slider_trajectory import SliderLimits



# ----------------------------------------------------------------------------------------------- setpoints
@dataclass(frozen=True)
class Setpoint:
    """A setpoint message in controller form: K >= 1 points of pose/twist/accel at absolute times ``t`` [s].

    ``t`` is on the controller clock (ROS time of the header stamp plus the point's time_from_start).
    ``lam``/``lamd``/``lamdd`` are filled in by :meth:`Supervisor.validate_setpoint` (IK of every point).
    """

    stamp: float
    frame_id: str
    t: np.ndarray          # (K,)
    poses: np.ndarray      # (K, 6)
    twists: np.ndarray     # (K, 6)
    accels: np.ndarray     # (K, 6)
    received: float        # controller clock at reception [s]
    source: str = "trajectory"
    lam: np.ndarray | None = None
    lamd: np.ndarray | None = None
    lamdd: np.ndarray | None = None
    tau: np.ndarray | None = None         # (K, 6) feedforward of each point, filled by the controller
    coef: np.ndarray | None = None        # (K-1, 6, 6) slider interpolation polynomials, filled by the controller
    lin: np.ndarray | None = None         # (K, 24) [tau, pose, twist, accel] for linear interpolation
    published: float = math.nan           # DDS source timestamp of the message (wall clock) [s]

    @property
    def t_end(self) -> float:
        return float(self.t[-1])


@dataclass
class Verdict:
    ok: bool
    reason: str = ""
    setpoint: Setpoint | None = None


# ----------------------------------------------------------------------------------------------- config
@dataclass(frozen=True)
class SupervisorConfig:
    """Supervisor parameters (``supervisor:`` in config/controller.yaml)."""

    frame_id: str = BASE_FRAME
    stall_timeout: float = 0.1          # no valid setpoint for this long -> jerk-limited stop and hold [s]
    max_extrapolation: float = 0.05     # a setpoint is extrapolated (pose + v h + a h^2/2) at most this far [s]
    max_future: float = 0.5             # a header stamp further ahead of the controller clock is rejected [s]
    max_step: float = 0.01              # largest slider-space discontinuity between consecutive valid setpoints [m]
    follow_factor: float = 1.25         # setpoint slider v/a beyond factor x limit are rejected (below: clamped)
    stroke_margin: float | None = None  # None: robot.slider_margin from hexaglide.yaml
    workspace_check_every: int = 5      # robot.check of a commanded pose off the setpoint every N cycles
    limit_tolerance: float = 1e-6       # relative tolerance of the command limit checks
    min_message_interval: float = 0.0   # messages closer than this are skipped while the latest still covers [s]
    workspace_check_points: int = 0     # robot.check on at most this many points per message (0 = all)

    @classmethod
    def from_section(cls, sec: Section) -> "SupervisorConfig":
        margin = sec.raw("stroke_margin", None)
        d = cls()                                   # the defaults: the dataclass is their one source
        return cls(
            frame_id=sec.string("frame_id", d.frame_id),
            stall_timeout=sec.number("stall_timeout", d.stall_timeout, min=0.0, min_exclusive=True),
            max_extrapolation=sec.number("max_extrapolation", d.max_extrapolation, min=0.0),
            max_future=sec.number("max_future", d.max_future, min=0.0),
            max_step=sec.number("max_step", d.max_step, min=0.0, min_exclusive=True),
            follow_factor=sec.number("follow_factor", d.follow_factor, min=1.0),
            stroke_margin=None if margin is None else sec.number("stroke_margin", min=0.0),
            workspace_check_every=sec.integer("workspace_check_every", d.workspace_check_every, min=1, max=1000),
            limit_tolerance=sec.number("limit_tolerance", d.limit_tolerance, min=0.0),
            min_message_interval=sec.number("min_message_interval", d.min_message_interval, min=0.0, max=1.0),
            workspace_check_points=sec.integer("workspace_check_points", d.workspace_check_points, min=0, max=1000),
        )


# ----------------------------------------------------------------------------------------------- helpers
def _brake_from(V: np.ndarray, a_max: np.ndarray, j_max: np.ndarray) -> np.ndarray:
    """Distance of a jerk-limited stop from speed V at zero acceleration."""
    return np.where(V < a_max * a_max / j_max, V * np.sqrt(V / j_max),
                    V * V / (2.0 * a_max) + V * a_max / (2.0 * j_max))


def _brake_scalar(V: float, a_max: float, j_max: float) -> float:
    return V * math.sqrt(V / j_max) if V < a_max * a_max / j_max else V * V / (2.0 * a_max) + V * a_max / (2.0 * j_max)


def stopping_distance(v: np.ndarray, a: np.ndarray, a_max: np.ndarray, j_max: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Upper bounds (forward, backward) of the excursion of a jerk-limited stop from velocity v, acceleration a.

    Forward (along ``d = sign(v)``, or sign(a) at rest): an acceleration a_s along d must first be ramped out
    (speed grows by a_s^2/2j over a_s/j), then the slider brakes from V = |v| + a_s^2/2j with jerk j and a_max:
    V sqrt(V/j) if V < a^2/j, else V^2/2a + V a/2j. Backward: a braking acceleration a_b larger than the speed
    can absorb reverses the slider with at most a_b^2/2j, which is then stopped the same way.
    """
    d = np.where(v != 0.0, np.sign(v), np.sign(a))
    speed = np.abs(v)
    a_s = np.maximum(a * d, 0.0)
    V = speed + a_s * a_s / (2.0 * j_max)
    fwd = V * (a_s / j_max) + _brake_from(V, a_max, j_max)
    a_b = np.maximum(-a * d, 0.0)
    Vb = a_b * a_b / (2.0 * j_max)
    back = Vb * (a_b / j_max) + _brake_from(Vb, a_max, j_max)
    return fwd, back


def _first_bad(mask: np.ndarray) -> int:
    idx = np.flatnonzero(mask.reshape(-1))
    return int(idx[0]) if idx.size else -1


# ----------------------------------------------------------------------------------------------- supervisor
class Supervisor:
    """Validates setpoints and checks targets/commands against every limit of the robot."""

    def __init__(self, robot: Any, limits: SliderLimits, cfg: SupervisorConfig, dt: float):
        self.robot = robot
        self.limits = limits
        self.cfg = cfg
        self.dt = float(dt)
        margin = robot.slider_margin if cfg.stroke_margin is None else cfg.stroke_margin
        self.margin = float(margin)
        self.lo = np.asarray(robot.lam_min, dtype=float) + self.margin     # soft stroke (targets live inside)
        self.hi = np.asarray(robot.lam_max, dtype=float) - self.margin
        self.hard_lo = np.asarray(robot.lam_min, dtype=float)              # mechanical stroke ends
        self.hard_hi = np.asarray(robot.lam_max, dtype=float)
        self.names = [f"slider_{i + 1}" for i in range(6)]
        # plain-float copies for the scalar per-cycle checks
        self._lo, self._hi = self.lo.tolist(), self.hi.tolist()
        self._hard_lo, self._hard_hi = self.hard_lo.tolist(), self.hard_hi.tolist()
        self._vmax, self._amax, self._jmax = (limits.v_max.tolist(), limits.a_max.tolist(), limits.j_max.tolist())
        self.counters: dict[str, int] = {}
        self.last_reason = ""
        self._cycle = 0

    def _count(self, key: str) -> None:
        self.counters[key] = self.counters.get(key, 0) + 1

    # -------------------------------------------------------------------- setpoint messages (ROS thread)
    def validate_setpoint(self, sp: Setpoint, prev: Setpoint | None, now: float) -> Verdict:
        """Accept or reject a setpoint message; on acceptance the returned setpoint carries its IK.

        Rejects: wrong frame, NaN/inf, stamps going backwards or too far ahead, stale on arrival, poses outside
        the workspace (reach, stroke with margin, passive joints, leg clearance, conditioning), slider
        velocities/accelerations beyond ``follow_factor`` x the limits, and steps the limits cannot follow.
        """
        v = self._validate(sp, prev, now)
        if not v.ok:
            self._count("rejected")
            self.last_reason = v.reason
        else:
            self._count("accepted")
        return v

    def _validate(self, sp: Setpoint, prev: Setpoint | None, now: float) -> Verdict:
        cfg = self.cfg
        if sp.frame_id != cfg.frame_id:
            return Verdict(False, f"wrong frame_id {sp.frame_id!r} (expected {cfg.frame_id!r})")
        t = np.asarray(sp.t, dtype=float).reshape(-1)
        K = t.shape[0]
        arrays = (sp.poses, sp.twists, sp.accels)
        if K == 0 or any(np.shape(x) != (K, 6) for x in arrays):
            return Verdict(False, f"malformed setpoint: {K} times, shapes {[np.shape(x) for x in arrays]}")
        if not (math.isfinite(sp.stamp) and np.all(np.isfinite(t))):
            return Verdict(False, "non-finite time stamp")
        for name, x in zip(("pose", "twist", "acceleration"), arrays):
            if not np.all(np.isfinite(x)):
                k = _first_bad(~np.isfinite(x)) // 6
                return Verdict(False, f"non-finite {name} in point {k}")
        if K > 1 and np.any(np.diff(t) <= 0.0):
            return Verdict(False, "point times not strictly increasing")
        if prev is not None and t[0] < prev.t[0] - 1e-9:
            return Verdict(False, f"time going backwards: stamp {t[0] - prev.t[0]:+.4f} s relative to the last "
                                  f"valid setpoint")
        if t[0] > now + cfg.max_future:
            return Verdict(False, f"stamp {t[0] - now:+.3f} s in the future (max {cfg.max_future} s): clock mismatch")
        if now - t[-1] > cfg.stall_timeout:
            return Verdict(False, f"stale on arrival: last point {now - t[-1]:.3f} s old "
                                  f"(timeout {cfg.stall_timeout} s)")
        # workspace: reach, stroke with margin, passive joints, leg clearance, conditioning
        poses = np.asarray(sp.poses, dtype=float)
        if np.any(np.abs(poses[:, 3:]) > math.pi):
            k = _first_bad(np.any(np.abs(poses[:, 3:]) > math.pi, axis=1))
            return Verdict(False, f"orientation beyond +-pi in point {k}")
        with np.errstate(all="ignore"):
            lam = self.robot.ik(poses)
            lamd = self.robot.ik_velocity(poses, sp.twists)
            lamdd = self.robot.ik_acceleration(poses, sp.twists, sp.accels)
        if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(lamd)) and np.all(np.isfinite(lamdd))):
            k = _first_bad(~np.all(np.isfinite(lam), axis=1))
            return Verdict(False, f"outside the workspace at point {max(k, 0)}: a leg cannot reach (inverse kinematics)")
        out = np.any((lam < self.lo) | (lam > self.hi), axis=1)
        if np.any(out):
            k = _first_bad(out)
            return Verdict(False, f"outside the workspace at point {k}: slider stroke (margin {self.margin} m) exceeded")
        f = cfg.follow_factor
        for name, val, lim in (("velocity", lamd, self.limits.v_max), ("acceleration", lamdd, self.limits.a_max)):
            bad = np.abs(val) > f * lim
            if np.any(bad):
                i = _first_bad(bad)
                k, s = divmod(i, 6)
                return Verdict(False, f"{self.names[s]} {name} {val[k, s]:.3g} exceeds {f} x limit {lim[s]:.3g} "
                                      f"at point {k}: the limits cannot follow")
        if K > 1:
            dlam = np.abs(np.diff(lam, axis=0))
            allowed = f * self.limits.v_max * np.diff(t)[:, None] + cfg.max_step
            bad = dlam > allowed
            if np.any(bad):
                k, s = divmod(_first_bad(bad), 6)
                return Verdict(False, f"step of {dlam[k, s]:.4f} m on {self.names[s]} between points {k} and "
                                      f"{k + 1}: the limits cannot follow")
        if prev is not None and prev.lam is not None and now - prev.received <= cfg.stall_timeout:
            ref = self.sample_sliders(prev, float(t[0]))
            if ref is not None:
                step = np.abs(lam[0] - ref)
                s = int(np.argmax(step))
                if step[s] > cfg.max_step:
                    return Verdict(False, f"step of {step[s]:.4f} m on {self.names[s]} from the last valid setpoint "
                                          f"(max {cfg.max_step} m): the limits cannot follow")
        # passive joints, leg clearance, conditioning (and reach/stroke again): the costly check, last, on at most
        # workspace_check_points points evenly spread over the message (always its first and last point)
        n_chk = cfg.workspace_check_points
        idx = np.arange(K) if (n_chk <= 0 or K <= n_chk) else np.unique(np.linspace(0, K - 1, n_chk).round().astype(int))
        rep = self.robot.check(poses[idx])
        ok = np.atleast_1d(rep.ok)
        if not np.all(ok):
            k = int(idx[_first_bad(~ok)])
            return Verdict(False, f"outside the workspace at point {k}: {rep.summary(3)}")
        return Verdict(True, "", replace(sp, t=t, poses=poses, lam=lam, lamd=lamd, lamdd=lamdd))

    def sample_sliders(self, sp: Setpoint, t: float) -> np.ndarray | None:
        """Slider positions of a validated setpoint at time ``t`` (linear in the points, Taylor beyond)."""
        if sp.lam is None:
            return None
        ts = sp.t
        if t <= ts[0]:
            h = max(t - ts[0], -self.cfg.max_extrapolation)
            return sp.lam[0] + sp.lamd[0] * h + 0.5 * sp.lamdd[0] * h * h
        if t >= ts[-1]:
            h = min(t - ts[-1], self.cfg.max_extrapolation)
            return sp.lam[-1] + sp.lamd[-1] * h + 0.5 * sp.lamdd[-1] * h * h
        k = int(np.searchsorted(ts, t)) - 1
        w = (t - ts[k]) / (ts[k + 1] - ts[k])
        return sp.lam[k] * (1.0 - w) + sp.lam[k + 1] * w

    # -------------------------------------------------------------------- per cycle
    def check_target(self, lam: np.ndarray, lamd: np.ndarray, lamdd: np.ndarray) -> tuple[bool, str, np.ndarray]:
        """Per-cycle check of the sampled target in slider space.

        Returns (ok, reason, lam_clamped): a position slightly outside the stroke-with-margin (extrapolation) is
        clamped into it; a non-finite target or one whose velocity/acceleration exceeds ``follow_factor`` x the
        limits is refused.
        """
        f = self.cfg.follow_factor
        clamp = False
        for p, v, a, lo, hi, vm, am in zip(lam.tolist(), lamd.tolist(), lamdd.tolist(), self._lo, self._hi,
                                           self._vmax, self._amax):
            if not (math.isfinite(p) and math.isfinite(v) and math.isfinite(a)):
                self._count("target_invalid")
                return False, "non-finite target (IK failed)", lam
            if abs(v) > f * vm or abs(a) > f * am:
                self._count("target_invalid")
                return False, "target velocity/acceleration beyond the limits", lam
            if p < lo or p > hi:
                clamp = True
        if clamp:
            return True, "", np.minimum(np.maximum(lam, self.lo), self.hi)
        return True, "", lam

    def must_brake(self, lam: np.ndarray, lamd: np.ndarray, lamdd: np.ndarray) -> tuple[bool, str]:
        """True when a jerk-limited stop started next cycle could no longer stay inside the stroke.

        Uses the position one cycle ahead plus :func:`stopping_distance` (both directions); the allowed zone is
        the stroke minus half the margin (targets live inside stroke minus the full margin). Scalar code: six
        floats are cheaper in Python than through numpy's per-call overhead.
        """
        half = 0.5 * self.margin
        dt = self.dt
        for i, (p, v, a) in enumerate(zip(lam.tolist(), lamd.tolist(), lamdd.tolist())):
            am, jm = self._amax[i], self._jmax[i]
            d = (1.0 if v > 0 else -1.0) if v != 0.0 else (1.0 if a > 0 else -1.0 if a < 0 else 0.0)
            a_s = max(a * d, 0.0)
            V = abs(v) + a_s * a_s / (2.0 * jm)
            fwd = V * a_s / jm + _brake_scalar(V, am, jm)
            a_b = max(-a * d, 0.0)
            Vb = a_b * a_b / (2.0 * jm)
            back = Vb * a_b / jm + _brake_scalar(Vb, am, jm)
            pn = p + v * dt
            top, bottom = max(pn + d * fwd, pn - d * back), min(pn + d * fwd, pn - d * back)
            if top > self._hard_hi[i] - half or bottom < self._hard_lo[i] + half:
                self._count("brake_stroke")
                stop = top if top > self._hard_hi[i] - half else bottom
                return True, (f"{self.names[i]} would stop at {stop:.4f} m, beyond the stroke "
                              f"[{self._hard_lo[i]:.3f}, {self._hard_hi[i]:.3f}] m minus {half:.3f} m: braking")
        return False, ""

    def check_workspace(self, pose: np.ndarray, force: bool = False) -> tuple[bool, str]:
        """robot.check of a commanded pose that is not a validated setpoint (every ``workspace_check_every``
        cycles, or when forced). Poses on the setpoint were checked, point by point, when it was validated."""
        self._cycle += 1
        if not force and self._cycle % self.cfg.workspace_check_every:
            return True, ""
        if not np.all(np.isfinite(pose)):
            self._count("workspace")
            return False, "commanded pose not finite (forward kinematics failed)"
        rep = self.robot.check(pose)
        if not bool(rep.ok):
            self._count("workspace")
            return False, f"commanded pose outside the workspace: {rep.summary(3)}"
        return True, ""

    def command_within_limits(self, lam: np.ndarray, lamd: np.ndarray, lamdd: np.ndarray,
                              prev_lamdd: np.ndarray | None) -> tuple[bool, str]:
        """Final backstop on the command: stroke, |v| <= v_max, |a| <= a_max, |da/dt| <= j_max."""
        tol = 1.0 + self.cfg.limit_tolerance
        dt = self.dt
        prev = prev_lamdd.tolist() if prev_lamdd is not None else None
        for i, (p, v, a) in enumerate(zip(lam.tolist(), lamd.tolist(), lamdd.tolist())):
            if not (math.isfinite(p) and math.isfinite(v) and math.isfinite(a)):
                return False, "non-finite command"
            if p < self._hard_lo[i] or p > self._hard_hi[i]:
                return False, "command outside the slider stroke"
            if abs(v) > self._vmax[i] * tol + 1e-12:
                return False, "command velocity beyond the limit"
            if abs(a) > self._amax[i] * tol + 1e-9:
                return False, "command acceleration beyond the limit"
            if prev is not None and abs(a - prev[i]) > self._jmax[i] * dt * tol + 1e-9:
                return False, "command jerk beyond the limit"
        return True, ""
