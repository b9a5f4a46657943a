"""What the real-time core and the controller adapter exchange through shared memory, and its encoding.

In (adapter -> core): the latest validated setpoint (``setpoint`` slot), commands (``commands`` ring: home, arm,
disarm, e-stop, recover, park, feedforward mode, shutdown), the adapter's liveness (``parent_beat``).
Out (core -> adapter): one record per cycle (``records`` ring: feedback, command, timing), a numeric ``status``
slot every cycle, a JSON ``status_text`` slot (reasons, faults, drive diagnostics) a few times a second, the
outcome of every command (``replies`` ring), log lines (``log`` ring) and the core's liveness (``child_beat``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hexaglide_drivers import cia402 as ds
from hexaglide_drivers.shm import Layout, pop_texts, push_text

from .controller import STATE_CODE, STATES, CycleRecord  # noqa: F401  (re-exported for the adapter)
from .setpoints import FEEDFORWARD_MODES, setpoint_capacity

N = 6
RECORD_RING_ROWS = 16384           # 65 s of cycles at 250 Hz: the adapter drains every 20 ms
TEXT_CAPACITY = 8192               # float64 values of the JSON status (64 KiB)

# ----------------------------------------------------------------------------------------------- commands
COMMANDS = ("home", "arm", "disarm", "estop", "recover", "park", "feedforward", "shutdown")
COMMAND_CODE = {name: i + 1 for i, name in enumerate(COMMANDS)}
COMMAND_WIDTH = 4                   # [id, code, argument, 0]

# ----------------------------------------------------------------------------------------------- core phases
PHASES = ("starting", "booting", "homing", "running", "stopping", "stopped", "failed")


def core_layout() -> Layout:
    """Channels between the controller adapter and the real-time core (both build it from this function)."""
    return (Layout().beat("child_beat").beat("parent_beat")
            .slot("setpoint", setpoint_capacity())
            .ring("commands", 64, COMMAND_WIDTH)
            .ring("records", RECORD_RING_ROWS, RECORD_WIDTH)
            .slot("status", STATUS_SIZE)
            .slot("status_text", TEXT_CAPACITY)
            .ring("replies", 64, 512, "u1")
            .ring("log", 1024, 512, "u1"))


# ----------------------------------------------------------------------------------------------- records
SCALAR_FIELDS = ("cycle", "t", "state", "compute_s", "io_s", "sync_late_s", "sync_mono_s", "skipped",
                 "fresh_mask", "all_enabled", "halted", "setpoint_published", "setpoint_received", "rpdo_wall_s",
                 "reserved_0", "reserved_1")
VECTOR_FIELDS = ("lam_meas", "lamd_meas", "force_meas", "lam_cmd", "lamd_cmd", "lamdd_cmd", "force_ff", "pose_cmd",
                 "twist_cmd", "accel_cmd", "pose_ref_meas", "statusword", "drive_state")
RECORD_WIDTH = len(SCALAR_FIELDS) + N * len(VECTOR_FIELDS)
_S = {name: i for i, name in enumerate(SCALAR_FIELDS)}
_V = {name: len(SCALAR_FIELDS) + N * i for i, name in enumerate(VECTOR_FIELDS)}


def record_index(name: str) -> slice | int:
    """Column (scalar) or column slice (6-vector) of ``name`` in a record row."""
    if name in _S:
        return _S[name]
    i = _V[name]
    return slice(i, i + N)


def pack_record(rec: CycleRecord, fb: Any, row: np.ndarray) -> None:
    """The controller's record and the drive feedback of one cycle into ``row`` (timing filled in later)."""
    row[_S["cycle"]] = rec.cycle
    row[_S["t"]] = rec.t
    row[_S["state"]] = STATE_CODE[rec.state]
    row[_S["compute_s"]] = rec.compute_s
    row[_S["fresh_mask"]] = float(sum(1 << k for k in range(N) if fb.fresh[k]))
    row[_S["all_enabled"]] = 1.0 if fb.all_enabled else 0.0
    row[_S["halted"]] = 1.0 if fb.halted else 0.0
    row[_S["setpoint_published"]] = rec.setpoint_published
    row[_S["setpoint_received"]] = rec.setpoint_received
    for name in ("lam_meas", "lamd_meas", "force_meas", "lam_cmd", "lamd_cmd", "lamdd_cmd", "force_ff", "pose_cmd",
                 "twist_cmd", "accel_cmd"):
        i = _V[name]
        row[i:i + N] = getattr(rec, name)
    i = _V["pose_ref_meas"]
    row[i:i + N] = rec.pose_ref_meas if rec.pose_ref_meas is not None else math.nan
    i = _V["statusword"]
    row[i:i + N] = fb.statusword
    i = _V["drive_state"]
    row[i:i + N] = [ds.STATE_CODE.get(s, 0) for s in fb.state]


def pack_timing(row: np.ndarray, io_ns: int, late_ns: int, sync_ns: int, skipped: int, rpdo_wall: float) -> None:
    """The master's timing of the cycle (after its SYNC) into ``row``."""
    row[_S["io_s"]] = io_ns * 1e-9
    row[_S["sync_late_s"]] = late_ns * 1e-9
    row[_S["sync_mono_s"]] = sync_ns * 1e-9
    row[_S["skipped"]] = skipped
    row[_S["rpdo_wall_s"]] = rpdo_wall


@dataclass
class Records:
    """A block of drained record rows with named access (``recs.col('t')``, ``recs.vec('lam_meas')``)."""

    rows: np.ndarray

    def __len__(self) -> int:
        return self.rows.shape[0]

    def col(self, name: str) -> np.ndarray:
        return self.rows[:, _S[name]]

    def vec(self, name: str) -> np.ndarray:
        i = _V[name]
        return self.rows[:, i:i + N]

    def state(self, k: int = -1) -> str:
        return STATES[int(self.rows[k, _S["state"]])]


# ----------------------------------------------------------------------------------------------- status
STATUS_FIELDS = ("phase", "state", "homed", "all_enabled", "feedforward", "violations", "trajectory_fallbacks",
                 "realtime", "halted", "command_done_id", "command_ok", "configured", "cycle", "records_dropped",
                 "period_s", "boot_attempts")
STATUS_SIZE = len(STATUS_FIELDS)
_ST = {name: i for i, name in enumerate(STATUS_FIELDS)}


def status_dict(vec: np.ndarray) -> dict[str, Any]:
    """Decoded numeric status (phase, controller state and feedforward as names)."""
    out: dict[str, Any] = {name: float(vec[i]) for i, name in enumerate(STATUS_FIELDS)}
    out["phase"] = PHASES[int(out["phase"])]
    out["state"] = STATES[int(out["state"])]
    out["feedforward"] = FEEDFORWARD_MODES[int(out["feedforward"])]
    for key in ("homed", "all_enabled", "realtime", "halted", "command_ok", "configured"):
        out[key] = bool(out[key])
    for key in ("violations", "trajectory_fallbacks", "command_done_id", "cycle", "records_dropped",
                "boot_attempts"):
        out[key] = int(out[key])
    return out


def status_index(name: str) -> int:
    return _ST[name]


def write_text(slot, text: str) -> None:
    """A UTF-8 text (JSON) into a float64 slot: [length, bytes padded to 8]."""
    data = text.encode("utf-8")
    pad = data + b"\0" * (-len(data) % 8)
    max_bytes = (slot.capacity - 1) * 8
    if len(pad) > max_bytes:
        data = data[:max_bytes]
        pad = data + b"\0" * (-len(data) % 8)
    vals = np.empty(1 + len(pad) // 8)
    vals[0] = len(data)
    vals[1:] = np.frombuffer(pad, dtype=np.float64)
    slot.write(vals)


def read_text(slot, buf: np.ndarray) -> str | None:
    """The text of a slot written by :func:`write_text` (None when never written or no consistent copy)."""
    n, _ = slot.read(buf)
    if n <= 0:
        return None
    nbytes = int(buf[0])
    return buf[1:n].tobytes()[:nbytes].decode("utf-8", "replace")


def dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), default=str)


def push_reply(ring, cid: int, ok: bool, message: str) -> bool:
    """The outcome of command ``cid`` as a text row "<id>|<message>", ok as its level."""
    return push_text(ring, 1 if ok else 0, f"{cid}|{message}")


def pop_replies(ring):
    """(command id, ok, message) of every queued reply."""
    for ok, text in pop_texts(ring):
        cid, _, msg = text.partition("|")
        yield int(cid), bool(ok), msg
