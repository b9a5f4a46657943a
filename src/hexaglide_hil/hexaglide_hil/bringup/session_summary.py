"""The summary of a HIL session, from the controller's statuses on ``/diagnostics`` (plain values in, text out).

The controller adapter sees every cycle's record of the real-time core and reports on ``/diagnostics``:
``controller: tracking`` (RMS and max TCP tracking error per DoF while tracking, peak slider forces),
``controller: timing`` (cycles, missed deadlines, jitter, compute, setpoint -> RPDO latency) and
``controller: state`` / ``controller: setpoints``. The bring-up resets the tracking statistics when the measured
window starts and prints this summary at the end.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DOF = ("x", "y", "z", "roll", "pitch", "yaw")
TRACKING, TIMING, STATE, SETPOINTS = ("controller: tracking", "controller: timing", "controller: state",
                                      "controller: setpoints")


def _f(values: dict, key: str, default: float = float("nan")) -> float:
    try:
        return float(values.get(key, default))
    except (TypeError, ValueError):
        return default


@dataclass
class SessionStats:
    """The last value of each controller status, plus the controller states seen during the measured window."""

    tracking: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    setpoints: dict = field(default_factory=dict)
    states: list = field(default_factory=list)       # (controller state, reason) whenever it changed
    collecting: bool = False

    def add_diagnostic(self, name: str, values: dict) -> None:
        if name == TRACKING:
            self.tracking = dict(values)
        elif name == TIMING:
            self.timing = dict(values)
        elif name == SETPOINTS:
            self.setpoints = dict(values)
        elif name == STATE:
            self.controller = dict(values)
            state = (values.get("state", "?"), values.get("reason", ""))
            if self.collecting and (not self.states or self.states[-1][0] != state[0]):
                self.states.append(state)

    @property
    def n_err(self) -> int:
        return int(_f(self.tracking, "samples", 0))

    @property
    def rms(self) -> np.ndarray:
        return np.array([_f(self.tracking, f"rms_{d}") for d in DOF])

    @property
    def err_max(self) -> np.ndarray:
        return np.array([_f(self.tracking, f"max_{d}") for d in DOF])

    @property
    def peak_force(self) -> np.ndarray:
        return np.array([_f(self.tracking, f"peak_force_slider_{k + 1}", 0.0) for k in range(6)])

    @property
    def max_force(self) -> np.ndarray:
        return np.array([_f(self.tracking, f"max_force_slider_{k + 1}") for k in range(6)])

    def report(self, title: str = "HIL session") -> str:
        lines = [f"== {title} ==", f"TCP tracking error (measured - commanded, {self.n_err} samples while tracking):",
                 f"  {'DoF':6s} {'RMS':>10s} {'max':>10s}"]
        rms, mx = self.rms, self.err_max
        for i, name in enumerate(DOF):
            if i < 3:
                lines.append(f"  {name:6s} {rms[i] * 1e3:8.3f} mm {mx[i] * 1e3:8.3f} mm")
            else:
                lines.append(f"  {name:6s} {np.degrees(rms[i]) * 1e3:7.2f} mdeg {np.degrees(mx[i]) * 1e3:7.2f} mdeg")
        lines.append("Peak slider force vs drive limit (drives.max_force):")
        peak, lim = self.peak_force, self.max_force
        for i in range(6):
            pct = f"{100.0 * peak[i] / lim[i]:5.1f} %" if np.isfinite(lim[i]) and lim[i] > 0 else "   n/a"
            lines.append(f"  slider_{i + 1}: {peak[i]:7.1f} N of {lim[i]:7.1f} N ({pct})")
        t = self.timing
        if t:
            frac = 100.0 * _f(t, "missed_fraction", 0.0)
            lines.append(f"Cycle timing: cycles {t.get('cycles', '?')}, missed deadlines {t.get('missed_deadlines', '?')} "
                         f"({frac:.3f} %), SYNC period {_f(t, 'period_ms'):g} ms over {t.get('transport', '?')}"
                         f"{' (SCHED_FIFO)' if t.get('realtime') == 'True' else ''}")
            lines.append(f"  period jitter p99 {_f(t, 'period_jitter_p99_ms'):.3f} ms, SYNC late p99 "
                         f"{_f(t, 'sync_late_p99_ms'):.3f} ms, compute p50 {_f(t, 'compute_p50_ms'):.3f} ms / p99 "
                         f"{_f(t, 'compute_p99_ms'):.3f} ms, cycle I/O p99 {_f(t, 'cycle_io_p99_ms'):.3f} ms, "
                         f"setpoint -> RPDO p99 {_f(t, 'setpoint_to_rpdo_p99_ms'):.3f} ms")
        else:
            lines.append("Cycle timing: no timing diagnostics received")
        c = self.controller
        if c:
            sp = self.setpoints
            lines.append(f"Controller: state {c.get('state', '?')}, feedforward {c.get('feedforward', '?')}, "
                         f"setpoints accepted {sp.get('setpoints_accepted', 0)}, rejected "
                         f"{sp.get('setpoints_rejected', 0)}, command backstop hits {c.get('command_backstop_hits', '?')}")
            left = [s for s in self.states if s[0] != "tracking"]
            if left:
                lines.append("  left tracking during the run: " + "; ".join(f"{s}: {r[:160]}" for s, r in left[:5]))
        return "\n".join(lines)
