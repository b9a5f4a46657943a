"""Worst-case CAN bus load of the cyclic traffic (classic CAN, 11-bit identifiers, with bit stuffing).

Frame with N data bytes: 47 + 8 N bits, plus worst-case stuffing floor((34 + 8 N - 1) / 4) bits
(55 bits for N = 0, 135 bits for N = 8; docs/drivers.md, "Bus budget").
"""
from __future__ import annotations

from dataclasses import dataclass

from .config import DriveConfig


def frame_bits(n_bytes: int) -> int:
    """Worst-case length of a classic CAN frame (11-bit id) with ``n_bytes`` data bytes, incl. stuff bits."""
    if not 0 <= n_bytes <= 8:
        raise ValueError(f"CAN data length must be 0..8, got {n_bytes}")
    return 47 + 8 * n_bytes + (34 + 8 * n_bytes - 1) // 4


class BusBudgetError(RuntimeError):
    """The configured cyclic traffic exceeds the allowed bus load; the message carries the printed budget."""


@dataclass(frozen=True)
class BusBudget:
    rows: list[tuple[str, int, int, float]]   # (item, frames per cycle or per s, bits each, bits per second)
    bits_per_cycle: int
    bits_per_second: float
    load: float
    max_load: float
    bitrate: int
    period: float

    @property
    def ok(self) -> bool:
        return self.load <= self.max_load

    def table(self) -> str:
        lines = [f"CAN bus budget at {self.bitrate / 1e6:g} Mbit/s, cycle {self.period * 1e3:g} ms "
                 f"({1.0 / self.period:g} Hz), worst-case bit stuffing:"]
        lines.append(f"  {'item':<44}{'frames':>8}{'bits':>7}{'kbit/s':>10}")
        for item, count, bits, bps in self.rows:
            lines.append(f"  {item:<44}{count:>8}{bits:>7}{bps / 1e3:>10.1f}")
        lines.append(f"  cyclic bits per cycle: {self.bits_per_cycle}; total {self.bits_per_second / 1e3:.1f} kbit/s "
                     f"= {100 * self.load:.1f} % load (max {100 * self.max_load:.0f} %)"
                     + ("" if self.ok else "  -> REFUSED"))
        return "\n".join(lines)


def bus_budget(cfg: DriveConfig) -> BusBudget:
    """Cyclic load: SYNC + every mapped RPDO/TPDO of every drive per cycle, plus all heartbeats per second (and the
    node guarding requests when a drive may use node guarding; their answers are counted as the heartbeats)."""
    f = 1.0 / cfg.cycle_period
    n = cfg.n
    rows = []
    per_cycle = frame_bits(0)
    rows.append(("SYNC (0 bytes)", 1, frame_bits(0), frame_bits(0) * f))
    for kind, maps in (("RPDO", cfg.rpdo), ("TPDO", cfg.tpdo)):
        for i, m in enumerate(maps):
            nbytes = sum(e.bits for e in m) // 8
            bits = frame_bits(nbytes)
            per_cycle += n * bits
            rows.append((f"{kind}{i + 1} x{n} ({nbytes} B: {', '.join(e.name for e in m)})"[:44], n, bits,
                         n * bits * f))
    hb_bits = frame_bits(1)
    hb_rate = n / cfg.heartbeat_period + 1.0 / cfg.master_heartbeat_period
    rows.append((f"heartbeats ({n} drives + master), per s", int(round(hb_rate)), hb_bits, hb_rate * hb_bits))
    bps = per_cycle * f + hb_rate * hb_bits
    if cfg.error_control != "heartbeat":
        # node guarding (drives without a heartbeat producer): one RTR (no data field) per drive and period
        guard_rate = n / cfg.heartbeat_period
        rows.append((f"node guarding requests ({n} drives), per s", int(round(guard_rate)), frame_bits(0),
                     guard_rate * frame_bits(0)))
        bps += guard_rate * frame_bits(0)
    return BusBudget(rows=rows, bits_per_cycle=per_cycle, bits_per_second=bps, load=bps / cfg.bus.bitrate,
                     max_load=cfg.bus.max_load, bitrate=cfg.bus.bitrate, period=cfg.cycle_period)


def check_budget(cfg: DriveConfig) -> BusBudget:
    """The budget, or BusBudgetError (with the printed table) when it exceeds ``bus.max_load``."""
    b = bus_budget(cfg)
    if not b.ok:
        raise BusBudgetError("bus load over budget - refusing to start:\n" + b.table()
                             + "\n  fix: lengthen cycle.period, drop a PDO (e.g. velocity_offset) or raise bus.max_load")
    return b
