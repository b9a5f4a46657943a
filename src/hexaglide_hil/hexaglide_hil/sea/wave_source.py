"""Wave motion sources: regular waves or irregular JONSWAP sea states at FULL scale, turned into 6-DoF floater motion
through an :class:`RAOTable` (amplitude + phase per DoF versus frequency, linear interpolation), then Froude scaled to
model scale 1:``scale`` (translations / n, angles unchanged, time / sqrt(n)). RAOs refer to a floater reference point
(e.g. the still-water line); ``lever_arm`` [m, full scale] is the vector from it to the point the TCP represents (e.g.
the tower base), applied as a rigid body: p_tcp = p_ref + (R - I) r (:class:`~.source_base.SetpointSource`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section, find_config, load_yaml

from . import waves
from .source_base import SetpointSource
from .waves import WaveComponents

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")

__all__ = ["RAOTable", "WaveMotionSource", "regular_wave_source", "jonswap_source", "DOF_NAMES"]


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
