"""Jerk-limited 6-slider trajectory generator (ruckig 0.19.4 Community) for the controller cycle.

One :class:`SliderTrajectory` owns one ``ruckig.Ruckig`` instance with a fixed ``delta_time`` (the SYNC period)
and feeds back the *generated* state every cycle (never the measured one: ruckig is an online generator of
the reference, the drives close the loop). Pitfalls of ruckig 0.19.4 handled here (docs/controller.md, "Trajectory generation"):

- ``max_velocity`` defaults to 0: the limits are always set from config.
- Target velocity/acceleration must lie within the limits: they are clamped to ``|v| <= v_max`` and
  ``|a| <= sqrt(2 j_max (v_max - |v|))`` (a target state from which the velocity limit can still be kept).
- ruckig raises ``RuckigError`` on invalid input and ``ValueError`` (``-101 is not a valid Result``) on very long
  durations: both are caught and the generator falls back to a jerk-limited stop that cannot fail.
- Community does not enforce ``min_position``/``max_position``: position limits are the supervisor's job.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import ruckig

from hexaglide_kinematics.configio import ConfigError, Section

N_SLIDERS = 6


@dataclass(frozen=True)
class SliderLimits:
    """Per-slider kinematic limits of the commanded motion [m/s, m/s^2, m/s^3]."""

    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray

    def __post_init__(self) -> None:
        for name in ("v_max", "a_max", "j_max"):
            val = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if val.shape != (N_SLIDERS,):
                raise ConfigError(f"limits.{name}: expected {N_SLIDERS} values (one per slider), got {val.shape[0]}")
            if not np.all(np.isfinite(val)) or np.any(val <= 0.0):
                raise ConfigError(f"limits.{name}: expected finite numbers > 0, got {val.tolist()}")
            object.__setattr__(self, name, val)

    @classmethod
    def from_section(cls, sec: Section) -> "SliderLimits":
        """Read ``velocity``, ``acceleration``, ``jerk`` (a number for all sliders or a list of 6)."""
        vals = {}
        for key, name in (("velocity", "v_max"), ("acceleration", "a_max"), ("jerk", "j_max")):
            raw = sec.raw(key)
            if isinstance(raw, (int, float)) and not isinstance(raw, bool):
                v = sec.number(key, min=0.0, min_exclusive=True)
                vals[name] = np.full(N_SLIDERS, v)
            else:
                vec = sec.vector(key, N_SLIDERS)
                if min(vec) <= 0.0:
                    raise sec.fail(key, "6 numbers > 0", vec)
                vals[name] = np.array(vec)
        return cls(**vals)

    def scaled(self, factor: float, velocity_factor: float | None = None) -> "SliderLimits":
        """Acceleration and jerk limits scaled by ``factor`` (0, 1], the velocity limit by ``velocity_factor``
        (default ``factor``): soft start keeps the velocity to catch a moving setpoint, park scales all three."""
        f = float(min(max(factor, 1e-3), 1.0))
        fv = f if velocity_factor is None else float(min(max(velocity_factor, 1e-3), 1.0))
        return SliderLimits(self.v_max * fv, self.a_max * f, self.j_max * f)


def clamp_target(vel: np.ndarray, acc: np.ndarray, limits: SliderLimits, margin: float = 0.995
                 ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Clamp a target (v, a) so that ruckig accepts it: ``|v| <= v_max``, ``|a| <= sqrt(2 j (v_max - |v|))``.

    ``margin`` keeps the clamped state strictly inside the limits (ruckig's own validation is exact).
    Returns (v, a, changed).
    """
    v_max = limits.v_max * margin
    v = np.minimum(np.maximum(vel, -v_max), v_max)
    a_bound = np.minimum(limits.a_max * margin,
                         np.sqrt(np.maximum(2.0 * margin * limits.j_max * (v_max - np.abs(v)), 0.0)))
    a = np.minimum(np.maximum(acc, -a_bound), a_bound)
    changed = not (np.array_equal(v, vel) and np.array_equal(a, acc))
    return v, a, changed


@dataclass
class SliderState:
    """Generated (commanded) slider state."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(N_SLIDERS))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(N_SLIDERS))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(N_SLIDERS))
    jerk: np.ndarray = field(default_factory=lambda: np.zeros(N_SLIDERS))


@dataclass
class StepResult:
    """Outcome of one generator step."""

    state: SliderState
    finished: bool          # ruckig reached the target state (for a moving target: caught up)
    clamped: bool           # the target had to be clamped into the limits
    fallback: bool          # ruckig failed; the analytic jerk-limited stop was used
    error: str = ""


class SliderTrajectory:
    """6-DoF online trajectory generator with a fixed cycle ``dt``.

    ``step(target_pos, target_vel, target_acc)`` advances one cycle towards a (possibly moving) target: pass the
    reference *at the end of this cycle*; a reference within the limits is then reproduced exactly (ruckig's
    ``minimum_duration`` is the cycle), one outside them is followed jerk-limited;
    ``stop_step()`` advances one cycle of a jerk-limited stop (velocity interface, target v = a = 0).
    """

    def __init__(self, limits: SliderLimits, dt: float, synchronization: str = "time"):
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"cycle period: expected a number > 0, got {dt!r}")
        sync = {"time": ruckig.Synchronization.Time, "none": ruckig.Synchronization.No,
                "phase": ruckig.Synchronization.Phase}
        if synchronization not in sync:
            raise ConfigError(f"trajectory.synchronization: expected one of {sorted(sync)}, got {synchronization!r}")
        self.limits = limits
        self.dt = float(dt)
        self._otg = ruckig.Ruckig(N_SLIDERS, self.dt)
        self._inp = ruckig.InputParameter(N_SLIDERS)
        self._out = ruckig.OutputParameter(N_SLIDERS)
        self._sync = sync[synchronization]
        self._inp.synchronization = self._sync
        self._state = SliderState()
        self._interface: object = None
        self.failures = 0
        self.last_error = ""
        self._apply_limits(limits)

    # -- state ---------------------------------------------------------------------------------------------
    @property
    def state(self) -> SliderState:
        return self._state

    def reset(self, position: Sequence[float], velocity: Sequence[float] | None = None,
              acceleration: Sequence[float] | None = None) -> None:
        """Restart the generator from a given state (e.g. the measured sliders at arm / after a fault)."""
        p = np.asarray(position, dtype=float).reshape(N_SLIDERS).copy()
        v = np.zeros(N_SLIDERS) if velocity is None else np.asarray(velocity, dtype=float).reshape(N_SLIDERS).copy()
        a = np.zeros(N_SLIDERS) if acceleration is None else np.asarray(acceleration, dtype=float).reshape(N_SLIDERS).copy()
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
            raise ValueError(f"SliderTrajectory.reset: non-finite state p={p} v={v} a={a}")
        self._state = SliderState(p, v, a, np.zeros(N_SLIDERS))
        self._otg.reset()
        self._interface = None

    def _apply_limits(self, limits: SliderLimits) -> None:
        self._inp.max_velocity = limits.v_max.tolist()
        self._inp.max_acceleration = limits.a_max.tolist()
        self._inp.max_jerk = limits.j_max.tolist()
        self._active_limits = limits

    def _load_current(self) -> None:
        s = self._state
        self._inp.current_position = s.position.tolist()
        self._inp.current_velocity = s.velocity.tolist()
        self._inp.current_acceleration = s.acceleration.tolist()

    def _take_output(self) -> SliderState | None:
        o = self._out
        p, v, a = o.new_position, o.new_velocity, o.new_acceleration
        if not math.isfinite(sum(p) + sum(v) + sum(a)):
            return None
        self._state = SliderState(np.array(p), np.array(v), np.array(a), np.array(o.new_jerk))
        return self._state

    # -- steps -----------------------------------------------------------------------------------------------
    def step(self, target_pos: np.ndarray, target_vel: np.ndarray, target_acc: np.ndarray,
             limits: SliderLimits | None = None) -> StepResult:
        """One cycle towards the target state; ``limits`` overrides the configured limits (soft start)."""
        lim = limits if limits is not None else self.limits
        if lim is not self._active_limits:
            self._apply_limits(lim)
        p = np.asarray(target_pos, dtype=float)
        v, a, clamped = clamp_target(np.asarray(target_vel, dtype=float), np.asarray(target_acc, dtype=float), lim)
        if not math.isfinite(float(p.sum() + v.sum() + a.sum())):
            return self._fallback("non-finite target")
        if self._interface is not ruckig.ControlInterface.Position:
            self._inp.control_interface = ruckig.ControlInterface.Position
            # A target that is reachable within one cycle is reached exactly at the end of the cycle (no
            # min-time overshoot-and-coast, which makes a chased moving target oscillate by millimetres).
            self._inp.minimum_duration = self.dt
            self._inp.synchronization = self._sync
            self._interface = ruckig.ControlInterface.Position
        self._load_current()
        self._inp.target_position = p.tolist()
        self._inp.target_velocity = v.tolist()
        self._inp.target_acceleration = a.tolist()
        try:
            res = self._otg.update(self._inp, self._out)
        except (ruckig.RuckigError, ValueError) as exc:
            return self._fallback(f"ruckig: {exc}")
        state = self._take_output()
        if state is None:
            return self._fallback("ruckig produced a non-finite state")
        return StepResult(state, res == ruckig.Result.Finished, clamped, False)

    def stop_step(self, limits: SliderLimits | None = None) -> StepResult:
        """One cycle of a jerk-limited stop (target velocity and acceleration zero)."""
        lim = limits if limits is not None else self.limits
        if lim is not self._active_limits:
            self._apply_limits(lim)
        if self._interface is not ruckig.ControlInterface.Velocity:
            self._inp.control_interface = ruckig.ControlInterface.Velocity
            self._inp.minimum_duration = None
            # every slider stops as fast as it can: a synchronized stop would lengthen the braking distances
            self._inp.synchronization = ruckig.Synchronization.No
            self._interface = ruckig.ControlInterface.Velocity
        self._load_current()
        self._inp.target_velocity = [0.0] * N_SLIDERS
        self._inp.target_acceleration = [0.0] * N_SLIDERS
        try:
            res = self._otg.update(self._inp, self._out)
        except (ruckig.RuckigError, ValueError) as exc:
            return self._fallback(f"ruckig stop: {exc}")
        state = self._take_output()
        if state is None:
            return self._fallback("ruckig stop produced a non-finite state")
        return StepResult(state, res == ruckig.Result.Finished, False, False)

    def hold(self) -> SliderState:
        """Stand still at the current generated position (only valid when already at rest)."""
        s = self._state
        self._state = SliderState(s.position.copy(), np.zeros(N_SLIDERS), np.zeros(N_SLIDERS), np.zeros(N_SLIDERS))
        return self._state

    @staticmethod
    def _finite(s: SliderState) -> bool:
        return bool(np.all(np.isfinite(s.position)) and np.all(np.isfinite(s.velocity))
                    and np.all(np.isfinite(s.acceleration)))

    def _fallback(self, reason: str) -> StepResult:
        """Analytic per-slider jerk-limited stop: cannot fail, used when ruckig raises."""
        self.failures += 1
        self.last_error = reason
        self._otg.reset()
        self._interface = None
        s = self._state
        lim = self.limits
        dt = self.dt
        v, a = s.velocity.copy(), s.acceleration.copy()
        v = np.where(np.isfinite(v), v, 0.0)
        a = np.where(np.isfinite(a), a, 0.0)
        # acceleration demand that brings v to 0 as a reaches 0 (a^2 / 2j = |v|)
        a_des = -np.sign(v) * np.minimum(lim.a_max, np.sqrt(2.0 * lim.j_max * np.abs(v)))
        da = np.clip(a_des - a, -lim.j_max * dt, lim.j_max * dt)
        a_new = a + da
        v_new = v + 0.5 * (a + a_new) * dt
        crossed = ((np.sign(v_new) != np.sign(v)) & (v != 0.0)) | (np.abs(v_new) < 1e-9)
        # at (or past) standstill: hold v = 0 and ramp the remaining acceleration out at the jerk limit
        v_new = np.where(crossed, 0.0, v_new)
        a_new = np.where(crossed, a + np.clip(-a, -lim.j_max * dt, lim.j_max * dt), a_new)
        stopped = crossed & (a_new == 0.0)
        p_new = s.position + 0.5 * (v + v_new) * dt
        self._state = SliderState(p_new, v_new, a_new, (a_new - a) / dt)
        return StepResult(self._state, bool(np.all(stopped)), False, True, reason)
