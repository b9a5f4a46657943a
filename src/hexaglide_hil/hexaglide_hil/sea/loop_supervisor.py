"""Runtime protection of the closed HIL loop (no ROS): energy-flow watch, damping, jerk-limited stop, loop status.

The sea model feeds the measured aerodynamic wrench back into the floater; with compensation errors and delays that
feedback can pump energy into a lightly damped floater mode (docs/sea_model.md "Stability of the closed loop"). The
supervisor watches, per DoF of the floater (full scale, each model step), band-passed around the DoF's natural
frequency (so that the mean thrust's work on a slow drift does not count):

* **the loop's damping** ``zeta_loop = -<F v> / (2 M sqrt(<a^2> <v^2>))``: the power ``F v`` the aero input puts
  into the DoF over its kinetic measure (``omega = sqrt(<a^2>/<v^2>)``), exponentially averaged over
  ``window_periods`` natural periods (at most ``max_window``). A viscous aero force ``-c v`` reads
  ``c / (2 M omega)``. Judged only while the DoF moves more than ``min_amplitude`` and ``settle_time`` after the
  wave and aero ramp-ins.
* **damps** when the loop pumps the DoF: the aero input supplies more than the DoF dissipates
  (``zeta_loop < -(zeta_own + source_margin)``) *and* the DoF's band energy grew by ``growth`` in each of the last
  two spans of ``growth_span`` windows, not decelerating (``sustain``). Energy flow alone cannot tell an external force from a
  feedback (a stationary forced response takes in what it dissipates, a forced build-up takes in more); the
  sustained exponential growth can: a forced build-up decelerates, an unstable mode does not. It then adds damping
  ``zeta_sup`` to that DoF (a force ``-2 zeta_sup omega_n M v`` in the model), raised at ``damping_rate`` per second
  up to what restores ``min_damping`` net (or the DoF's own damping where that is less: it gives back what the loop
  takes), at most ``max_damping``, released at a tenth of that rate once the DoF decays with ``release_margin`` to
  spare.
* **stops** (asks the sea model for a jerk-limited stop: brake from the current motion, hold, ramp to the mean
  pose) when the DoF keeps growing by ``growth_stop`` with the damping at ``max_damping``, or when the slider forces
  the published setpoint needs (``robot.inverse_dynamics``, checked by the node) exceed ``force_stop`` x
  ``drives.max_force``; the reason goes to /diagnostics.

:class:`LoopStatus` keeps the truthful account the session summary needs: how long the loop was closed, how often
and why it opened.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section

from .floater import DOF_NAMES, FloaterParams

__all__ = ["SupervisorConfig", "LoopSupervisor", "LoopStatus"]


@dataclass
class SupervisorConfig:
    """``supervisor.*`` parameters of config/sea_model.yaml (model-scale seconds)."""

    enabled: bool = True
    min_damping: float = 0.01          # net linear damping ratio a DoF must keep [-]
    max_damping: float = 0.15          # most damping the supervisor may add to a DoF [-]; beyond -> stop
    damping_rate: float = 0.02         # [1/s] rise of the added damping ratio
    release_margin: float = 0.01       # added damping is released once the DoF has this much to spare
    engage: float = 0.003              # damping is first added when the loop takes more than this beyond the target
    source_margin: float = 0.005       # the aero input is the source when it supplies this much more than the DoF
                                       # dissipates (zeta_loop < -(own + margin))
    growth: float = 4.0                # damping engages when the DoF's band energy grew by this factor in each of the
    growth_span: float = 2.0           # last two spans of this many averaging windows, the aero input the source
    growth_stop: float = 16.0          # ... and the motion is stopped when it grows this much with the damping at max
    sustain: float = 0.6               # growth counts as sustained when this span's factor >= sustain x the last's
    settle_time: float = 10.0          # [s] after the ramp-ins (waves, aero) before the energy watch decides
    window_periods: float = 3.0        # averaging window of the energy flow, in natural periods of the DoF
    max_window: float = 15.0           # [s] cap of that window (model scale)
    min_amplitude: tuple[float, float] = (0.002, 0.004)   # [m, rad] model scale: below, no decision
    force_stop: float = 0.75           # predicted slider force / drives.max_force beyond this -> stop
    force_warn: float = 0.6            # ... beyond this -> WARN

    @classmethod
    def from_mapping(cls, flat: Mapping[str, Any], where: str) -> "SupervisorConfig":
        """From flattened ros__parameters ``supervisor.*`` (errors name the key)."""
        s = Section(dict(flat), where)
        d = cls()
        for key, attr, lo, hi in (("supervisor.min_damping", "min_damping", 0.0, 0.5),
                                  ("supervisor.max_damping", "max_damping", 0.0, 2.0),
                                  ("supervisor.damping_rate", "damping_rate", 0.0, 10.0),
                                  ("supervisor.release_margin", "release_margin", 0.0, 0.5),
                                  ("supervisor.engage", "engage", 0.0, 0.5),
                                  ("supervisor.source_margin", "source_margin", 0.0, 1.0),
                                  ("supervisor.growth", "growth", 1.0, 1e6),
                                  ("supervisor.growth_span", "growth_span", 0.5, 20.0),
                                  ("supervisor.growth_stop", "growth_stop", 1.0, 1e9),
                                  ("supervisor.sustain", "sustain", 0.0, 10.0),
                                  ("supervisor.settle_time", "settle_time", 0.0, 600.0),
                                  ("supervisor.window_periods", "window_periods", 0.5, 50.0),
                                  ("supervisor.max_window", "max_window", 0.1, 600.0),
                                  ("supervisor.force_stop", "force_stop", 0.0, 1.0),
                                  ("supervisor.force_warn", "force_warn", 0.0, 1.0)):
            if key in flat:
                setattr(d, attr, s.number(key, min=lo, max=hi))
        if "supervisor.enabled" in flat:
            d.enabled = s.boolean("supervisor.enabled")
        if "supervisor.min_amplitude" in flat:
            v = s.vector("supervisor.min_amplitude", 2)
            if min(v) <= 0:
                raise ConfigError(f"{where}: supervisor.min_amplitude: expected [m, rad] > 0, got {v}")
            d.min_amplitude = (float(v[0]), float(v[1]))
        if d.force_warn > d.force_stop:
            raise ConfigError(f"{where}: supervisor.force_warn: expected a number <= supervisor.force_stop = "
                              f"{d.force_stop}, got {d.force_warn}")
        return d


class LoopSupervisor:
    """Per-DoF energy-flow watch of the aero feedback; damping requests and stop requests (module doc).

    ``observe(x, v, a, f_aero)`` once per model step (full scale); ``damping_force(v)`` is the force to add to the
    model; ``observe_forces(ratio)`` with the predicted slider force ratio; ``stop_reason`` becomes non-empty when
    the supervisor wants the motion stopped."""

    def __init__(self, cfg: SupervisorConfig, floater: FloaterParams, dt_full: float, scale: float,
                 stabilization: np.ndarray | None = None):
        self.cfg = cfg
        self.dt = float(dt_full)
        self.n = float(scale)
        self.mass = np.diag(floater.inertia_total).copy()
        periods, _ = floater.natural_periods_coupled()
        periods = np.where(np.isfinite(periods), periods, 100.0)
        self.omega_n = 2 * math.pi / periods
        # linear damping the floater has by itself at its natural frequency: additional linear + radiation
        zeta = np.zeros(6)
        for j in range(6):
            b = floater.damping_linear[j, j]
            if (j, j) in floater.radiation:
                b += float(np.interp(self.omega_n[j], floater.rad_omega, floater.radiation[(j, j)]))
            zeta[j] = b / (2 * self.omega_n[j] * self.mass[j])
        self.zeta_model = zeta
        self.zeta_stab = np.zeros(6) if stabilization is None else np.asarray(stabilization, dtype=float).copy()
        sq = math.sqrt(scale)
        t_model = periods / sq                          # natural periods, model scale
        win = np.minimum(cfg.window_periods * t_model, cfg.max_window) * sq          # full-scale seconds
        self._k_win = 1.0 - np.exp(-self.dt / win)
        # band energy snapshots every half window; growth = now / smallest over growth_span windows
        self._snap_every = np.maximum(1, np.round(0.5 * win / self.dt)).astype(int)
        self._span = max(1, int(round(2 * cfg.growth_span)))          # snapshots per growth span
        self._snap_keep = 2 * self._span + 1
        # band-pass (2nd order, Q = 1, unit gain at omega_n) of force, velocity and acceleration per DoF: the power
        # is taken in the band of the DoF's own mode, so the mean thrust's work on a slow drift (ramp-ins) and
        # content far from the mode do not count
        w0 = np.clip(self.omega_n * self.dt, 1e-6, 0.5 * math.pi)
        alpha = np.sin(w0) / 2.0
        self._bp = (alpha / (1 + alpha), -alpha / (1 + alpha), -2 * np.cos(w0) / (1 + alpha), (1 - alpha) / (1 + alpha))
        amp = np.array([cfg.min_amplitude[0] * scale] * 3 + [cfg.min_amplitude[1]] * 3)
        self._v_floor2 = (0.5 * (self.omega_n * amp) ** 2)       # <v^2> of a sine of that amplitude at omega_n
        self.reset()

    def reset(self) -> None:
        self._bx = np.zeros((2, 3, 6))        # band-pass input history (x[n-1], x[n-2]) of F, v, a
        self._by = np.zeros((2, 3, 6))        # output history
        self.p_avg = np.zeros(6)
        self.v2_avg = np.zeros(6)
        self._snaps = [deque(maxlen=self._snap_keep) for _ in range(6)]
        self._steps = 0
        self.growth = np.ones(6)          # band energy now / one growth span ago
        self.growth_prev = np.ones(6)     # ... one span ago / two spans ago
        self._engaged = [(math.nan, math.nan)] * 6   # loop damping and growth when the damping engaged
        self.armed = False
        self.a2_avg = np.zeros(6)
        self.zeta_loop = np.full(6, np.nan)
        self.zeta_sup = np.zeros(6)
        self.state = "watching"
        self.reason = ""
        self.stop_reason = ""
        self.force_ratio = 0.0
        self.force_ratio_max = 0.0
        self.t = 0.0
        self.n_damp_events = 0

    # ------------------------------------------------------------------ observation
    def observe(self, v: np.ndarray, a: np.ndarray, f_aero: np.ndarray, armed: bool = True) -> None:
        """One model step: floater velocity and acceleration (full scale) and the aero input the model received.
        While not ``armed`` (ramp-ins: the mean thrust doing work on the drift it causes) it only averages."""
        if not self.cfg.enabled:
            return
        self.t += self.dt
        b0, b2, a1, a2 = self._bp
        x = np.stack((f_aero, v, a))
        y = b0 * x + b2 * self._bx[1] - a1 * self._by[0] - a2 * self._by[1]
        self._bx[1] = self._bx[0]
        self._bx[0] = x
        self._by[1] = self._by[0]
        self._by[0] = y
        fb, vb, ab = y
        k = self._k_win
        self.p_avg += k * (fb * vb - self.p_avg)
        self.v2_avg += k * (vb * vb - self.v2_avg)
        self.a2_avg += k * (ab * ab - self.a2_avg)
        self._steps += 1
        self.armed = bool(armed)
        if self.armed:            # growth is judged from the arming on (ramp-ins and their ringing out excluded)
            for j in np.nonzero(self._steps % self._snap_every == 0)[0]:
                sn = self._snaps[j]
                sn.append(self.v2_avg[j])
                if len(sn) > self._span:
                    e0 = sn[-1 - self._span]
                    self.growth[j] = sn[-1] / e0 if e0 > 0 else 1.0
                if len(sn) > 2 * self._span:
                    e00 = sn[0]
                    self.growth_prev[j] = sn[-1 - self._span] / e00 if e00 > 0 else 1.0
        valid = (self.v2_avg > self._v_floor2) & self.armed
        with np.errstate(divide="ignore", invalid="ignore"):
            z = -self.p_avg / (2 * self.mass * np.sqrt(self.a2_avg * self.v2_avg))
        self.zeta_loop = np.where(valid, z, np.nan)
        self._decide(valid)

    def _decide(self, valid: np.ndarray) -> None:
        c = self.cfg
        own = self.zeta_model + self.zeta_stab
        net = own + np.where(valid, self.zeta_loop, 0.0)
        # restore min_damping net, or the DoF's own damping where that is less (the supervisor undoes what the loop
        # takes, it does not add damping a floater never had); engage only beyond c.engage (estimate noise)
        need = np.clip(np.minimum(c.min_damping, own) - net, 0.0, None)
        rate = c.damping_rate * self.dt / math.sqrt(self.n)            # per step (rate per model-scale second)
        # the aero input is the source of the DoF's energy (it supplies more than the DoF dissipates) and that energy
        # grew by `growth` within growth_span windows: the loop pumps this mode (a stationary response to an external
        # force, a gust or wave group, supplies what is dissipated and does not keep growing)
        source = valid & (np.nan_to_num(self.zeta_loop, nan=0.0) < -(own + c.source_margin))
        for j in range(6):
            g = self.growth[j]
            # sustained: an instability grows exponentially (the same factor span after span); the build-up of a
            # forced response from rest decelerates as it approaches its level
            sustained = g >= c.growth and self.growth_prev[j] >= c.growth and g >= c.sustain * self.growth_prev[j]
            if self.zeta_sup[j] == 0.0:
                if source[j] and sustained and need[j] > c.engage:
                    self.n_damp_events += 1
                    self.zeta_sup[j] = min(rate, c.max_damping)
                    self._engaged[j] = (self.zeta_loop[j], g)
            elif need[j] > self.zeta_sup[j] and (g > 1.0 or source[j]):
                self.zeta_sup[j] = min(need[j], self.zeta_sup[j] + rate, c.max_damping)
            elif g < 1.0 and need[j] + c.release_margin < self.zeta_sup[j]:
                self.zeta_sup[j] = max(0.0, self.zeta_sup[j] - 0.1 * rate)
            if (self.zeta_sup[j] >= c.max_damping and g >= c.growth_stop and sustained and source[j]
                    and not self.stop_reason):
                self.stop_reason = (f"supervisor: {DOF_NAMES[j]}: the loop removes {-100 * self.zeta_loop[j]:.1f} % "
                                    f"of critical damping and the motion keeps growing ({g:.0f}x in energy) with "
                                    f"the {100 * c.max_damping:.0f} % the supervisor may add")
        if self.stop_reason:
            self.state, self.reason = "stopping", self.stop_reason
        elif np.any(self.zeta_sup > 0):
            j = int(np.argmax(self.zeta_sup))
            z0, g0 = self._engaged[j]
            self.state = "damping"
            self.reason = (f"supervisor: {DOF_NAMES[j]}: the aero feedback pumped energy into it (loop damping "
                           f"{100 * z0:+.2f} % of critical, energy x{g0:.1f} in {c.growth_span:g} windows): adding "
                           f"{100 * self.zeta_sup[j]:.2f} % damping")
        elif self.force_ratio > c.force_warn:
            self.state = "watching"
            self.reason = f"supervisor: predicted slider force {100 * self.force_ratio:.0f} % of drives.max_force"
        else:
            self.state, self.reason = "watching", ""

    def observe_forces(self, ratio: float) -> None:
        """Predicted peak slider force of the published setpoint / drives.max_force."""
        if not self.cfg.enabled or not math.isfinite(ratio):
            return
        self.force_ratio = float(ratio)
        self.force_ratio_max = max(self.force_ratio_max, self.force_ratio)
        if ratio > self.cfg.force_stop and not self.stop_reason:
            self.stop_reason = (f"supervisor: predicted slider force {100 * ratio:.0f} % of drives.max_force, beyond "
                                f"supervisor.force_stop {100 * self.cfg.force_stop:.0f} %")
            self.state, self.reason = "stopping", self.stop_reason

    def damping_force(self, v: np.ndarray) -> np.ndarray:
        """Full-scale force of the added damping: -2 zeta_sup omega_n M v."""
        if not np.any(self.zeta_sup):
            return np.zeros(6)
        return -2.0 * self.zeta_sup * self.omega_n * self.mass * v

    def status(self) -> dict[str, str]:
        def vec(x, fmt="{:+.2f}"):
            return " ".join("nan" if not math.isfinite(v) else fmt.format(100 * v) for v in x)
        return {
            "supervisor_state": self.state, "supervisor_reason": self.reason,
            "supervisor_loop_damping_pct": vec(self.zeta_loop),
            "supervisor_added_damping_pct": vec(self.zeta_sup, "{:.2f}"),
            "supervisor_model_damping_pct": vec(self.zeta_model + self.zeta_stab, "{:.2f}"),
            "predicted_force_ratio": f"{self.force_ratio:.3f}",
            "predicted_force_ratio_max": f"{self.force_ratio_max:.3f}",
            "supervisor_damping_events": str(self.n_damp_events),
            "supervisor_energy_growth": " ".join(f"{g:.2f}" for g in self.growth),
            "supervisor_energy_growth_prev": " ".join(f"{g:.2f}" for g in self.growth_prev),
        }


@dataclass
class LoopStatus:
    """How long the HIL loop was closed and why it opened (model time, seconds).

    ``update(t, closed, why)`` each tick: ``closed`` = the measured aero wrench drives the model (running, fresh
    compensated samples, not held); ``why`` = the reason when not closed."""

    closed_s: float = 0.0
    open_s: float = 0.0
    openings: int = 0
    state: str = "waiting"             # waiting (never closed yet) | closed | open
    open_reason: str = ""
    first_closed_t: float = math.nan
    last_change_t: float = math.nan
    _t: float | None = field(default=None, repr=False)

    def update(self, t: float, closed: bool, why: str = "") -> bool:
        """Account the time since the last call; True when the state changed."""
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        self._t = t
        if self.state == "closed":
            self.closed_s += dt
        elif self.state == "open":
            self.open_s += dt
        new = "closed" if closed else ("open" if self.state != "waiting" else "waiting")
        changed = new != self.state
        if changed:
            if new == "closed" and math.isnan(self.first_closed_t):
                self.first_closed_t = t
            if new == "open":
                self.openings += 1
                self.open_reason = why or "unknown"       # the reason it opened (kept until it opens again)
            self.last_change_t = t
            self.state = new
        return changed

    def restart_clock(self) -> None:
        """The model time restarts (sea model reset): the account goes on from the next update."""
        self._t = None

    def status(self) -> dict[str, str]:
        total = self.closed_s + self.open_s
        return {
            "loop_state": self.state, "loop_closed_s": f"{self.closed_s:.2f}", "loop_open_s": f"{self.open_s:.2f}",
            "loop_closed_fraction": f"{self.closed_s / total:.4f}" if total > 0 else "nan",
            "loop_openings": str(self.openings), "loop_open_reason": self.open_reason,
            "loop_first_closed_s": "nan" if math.isnan(self.first_closed_t) else f"{self.first_closed_t:.2f}",
            "loop_last_change_s": "nan" if math.isnan(self.last_change_t) else f"{self.last_change_t:.2f}",
        }
