"""Diagnostics of the drive master: diagnostic_msgs/DiagnosticStatus-like dicts, one per drive and one for the bus
(name, hardware_id, level 0 OK / 1 WARN / 2 ERROR, message, values). Used by the canopen_driver node and the HIL
controller's adapter; the keys are listed in docs/drivers.md."""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

from . import cia301 as co
from . import cia402 as ds

if TYPE_CHECKING:
    from .master import DriveMaster


def drive_diagnostics(m: "DriveMaster") -> list[dict]:
    """The status of every drive of ``m`` and of its bus, now."""
    out = []
    now = time.monotonic()
    faults = m.faults()
    img = m.image
    position = m.scaling.inc_to_position(img.pos)
    for k, ax in enumerate(m.axes):
        mine = [f for f in faults if f.startswith(ax.name + ":") or f.startswith(ax.name + " ")]
        st = img.state[k]
        level = 2 if (mine or st in (ds.FAULT, ds.FAULT_REACTION) or ax.lost) else (
            0 if st == ds.OPERATION_ENABLED or not m.armed else 1)
        hb_age = (now - ax.hb_time) if ax.hb_time is not None else float("nan")
        facts = ax.facts
        values = {
            "node_id": str(ax.node_id), "state": st, "statusword": f"0x{int(img.statusword[k]):04X}",
            "nmt": co.NMT_STATE_NAMES.get(ax.hb_state, str(ax.hb_state)), "heartbeat_age_s": f"{hb_age:.3f}",
            "heartbeat_lost": str(ax.lost), "position_m": f"{float(position[k]):.6f}",
            "missed_tpdo": str(ax.missed_tpdo), "identity": ax.identity,
            "error_control": facts.error_control if facts else "?", "units": facts.units if facts else "?",
            "quick_stop_option": str(int(m.quick_stop_options[k])),
            "workarounds": "; ".join(facts.notes) if facts and facts.notes else "none",
            "emcy_history": "; ".join(f"0x{c:04X} {t}" for (_, c, _, t) in list(ax.emcy)[-8:]) or "none",
        }
        out.append({"name": ax.name, "hardware_id": f"canopen node {ax.node_id}",
                    "level": level, "message": "; ".join(mine) if mine else st, "values": values})
    cfg = m.cfg
    bvals = {"bus": cfg.bus.describe(), "bus_load_percent": f"{100 * m.budget.load:.1f}",
             "bus_load_max_percent": f"{100 * m.budget.max_load:.0f}",
             "cycle_period_ms": f"{cfg.cycle_period * 1e3:g}", "homed": str(m.homed),
             "halted": str(m.halted), "halt_reason": m.halt_reason or "none",
             "transport_error": m.bus_error or "none"}
    out.append({"name": "bus", "hardware_id": f"can bus {cfg.bus.interface} {cfg.bus.channel}",
                "level": 2 if (m.halted or m.bus_error) else 0,
                "message": ("halted: " + m.halt_reason) if m.halted else "ok", "values": bvals})
    return out
