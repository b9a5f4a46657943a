"""The controller's parameters (``controller.ros__parameters`` of config/controller.yaml): one dataclass whose
defaults are the single source of the defaults (the ROS parameter specs of controller_params.py derive from it),
validated on load with errors that name the key."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section, load_yaml

from .setpoints import FEEDFORWARD_MODES
from .slider_trajectory import SliderLimits
from .supervisor import SupervisorConfig

N = 6


@dataclass(frozen=True)
class ControllerConfig:
    """Parameters of the controller (``controller.ros__parameters`` in config/controller.yaml)."""

    robot_config: str = "hexaglide.yaml"
    include_payload: bool = True
    feedforward: str = "full"
    velocity_feedforward: bool = True
    command_lead: float = 0.0035        # setpoint sampled this far ahead: the known command loop delay [s]
    feedback_delay: float = 0.004       # age of the slider feedback relative to the cycle start [s]
    soft_start_scale: float = 0.1       # fraction of the a/j limits used by soft start and resume
    soft_start_velocity_scale: float = 0.3  # fraction of the velocity limit for the soft start's offset (it rides on
                                        # the moving setpoint: their sum must stay within the full limits)
    park_scale: float = 0.1
    park_pose: tuple = ()               # () = robot home pose
    synchronization: str = "time"
    limit_scale: float = 1.0            # commanded v/a/j limits = limit_scale x hexaglide.yaml limits
    velocity_limit: tuple = ()          # optional per-slider overrides (6 values) [m/s, m/s^2, m/s^3]
    acceleration_limit: tuple = ()
    jerk_limit: tuple = ()
    belt_stiffness: float = 0.0         # [N/m] belt compliance compensation (0 = off)
    feedforward_midpoint: bool = True   # velocity/force offsets at the middle of the interpolated SYNC period
    transition_dynamics_every: int = 1  # off the setpoint: FK + inverse dynamics every N cycles (held between)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)

    @classmethod
    def from_dict(cls, data: dict, where: str = "controller.yaml") -> "ControllerConfig":
        sec = Section(data, where, "controller.ros__parameters")
        d = cls()                                   # the defaults: the dataclass is their one source

        def vec(key: str) -> tuple:
            if not sec.has(key) or sec.raw(key) in (None, [], ()):
                return ()
            v = sec.vector(key, N)
            if min(v) <= 0.0:
                raise sec.fail(key, "6 numbers > 0", v)
            return tuple(v)

        park = () if not sec.has("park_pose") or sec.raw("park_pose") in (None, [], ()) else tuple(
            sec.vector("park_pose", N))
        return cls(
            robot_config=sec.string("robot_config", d.robot_config),
            include_payload=sec.boolean("include_payload", d.include_payload),
            feedforward=sec.string("feedforward", d.feedforward, choices=FEEDFORWARD_MODES),
            velocity_feedforward=sec.boolean("velocity_feedforward", d.velocity_feedforward),
            command_lead=sec.number("command_lead", d.command_lead, min=0.0, max=0.5),
            feedback_delay=sec.number("feedback_delay", d.feedback_delay, min=0.0, max=0.5),
            soft_start_scale=sec.number("soft_start_scale", d.soft_start_scale, min=0.01, max=1.0),
            soft_start_velocity_scale=sec.number("soft_start_velocity_scale", d.soft_start_velocity_scale, min=0.01,
                                                 max=1.0),
            park_scale=sec.number("park_scale", d.park_scale, min=0.01, max=1.0),
            park_pose=park,
            synchronization=sec.string("synchronization", d.synchronization, choices=("time", "phase", "none")),
            limit_scale=sec.number("limit_scale", d.limit_scale, min=0.01, max=1.0),
            velocity_limit=vec("velocity_limit"),
            acceleration_limit=vec("acceleration_limit"),
            jerk_limit=vec("jerk_limit"),
            belt_stiffness=sec.number("belt_stiffness", d.belt_stiffness, min=0.0),
            feedforward_midpoint=sec.boolean("feedforward_midpoint", d.feedforward_midpoint),
            transition_dynamics_every=sec.integer("transition_dynamics_every", d.transition_dynamics_every,
                                                  min=1, max=100),
            supervisor=SupervisorConfig.from_section(sec.section("supervisor", {})),
        )

    def slider_limits(self, robot: Any) -> SliderLimits:
        """Commanded limits: hexaglide.yaml limits x limit_scale, or the per-slider overrides (never above)."""
        out = []
        for over, base, name in ((self.velocity_limit, robot.v_max, "velocity_limit"),
                                 (self.acceleration_limit, robot.a_max, "acceleration_limit"),
                                 (self.jerk_limit, robot.j_max, "jerk_limit")):
            base = np.asarray(base, dtype=float) * self.limit_scale
            if over:
                o = np.asarray(over, dtype=float)
                if np.any(o > np.asarray(base) / self.limit_scale + 1e-12):
                    raise ConfigError(f"controller.yaml: controller.ros__parameters.{name}: expected values <= the "
                                      f"robot limits {list(np.asarray(base) / self.limit_scale)}, got {list(o)}")
                base = o
            out.append(base)
        return SliderLimits(*out)


def load_controller_config(path: str = "controller.yaml", overrides: dict | None = None) -> ControllerConfig:
    """Read ``controller: ros__parameters:`` from config/controller.yaml (overrides merged over it)."""
    data, resolved = load_yaml(path)
    try:
        params = dict(data["controller"]["ros__parameters"])
    except (KeyError, TypeError):
        raise ConfigError(f"{resolved.name}: controller.ros__parameters: missing required key") from None
    if overrides:
        for k, v in overrides.items():
            if isinstance(v, dict) and isinstance(params.get(k), dict):
                params[k] = {**params[k], **v}
            else:
                params[k] = v
    return ControllerConfig.from_dict(params, resolved.name)
