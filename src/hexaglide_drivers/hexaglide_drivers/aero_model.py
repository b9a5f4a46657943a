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
        self._axis = tuple(float(x) for x in self.rotor_axis)
        self._hub = tuple(float(x) for x in self.hub_position)
        self._wind_dir = tuple(float(x) for x in self.wind_direction)
        self._half_rho_a_ct = 0.5 * self.air_density * self.disk_area * self.thrust_coefficient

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

    def _eval(self, pose: np.ndarray, twist: np.ndarray, t: float) -> tuple[float, tuple, tuple]:
        # scalar float arithmetic: this runs inside the mock plant's integration loop (numpy call overhead of
        # np.cross / small arrays is ~50x the arithmetic here)
        if pose.shape != (6,) or twist.shape != (6,):
            raise ValueError(f"RotorThrustModel: expected pose (6,) and twist (6,), got {pose.shape}, {twist.shape}")
        r = _rpy_tuple(float(pose[3]), float(pose[4]), float(pose[5]))
        ax, ay, az = self._axis
        hx, hy, hz = self._hub
        n = (r[0] * ax + r[1] * ay + r[2] * az, r[3] * ax + r[4] * ay + r[5] * az, r[6] * ax + r[7] * ay + r[8] * az)
        rh = (r[0] * hx + r[1] * hy + r[2] * hz, r[3] * hx + r[4] * hy + r[5] * hz, r[6] * hx + r[7] * hy + r[8] * hz)
        vx, vy, vz, wx, wy, wz = (float(v) for v in twist)
        vh = (vx + wy * rh[2] - wz * rh[1], vy + wz * rh[0] - wx * rh[2], vz + wx * rh[1] - wy * rh[0])
        ex, ey, ez = self._wind_dir
        u_rel = self.wind(t) * (ex * n[0] + ey * n[1] + ez * n[2]) - (vh[0] * n[0] + vh[1] * n[1] + vh[2] * n[2])
        thrust = self._half_rho_a_ct * u_rel * abs(u_rel)
        return thrust, n, rh

    def wrench(self, pose, twist, t: float = 0.0) -> np.ndarray:
        """(6,) aerodynamic wrench [N, N m] about the TCP, base frame, applied to the platform."""
        thrust, n, rh = self._eval(np.asarray(pose, float), np.asarray(twist, float), t)
        fx, fy, fz = thrust * n[0], thrust * n[1], thrust * n[2]
        out = np.array([fx, fy, fz, rh[1] * fz - rh[2] * fy, rh[2] * fx - rh[0] * fz, rh[0] * fy - rh[1] * fx])
        if not np.all(np.isfinite(out)):
            raise ValueError(f"RotorThrustModel: non-finite wrench for pose {pose} twist {twist}")
        return out


def _rpy_tuple(a: float, b: float, g: float) -> tuple:
    """Row-major R = Rz(g) Ry(b) Rx(a) as a 9-tuple."""
    ca, cb, cg = math.cos(a), math.cos(b), math.cos(g)
    sa, sb, sg = math.sin(a), math.sin(b), math.sin(g)
    return (cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa,
            sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa,
            -sb, cb * sa, cb * ca)
