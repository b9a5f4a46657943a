"""The sea model's parameters (``config/sea_model.yaml``, ``sea_model.ros__parameters``): :class:`SeaModelConfig`,
validated on load with errors naming the key, and the loaders (no ROS)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section

from . import waves
from .loop_supervisor import SupervisorConfig

__all__ = ["SeaModelConfig", "load_sea_params", "load_sea_config"]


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


def fit_offset_box(cfg: SeaModelConfig, workspace_check: Callable[[np.ndarray], np.ndarray]) -> float:
    """Shrink ``cfg.max_offset`` (in place) until every pose of a 3^6 grid over the clamp box about ``mean_pose``
    passes ``workspace_check(poses (K, 6)) -> ok (K,)``; returns the factor applied."""
    grid = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * 6, indexing="ij")).reshape(6, -1).T
    scale = 1.0
    for _ in range(30):
        ok = np.asarray(workspace_check(cfg.mean_pose + grid * (scale * cfg.max_offset)), dtype=bool)
        if np.all(ok):
            break
        scale *= 0.9
    else:
        raise ConfigError(f"limits.max_offset: no box about mean_pose {cfg.mean_pose.tolist()} passes the "
                          "workspace check; expected mean_pose inside the robot's workspace")
    if scale < 1.0:
        cfg.max_offset = cfg.max_offset * scale
    return scale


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
