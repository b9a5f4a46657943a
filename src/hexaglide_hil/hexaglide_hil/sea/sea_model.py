"""HIL sea model: the floater driven by waves and the measured aerodynamic wrench, as rig setpoints (no ROS).

Chain per step (real time = model-scale time):

    measured balance wrench --(inertial compensation, :mod:`inertial_compensation`)--> aerodynamic wrench [model]
      --(Froude: force * n^3, moment * n^4)--> full-scale F_aero
    F_exc(t) (regular / JONSWAP through the excitation coefficients, cosine ramp) + F_aero
      --> :class:`~hexaglide_hil.sea.floater.FloaterModel` (Cummins, full scale, dt_full = dt_model * sqrt(n))
      --> floater motion x at the SWL reference point --(Froude, TCP mapping)--> TCP pose/twist/accel [model]
      --> prediction (integrate ahead, input held / waves known) by the compensated delay, clamp, safe stop.

TCP mapping (documented in docs/sea_model.md): the rig TCP represents the floater's reference point on the still
water line, scaled 1:n; rotations are equal. ``p_tcp = p_mean + x[0:3] / n``, ``rpy = rpy_mean + x[3:6]``;
linear velocity / sqrt(n), linear acceleration * 1, Euler-angle rates * sqrt(n), angular acceleration * n; the twist
carries omega in the base frame (rotations.omega_from_rpy_rates), accel omega-dot.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.configio import ConfigError, Section

from . import waves
from .floater import FloaterModel, FloaterParams, load_floater
from .loop_supervisor import LoopSupervisor, SupervisorConfig

__all__ = ["SeaModelConfig", "SeaModel", "LagEstimator", "SetpointBatch", "floater_to_tcp", "smoothstep5", "butterworth2",
           "load_sea_params", "load_sea_config"]


# ----------------------------------------------------------------------------------------------- config
@dataclass
class SeaModelConfig:
    """Parameters of the sea model (config/sea_model.yaml, ros__parameters; model scale unless noted)."""

    floater: str = "floaters/oc4_deepcwind.yaml"
    scale: float = 75.0                      # length scale 1:scale
    rate: float = 200.0                      # model step rate [Hz], model-scale time
    radiation: bool = True
    mean_pose: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0]))
    wave_kind: str = "jonswap"               # none | regular | jonswap
    wave_height: float = 4.0                 # regular: H [m] full scale
    wave_period: float = 10.0                # regular: T [s] full scale
    wave_hs: float = 4.0                     # JONSWAP Hs [m] full scale
    wave_tp: float = 10.0                    # JONSWAP Tp [s] full scale
    wave_gamma: float = 0.0                  # 0: IEC default from Tp / sqrt(Hs)
    wave_seed: int = 1
    wave_components: int = 200
    wave_f_min: float = 0.02                 # [Hz] full scale
    wave_f_max: float = 0.40                 # [Hz] full scale
    wave_ramp_time: float = 100.0            # [s] full scale
    aero_enabled: bool = True
    aero_gain: float = 1.0
    aero_ramp_time: float = 20.0             # [s] model scale: cosine ramp-in of the measured aero wrench
    aero_timeout: float = 0.25               # [s] wrench older than this -> aero input 0 (diagnostic)
    aero_filter_hz: Any = 5.0                # 2nd-order Butterworth low-pass of the aero input [Hz] (0: off);
                                             # a number or 6 per DoF (surge .. yaw)
    horizon: float = 0.1                     # [s] span of the published future points
    points: int = 6                          # number of trajectory points (>= 1)
    delay_mode: str = "auto"                 # auto | fixed | off
    delay_fixed: float = 0.02                # [s] used when delay_mode == fixed (and as the auto start value)
    delay_max: float = 0.2                   # [s] bound of the compensated delay
    delay_offset: float = -0.010             # [s] added to the measured (auto) delay: calibration against the offline
                                             # truth (the held aero input over the horizon; docs/sea_model.md)
    aero_extrapolation: bool = False         # prediction extrapolates the low-passed aero input linearly (else held)
    blend_time: float = 0.2                  # [s] continuity of the published trajectory across messages
                                             # (docs/sea_model.md "Continuity"): each message starts where the
                                             # previous one says the rig is (pose, velocity, acceleration) and blends
                                             # into the fresh prediction over this time (0: off, a fresh prediction)
    delay_slew: float = 0.005                # [s/s] rate limit of a change of the prediction delay D (a step in D
                                             # is a step of the predicted pose: v x dD; 0: no limit)
    extrapolation_hz: float = 1.0            # first-order low-pass of that slope [Hz] (0: none)
    max_offset: np.ndarray = field(default_factory=lambda: np.array([0.40, 0.30, 0.15, 0.26, 0.26, 0.26]))
    divergence_factor: float = 2.0           # model offset beyond factor * max_offset (or NaN) -> safe stop
    safe_stop_brake: float = 0.5             # [s] shortest jerk-limited brake from the motion to rest
    stop_jerk: tuple = (2.0, 5.0)            # [m/s^3, rad/s^3] jerk bound of that brake (TCP)
    stop_accel: tuple = (2.0, 2.0)           # [m/s^2, rad/s^2] acceleration bound of that brake (TCP)
    safe_stop_hold: float = 0.3              # [s] hold at rest after the brake, then
    safe_stop_time: float = 4.0              # [s] quintic ramp to the mean pose
    # added linear damping of the emulator, fraction of critical per DoF (docs/sea_model.md: the lateral DoFs,
    # undriven in head seas, carry 0.3-0.4 % of their own and set the loop's margins)
    stabilization_damping: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.02, 0.0, 0.02, 0.0, 0.02]))
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)

    @property
    def dt(self) -> float:
        return 1.0 / self.rate

    def filter_cutoffs(self) -> np.ndarray:
        """(6,) cutoff of the aero low-pass per DoF [Hz] (0: that DoF unfiltered)."""
        fc = np.asarray(self.aero_filter_hz, dtype=float)
        return np.full(6, float(fc)) if fc.ndim == 0 else fc.reshape(6).copy()

    def filter_text(self) -> str:
        """The aero low-pass cutoff(s) as text, e.g. '3' or '[3, 3, 3, 0.5, 3, 3]' [Hz]."""
        fc = self.filter_cutoffs()
        return f"{fc[0]:g}" if np.all(fc == fc[0]) else "[" + ", ".join(f"{v:g}" for v in fc) + "]"

    @property
    def filter_delay(self) -> float:
        """Low-frequency group delay sqrt(2) / (2 pi f_c) of the aero low-pass in the wave-driven DoFs (surge, heave,
        pitch; the largest of them) [s]: the part of the loop delay the prediction compensates."""
        fc = self.filter_cutoffs()[[0, 2, 4]]
        fc = fc[fc > 0]
        return float(math.sqrt(2.0) / (2.0 * math.pi * fc.min())) if fc.size else 0.0

    @property
    def dt_full(self) -> float:
        return waves.froude_scale(self.dt, "time", self.scale, inverse=True)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None, where: str = "sea_model") -> "SeaModelConfig":
        """From a (possibly nested) mapping of ros__parameters; dotted keys ``waves.hs`` and nesting both work."""
        flat: dict[str, Any] = {}

        def walk(d: Mapping[str, Any], prefix: str) -> None:
            for k, v in d.items():
                key = f"{prefix}{k}"
                if isinstance(v, Mapping):
                    walk(v, key + ".")
                else:
                    flat[key] = v
        walk(data or {}, "")
        s = Section(flat, where)
        d = cls()
        mapping = {
            "floater": ("floater", "string"), "scale": ("scale", "pos"), "rate": ("rate", "pos"),
            "radiation": ("radiation", "bool"),
            "waves.kind": ("wave_kind", "kind"), "waves.height": ("wave_height", "nonneg"),
            "waves.period": ("wave_period", "pos"), "waves.hs": ("wave_hs", "pos"), "waves.tp": ("wave_tp", "pos"),
            "waves.gamma": ("wave_gamma", "nonneg"), "waves.seed": ("wave_seed", "int"),
            "waves.components": ("wave_components", "count"), "waves.f_min": ("wave_f_min", "pos"),
            "waves.f_max": ("wave_f_max", "pos"), "waves.ramp_time": ("wave_ramp_time", "nonneg"),
            "aero.enabled": ("aero_enabled", "bool"), "aero.gain": ("aero_gain", "nonneg"),
            "aero.ramp_time": ("aero_ramp_time", "nonneg"), "aero.timeout": ("aero_timeout", "pos"),
            "prediction.horizon": ("horizon", "nonneg"), "prediction.points": ("points", "count"),
            "prediction.delay_mode": ("delay_mode", "delay"), "prediction.delay_fixed": ("delay_fixed", "nonneg"),
            "prediction.delay_max": ("delay_max", "nonneg"), "prediction.delay_offset": ("delay_offset", "real"),
            "prediction.aero_extrapolation": ("aero_extrapolation", "bool"),
            "prediction.extrapolation_hz": ("extrapolation_hz", "nonneg"),
            "prediction.blend_time": ("blend_time", "nonneg"), "prediction.delay_slew": ("delay_slew", "nonneg"),
            "limits.divergence_factor": ("divergence_factor", "gt1"),
            "limits.safe_stop_hold": ("safe_stop_hold", "nonneg"), "limits.safe_stop_time": ("safe_stop_time", "pos"),
            "limits.safe_stop_brake": ("safe_stop_brake", "pos"),
        }
        for key, (attr, kind) in mapping.items():
            if key not in flat:
                continue
            if kind == "string":
                val: Any = s.string(key)
            elif kind == "bool":
                val = s.boolean(key)
            elif kind == "kind":
                val = s.string(key, choices=["none", "regular", "jonswap"])
            elif kind == "delay":
                val = s.string(key, choices=["auto", "fixed", "off"])
            elif kind == "int":
                val = s.integer(key)
            elif kind == "count":
                val = s.integer(key, min=1, max=100000)
            elif kind == "pos":
                val = s.number(key, min=0.0, min_exclusive=True)
            elif kind == "real":
                val = s.number(key)
            elif kind == "gt1":
                val = s.number(key, min=1.0, min_exclusive=True)
            else:
                val = s.number(key, min=0.0)
            setattr(d, attr, val)
        if "aero.filter_hz" in flat:
            raw = flat["aero.filter_hz"]
            if isinstance(raw, (list, tuple)):
                d.aero_filter_hz = np.array(s.vector("aero.filter_hz", 6))
                if np.any(d.aero_filter_hz < 0):
                    raise ConfigError(f"{where}: aero.filter_hz: expected a number >= 0 or 6 of them [Hz], got "
                                      f"{list(raw)}")
            else:
                d.aero_filter_hz = s.number("aero.filter_hz", min=0.0)
        if "mean_pose" in flat:
            d.mean_pose = np.array(s.vector("mean_pose", 6))
        if "limits.max_offset" in flat:
            mo = np.array(s.vector("limits.max_offset", 6))
            if np.any(mo <= 0):
                raise ConfigError(f"{where}: limits.max_offset: expected 6 numbers > 0 (m, m, m, rad, rad, rad), "
                                  f"got {mo.tolist()}")
            d.max_offset = mo
        for key, attr, unit in (("limits.stop_jerk", "stop_jerk", "m/s^3, rad/s^3"),
                                ("limits.stop_accel", "stop_accel", "m/s^2, rad/s^2")):
            if key in flat:
                v = s.vector(key, 2)
                if min(v) <= 0:
                    raise ConfigError(f"{where}: {key}: expected [{unit}] > 0, got {v}")
                setattr(d, attr, (float(v[0]), float(v[1])))
        if "stabilization.damping_ratio" in flat:
            z = np.array(s.vector("stabilization.damping_ratio", 6))
            if np.any(z < 0) or np.any(z > 1):
                raise ConfigError(f"{where}: stabilization.damping_ratio: expected 6 fractions of critical damping in "
                                  f"[0, 1], got {z.tolist()}")
            d.stabilization_damping = z
        d.supervisor = SupervisorConfig.from_mapping({k: v for k, v in flat.items() if k.startswith("supervisor.")},
                                                     where)
        if d.rate < 200.0 - 1e-9:
            raise ConfigError(f"{where}: rate: expected a number >= 200 Hz (fixed-step model rate), got {d.rate}")
        if d.wave_f_max <= d.wave_f_min:
            raise ConfigError(f"{where}: waves.f_max: expected a number > waves.f_min = {d.wave_f_min}, "
                              f"got {d.wave_f_max}")
        if d.wave_gamma and not (1.0 <= d.wave_gamma <= 20.0):
            raise ConfigError(f"{where}: waves.gamma: expected 0 (default) or a number in [1, 20], got {d.wave_gamma}")
        return d


def load_sea_params(name: str = "sea_model.yaml", overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The flattened ``sea_model.ros__parameters`` of a config file (dotted keys), with ``overrides`` applied."""
    from hexaglide_kinematics.configio import load_yaml
    data, path = load_yaml(name)
    node = data.get("sea_model", data)
    params = node.get("ros__parameters", node) if isinstance(node, dict) else None
    if not isinstance(params, dict):
        raise ConfigError(f"{path.name}: sea_model.ros__parameters: expected a mapping")
    flat: dict[str, Any] = {}

    def walk(d: Mapping[str, Any], prefix: str) -> None:
        for k, v in d.items():
            if isinstance(v, Mapping):
                walk(v, f"{prefix}{k}.")
            else:
                flat[f"{prefix}{k}"] = v
    walk(params, "")
    flat.update(overrides or {})
    return flat


def load_sea_config(name: str = "sea_model.yaml", overrides: Mapping[str, Any] | None = None) -> SeaModelConfig:
    """SeaModelConfig from a config file (node-only keys are ignored), e.g. for the offline tools."""
    return SeaModelConfig.from_mapping(load_sea_params(name, overrides), where=name)


# ----------------------------------------------------------------------------------------------- helpers
def _ramp(t: float, t_ramp: float) -> float:
    """Scalar cosine ramp, same as waves.cosine_ramp (fast path for the per-step code)."""
    if t >= t_ramp:
        return 1.0
    if t <= 0.0:
        return 0.0
    return 0.5 * (1.0 - math.cos(math.pi * t / t_ramp))


def butterworth2(fc: np.ndarray, fs: float) -> tuple[np.ndarray, ...]:
    """2nd-order Butterworth low-pass per channel (bilinear transform, prewarped): (b0, b1, b2, a1, a2), each like
    ``fc``; a channel with fc = 0 passes unfiltered (b0 = 1, the rest 0)."""
    fc = np.asarray(fc, dtype=float)
    on = fc > 0
    k = np.tan(math.pi * np.where(on, fc, 1.0) / fs)
    q = math.sqrt(2.0)
    norm = 1.0 / (1.0 + q * k + k * k)
    b0 = np.where(on, k * k * norm, 1.0)
    a1 = np.where(on, 2.0 * (k * k - 1.0) * norm, 0.0)
    a2 = np.where(on, (1.0 - q * k + k * k) * norm, 0.0)
    return b0, np.where(on, 2 * b0, 0.0), np.where(on, b0, 0.0), a1, a2


def smoothstep5(s):
    """Quintic 0 -> 1 on [0, 1] with zero slope and curvature at both ends, and its two derivatives."""
    s = np.clip(s, 0.0, 1.0)
    return (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5, 30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4,
            60 * s - 180 * s ** 2 + 120 * s ** 3)


def _hermite5(t: np.ndarray, tp: np.ndarray, ps: np.ndarray, tw: np.ndarray, ac: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose, velocity and acceleration (K, 6) of a published trajectory (points at times ``tp`` with poses, twists,
    accels) at times ``t`` inside its span: the quintic Hermite between neighbouring points, as the controller
    samples it (rotations: omega and omega-dot taken as rpy rates, the differences involved are small)."""
    t = np.asarray(t, dtype=float)
    if len(tp) == 1:
        return (np.repeat(ps[:1], t.size, 0), np.repeat(tw[:1], t.size, 0), np.repeat(ac[:1], t.size, 0))
    i = np.clip(np.searchsorted(tp, t) - 1, 0, len(tp) - 2)
    h = (tp[i + 1] - tp[i])[:, None]
    x = ((t - tp[i])[:, None]) / h
    x2, x3 = x * x, x * x * x
    x4, x5 = x3 * x, x3 * x2
    p0, v0, a0, p1, v1, a1 = ps[i], tw[i], ac[i], ps[i + 1], tw[i + 1], ac[i + 1]
    pos = ((1 - 10 * x3 + 15 * x4 - 6 * x5) * p0 + (x - 6 * x3 + 8 * x4 - 3 * x5) * h * v0
           + (0.5 * x2 - 1.5 * x3 + 1.5 * x4 - 0.5 * x5) * h * h * a0 + (10 * x3 - 15 * x4 + 6 * x5) * p1
           + (-4 * x3 + 7 * x4 - 3 * x5) * h * v1 + (0.5 * x3 - x4 + 0.5 * x5) * h * h * a1)
    vel = ((-30 * x2 + 60 * x3 - 30 * x4) * p0 / h + (1 - 18 * x2 + 32 * x3 - 15 * x4) * v0
           + (x - 4.5 * x2 + 6 * x3 - 2.5 * x4) * h * a0 + (30 * x2 - 60 * x3 + 30 * x4) * p1 / h
           + (-12 * x2 + 28 * x3 - 15 * x4) * v1 + (1.5 * x2 - 4 * x3 + 2.5 * x4) * h * a1)
    acc = ((-60 * x + 180 * x2 - 120 * x3) * p0 / (h * h) + (-36 * x + 96 * x2 - 60 * x3) * v0 / h
           + (1 - 9 * x + 18 * x2 - 10 * x3) * a0 + (60 * x - 180 * x2 + 120 * x3) * p1 / (h * h)
           + (-24 * x + 84 * x2 - 60 * x3) * v1 / h + (3 * x - 12 * x2 + 10 * x3) * a1)
    return pos, vel, acc


def _decay5(t: np.ndarray, e: np.ndarray, ev: np.ndarray, ea: np.ndarray, T: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic from value ``e``, rate ``ev``, acceleration ``ea`` (6,) at t = 0 to zero value, rate and acceleration
    at ``T`` (zero beyond): value, rate, acceleration (K, 6) at times ``t`` (K,)."""
    s = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)[:, None]
    s2, s3 = s * s, s * s * s
    s4, s5 = s3 * s, s3 * s2
    c = ((1 - 10 * s3 + 15 * s4 - 6 * s5) * e + (s - 6 * s3 + 8 * s4 - 3 * s5) * T * ev
         + (0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5) * T * T * ea)
    cd = ((-30 * s2 + 60 * s3 - 30 * s4) * e / T + (1 - 18 * s2 + 32 * s3 - 15 * s4) * ev
          + (s - 4.5 * s2 + 6 * s3 - 2.5 * s4) * T * ea)
    cdd = ((-60 * s + 180 * s2 - 120 * s3) * e / (T * T) + (-36 * s + 96 * s2 - 60 * s3) * ev / T
           + (1 - 9 * s + 18 * s2 - 10 * s3) * ea)
    return c, cd, cdd


def _q_to_twist(pose: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose with rpy rates / accelerations (K, 6) -> pose, twist (v, omega), accel (a, omega-dot) (App. B)."""
    twist, acc = qd.copy(), qdd.copy()
    twist[:, 3:6] = rot.omega_from_rpy_rates(pose[:, 3:6], qd[:, 3:6])
    acc[:, 3:6] = rot.omega_dot_from_rpy(pose[:, 3:6], qd[:, 3:6], qdd[:, 3:6])
    return pose, twist, acc


def _twist_to_q(pose: np.ndarray, twist: np.ndarray, acc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`_q_to_twist`: omega-dot = E(rpy) rpy'' + E'(rpy, rpy') rpy' solved for rpy''."""
    rpy = pose[:, 3:6]
    rd = rot.rpy_rates_from_omega(rpy, twist[:, 3:6])
    rest = acc[:, 3:6] - rot.omega_dot_from_rpy(rpy, rd, np.zeros_like(rd))
    qd = np.concatenate([twist[:, 0:3], rd], axis=1)
    qdd = np.concatenate([acc[:, 0:3], np.linalg.solve(rot.rate_matrix(rpy), rest[..., None])[..., 0]], axis=1)
    return pose.copy(), qd, qdd


def floater_to_tcp(x: np.ndarray, v: np.ndarray, a: np.ndarray, scale: float, mean_pose: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full-scale floater motion (..., 6) -> model-scale TCP pose, twist (v, omega), accel (a, omega-dot)."""
    sq = math.sqrt(scale)
    pose = np.empty_like(x)
    twist = np.empty_like(v)
    acc = np.empty_like(a)
    pose[..., 0:3] = mean_pose[0:3] + x[..., 0:3] / scale
    rpy = mean_pose[3:6] + x[..., 3:6]
    pose[..., 3:6] = rpy
    rpy_d = v[..., 3:6] * sq
    rpy_dd = a[..., 3:6] * scale
    twist[..., 0:3] = v[..., 0:3] / sq
    twist[..., 3:6] = rot.omega_from_rpy_rates(rpy, rpy_d)
    acc[..., 0:3] = a[..., 0:3]
    acc[..., 3:6] = rot.omega_dot_from_rpy(rpy, rpy_d, rpy_dd)
    return pose, twist, acc


@dataclass
class SetpointBatch:
    """What the node publishes: t_offsets (K,) after the stamp, and (K, 6) pose/twist/accel, model scale."""

    t: float                  # model time of the stamp [s]
    t_offsets: np.ndarray
    poses: np.ndarray
    twists: np.ndarray
    accels: np.ndarray
    delay: float              # compensated delay used [s]
    clamped: bool
    clamp_reason: str
    mode: str                 # running | safe_stop | stopped


class LagEstimator:
    """Loop delay between the published setpoint stream s(t) and the rig's motion m(t) ~= s(t - L).

    L minimizes the mean squared difference over a sliding window on a grid of candidate lags (resolution
    ``step``); it is only updated while the setpoint moves enough to be observable (std above ``min_std``) and when
    the best lag explains the data (relative misfit below ``max_residual``, not at the end of the search range).
    """

    def __init__(self, max_lag: float = 0.2, window: float = 4.0, step: float = 0.001, min_std: float = 1e-4,
                 max_residual: float = 0.05):
        self.max_residual = max_residual   # mean squared misfit per DoF relative to its variance
        self.max_lag = max_lag
        self.window = window
        self.step = step
        self.min_std = min_std
        self._sp: deque = deque()
        self._meas: deque = deque()
        self.lag: float | None = None
        self.residual: float = float("nan")

    def add_setpoint(self, t: float, pose: np.ndarray) -> None:
        self._sp.append((t, np.array(pose[:6], dtype=float)))
        while self._sp and self._sp[0][0] < t - self.window - self.max_lag - 1.0:
            self._sp.popleft()

    def add_measurement(self, t: float, pose: np.ndarray) -> None:
        self._meas.append((t, np.array(pose[:6], dtype=float)))
        while self._meas and self._meas[0][0] < t - self.window:
            self._meas.popleft()

    def update(self) -> float | None:
        if len(self._sp) < 10 or len(self._meas) < 10:
            return self.lag
        ts = np.array([p[0] for p in self._sp])
        ps = np.array([p[1] for p in self._sp])
        tm = np.array([p[0] for p in self._meas])
        pm = np.array([p[1] for p in self._meas])
        keep = tm >= ts[0] + self.max_lag
        tm, pm = tm[keep], pm[keep]
        if tm.size < 10:
            return self.lag
        # normalise each DoF by its spread so translations and rotations weigh alike
        spread = ps.std(axis=0)
        use = spread > self.min_std
        if not np.any(use):
            return self.lag
        lags = np.arange(0.0, self.max_lag + 1e-12, self.step)
        tq = (tm[None, :] - lags[:, None]).ravel()           # every lag at once (one interpolation per DoF)
        cost = np.zeros(lags.size)
        for d in np.nonzero(use)[0]:
            ref = np.interp(tq, ts, ps[:, d]).reshape(lags.size, tm.size)
            cost += np.mean((pm[None, :, d] - ref) ** 2, axis=1) / spread[d] ** 2
        i = int(np.argmin(cost))
        self.residual = float(cost[i] / np.count_nonzero(use))
        if self.residual > self.max_residual or i == lags.size - 1:
            return self.lag            # no delay explains the data (transient, not tracking): keep the last value
        self.lag = float(lags[i])
        return self.lag


# ----------------------------------------------------------------------------------------------- model
class SeaModel:
    """Real-time floater model and setpoint generator (module doc). Time ``t`` is model-scale seconds."""

    def __init__(self, cfg: SeaModelConfig | None = None, floater: FloaterParams | None = None,
                 workspace_check: Callable[[np.ndarray], np.ndarray] | None = None, check_every: int = 5,
                 force_check: Callable[[np.ndarray, np.ndarray, np.ndarray], float] | None = None,
                 force_check_every: int = 1):
        """``workspace_check(poses (K, 6)) -> ok (K,) bool`` is e.g. ``lambda p: robot.check(p).ok``. At start the
        clamp box ``max_offset`` is validated with it on a 3^6 grid (and shrunk until every grid pose passes);
        published points are checked every ``check_every``-th call and whenever the box clamp engaged.
        ``force_check(pose, twist, accel) -> peak slider force / drives.max_force`` of the first published point
        (every ``force_check_every``-th call) feeds the loop supervisor's force guard."""
        self.cfg = cfg or SeaModelConfig()
        c = self.cfg
        self.params = floater or load_floater(c.floater)
        # the model integrates the floater plus the emulator's stabilization damping (exact, in the linear part)
        self.model = FloaterModel(self.params.with_added_damping(c.stabilization_damping), c.dt_full,
                                  radiation=c.radiation)
        self.supervisor = LoopSupervisor(c.supervisor, self.params, c.dt_full, c.scale, c.stabilization_damping) \
            if c.supervisor.enabled else None
        self.force_check = force_check
        self.force_check_every = max(1, int(force_check_every))
        self._n_force_calls = 0
        self.last_twist = np.zeros(6)
        self.last_accel = np.zeros(6)
        self._brake: tuple | None = None       # (T_b, p0, v0, a0, c3, c4, c5, p1) of the jerk-limited stop
        self._published: tuple | None = None   # (times, pose, rpy rates, rpy accelerations) of the last running batch
        self._t_slew: float | None = None      # stamp of the last delay slew step
        self._last_stamp = 0.0                 # stamp of the last running batch (the brake starts there)
        self.aero_rate = np.zeros(6)           # d/dt of the aero input (full scale), for the prediction
        self._f_aero_prev = np.zeros(6)
        self._aero_fresh_prev = False
        fr = c.extrapolation_hz
        self._k_rate = 1.0 - math.exp(-2 * math.pi * fr * c.dt) if fr > 0 else 1.0    # low-pass of that slope
        self.workspace_check = workspace_check
        self.n = c.scale
        self._build_waves()
        self.t = 0.0
        self.steps = 0
        self.aero_model = np.zeros(6)          # latest compensated aero wrench, model scale
        self.aero_filtered = np.zeros(6)       # low-passed (model rate)
        self._aero_t0: float | None = None
        self.aero_t: float | None = None       # model time of that sample
        self.aero_stale = True
        self._init_aero_filter()
        self.delay = c.delay_fixed if c.delay_mode != "off" else 0.0
        self.delay_target: float | None = None  # where the estimators want the delay (None: self.delay is set
                                                # directly); self.delay follows it slew-limited
        self.mode = "running"
        self.diverged_reason = ""
        self._stop_t0 = 0.0
        self._stop_pose = c.mean_pose.copy()
        self.last_pose = c.mean_pose.copy()
        self.clamp_count = 0
        self.check_every = max(1, int(check_every))
        self._n_clamp_calls = 0
        self.box_scale = 1.0
        if workspace_check is not None:
            self.box_scale = self._validate_box()
        lim = c.divergence_factor * c.max_offset
        self._div_lim_full = lim * np.array([self.n, self.n, self.n, 1.0, 1.0, 1.0])

    def _validate_box(self) -> float:
        """Shrink max_offset until every pose of a 3^6 grid over the box passes the workspace check."""
        c = self.cfg
        grid = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T
        scale = 1.0
        for _ in range(30):
            ok = np.asarray(self.workspace_check(c.mean_pose + grid * (scale * c.max_offset)), dtype=bool)
            if np.all(ok):
                break
            scale *= 0.9
        else:
            raise ConfigError(f"limits.max_offset: no box about mean_pose {c.mean_pose.tolist()} passes the "
                              "workspace check; expected mean_pose inside the robot's workspace")
        if scale < 1.0:
            c.max_offset = c.max_offset * scale
        return scale

    # ------------------------------------------------------------------ waves
    def _build_waves(self) -> None:
        c = self.cfg
        self._ph_t: float | None = None
        self._ph = None
        self._ph_n = 0
        depth = self.params.water_depth
        if c.wave_kind == "none":
            self.waves = None
            self._exc_c = np.zeros((6, 0), dtype=complex)
            self._exc_w = np.zeros(0)
            return
        if c.wave_kind == "regular":
            comps = waves.regular_component(c.wave_height, c.wave_period, 0.0, depth=depth, g=self.params.g)
        else:
            gamma = c.wave_gamma or None
            comps = waves.wave_components(lambda f: waves.jonswap_spectrum(f, c.wave_hs, c.wave_tp, gamma),
                                          c.wave_f_min, c.wave_f_max, c.wave_components, seed=c.wave_seed,
                                          depth=depth, g=self.params.g)
        self.waves = comps
        x = self.params.excitation_at(comps.omega)
        self._exc_c = x * (comps.amplitude * np.exp(1j * comps.phase))
        self._exc_w = comps.omega
        self._ph_rot = np.exp(1j * self._exc_w * self.cfg.dt_full)

    def excitation(self, t_full) -> np.ndarray:
        """Full-scale wave excitation (6,) (or (..., 6)) at full-scale time(s), with the cosine ramp."""
        if self._exc_w.size == 0:
            return np.zeros(np.shape(t_full) + (6,))
        if isinstance(t_full, float):
            f = (self._exc_c @ np.exp(1j * self._exc_w * t_full)).real
            return f * _ramp(t_full, self.cfg.wave_ramp_time)
        t_full = np.asarray(t_full, dtype=float)
        e = np.exp(1j * np.multiply.outer(t_full, self._exc_w))
        f = (e @ self._exc_c.T).real
        r = waves.cosine_ramp(t_full, self.cfg.wave_ramp_time)
        return f * np.asarray(r)[..., None]

    def _excitation_step(self, t_full: float) -> np.ndarray:
        """excitation(t_full) for the sequential real-time steps: the phasors advance by one complex product per
        step (e^{i w (t + dt)} = e^{i w t} e^{i w dt}), recomputed exactly every 2000 steps or on a time jump."""
        if self._exc_w.size == 0:
            return np.zeros(6)
        dtf = self.cfg.dt_full
        if self._ph_t is not None and abs(t_full - self._ph_t - dtf) < 1e-9 * max(1.0, t_full) and self._ph_n < 2000:
            self._ph = self._ph * self._ph_rot
            self._ph_n += 1
        else:
            self._ph = np.exp(1j * self._exc_w * t_full)
            self._ph_n = 0
        self._ph_t = t_full
        return (self._exc_c @ self._ph).real * _ramp(t_full, self.cfg.wave_ramp_time)

    def elevation(self, t_full: float) -> float:
        """Wave elevation at the reference point [m, full scale] (ramped like the excitation)."""
        if self.waves is None:
            return 0.0
        return float(self.waves.elevation(t_full) * waves.cosine_ramp(t_full, self.cfg.wave_ramp_time))

    # ------------------------------------------------------------------ inputs
    def set_aero(self, wrench_model: np.ndarray, t: float | None = None) -> bool:
        """Latest compensated aerodynamic wrench (model scale, about the TCP, base frame). False if rejected."""
        w = np.asarray(wrench_model, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            return False
        self.aero_model = w
        self.aero_t = self.t if t is None else float(t)
        if self._aero_t0 is None:
            self._aero_t0 = self.aero_t          # the ramp-in starts with the first accepted sample
        self.aero_stale = False
        return True

    def aero_full(self, t: float | None = None) -> np.ndarray:
        """Full-scale aero wrench entering the model now (gain, ramp-in, timeout applied)."""
        c = self.cfg
        t = self.t if t is None else t
        if not c.aero_enabled or self.aero_t is None or t - self.aero_t > c.aero_timeout:
            self.aero_stale = self.aero_t is None or t - self.aero_t > c.aero_timeout
            return np.zeros(6)
        g = c.aero_gain * _ramp(float(t) - (self._aero_t0 or 0.0), c.aero_ramp_time)
        w = self.aero_filtered if self._filt is not None and self._fy_init else self.aero_model
        out = np.empty(6)
        out[0:3] = w[0:3] * (g * self.n ** 3)
        out[3:6] = w[3:6] * (g * self.n ** 4)
        return out

    def _init_aero_filter(self) -> None:
        """2nd-order Butterworth low-pass (bilinear transform, prewarped) run at the model rate on the aero input.

        Why: the rig's payload inertia exceeds the Froude-scaled floater's in pitch (``inertial_loop_gain``), so any
        compensation error of the angular acceleration is fed back with a gain > 1 through the algebraic path
        force -> model acceleration -> setpoint acceleration -> balance; the filter bounds that loop gain at high
        frequency. Its low-frequency group delay sqrt(2) / (2 pi f_c) is added to the compensated delay.
        """
        fc = self.cfg.filter_cutoffs()
        self._filt = None
        self.filter_delay = 0.0
        if not np.any(fc > 0):
            return
        fs = self.cfg.rate
        if np.any(fc >= 0.45 * fs):
            raise ConfigError(f"aero.filter_hz: expected numbers < 0.45 x rate = {0.45 * fs:g} Hz, got "
                              f"{fc.tolist() if np.ptp(fc) else float(fc[0])}")
        self._filt = butterworth2(fc, fs)
        self._fx = np.zeros((2, 6))    # past inputs
        self._fy = np.zeros((2, 6))    # past outputs
        self._fy_init = False
        self.filter_delay = self.cfg.filter_delay

    def _filter_aero(self, u: np.ndarray) -> np.ndarray:
        if self._filt is None:
            return u
        if not self._fy_init:          # start at steady state on the first sample (no start transient)
            self._fx[:] = u
            self._fy[:] = u
            self._fy_init = True
        b0, b1, b2, a1, a2 = self._filt
        y = b0 * u + b1 * self._fx[0] + b2 * self._fx[1] - a1 * self._fy[0] - a2 * self._fy[1]
        self._fx[1] = self._fx[0]
        self._fx[0] = u
        self._fy[1] = self._fy[0]
        self._fy[0] = y
        return y

    # ------------------------------------------------------------------ stepping
    @property
    def t_full(self) -> float:
        return waves.froude_scale(self.t, "time", self.n, inverse=True)

    def step(self) -> None:
        """Advance the model one fixed step (real-time model time += dt)."""
        if self.mode != "running":
            self.t += self.cfg.dt
            self.steps += 1
            return
        dtf = self.cfg.dt_full
        if self._filt is not None and self.aero_t is not None:
            self.aero_filtered = self._filter_aero(self.aero_model)
        f_aero = self.aero_full()
        # slope of the (low-passed) aero input for the prediction's first-order extrapolation (0 across a gap)
        fresh = not self.aero_stale and self._filt is not None
        raw = (f_aero - self._f_aero_prev) / dtf if fresh and self._aero_fresh_prev else np.zeros(6)
        self.aero_rate = self.aero_rate + self._k_rate * (raw - self.aero_rate) if fresh else np.zeros(6)
        self._f_aero_prev = f_aero
        self._aero_fresh_prev = fresh
        sup = self.supervisor
        v0 = self.model.state[6:12].copy()
        f = self._excitation_step(float(self.t_full + 0.5 * dtf)) + f_aero
        if sup is not None:
            f = f + sup.damping_force(v0)
        self.model.step(f)
        self.t += self.cfg.dt
        self.steps += 1
        if sup is not None:
            v1 = self.model.state[6:12]
            sup.observe(v1, (v1 - v0) / dtf, f_aero, armed=self._supervisor_armed())
            if sup.stop_reason:
                self._safe_stop(sup.stop_reason)
        self._check_divergence()

    def _supervisor_armed(self) -> bool:
        """The energy watch decides once the waves and the aero input are ramped in and settled."""
        c = self.cfg
        settle = c.supervisor.settle_time
        if self.t_full < c.wave_ramp_time or self.t < waves.froude_scale(c.wave_ramp_time, "time", self.n) + settle:
            return False
        if self._aero_t0 is not None and self.t < self._aero_t0 + c.aero_ramp_time + settle:
            return False
        return True

    def advance_to(self, t: float, max_steps: int = 1000) -> int:
        """Step until model time reaches ``t`` (at most ``max_steps``); returns the number of steps taken."""
        n = 0
        while self.t + 0.5 * self.cfg.dt <= t and n < max_steps:
            self.step()
            n += 1
        return n

    def _check_divergence(self) -> None:
        st = self.model.state
        if not math.isfinite(float(st.sum())):
            self._safe_stop("model state is not finite")
            return
        x = st[0:6]
        if not bool((np.abs(x) <= self._div_lim_full).all()):
            i = int(np.argmax(np.abs(x) / self._div_lim_full))
            off = x[i] / (self.n if i < 3 else 1.0)
            lim = self.cfg.divergence_factor * self.cfg.max_offset[i]
            self._safe_stop(f"model diverged: DoF {i} offset {off:.4g} beyond {lim:.4g} "
                            f"(divergence_factor x limits.max_offset)")

    def _safe_stop(self, reason: str) -> None:
        """Stop feeding motion: a jerk-limited brake from the last published state (pose, twist, accel of the first
        point, which the rig is executing) to rest, a hold, then a quintic ramp to the mean pose."""
        if self.mode == "running":
            self.mode = "safe_stop"
            self.diverged_reason = reason
            self._stop_t0 = self._last_stamp
            self._brake = self._plan_brake(self.last_pose, self.last_twist, self.last_accel)
            self._stop_pose = self._brake[7].copy()

    def _plan_brake(self, p0: np.ndarray, v0: np.ndarray, a0: np.ndarray) -> tuple:
        """Quintic per DoF from (p0, v0, a0) to rest at p1 = p0 + v0 T / 2 + a0 T^2 / 12 (the end the motion
        reaches without reversing). T: the shortest of safe_stop_brake x 1.25^k (at most 4 x safe_stop_brake) whose
        jerk stays within stop_jerk and acceleration within stop_accel; the one with the least excess otherwise
        (a stop is never stretched into a long excursion). The start acceleration is limited to stop_accel (a
        diverging model's), p1 kept inside the clamp box. Twist/accel are taken as the pose's derivatives (small
        angles)."""
        c = self.cfg
        jlim = np.array([c.stop_jerk[0]] * 3 + [c.stop_jerk[1]] * 3)
        alim = np.array([c.stop_accel[0]] * 3 + [c.stop_accel[1]] * 3)
        v0 = np.where(np.isfinite(v0), v0, 0.0)
        a0 = np.clip(np.where(np.isfinite(a0), a0, 0.0), -alim, alim)
        lo, hi = c.mean_pose - c.max_offset, c.mean_pose + c.max_offset
        best = None
        tb = c.safe_stop_brake
        s01 = np.linspace(0.0, 1.0, 41)[:, None]
        while tb <= 4.0 * c.safe_stop_brake * (1 + 1e-9):
            p1 = np.clip(p0 + v0 * tb / 2 + a0 * tb * tb / 12, np.minimum(lo, p0), np.maximum(hi, p0))
            d = p1 - p0
            c3 = (20 * d - 12 * v0 * tb - 3 * a0 * tb ** 2) / (2 * tb ** 3)
            c4 = (-30 * d + 16 * v0 * tb + 3 * a0 * tb ** 2) / (2 * tb ** 4)
            c5 = (12 * d - 6 * v0 * tb - a0 * tb ** 2) / (2 * tb ** 5)
            t = s01 * tb
            jerk = 6 * c3 + 24 * c4 * t + 60 * c5 * t * t
            acc = a0 + 6 * c3 * t + 12 * c4 * t ** 2 + 20 * c5 * t ** 3
            excess = max(float(np.max(np.abs(jerk) / jlim)), float(np.max(np.abs(acc) / alim)))
            cand = (tb, p0.copy(), v0.copy(), a0.copy(), c3, c4, c5, p1)
            if best is None or excess < best[0]:
                best = (excess, cand)
            if excess <= 1.0 + 1e-9:
                return cand
            tb *= 1.25
        return best[1]

    def trigger_safe_stop(self, reason: str) -> None:
        """External request (e.g. the node lost its inputs for good)."""
        self._safe_stop(reason)

    def reset(self) -> None:
        """Back to rest at the mean pose, waves restarted with their ramp (after a safe stop)."""
        self.model.reset()
        self.t = 0.0
        self.mode = "running"
        self.diverged_reason = ""
        self.last_pose = self.cfg.mean_pose.copy()
        self.last_twist = np.zeros(6)
        self.last_accel = np.zeros(6)
        self._brake = None
        self._published = None
        self._t_slew = None
        self._last_stamp = 0.0
        self.aero_t = None
        self._aero_t0 = None
        self._init_aero_filter()
        if self.supervisor is not None:
            self.supervisor.reset()

    # ------------------------------------------------------------------ outputs
    def floater_accel(self, state: np.ndarray, t_model: float) -> np.ndarray:
        tf = float(waves.froude_scale(float(t_model), "time", self.n, inverse=True))
        return self.model.acceleration(state, self.excitation(tf) + self.aero_full(t_model))

    def predict_states(self, times: np.ndarray) -> np.ndarray:
        """Floater states at future model times ``times`` (>= self.t), aero held, waves known (linear interp)."""
        times = np.asarray(times, dtype=float)
        dt = self.cfg.dt
        dtf = self.cfg.dt_full
        n_max = int(math.ceil((float(times.max()) - self.t) / dt - 1e-9)) if times.size else 0
        states = [self.model.state]
        st = self.model.state
        aero = self.aero_full()
        tf0 = self.t_full
        if n_max > 0:
            tk = (np.arange(n_max) + 0.5) * dtf
            exc = self.excitation(tf0 + tk) + aero
            if self.cfg.aero_extrapolation:
                exc = exc + np.outer(tk, self.aero_rate)
            damped = self.supervisor is not None and bool(np.any(self.supervisor.zeta_sup))
            for k in range(n_max):
                st = self.model.step_state(st, exc[k] + self.supervisor.damping_force(st[6:12]) if damped else exc[k])
                states.append(st)
        states = np.array(states)
        s = np.clip((times - self.t) / dt, 0.0, len(states) - 1)
        i0 = np.minimum(np.floor(s).astype(int), len(states) - 1)
        i1 = np.minimum(i0 + 1, len(states) - 1)
        w = (s - i0)[:, None]
        return states[i0] * (1 - w) + states[i1] * w

    def tcp_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Model-scale TCP pose/twist/accel (K, 6) at future model times (unclamped)."""
        return self._tcp(times, q_space=False)

    def tcp_q_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Model-scale TCP pose (K, 6) and its time derivatives (rpy rates / accelerations for the rotations)."""
        return self._tcp(times, q_space=True)

    def _tcp(self, times: np.ndarray, q_space: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        states = self.predict_states(times)
        tf = waves.froude_scale(np.asarray(times, dtype=float), "time", self.n, inverse=True)
        force = self.excitation(tf) + self.aero_full()
        if self.cfg.aero_extrapolation:
            force = force + np.outer(np.asarray(tf) - self.t_full, self.aero_rate)
        m = self.model
        v = states[:, 6:12]
        if self.supervisor is not None and np.any(self.supervisor.zeta_sup):
            force = force + self.supervisor.damping_force(v)
        if np.any(m.p.damping_quadratic != 0):
            force = force - m.p.damping_quadratic * v * np.abs(v)
        acc = states @ m.f_cont[6:12].T + force @ m.m_inv.T
        if q_space:
            sq = math.sqrt(self.n)
            x, v = states[:, 0:6], states[:, 6:12]
            pose = np.empty_like(x)
            pose[:, 0:3] = self.cfg.mean_pose[0:3] + x[:, 0:3] / self.n
            pose[:, 3:6] = self.cfg.mean_pose[3:6] + x[:, 3:6]
            qd = np.concatenate([v[:, 0:3] / sq, v[:, 3:6] * sq], axis=1)
            qdd = np.concatenate([acc[:, 0:3], acc[:, 3:6] * self.n], axis=1)
            return pose, qd, qdd
        return floater_to_tcp(states[:, 0:6], states[:, 6:12], acc, self.n, self.cfg.mean_pose)

    def _slew_delay(self, t_ref: float) -> None:
        """Move the prediction delay towards ``delay_target`` at most ``delay_slew`` per second of stamps: the
        prediction samples the model at t + D, so a step dD is a step v dD of the published pose (measured: the first
        estimate moved D by 54 ms, a 185 urad pitch step)."""
        c = self.cfg
        target = self.delay_target
        if target is not None:
            if c.delay_slew <= 0:
                self.delay = target
            elif self._t_slew is not None:
                step = c.delay_slew * max(t_ref - self._t_slew, 0.0)
                self.delay += min(max(target - self.delay, -step), step)
        self._t_slew = t_ref

    def setpoints(self, t_ref: float | None = None) -> SetpointBatch:
        """The trajectory to publish now: points at t_ref + delay + t_offsets, clamped; or the safe-stop ramp.

        ``t_ref`` (>= the model time, default the model time) is the stamp time: a node whose tick runs late predicts
        from the model state to the wall clock, so that the message is never older than its stamp says."""
        c = self.cfg
        t_ref = self.t if t_ref is None else max(float(t_ref), self.t)
        k = max(1, c.points)
        offs = np.linspace(0.0, c.horizon, k) if k > 1 else np.zeros(1)
        self._slew_delay(t_ref)
        delay = 0.0 if c.delay_mode == "off" else min(max(self.delay, 0.0), c.delay_max)
        if self.mode != "running":
            self._published = None
            poses, twists, accels = self._stop_ramp(t_ref + offs)
            self.last_pose = poses[0].copy()
            return SetpointBatch(t_ref, offs, poses, twists, accels, delay, False, "", self.mode)
        if c.blend_time > 0 and k > 1 and c.horizon > 0:     # (a one-point message cannot blend: no decay in it)
            poses, twists, accels = self._blended(t_ref, offs, delay)
        else:
            poses, twists, accels = self.tcp_at(t_ref + delay + offs)
        clamped, reason = self._clamp(poses, twists, accels)
        if clamped:
            self.clamp_count += 1
        self.last_pose = poses[0].copy()
        self.last_twist = twists[0].copy()
        self.last_accel = accels[0].copy()
        self._last_stamp = t_ref
        if c.blend_time > 0 and k > 1 and c.horizon > 0 and clamped:
            self._published = (t_ref + offs, *_twist_to_q(poses, twists, accels))
        if self.force_check is not None and self.supervisor is not None:
            self._n_force_calls += 1
            if self._n_force_calls % self.force_check_every == 0:
                self.supervisor.observe_forces(float(self.force_check(poses[0], twists[0], accels[0])))
                if self.supervisor.stop_reason:
                    self._safe_stop(self.supervisor.stop_reason)
        return SetpointBatch(t_ref, offs, poses, twists, accels, delay, clamped, reason, "running")

    def _blended(self, t_ref: float, offs: np.ndarray, delay: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The prediction, continuous with the previously published trajectory (docs/sea_model.md "Continuity").

        Each message is a fresh prediction (the model ``delay`` ahead, the aero input held). When the aero input has
        changed by dF since the last message, the two predictions differ at the same time by dF/M (D^2/2, D, 1) in
        pose, velocity and acceleration. The controller reproduces the sampled positions exactly, so that step
        becomes an acceleration impulse of the rig (measured in the multi-process loop: a 185 urad pitch step gave
        12 rad/s^2 for one cycle), which the balance measures and the 50 Hz command stream does not resolve: a
        feedback the linear analysis (rig acceleration = the prediction's) does not have.

        Here the message starts at ``t_ref`` exactly where the previous one says the rig is (pose, rate and
        acceleration, in rpy space) and a quintic correction (zero value, rate and acceleration at ``blend_time``)
        blends into the prediction. Successive messages chain: the correction of the innovation behaves like a
        third-order low-pass with its poles at about 4 / ``blend_time`` rad/s; the slow motion is the prediction.
        """
        pose, qd, qdd = self.tcp_q_at(t_ref + delay + offs)
        prev = self._continuation(t_ref)
        if prev is not None:
            e = (prev[0] - pose[0], prev[1] - qd[0], prev[2] - qdd[0])
            cc, cd, cdd = _decay5(offs, *e, self.cfg.blend_time)
            pose, qd, qdd = pose + cc, qd + cd, qdd + cdd
        self._published = (t_ref + offs, pose.copy(), qd, qdd)     # replaced below if the clamp changes it
        return _q_to_twist(pose, qd, qdd)

    def _continuation(self, t_ref: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Pose, rpy rates and rpy accelerations (6,) of the last published running trajectory at ``t_ref``, as the
        controller samples it: inside its points the quintic Hermite, beyond them a Taylor extrapolation of at most
        the controller's 50 ms (``supervisor.max_extrapolation``); None without one (first message, after a stop)."""
        pub = self._published
        if pub is None:
            return None
        tp, pose, qd, qdd = pub
        if t_ref <= tp[-1] + 1e-12:
            p, v, a = _hermite5(np.array([max(t_ref, tp[0])]), tp, pose, qd, qdd)
            return p[0], v[0], a[0]
        h = t_ref - tp[-1]
        if h > 0.05:
            return None
        return pose[-1] + qd[-1] * h + 0.5 * qdd[-1] * h * h, qd[-1] + qdd[-1] * h, qdd[-1].copy()

    def _stop_ramp(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The safe-stop stream at stamp times: brake (jerk-limited), hold, quintic ramp to the mean pose."""
        c = self.cfg
        tau = np.asarray(times, dtype=float) - self._stop_t0
        tb = 0.0
        poses = np.empty((tau.size, 6))
        twists = np.zeros((tau.size, 6))
        accels = np.zeros((tau.size, 6))
        if self._brake is not None:
            tb, p0, v0, a0, c3, c4, c5, _ = self._brake
            b = tau < tb
            if np.any(b):
                t = np.clip(tau[b], 0.0, None)[:, None]
                poses[b] = p0 + v0 * t + a0 * t ** 2 / 2 + c3 * t ** 3 + c4 * t ** 4 + c5 * t ** 5
                twists[b] = v0 + a0 * t + 3 * c3 * t ** 2 + 4 * c4 * t ** 3 + 5 * c5 * t ** 4
                accels[b] = a0 + 6 * c3 * t + 12 * c4 * t ** 2 + 20 * c5 * t ** 3
        r = tau >= tb
        if np.any(r):
            s, sd, sdd = smoothstep5((tau[r] - tb - c.safe_stop_hold) / c.safe_stop_time)
            d = c.mean_pose - self._stop_pose
            poses[r] = self._stop_pose + np.outer(s, d)
            twists[r] = np.outer(sd / c.safe_stop_time, d)
            accels[r] = np.outer(sdd / c.safe_stop_time ** 2, d)
        if np.all(tau >= tb + c.safe_stop_hold + c.safe_stop_time):
            self.mode = "stopped"
        return poses, twists, accels

    def _clamp(self, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray) -> tuple[bool, str]:
        c = self.cfg
        mean = c.mean_pose
        lim = c.max_offset
        off = poses - mean
        over = np.abs(off) > lim
        reasons = []
        if np.any(over):
            off = np.clip(off, -lim, lim)
            poses[:] = mean + off
            twists[over] = 0.0
            accels[over] = 0.0
            names = [n for n, o in zip(("x", "y", "z", "roll", "pitch", "yaw"), np.any(over, axis=0)) if o]
            reasons.append("limits.max_offset (" + ",".join(names) + ")")
        self._n_clamp_calls += 1
        if self.workspace_check is not None and (np.any(over) or self._n_clamp_calls % self.check_every == 0):
            ok = np.asarray(self.workspace_check(poses), dtype=bool).reshape(-1)
            bad = np.nonzero(~ok)[0]
            if bad.size:
                # batched bisection towards the mean pose for the failing points
                lo = np.zeros(bad.size)
                hi = np.ones(bad.size)
                d = poses[bad] - mean
                for _ in range(12):
                    mid = 0.5 * (lo + hi)
                    good = np.asarray(self.workspace_check(mean + mid[:, None] * d), dtype=bool).reshape(-1)
                    lo = np.where(good, mid, lo)
                    hi = np.where(good, hi, mid)
                poses[bad] = mean + lo[:, None] * d
                twists[bad] = 0.0
                accels[bad] = 0.0
                reasons.append("robot workspace (robot.check)")
        return bool(reasons), "; ".join(reasons)

    # ------------------------------------------------------------------ diagnostics
    def status(self) -> dict[str, str]:
        x = self.model.x
        return {
            "mode": self.mode, "reason": self.diverged_reason, "model_time": f"{self.t:.3f}",
            "steps": str(self.steps), "delay_compensation": f"{self.delay:.4f}",
            "aero_stale": str(self.aero_stale), "clamp_count": str(self.clamp_count),
            "surge_m_full": f"{x[0]:.4g}", "heave_m_full": f"{x[2]:.4g}", "pitch_deg": f"{math.degrees(x[4]):.4g}",
            "roll_deg": f"{math.degrees(x[3]):.4g}",
            "stabilization_damping_pct": " ".join(f"{100 * z:.2f}" for z in self.cfg.stabilization_damping),
            **(self.supervisor.status() if self.supervisor is not None else {"supervisor_state": "off"}),
        }
