"""Feasibility of a whole motion before it starts (plain numpy, no ROS).

:func:`check_feasibility` samples the WHOLE motion densely and refuses it (``MotionRefused``) at the first time it
leaves the safe workspace (``robot.check``: stroke with margin, reach, passive joints, leg clearance, conditioning) or
needs slider velocity / acceleration / jerk above the limits (``robot.ik_velocity`` / ``robot.ik_acceleration``
against ``robot.v_max`` / ``robot.a_max``; jerk by finite differences against ``robot.j_max``; each times a usable
fraction). :func:`controller_limits` reads the limits the controller will command from its config.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexaglide_kinematics.configio import Section, load_yaml
from hexaglide_kinematics.robot import Robot

from .source_base import SetpointSource

__all__ = ["MotionRefused", "FeasibilityReport", "check_feasibility", "ensure_feasible", "motion_limits",
           "controller_limits"]


class MotionRefused(ValueError):
    """The motion would leave the safe workspace or exceed a slider limit; ``report`` says where and why."""

    def __init__(self, report: "FeasibilityReport"):
        super().__init__(report.message)
        self.report = report


@dataclass
class FeasibilityReport:
    ok: bool
    message: str
    t: float | None = None          # first violating model-scale time [s]
    limit: str = ""                 # e.g. "slider velocity", "stroke_high"
    dof: str = ""                   # "slider_3", "legs 2-3", platform coordinate, ...
    value: float | None = None      # the violating value (slider limits) or how far beyond (workspace limits)
    limit_value: float | None = None
    samples: int = 0
    peaks: dict[str, float] = field(default_factory=dict)   # peak |lamd|/limit etc. over the whole motion


def controller_limits(robot: Robot, name: str = "controller.yaml") -> tuple[np.ndarray, np.ndarray, str]:
    """The slider velocity/acceleration limits the controller will command (config/controller.yaml
    ``controller.ros__parameters``: ``limit_scale`` x the robot limits, capped by ``velocity_limit`` /
    ``acceleration_limit`` overrides when given). Returns (v (6,), a (6,), where from)."""
    v = np.broadcast_to(np.asarray(robot.v_max, float), (6,)).copy()
    a = np.broadcast_to(np.asarray(robot.a_max, float), (6,)).copy()
    data, path = load_yaml(name)
    p = Section(data, path.name).section("controller", {}).section("ros__parameters", {})
    scale = p.number("limit_scale", 1.0, min=0.0, min_exclusive=True, max=1.0)
    v, a = v * scale, a * scale
    for key, arr in (("velocity_limit", v), ("acceleration_limit", a)):
        raw = p.raw(key, [])
        if raw:
            arr[:] = np.minimum(arr, np.array(p.vector(key, 6)))
    return v, a, f"{path.name} (limit_scale {scale:g})"


def motion_limits(robot: Robot, fraction: float = 0.9, velocity=None,
                  acceleration=None) -> tuple[np.ndarray, np.ndarray]:
    """Usable slider velocity/acceleration limits (6,): explicit values (scalar or 6), else the robot model's
    v_max / a_max, times ``fraction``."""
    def pick(explicit, model_value):
        use = explicit if explicit is not None and np.all(np.asarray(explicit, float) > 0) else model_value
        return np.broadcast_to(np.asarray(use, float), (6,)).copy()
    return pick(velocity, robot.v_max) * fraction, pick(acceleration, robot.a_max) * fraction


def _fmt_pose(p: np.ndarray) -> str:
    return (f"x={p[0]:+.4f} m y={p[1]:+.4f} m z={p[2]:+.4f} m roll={math.degrees(p[3]):+.2f} deg "
            f"pitch={math.degrees(p[4]):+.2f} deg yaw={math.degrees(p[5]):+.2f} deg")


def check_feasibility(robot: Robot, source: SetpointSource, dt: float = 0.01, fraction: float = 0.9,
                      velocity=None, acceleration=None, chunk: int = 20000) -> FeasibilityReport:
    """Sample the whole motion every ``dt`` s and report the first violation (time, limit, DoF) if any."""
    v_lim, a_lim = motion_limits(robot, fraction, velocity, acceleration)
    j_lim = np.broadcast_to(np.asarray(robot.j_max, float), (6,)) * fraction
    t_all = source.check_times(dt)
    step = float(t_all[1] - t_all[0]) if t_all.size > 1 else dt
    peak_v = peak_a = peak_j = 0.0
    first: FeasibilityReport | None = None
    prev_lamdd = None
    for i in range(0, t_all.size, chunk):
        t = t_all[i:i + chunk]
        pose, twist, accel = source.sample(t)
        bad_pose = ~np.all(np.isfinite(pose) & np.isfinite(twist) & np.isfinite(accel), axis=1)
        rep = robot.check(pose)
        ok = np.asarray(rep.ok, dtype=bool).reshape(-1) & ~bad_pose
        with np.errstate(invalid="ignore"):
            lamd = robot.ik_velocity(pose, twist)
            lamdd = robot.ik_acceleration(pose, twist, accel)
            # setpoint slider jerk by finite differences of the analytic accelerations between samples
            ext = lamdd if prev_lamdd is None else np.vstack([prev_lamdd[None], lamdd])
            jerk = np.diff(ext, axis=0) / step
            if prev_lamdd is None:
                jerk = np.vstack([np.zeros((1, 6)), jerk])
        prev_lamdd = lamdd[-1]
        rv = np.abs(lamd) / v_lim
        ra = np.abs(lamdd) / a_lim
        rj = np.abs(jerk) / j_lim
        with np.errstate(invalid="ignore"):
            peak_v = max(peak_v, float(np.nanmax(rv)) if np.any(np.isfinite(rv)) else math.inf)
            peak_a = max(peak_a, float(np.nanmax(ra)) if np.any(np.isfinite(ra)) else math.inf)
            peak_j = max(peak_j, float(np.nanmax(rj)) if np.any(np.isfinite(rj)) else math.inf)
        if first is not None:
            continue
        vbad = ~np.all(rv <= 1.0, axis=1)    # NaN counts as a violation
        abad = ~np.all(ra <= 1.0, axis=1)
        jbad = ~np.all(rj <= 1.0, axis=1)
        cand = np.flatnonzero(~ok | vbad | abad | jbad)
        if cand.size == 0:
            continue
        k = int(cand[0])
        tk, pk = float(t[k]), pose[k]
        head = f"refused before start: {source.describe()} "
        if bad_pose[k]:
            first = FeasibilityReport(False, head + f"produces a non-finite setpoint at t = {tk:.3f} s",
                                      tk, "finite", "pose")
        elif not ok[k]:
            one = robot.check(pk)
            v = one.violations[0] if one.violations else None
            first = FeasibilityReport(
                False, head + f"leaves the safe workspace at t = {tk:.3f} s: {one.summary(3)} "
                f"(pose {_fmt_pose(pk)})", tk, v.name if v else "limits", v.chain if v else "",
                None if v is None else v.excess, None)
        else:
            kind = 0 if vbad[k] else (1 if abad[k] else 2)
            r = (rv, ra, rj)[kind][k]
            j = int(np.nanargmax(np.where(np.isfinite(r), r, np.inf)))
            val = float((lamd, lamdd, jerk)[kind][k, j])
            lim = float((v_lim, a_lim, j_lim)[kind][j])
            what, unit, key = (("velocity", "m/s", "slider_velocity_max"),
                               ("acceleration", "m/s^2", "slider_acceleration_max"),
                               ("jerk", "m/s^3", "slider_jerk_max"))[kind]
            first = FeasibilityReport(
                False, head + f"needs slider_{j + 1} {what} |{val:.3f}| {unit} at t = {tk:.3f} s, above the limit "
                f"{lim:.3f} {unit} ({fraction:.0%} of limits.{key}) (pose {_fmt_pose(pk)})",
                tk, f"slider {what}", f"slider_{j + 1}", val, lim)
    peaks = {"slider_velocity_ratio": peak_v, "slider_acceleration_ratio": peak_a, "slider_jerk_ratio": peak_j}
    if first is not None:
        first.samples = int(t_all.size)
        first.peaks = peaks
        worst = max(peak_v, peak_a)
        if math.isfinite(worst) and worst > 1.0:
            first.message += (f"; over the whole motion the peak slider velocity is {peak_v:.2f} x and acceleration "
                              f"{peak_a:.2f} x the usable limit")
        return first
    return FeasibilityReport(True, f"{source.describe()}: feasible over {t_all.size} samples "
                             f"(peak slider velocity {peak_v:.0%}, acceleration {peak_a:.0%}, jerk {peak_j:.0%} of the "
                             f"usable limits)",
                             samples=int(t_all.size), peaks=peaks)


def ensure_feasible(robot: Robot, source: SetpointSource, **kw) -> FeasibilityReport:
    """:func:`check_feasibility` that raises :class:`MotionRefused` on the first violation."""
    rep = check_feasibility(robot, source, **kw)
    if not rep.ok:
        raise MotionRefused(rep)
    return rep
