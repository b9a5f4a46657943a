"""Statistics of a HIL session from the controller's topics (no ROS types needed: plain numbers in, text out).

Fed by the bring-up (:mod:`hexaglide_hil.bringup.hil_session`) from ``/hexaglide/tracking_error`` (TwistStamped, measured -
commanded TCP pose; header.frame_id = controller state), ``/hexaglide/sliders/state`` (JointState effort = slider
force [N]) and the ``hexaglide/controller*`` statuses on ``/diagnostics``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DOF = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass
class SessionStats:
    """Accumulates tracking errors (only while ``tracking``), slider forces and the last timing figures."""

    max_force: np.ndarray = field(default_factory=lambda: np.full(6, np.nan))
    err_sq: np.ndarray = field(default_factory=lambda: np.zeros(6))
    err_max: np.ndarray = field(default_factory=lambda: np.zeros(6))
    n_err: int = 0
    n_err_all: int = 0
    peak_force: np.ndarray = field(default_factory=lambda: np.zeros(6))
    n_state: int = 0
    timing: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    collecting: bool = False

    def add_error(self, err6, state: str) -> None:
        """One tracking-error sample: [m, m, m, rad, rad, rad]; counted only in the ``tracking`` state."""
        self.n_err_all += 1
        if not self.collecting or state != "tracking":
            return
        e = np.abs(np.asarray(err6, dtype=float))
        if not np.all(np.isfinite(e)):
            return
        self.err_sq += e * e
        self.err_max = np.maximum(self.err_max, e)
        self.n_err += 1

    def add_force(self, force6) -> None:
        f = np.asarray(force6, dtype=float)
        if f.shape == (6,) and np.all(np.isfinite(f)) and self.collecting:
            self.peak_force = np.maximum(self.peak_force, np.abs(f))
            self.n_state += 1

    def add_diagnostic(self, name: str, values: dict) -> None:
        if name == "hexaglide/controller/timing":
            self.timing = dict(values)
        elif name == "hexaglide/controller":
            self.controller = dict(values)
            mf = [values.get(f"max_force_slider_{i + 1}") for i in range(6)]
            if all(v is not None for v in mf):
                try:
                    self.max_force = np.array([float(v) for v in mf])
                except ValueError:
                    pass
        elif name == "hexaglide/controller/events":
            for k, v in values.items():
                if (k, v) not in self.events:
                    self.events.append((k, v))

    @property
    def rms(self) -> np.ndarray:
        return np.sqrt(self.err_sq / self.n_err) if self.n_err else np.full(6, np.nan)

    def report(self, title: str = "HIL session") -> str:
        lines = [f"== {title} ==", f"TCP tracking error (measured - commanded, {self.n_err} samples while tracking):",
                 f"  {'DoF':6s} {'RMS':>10s} {'max':>10s}"]
        rms = self.rms
        for i, name in enumerate(DOF):
            if i < 3:
                lines.append(f"  {name:6s} {rms[i] * 1e3:8.3f} mm {self.err_max[i] * 1e3:8.3f} mm")
            else:
                lines.append(f"  {name:6s} {np.degrees(rms[i]) * 1e3:7.2f} mdeg {np.degrees(self.err_max[i]) * 1e3:7.2f} mdeg")
        lines.append("Peak slider force vs drive limit (drives.max_force):")
        for i in range(6):
            lim = self.max_force[i]
            pct = f"{100.0 * self.peak_force[i] / lim:5.1f} %" if np.isfinite(lim) and lim > 0 else "   n/a"
            lines.append(f"  slider_{i + 1}: {self.peak_force[i]:7.1f} N of {lim:7.1f} N ({pct})")
        t = self.timing
        if t:
            lines.append(f"Cycle timing: cycles {t.get('cycles', '?')}, missed deadlines {t.get('missed_deadlines', '?')}, "
                         f"compute p50 {t.get('compute_p50_us', '?')} us, p99 {t.get('compute_p99_us', '?')} us, "
                         f"period jitter p99 {t.get('period_jitter_p99_us', '?')} us")
        else:
            lines.append("Cycle timing: no timing diagnostics received")
        c = self.controller
        if c:
            lines.append(f"Controller: state {c.get('state', '?')}, feedforward {c.get('feedforward', '?')}, "
                         f"setpoints accepted {c.get('setpoints_accepted', 0)}, rejected {c.get('setpoints_rejected', 0)}, "
                         f"command backstop hits {c.get('command_backstop_hits', '?')}")
            if c.get("state") in ("fault", "estop", "stopping", "holding"):
                lines.append(f"  reason: {c.get('reason', '')[:300]}")
        return "\n".join(lines)
