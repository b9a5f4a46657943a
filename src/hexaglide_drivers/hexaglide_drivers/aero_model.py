"""Rotor thrust model of the wind-tunnel payload, model scale, plain numpy (docs/CONTRACTS.md "Rotor thrust model").

Actuator-disk thrust along the rotor axis at the hub, from the wind speed relative to the moving hub::

    u_rel = U (e_wind . n) - v_hub . n,    T = 0.5 rho A C_T u_rel |u_rel|,    F = T n,    M = r_hub x F

with n = R e_axis (rotor axis in the base frame, R = Rz Ry Rx of the platform), r_hub = R p_hub (hub from the TCP),
v_hub = v + omega x r_hub. A platform moving downwind lowers the relative wind and the thrust, so the platform
motion sees aerodynamic damping ``dT/dv = -rho A C_T U`` (for u_rel > 0). An optional gust modulation
``U(t) = U0 (1 + gust_amplitude sin(2 pi gust_frequency t))`` makes the load time-varying for tests.

The wrench is about the TCP, in the base frame, applied *to the platform* by the environment (the payload passes it
through the balance), so the mock drives add it to the plant and the mock balance measures it.

The hub position and rotor axis default to the robot config's payload entry named ``rotor`` (config/hexaglide.yaml:
disk centre [-0.1, 0, 1.7] m on the TCP, axis x) when present; parameters override it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

__all__ = ["RotorThrustModel", "rotor_geometry_from_robot_config"]


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    ca, cb, cg = np.cos(rpy)
    sa, sb, sg = np.sin(rpy)
    return np.array([[cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
                     [sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa],
                     [-sb, cb * sa, cb * ca]])


def rotor_geometry_from_robot_config(name: str = "hexaglide.yaml") -> dict[str, Any] | None:
    """Hub position, axis and disk radius of the payload entry ``rotor`` of the robot config, or None."""
    try:
        from hexaglide_kinematics.configio import load_yaml
        data, _ = load_yaml(name)
    except Exception:  # no config available (e.g. an installed mock without the kinematics package)
        return None
    for item in (data.get("masses", {}) or {}).get("payload", []) or []:
        if isinstance(item, dict) and item.get("name") == "rotor":
            axis = {"x": [1.0, 0.0, 0.0], "y": [0.0, 1.0, 0.0], "z": [0.0, 0.0, 1.0]}.get(item.get("axis", "x"))
            return {"hub_position": [float(v) for v in item.get("center", [0.0, 0.0, 1.7])],
                    "rotor_axis": axis or [1.0, 0.0, 0.0], "rotor_radius": float(item.get("radius", 1.0))}
    return None


@dataclass
class RotorThrustModel:
    """Actuator-disk thrust; all parameters model scale SI."""

    air_density: float = 1.2                                   # [kg/m^3]
    rotor_radius: float = 1.0                                  # [m] (Table 4-5 disk radius)
    thrust_coefficient: float = 0.75                           # C_T [-] (near-rated actuator disk)
    wind_speed: float = 1.316                                  # U0 [m/s]: 11.4 m/s rated wind Froude-scaled 1:75
    wind_direction: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    hub_position: np.ndarray = field(default_factory=lambda: np.array([-0.1, 0.0, 1.7]))   # from the TCP, platform frame
    rotor_axis: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))     # platform frame
    gust_amplitude: float = 0.0                                # relative
    gust_frequency: float = 0.0                                # [Hz]
    ramp_time: float = 0.0                                     # [s] cosine ramp of the wind from 0 at t = 0

    def __post_init__(self) -> None:
        for name in ("air_density", "rotor_radius", "thrust_coefficient"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"RotorThrustModel: {name}: expected a finite number > 0, got {v!r}")
        for name in ("wind_speed", "gust_amplitude", "gust_frequency", "ramp_time"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"RotorThrustModel: {name}: expected a finite number >= 0, got {v!r}")
        for name in ("wind_direction", "hub_position", "rotor_axis"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"RotorThrustModel: {name}: expected 3 finite numbers, got {getattr(self, name)!r}")
            if name != "hub_position":
                n = float(np.linalg.norm(v))
                if n < 1e-9:
                    raise ValueError(f"RotorThrustModel: {name}: expected a non-zero vector, got {v.tolist()}")
                v = v / n
            setattr(self, name, v)

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None = None, robot_config: str | None = "hexaglide.yaml"
                    ) -> "RotorThrustModel":
        """Build from a parameter dict (keys = field names); unknown keys raise. Geometry not given is taken from
        the robot config's ``rotor`` payload entry when available."""
        params = dict(params or {})
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(params) - known)
        if unknown:
            raise ValueError(f"RotorThrustModel: unknown parameter(s) {unknown}; expected a subset of {sorted(known)}")
        geo = rotor_geometry_from_robot_config(robot_config) if robot_config else None
        if geo:
            for k, v in geo.items():
                params.setdefault(k, v)
        return cls(**params)

    @property
    def disk_area(self) -> float:
        return math.pi * self.rotor_radius ** 2

    def wind(self, t: float) -> float:
        """Free-stream speed U(t) [m/s]."""
        u = self.wind_speed * (1.0 + self.gust_amplitude * math.sin(2.0 * math.pi * self.gust_frequency * t))
        if self.ramp_time > 0 and t < self.ramp_time:
            u *= 0.5 * (1.0 - math.cos(math.pi * max(t, 0.0) / self.ramp_time))
        return u

    def thrust(self, pose, twist, t: float = 0.0) -> float:
        """Thrust magnitude T [N] (signed along the rotor axis)."""
        return self._eval(np.asarray(pose, float), np.asarray(twist, float), t)[0]

    def damping_coefficient(self, t: float = 0.0) -> float:
        """Linearized aerodynamic damping dT/dv_hub = -rho A C_T U [N s/m] (u_rel > 0)."""
        return -self.air_density * self.disk_area * self.thrust_coefficient * self.wind(t)

    def _eval(self, pose: np.ndarray, twist: np.ndarray, t: float) -> tuple[float, np.ndarray, np.ndarray]:
        if pose.shape != (6,) or twist.shape != (6,):
            raise ValueError(f"RotorThrustModel: expected pose (6,) and twist (6,), got {pose.shape}, {twist.shape}")
        r = _rpy_matrix(pose[3:6])
        n = r @ self.rotor_axis
        r_hub = r @ self.hub_position
        v_hub = twist[0:3] + np.cross(twist[3:6], r_hub)
        u_rel = self.wind(t) * float(self.wind_direction @ n) - float(v_hub @ n)
        thrust = 0.5 * self.air_density * self.disk_area * self.thrust_coefficient * u_rel * abs(u_rel)
        return thrust, n, r_hub

    def wrench(self, pose, twist, t: float = 0.0) -> np.ndarray:
        """(6,) aerodynamic wrench [N, N m] about the TCP, base frame, applied to the platform."""
        thrust, n, r_hub = self._eval(np.asarray(pose, float), np.asarray(twist, float), t)
        f = thrust * n
        out = np.empty(6)
        out[0:3] = f
        out[3:6] = np.cross(r_hub, f)
        if not np.all(np.isfinite(out)):
            raise ValueError(f"RotorThrustModel: non-finite wrench for pose {pose} twist {twist}")
        return out
