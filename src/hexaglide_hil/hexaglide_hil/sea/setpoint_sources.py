"""Setpoint sources: prescribed platform motion as analytic pose + twist + acceleration (plain numpy, no ROS).

Every source is a :class:`SetpointSource`: ``sample(t)`` for model-scale times ``t`` [s since start] (any shape)
returns ``(pose, twist, accel)``, (..., 6) each, in ``hexaglide_base``: pose ``[x, y, z, roll, pitch, yaw]``
(R = Rz Ry Rx), twist = TCP linear velocity + angular velocity omega (base frame), accel = linear acceleration +
omega-dot. Motion is a displacement ``d(t)`` (Euler coordinates) about ``base_pose = robot.home_pose + offset``:

    pose = base_pose + e(t) * d(t)   (translations; plus an optional rigid lever arm, see below)

with a cosine ramp-in / ramp-out envelope ``e(t)`` (:func:`hexaglide_hil.sea.waves.cosine_ramp`), so motion starts and
ends at rest at the base pose. Sources:

* :class:`MotionLawSource` — the thesis' sinusoidal laws (:mod:`hexaglide_hil.sea.motion_laws`).
* :class:`WaveMotionSource` — regular waves or irregular JONSWAP sea states at FULL scale, turned into 6-DoF floater
  motion through an :class:`RAOTable` (amplitude + phase per DoF versus frequency, linear interpolation), then Froude
  scaled to model scale 1:``scale`` (translations / n, angles unchanged, time / sqrt(n)). RAOs refer to a floater
  reference point (e.g. the still-water line); ``lever_arm`` [m, full scale] is the vector from it to the point the
  TCP represents (e.g. the tower base), applied as a rigid body: p_tcp = p_ref + (R - I) r.
* :class:`CsvSource` — time-series playback (columns t, x, y, z, roll, pitch, yaw; optional derivative columns),
  derivatives by Savitzky-Golay smoothing differentiation when not given.

:func:`check_feasibility` samples the WHOLE motion densely before it starts and refuses it (``MotionRefused``) at the
first time it leaves the safe workspace (``robot.check``: stroke with margin, reach, passive joints, leg clearance,
conditioning) or needs slider velocity / acceleration / jerk above the limits (``robot.ik_velocity`` /
``robot.ik_acceleration`` against ``robot.v_max`` / ``robot.a_max``; jerk by finite differences against
``robot.j_max``; each times a usable fraction).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import waves
from .motion_laws import SinusoidalMotion, euler_to_twist_accel, thesis_law
from .waves import WaveComponents, cosine_ramp_derivs

try:
    from hexaglide_kinematics.configio import ConfigError, Section, find_config, load_yaml
except Exception:  # pragma: no cover - configio is part of the skeleton; keep the module importable regardless
    ConfigError = ValueError  # type: ignore
    Section = None  # type: ignore

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
POSE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
SOURCES = ("motion_law", "regular", "jonswap", "csv", "identification")

__all__ = ["SetpointSource", "MotionLawSource", "WaveMotionSource", "CsvSource", "RAOTable", "MotionRefused",
           "FeasibilityReport", "check_feasibility", "ensure_feasible", "build_source", "regular_wave_source",
           "jonswap_source", "motion_limits", "controller_limits", "DOF_NAMES", "POSE_NAMES", "SOURCES", "savgol_derivatives"]


# ================================================================================================ base class
def _rot_vec(rpy: np.ndarray, r: np.ndarray) -> np.ndarray:
    """R(rpy) @ r for R = Rz(yaw) Ry(pitch) Rx(roll), rpy (N, 3), r (3,) -> (N, 3), element-wise."""
    a, b, g = rpy[:, 0], rpy[:, 1], rpy[:, 2]
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    out = np.empty(rpy.shape)
    out[:, 0] = cg * cb * r[0] + (cg * sb * sa - sg * ca) * r[1] + (cg * sb * ca + sg * sa) * r[2]
    out[:, 1] = sg * cb * r[0] + (sg * sb * sa + cg * ca) * r[1] + (sg * sb * ca - cg * sa) * r[2]
    out[:, 2] = -sb * r[0] + cb * sa * r[1] + cb * ca * r[2]
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return out


class SetpointSource:
    """Analytic motion about ``base_pose`` with a cosine ramp-in/out envelope (see module doc)."""

    kind = "base"

    def __init__(self, base_pose, duration: float | None, ramp_in: float = 0.0, ramp_out: float | None = None,
                 lever_arm=None, name: str = ""):
        self.base_pose = np.asarray(base_pose, dtype=float).reshape(6).copy()
        if duration is not None and not (duration > 0 and math.isfinite(duration)):
            duration = None
        self.duration = duration
        self.ramp_in = max(0.0, float(ramp_in))
        self.ramp_out = self.ramp_in if ramp_out is None else max(0.0, float(ramp_out))
        if self.duration is None:
            self.ramp_out = 0.0
        elif self.ramp_in + self.ramp_out > self.duration + 1e-12:
            raise ValueError(f"{name or self.kind}: ramp_time {self.ramp_in} s + ramp_out_time {self.ramp_out} s "
                             f"exceed the duration {self.duration} s")
        self.lever_arm = None if lever_arm is None or not np.any(lever_arm) else np.asarray(lever_arm, float).reshape(3)
        self.name = name or self.kind

    # --------------------------------------------------------------- to implement
    def _raw(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement in Euler coordinates and its first/second time derivatives, (N, 6) each, t (N,)."""
        raise NotImplementedError

    def describe(self) -> str:
        return self.name

    # --------------------------------------------------------------- public
    @property
    def endless(self) -> bool:
        return self.duration is None

    def envelope(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, ad, add = cosine_ramp_derivs(t, self.ramp_in)
        if self.duration is None or self.ramp_out <= 0:
            return a, ad, add
        b, bd, bdd = cosine_ramp_derivs(self.duration - t, self.ramp_out)
        bd = -bd
        return a * b, ad * b + a * bd, add * b + 2 * ad * bd + a * bdd

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, twist (v, omega), accel (a, omega-dot) at model-scale times t [s] (any shape) -> (..., 6)."""
        t = np.asarray(t, dtype=float)
        shape = t.shape
        tf = t.reshape(-1)
        end = self.duration if self.duration is not None else math.inf
        tc = np.clip(tf, 0.0, end)
        outside = (tf < 0.0) | (tf > end)
        q, qd, qdd = self._raw(tc)
        e, ed, edd = self.envelope(tc)
        e, ed, edd = e[:, None], ed[:, None], edd[:, None]
        d = e * q
        dd = ed * q + e * qd
        ddd = edd * q + 2 * ed * qd + e * qdd
        if self.lever_arm is not None:
            d, dd, ddd = self._apply_lever_arm(d, dd, ddd)
        pose = self.base_pose + d
        dd[outside] = 0.0
        ddd[outside] = 0.0
        twist, accel = euler_to_twist_accel(pose, dd, ddd)
        return pose.reshape(shape + (6,)), twist.reshape(shape + (6,)), accel.reshape(shape + (6,))

    def _apply_lever_arm(self, d, dd, ddd):
        """Move the displaced point by the rigid lever arm r: p = d_xyz + (R - I) r and its Euler-coord derivatives."""
        r = self.lever_arm
        zero = np.zeros_like(d)
        zero[:, 3:] = d[:, 3:]
        tw, ac = euler_to_twist_accel(zero, dd, ddd)        # omega, omega-dot of the displacement rotation
        w, wd = tw[:, 3:], ac[:, 3:]
        Rr = _rot_vec(d[:, 3:], r)
        wRr = _cross(w, Rr)
        out, outd, outdd = d.copy(), dd.copy(), ddd.copy()
        out[:, :3] += Rr - r
        outd[:, :3] += wRr
        outdd[:, :3] += _cross(wd, Rr) + _cross(w, wRr)
        return out, outd, outdd

    def check_times(self, dt: float, periods: int = 2) -> np.ndarray:
        """The dense sample used by :func:`check_feasibility`: the whole motion, or ramp + a few periods if endless."""
        if self.duration is not None:
            end = self.duration
        else:
            end = self.ramp_in + periods * self._period()
        n = int(math.ceil(end / dt)) + 1
        return np.linspace(0.0, end, max(n, 2))

    def _period(self) -> float:
        raise ValueError(f"{self.name}: endless motion needs a finite duration for its feasibility check")


# ================================================================================================ motion laws
class MotionLawSource(SetpointSource):
    """A thesis motion law (or any :class:`SinusoidalMotion`); endless unless a duration is given."""

    kind = "motion_law"

    def __init__(self, law: SinusoidalMotion, duration: float | None = None, ramp_in: float = 0.0,
                 ramp_out: float | None = None):
        super().__init__(law.center, duration, ramp_in, ramp_out, name=f"motion law {law.name}")
        self.law = law

    def _raw(self, t):
        q, qd, qdd = self.law.euler(t)
        return q - self.law.center, qd, qdd

    def _period(self) -> float:
        p = self.law.period
        return 1.0 if not math.isfinite(p) else p

    def describe(self) -> str:
        moving = [f"{POSE_NAMES[j]} {self.law.amplitude[j]:.4g}" for j in range(6) if self.law.amplitude[j] != 0]
        f = self.law.frequency[self.law.amplitude != 0]
        return (f"{self.name}: amplitude {', '.join(moving) or 'none'} at "
                f"{f[0] if f.size else 0:.3g} Hz about {np.round(self.base_pose, 4).tolist()}")


# ================================================================================================ RAO table
@dataclass(frozen=True)
class RAOTable:
    """Response amplitude operators per DoF versus frequency (full scale unless stated)."""

    name: str
    freq_hz: np.ndarray      # (m,) increasing
    amplitude: np.ndarray    # (6, m): m/m (surge, sway, heave), rad/m (roll, pitch, yaw)
    phase: np.ndarray        # (6, m) rad, unwrapped, relative to the wave elevation at x = 0
    scale: str = "full"
    heading_deg: float = 0.0
    source: str = ""

    def evaluate(self, f_hz) -> np.ndarray:
        """Complex RAO (6, n) at frequencies f_hz (n,), linear interpolation of amplitude and phase."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        amp = np.stack([np.interp(f, self.freq_hz, self.amplitude[j]) for j in range(6)])
        ph = np.stack([np.interp(f, self.freq_hz, self.phase[j]) for j in range(6)])
        return amp * np.exp(1j * ph)

    @staticmethod
    def load(name: str | Path) -> "RAOTable":
        """Load ``config/raos/<name>.yaml`` (key ``rao``); missing DoFs respond with zero. Errors name the key."""
        name = str(name)
        cand = name if name.endswith((".yaml", ".yml")) else f"{name}.yaml"
        try:
            path = find_config(cand)
        except ConfigError:
            path = find_config(str(Path("raos") / cand))
        data, path = load_yaml(path)
        root = Section(data, path.name).section("rao")
        f = np.array(root.vector("frequency_hz"))
        if f.size < 2 or np.any(np.diff(f) <= 0) or f[0] < 0:
            raise ConfigError(f"{path.name}: rao.frequency_hz: expected >= 2 increasing frequencies >= 0 Hz, "
                              f"got {f.tolist()}")
        amp = np.zeros((6, f.size))
        ph = np.zeros((6, f.size))
        for j, dof in enumerate(DOF_NAMES):
            if not root.has(dof):
                continue
            sec = root.section(dof)
            a = np.array(sec.vector("amplitude", f.size))
            p = np.array(sec.vector("phase", f.size, default=[0.0] * f.size))
            if np.any(a < 0):
                raise ConfigError(f"{path.name}: rao.{dof}.amplitude: expected values >= 0, got min {a.min()}")
            amp[j], ph[j] = a, np.unwrap(p)
        scale = root.string("scale", "full")
        return RAOTable(name=root.string("name", path.stem), freq_hz=f, amplitude=amp, phase=ph, scale=scale,
                        heading_deg=root.number("wave_heading_deg", 0.0), source=str(path))

    @staticmethod
    def unit(freq_hz=(0.0, 100.0)) -> "RAOTable":
        """Heave follows the wave elevation exactly (1 m/m, phase 0), nothing else moves (tests, demos)."""
        f = np.asarray(freq_hz, dtype=float)
        amp = np.zeros((6, f.size))
        amp[2] = 1.0
        return RAOTable("unit_heave", f, amp, np.zeros((6, f.size)))


# ================================================================================================ waves
class WaveMotionSource(SetpointSource):
    """Floater motion of a full-scale sea (WaveComponents) through RAOs, Froude scaled to 1:scale."""

    kind = "waves"

    def __init__(self, components: WaveComponents, rao: RAOTable, scale: float, base_pose, duration: float,
                 ramp_in: float = 0.0, ramp_out: float | None = None, lever_arm_full=None, name: str = "waves"):
        if not (scale >= 1.0 and math.isfinite(scale)):
            raise ValueError(f"{name}: scale: expected a Froude length scale 1:n with n >= 1, got {scale}")
        lever = None if lever_arm_full is None else waves.froude_scale(np.asarray(lever_arm_full, float), "length", scale)
        super().__init__(base_pose, duration, ramp_in, ramp_out, lever_arm=lever, name=name)
        self.components = components
        self.rao = rao
        self.scale = float(scale)
        H = rao.evaluate(components.freq_hz)                       # (6, n) full-scale RAO
        amp_full = components.amplitude * H                         # complex per-DoF amplitude [m or rad]
        unit = np.array([1.0 / scale] * 3 + [1.0] * 3)[:, None]    # translations / n, angles unchanged
        self.coef = amp_full * unit * np.exp(1j * components.phase)  # (6, n) model scale
        self.omega = waves.froude_scale(components.omega, "frequency", scale)   # model-scale rad/s
        # value, first and second time derivative coefficients side by side: one product per evaluation
        self._coef_all = np.concatenate([self.coef.T, (1j * self.omega * self.coef).T,
                                         (-(self.omega ** 2) * self.coef).T], axis=1)       # (n, 18)
        self._off: np.ndarray | None = None
        self._e_off: np.ndarray | None = None

    def _raw(self, t):
        n, m = t.size, self.omega.size
        if n <= 64:
            # per-tick path: a few points at fixed offsets from t[0]; exp(i w (t0 + d)) = exp(i w t0) exp(i w d)
            d = t - t[0]
            if self._off is None or self._off.shape != d.shape or float(np.max(np.abs(d - self._off))) > 1e-12:
                self._off = d.copy()
                self._e_off = np.exp(1j * np.multiply.outer(d, self.omega))
            E = self._e_off * np.exp(1j * self.omega * t[0])
            out = (E @ self._coef_all).real
            return out[:, :6], out[:, 6:12], out[:, 12:]
        q = np.empty((n, 18))
        step = max(1, 2_000_000 // max(1, m))
        for i in range(0, n, step):
            q[i:i + step] = (self._phasors(t[i:i + step]) @ self._coef_all).real
        return q[:, :6], q[:, 6:12], q[:, 12:]

    def _phasors(self, t: np.ndarray) -> np.ndarray:
        """exp(i w t) (len(t), n). Uniformly spaced t (the dense feasibility sample) use coarse x fine products,
        exp(i w (t0 + j B dt + k dt)) = exp(i w (t0 + j B dt)) exp(i w k dt): ~7x faster than one exp per element."""
        L, B = t.size, 64
        if L > 4 * B:
            dt = (t[-1] - t[0]) / (L - 1)
            if dt > 0 and np.all(np.abs(np.diff(t) - dt) <= 1e-9 * dt):
                nb = -(-L // B)
                coarse = np.exp(1j * np.multiply.outer(t[0] + np.arange(nb) * (B * dt), self.omega))
                fine = np.exp(1j * np.multiply.outer(np.arange(B) * dt, self.omega))
                return (coarse[:, None, :] * fine[None, :, :]).reshape(nb * B, -1)[:L]
        return np.exp(1j * np.multiply.outer(t, self.omega))

    def describe(self) -> str:
        c = self.components
        return (f"{self.name} through RAO '{self.rao.name}', 1:{self.scale:g} Froude, {c.n} components "
                f"{c.freq_hz.min():.4g}-{c.freq_hz.max():.4g} Hz full scale, duration {self.duration} s model scale")


def regular_wave_source(height: float, period: float, rao: RAOTable, scale: float, base_pose, duration: float,
                        ramp_in: float = 0.0, ramp_out: float | None = None, phase: float = 0.0,
                        depth: float | None = None, lever_arm_full=None) -> WaveMotionSource:
    """Regular (Airy) wave of full-scale height H [m] and period T [s]."""
    comp = waves.regular_component(height, period, phase, depth)
    return WaveMotionSource(comp, rao, scale, base_pose, duration, ramp_in, ramp_out, lever_arm_full,
                            name=f"regular wave H = {height:g} m, T = {period:g} s")


def jonswap_source(hs: float, tp: float, rao: RAOTable, scale: float, base_pose, duration: float,
                   gamma: float | None = None, seed: int = 0, depth: float | None = None,
                   f_min: float | None = None, f_max: float | None = None, n_components: int | None = None,
                   ramp_in: float = 0.0, ramp_out: float | None = None, lever_arm_full=None) -> WaveMotionSource:
    """Irregular JONSWAP sea state (full-scale Hs [m], Tp [s]); ``duration`` is model-scale seconds.

    Defaults: f in [0.5, 3.0] / Tp (full scale); n_components such that the envelope repeat time 1/df exceeds the
    full-scale duration (at least 100, at most 4000).
    """
    g = waves.default_gamma(hs, tp) if gamma is None else float(gamma)
    f_min = 0.5 / tp if f_min is None else float(f_min)
    f_max = 3.0 / tp if f_max is None else float(f_max)
    if n_components is None:
        t_full = waves.froude_scale(duration, "time", scale, inverse=True)
        n_components = int(min(4000, max(100, math.ceil((f_max - f_min) * t_full * 1.05))))
    comp = waves.wave_components(lambda f: waves.jonswap_spectrum(f, hs, tp, g), f_min, f_max, n_components,
                                 seed=seed, depth=depth)
    return WaveMotionSource(comp, rao, scale, base_pose, duration, ramp_in, ramp_out, lever_arm_full,
                            name=f"JONSWAP Hs = {hs:g} m, Tp = {tp:g} s, gamma = {g:.3g}, seed {seed}")


# ================================================================================================ CSV
def savgol_derivatives(y: np.ndarray, dt: float, window: int, order: int = 3) -> tuple[np.ndarray, ...]:
    """Savitzky-Golay smoothed value, first and second derivative of uniformly sampled columns y (N, m)."""
    y = np.asarray(y, dtype=float)
    n = y.shape[0]
    window = int(window) | 1
    window = min(window, n if n % 2 else n - 1)
    if window < order + 2:
        raise ValueError(f"savgol: need at least {order + 2} samples for order {order}, got {n}")
    h = window // 2
    tau = np.arange(-h, h + 1) * dt
    V = np.vander(tau, order + 1, increasing=True)            # (W, p+1)
    P = np.linalg.pinv(V)                                      # coefficients = P @ y_window
    out = [np.empty_like(y) for _ in range(3)]
    fac = (1.0, 1.0, 2.0)
    # interior by correlation with the kernels of c0, c1, 2 c2
    for d in range(3):
        ker = P[d] * fac[d]
        for j in range(y.shape[1]):
            out[d][h:n - h, j] = np.correlate(y[:, j], ker, mode="valid")
    # edges: the polynomial of the first / last window evaluated at the edge samples
    for sl, centre in ((slice(0, window), h), (slice(n - window, n), n - 1 - h)):
        c = P @ y[sl]                                          # (p+1, m)
        idx = np.arange(sl.start, sl.stop)
        edge = idx[:h] if centre == h else idx[-h:]
        s = ((edge - centre) * dt)[:, None]
        powers = np.arange(order + 1)
        val = (s[..., None] ** powers * c.T[None]).sum(-1)
        d1 = (powers[1:] * s[..., None] ** (powers[1:] - 1) * c[1:].T[None]).sum(-1)
        d2 = (powers[2:] * (powers[2:] - 1) * s[..., None] ** (powers[2:] - 2) * c[2:].T[None]).sum(-1)
        out[0][edge], out[1][edge], out[2][edge] = val, d1, d2
    return out[0], out[1], out[2]


class CsvSource(SetpointSource):
    """Playback of a motion time series (displacements about the base pose).

    Columns (header row, case-insensitive): ``t, x, y, z, roll, pitch, yaw``; optional first-derivative columns
    ``dx, dy, dz, droll, dpitch, dyaw`` and second-derivative columns ``ddx ... ddyaw`` (Euler-coordinate rates).
    Missing derivatives come from Savitzky-Golay smoothing differentiation (cubic, ``smoothing_window`` s) of the
    series resampled to its median step; values between samples are interpolated linearly. ``scale`` > 1 treats the
    file as full scale and Froude-scales it to 1:scale. ``angle_unit``: rad or deg.
    """

    kind = "csv"

    def __init__(self, path: str | Path, base_pose, ramp_in: float = 0.0, ramp_out: float | None = None,
                 scale: float = 1.0, angle_unit: str = "rad", smoothing_window: float = 0.05):
        path = Path(path)
        t, cols = self._read(path)
        if angle_unit not in ("rad", "deg"):
            raise ValueError(f"{path.name}: angle_unit: expected 'rad' or 'deg', got {angle_unit!r}")
        if not (scale >= 1.0):
            raise ValueError(f"{path.name}: scale: expected a Froude length scale n >= 1, got {scale}")
        t = t - t[0]
        t = waves.froude_scale(t, "time", scale)
        lin = np.array([1.0 / scale] * 3 + [math.radians(1.0) if angle_unit == "deg" else 1.0] * 3)
        tscale = math.sqrt(scale)                            # d/dt_model = sqrt(n) d/dt_full
        q = cols["q"] * lin
        qd = None if cols["qd"] is None else cols["qd"] * lin * tscale
        qdd = None if cols["qdd"] is None else cols["qdd"] * lin * scale
        dt = float(np.median(np.diff(t)))
        grid = np.arange(0.0, t[-1] + 0.5 * dt, dt)
        grid = grid[grid <= t[-1] + 1e-12]

        def resample(a):
            return np.stack([np.interp(grid, t, a[:, j]) for j in range(6)], axis=1)

        qg = resample(q)
        window = max(5, int(round(smoothing_window / dt)) | 1)
        if qd is None or qdd is None:
            s0, s1, s2 = savgol_derivatives(qg, dt, window)
            qd_g = resample(qd) if qd is not None else s1
            qdd_g = resample(qdd) if qdd is not None else (s2 if qd is None else savgol_derivatives(qd_g, dt, window)[1])
        else:
            qd_g, qdd_g = resample(qd), resample(qdd)
        self.grid, self.q, self.qd, self.qdd = grid, qg, qd_g, qdd_g
        self.path = path
        super().__init__(base_pose, float(grid[-1]), ramp_in, ramp_out, name=f"CSV {path.name}")

    @staticmethod
    def _read(path: Path) -> tuple[np.ndarray, dict[str, Any]]:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
        if len(rows) < 3:
            raise ValueError(f"{path.name}: expected a header row and at least 2 data rows")
        header = [h.strip().lower() for h in rows[0]]
        need = ["t", *POSE_NAMES]
        missing = [c for c in need if c not in header]
        if missing:
            raise ValueError(f"{path.name}: missing column(s) {missing}; expected header t,x,y,z,roll,pitch,yaw "
                             f"(optional dx..dyaw, ddx..ddyaw), got {header}")
        try:
            data = np.array([[float(v) for v in r] for r in rows[1:]])
        except ValueError as exc:
            raise ValueError(f"{path.name}: non-numeric value in the data rows: {exc}") from None
        if data.shape[1] != len(header) or not np.all(np.isfinite(data)):
            raise ValueError(f"{path.name}: every row needs {len(header)} finite numbers")
        col = {h: data[:, i] for i, h in enumerate(header)}
        t = col["t"]
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise ValueError(f"{path.name}: column t must increase strictly (row {k + 3}: {t[k + 1]} after {t[k]})")

        def block(prefix):
            names = [prefix + n for n in POSE_NAMES]
            if all(n in col for n in names):
                return np.stack([col[n] for n in names], axis=1)
            return None

        return t, {"q": block(""), "qd": block("d"), "qdd": block("dd")}

    def _raw(self, t):
        def interp(a):
            return np.stack([np.interp(t, self.grid, a[:, j]) for j in range(6)], axis=1)
        return interp(self.q), interp(self.qd), interp(self.qdd)

    def describe(self) -> str:
        return f"{self.name}: {self.grid.size} samples, {self.duration:.3f} s"


# ================================================================================================ feasibility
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


def controller_limits(robot, name: str = "controller.yaml") -> tuple[np.ndarray, np.ndarray, str]:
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


def motion_limits(robot, fraction: float = 0.9, velocity=None, acceleration=None) -> tuple[np.ndarray, np.ndarray]:
    """Usable slider velocity/acceleration limits (6,): explicit values (scalar or 6), else the robot model's
    v_max / a_max, times ``fraction``."""
    def pick(explicit, attr):
        if explicit is not None and np.all(np.asarray(explicit, float) > 0):
            return np.broadcast_to(np.asarray(explicit, float), (6,)).copy()
        val = getattr(robot, attr, None)
        if val is None:
            raise ConfigError(f"no slider limit: the robot model has no {attr} and none was given")
        return np.broadcast_to(np.asarray(val, float), (6,)).copy()
    return pick(velocity, "v_max") * fraction, pick(acceleration, "a_max") * fraction


def _fmt_pose(p: np.ndarray) -> str:
    return (f"x={p[0]:+.4f} m y={p[1]:+.4f} m z={p[2]:+.4f} m roll={math.degrees(p[3]):+.2f} deg "
            f"pitch={math.degrees(p[4]):+.2f} deg yaw={math.degrees(p[5]):+.2f} deg")


def check_feasibility(robot, source: SetpointSource, dt: float = 0.01, fraction: float = 0.9,
                      velocity=None, acceleration=None, chunk: int = 20000) -> FeasibilityReport:
    """Sample the whole motion every ``dt`` s and report the first violation (time, limit, DoF) if any."""
    v_lim, a_lim = motion_limits(robot, fraction, velocity, acceleration)
    j_lim = None if getattr(robot, "j_max", None) is None else np.broadcast_to(
        np.asarray(robot.j_max, float), (6,)) * fraction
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
        rj = np.zeros_like(ra) if j_lim is None else np.abs(jerk) / j_lim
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
            lim = float((v_lim, a_lim, j_lim if j_lim is not None else a_lim)[kind][j])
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


def ensure_feasible(robot, source: SetpointSource, **kw) -> FeasibilityReport:
    """:func:`check_feasibility` that raises :class:`MotionRefused` on the first violation."""
    rep = check_feasibility(robot, source, **kw)
    if not rep.ok:
        raise MotionRefused(rep)
    return rep


# ================================================================================================ from config
def _opt_positive(sec, key: str, default: float = 0.0) -> float | None:
    """A number where 0 (or negative) means "not set / automatic"."""
    v = sec.number(key, default)
    return v if v > 0 else None


def build_source(spec: Mapping[str, Any], robot, where: str = "sea_state") -> SetpointSource:
    """A source from a sea-state spec (the ``sea_state`` node parameters or a config/sea_states/*.yaml preset).

    Keys: ``source`` (motion_law | regular | jonswap | csv), ``duration`` [s model scale, <= 0: endless, motion laws
    only], ``ramp_time``, ``ramp_out_time`` (< 0: = ramp_time), ``offset`` (6) about robot.home_pose, ``scale``
    (Froude 1:n), ``rao`` (file under config/raos), ``reference_point_offset`` (3, full scale), and a section per
    source: ``motion_law`` {name, frequency, amplitude (<= 0: thesis value)}, ``regular`` {height, period, phase,
    depth (<= 0: deep)}, ``jonswap`` {hs, tp, gamma (<= 0: IEC default rule), seed, depth, f_min, f_max,
    n_components (<= 0: automatic)}, ``csv`` {file, angle_unit, smoothing_window, scale}.
    """
    sec = Section(spec, where)
    kind = sec.string("source", "jonswap", choices=SOURCES)
    duration = sec.number("duration", 0.0)
    duration = duration if duration > 0 else None
    ramp = sec.number("ramp_time", 0.0, min=0.0)
    ramp_out = sec.number("ramp_out_time", -1.0)
    ramp_out = None if ramp_out < 0 else ramp_out
    offset = np.array(sec.vector("offset", 6, default=[0.0] * 6))
    base = np.asarray(robot.home_pose, dtype=float) + offset
    if kind == "motion_law":
        m = sec.section("motion_law", {})
        amp = m.number("amplitude", 0.0)
        try:
            law = thesis_law(m.string("name", "law1"), robot.home_pose, offset=offset,
                             amplitude=amp if amp > 0 else None, frequency=m.number("frequency", 0.7, min=0.0))
        except ValueError as exc:
            raise ConfigError(f"{where}: motion_law.name: {exc}") from None
        return MotionLawSource(law, duration, ramp, ramp_out)
    if kind == "identification":        # the excitation for identification (identification_source.py)
        from .identification_source import identification_source
        return identification_source(sec, robot, base, duration, ramp, ramp_out, where)
    if kind == "csv":
        c = sec.section("csv", {})
        fname = c.string("file")
        try:
            path = find_config(fname)
        except ConfigError:
            path = Path(fname)
            if not path.is_file():
                raise ConfigError(f"{where}: csv.file: expected an existing CSV file, got {fname!r}") from None
        return CsvSource(path, base, ramp, ramp_out, scale=c.number("scale", 1.0, min=1.0),
                         angle_unit=c.string("angle_unit", "rad", choices=("rad", "deg")),
                         smoothing_window=c.number("smoothing_window", 0.05, min=0.0, min_exclusive=True))
    # waves
    if duration is None:
        raise ConfigError(f"{where}: duration: expected a finite duration > 0 s for the {kind} source "
                          f"(the whole motion is checked before it starts), got {sec.raw('duration', 0.0)!r}")
    scale = sec.number("scale", 75.0, min=1.0)
    rao_name = sec.string("rao", "raos/spar_oc3_illustrative.yaml")
    rao = RAOTable.unit() if rao_name == "unit_heave" else RAOTable.load(rao_name)
    lever = np.array(sec.vector("reference_point_offset", 3, default=[0.0, 0.0, 0.0]))
    if kind == "regular":
        r = sec.section("regular", {})
        return regular_wave_source(r.number("height", min=0.0), r.number("period", min=0.0, min_exclusive=True),
                                   rao, scale, base, duration, ramp, ramp_out, phase=r.number("phase", 0.0),
                                   depth=_opt_positive(r, "depth"), lever_arm_full=lever)
    j = sec.section("jonswap", {})
    hs = j.number("hs", min=0.0, min_exclusive=True)
    tp = j.number("tp", min=0.0, min_exclusive=True)
    gamma = _opt_positive(j, "gamma")
    if gamma is not None and not (1.0 <= gamma <= 20.0):
        raise ConfigError(f"{where}: jonswap.gamma: expected a number in [1, 20] (or 0 for the IEC default), got {gamma}")
    n = j.integer("n_components", 0)
    f_min, f_max = _opt_positive(j, "f_min"), _opt_positive(j, "f_max")
    if f_min is not None and f_max is not None and f_min >= f_max:
        raise ConfigError(f"{where}: jonswap.f_min/f_max: expected f_min < f_max, got {f_min}, {f_max}")
    return jonswap_source(hs, tp, rao, scale, base, duration, gamma=gamma, seed=j.integer("seed", 0, min=0),
                          depth=_opt_positive(j, "depth"), f_min=f_min, f_max=f_max,
                          n_components=n if n > 0 else None, ramp_in=ramp, ramp_out=ramp_out, lever_arm_full=lever)
