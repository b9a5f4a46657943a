"""The controller's /diagnostics statuses (diagnostic_updater conventions: ``"controller: <task>"``, a stable
hardware_id, levels that reflect the rig), built from what the adapter reads of the real-time core.

``state`` (state machine, core process, last command), ``timing`` (WARN above 0.05 % missed deadlines, ERROR above
1 %), ``setpoints`` (accepted / rejected, refused publishers), ``tracking`` (TCP error RMS, peak slider forces) and
one status per drive as the core reports it."""
from __future__ import annotations

import math
from typing import Any, Iterable

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from .controller import ESTOP, FAULT
from .telemetry import DOF, TrackingStats

NODE = "controller"
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
MISSED_WARN, MISSED_ERROR = 0.0005, 0.01        # missed-deadline fractions: WARN above 0.05 %, ERROR above 1 %
DEG = 180.0 / math.pi


def key_values(d: dict[str, Any]) -> list[KeyValue]:
    return [KeyValue(key=str(k), value=(f"{v:.6g}" if isinstance(v, float) else str(v))) for k, v in d.items()]


def status(task: str, hardware_id: str, level: bytes | int, message: str, values: dict[str, Any]
           ) -> DiagnosticStatus:
    return DiagnosticStatus(name=f"{NODE}: {task}", hardware_id=hardware_id,
                            level=level if isinstance(level, bytes) else bytes([level]),
                            message=message[:500], values=key_values(values))


def state_status(s: dict[str, Any], t: dict[str, Any], core_alive: bool, core_returncode: int | None,
                 core_pid: int | None, feedforward: str) -> DiagnosticStatus:
    """``s``: the core's numeric status slot, ``t``: its text status (reason, boot error, drives)."""
    state = s.get("state", "unknown")
    boot = t.get("boot_error", "")
    if not core_alive:
        level, msg = ERROR, f"real-time core exited with {core_returncode}: drives stopped"
    elif state in (ESTOP, FAULT) or boot or s.get("phase") == "failed":
        level, msg = ERROR, f"{state}: {boot or t.get('reason', '')}"
    elif state in ("stopping", "holding"):
        level, msg = WARN, f"{state}: {t.get('reason', '')}"
    else:
        level, msg = OK, f"{state}: {t.get('reason', '')}"
    values = {"state": state, "reason": t.get("reason", ""), "phase": s.get("phase", "starting"),
              "feedforward": s.get("feedforward", feedforward), "homed": s.get("homed", False),
              "enabled": s.get("all_enabled", False), "command_backstop_hits": s.get("violations", 0),
              "trajectory_fallbacks": s.get("trajectory_fallbacks", 0), "core_pid": core_pid,
              "core_alive": core_alive, "boot_error": boot, "last_command": t.get("command_message", ""),
              "adapter_lost": t.get("peer_lost", "")}
    return status("state", "hexaglide controller", level, msg, values)


def timing_status(tim: dict[str, Any], transport: str, s: dict[str, Any], t: dict[str, Any], dt: float
                  ) -> DiagnosticStatus:
    """``tim``: :meth:`TimingStats.summary` of the records since the last reset."""
    frac = tim["missed_fraction"]
    level = ERROR if frac > MISSED_ERROR else WARN if frac > MISSED_WARN else OK
    tim = {**tim, "transport": transport, "realtime": s.get("realtime", False),
           "records_dropped": s.get("records_dropped", 0), "compute_lead_ms": t.get("lead_ms", math.nan)}
    return status("timing", "hexaglide core", level,
                  f"{tim['missed_deadlines']} of {tim['cycles']} deadlines missed ({100 * frac:.3f} %) "
                  f"at {dt * 1e3:g} ms", tim)


def setpoints_status(counters: dict[str, int], last_reason: str, t: dict[str, Any], strangers: Iterable[str],
                     recently_rejected: bool) -> DiagnosticStatus:
    """The adapter's validation counters, the core's, and the publishers whose presence refuses every setpoint."""
    c = dict(counters)
    strangers = list(strangers)
    rejected = c.get("rejected", 0)
    values: dict[str, Any] = {f"setpoints_{k}": v for k, v in c.items()}
    values["last_rejection"] = last_reason
    values.update({f"core_{k}": v for k, v in t.get("supervisor", {}).items()})
    values["refused_publishers"] = ", ".join(strangers) or "none"
    level = ERROR if strangers else (WARN if rejected and recently_rejected else OK)
    msg = (f"refusing every setpoint: not allowed to publish: {', '.join(strangers)}" if strangers
           else f"{c.get('accepted', 0)} accepted, {rejected} rejected"
           + (f" (last: {last_reason})" if rejected else ""))
    return status("setpoints", "hexaglide controller", level, msg, values)


def tracking_status(tracking: TrackingStats, max_force: Iterable[float]) -> DiagnosticStatus:
    tr = tracking.summary()
    for k, f in enumerate(max_force):
        tr[f"max_force_slider_{k + 1}"] = float(f)
    rms = tracking.rms
    msg = ", ".join(f"{d} {rms[i] * (1e3 if i < 3 else DEG):.3f}{' mm' if i < 3 else ' deg'}"
                    for i, d in enumerate(DOF))
    return status("tracking", "hexaglide controller", OK, f"RMS {msg} ({tr['samples']} samples)", tr)


def drive_statuses(t: dict[str, Any]) -> list[DiagnosticStatus]:
    """One status per drive, as the core's master reports them (``canopen node N`` hardware ids)."""
    return [status(d["name"], d["hardware_id"], int(d["level"]), d["message"], d["values"])
            for d in t.get("drives", [])]
