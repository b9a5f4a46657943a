"""The mock drives' firmware process: six CiA 402 slaves and their plant, with no rclpy in the interpreter.

Started by the ``mock_drives`` node (:mod:`hexaglide_drivers.mock_node`) as its child. One thread serves the bus
(SYNC, SDO, NMT, heartbeats, watchdogs, plant integration: :meth:`MockDriveSet.serve`); after every SYNC it
publishes a snapshot of the plant into the shared ``snapshot`` slot, every 5 ms it executes the fault injections
queued in ``commands``. It stops when the node stops beating or exits (the drives vanish from the bus, as a
powered-off rack would).

    python -m hexaglide_drivers.mock_core --shm /dev/shm/... [--config drives.yaml] [--overrides YAML] ...
"""
from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
import time

import numpy as np

from . import cia402 as ds
from hexaglide_kinematics.clock_offset import ClockOffset
from hexaglide_kinematics.configio import ConfigError

from .config import load_drive_config, parse_overrides
from .mock_drives import FAULT_KINDS, MockDriveSet
from .plant import precompile
from .rt_process import EXIT_PEER_LOST, ParentWatch, attach_child
from .shm import Layout

N = 6
NMT_CODES = {0x00: 0, 0x04: 1, 0x05: 2, 0x7F: 3}
NMT_NAMES = ("BOOT-UP", "STOPPED", "OPERATIONAL", "PRE-OPERATIONAL")
# snapshot slot: scalars, then 6-vectors in this order
SCALARS = ("t", "sync_count", "plant_error", "end_stop_hits", "overruns", "time_dropped")
VECTORS = ("lam", "lamd", "xm", "force", "tau", "pose", "twist", "accel", "aero_wrench", "state", "nmt",
           "error_code", "silent", "no_heartbeat")
SNAPSHOT_SIZE = len(SCALARS) + N * len(VECTORS)
COMMAND_WIDTH = 4            # [command id, fault kind index, axis (-1 = all), value (NaN = none)]
# per-SYNC samples (--sync-samples): [wall-clock stamp of the state, plant time, then 6-vectors in this order]
SAMPLE_VECTORS = ("lam", "lamd", "tau", "pose", "twist", "accel", "aero_wrench", "balance_mean")
SAMPLE_WIDTH = 2 + N * len(SAMPLE_VECTORS)
SAMPLE_RING_ROWS = 1024      # 4 s of SYNCs at 250 Hz; the node drains them every 10 ms
EXIT_CONFIG = 2


def mock_layout() -> Layout:
    """Channels shared between the mock_drives node and this process."""
    return (Layout().beat("child_beat").beat("parent_beat").slot("snapshot", SNAPSHOT_SIZE)
            .ring("commands", 64, COMMAND_WIDTH).ring("samples", SAMPLE_RING_ROWS, SAMPLE_WIDTH)
            .ring("log", 256, 512, "u1"))


def pack_snapshot(drives: MockDriveSet, out: np.ndarray) -> None:
    """The plant and firmware state of ``drives`` into ``out`` (SNAPSHOT_SIZE float64)."""
    p = drives.plant
    out[0:6] = (p.t, drives.sync_count, 1.0 if drives.plant_error else 0.0, p.end_stop_hits, drives.overruns,
                drives.time_dropped)
    i = len(SCALARS)
    wrench = p.wrench if p.aero is not None else np.zeros(N)
    for vec in (p.lam, p.lamd, p.xm, p.force, p.tau, p.pose, p.twist, p.accel, wrench):
        out[i:i + N] = vec
        i += N
    for d in drives.drives:
        out[i + d.k] = ds.STATE_CODE.get(d.state, 0)
        out[i + N + d.k] = NMT_CODES.get(d.nmt, 3)
        out[i + 2 * N + d.k] = d.error_code
        out[i + 3 * N + d.k] = 1.0 if d.silent else 0.0
        out[i + 4 * N + d.k] = 1.0 if d.no_heartbeat else 0.0


def pack_sample(drives: MockDriveSet, out: np.ndarray, wall: ClockOffset) -> None:
    """The plant state after a SYNC's integration into ``out`` (SAMPLE_WIDTH float64), stamped with the wall-clock
    time it stands for: the plant is integrated up to ``plant_wall`` (monotonic), one period ahead of the SYNC;
    ``wall`` converts that monotonic time (its offset re-read from a bracketed pair, not two separate reads)."""
    p = drives.plant
    wall.update()
    out[0] = wall.to_other(drives.plant_wall)
    out[1] = p.t
    wrench = p.wrench if p.aero is not None else np.zeros(N)
    i = 2
    for vec in (p.lam, p.lamd, p.tau, p.pose, p.twist, p.accel, wrench, p.balance_mean):
        out[i:i + N] = vec
        i += N


def unpack_samples(rows: np.ndarray) -> dict:
    """The inverse of :func:`pack_sample` for a block of rows: 'stamp', 't' (n,) and the vectors (n, 6)."""
    out = {"stamp": rows[:, 0], "t": rows[:, 1]}
    for j, name in enumerate(SAMPLE_VECTORS):
        out[name] = rows[:, 2 + N * j:2 + N * (j + 1)]
    return out


def unpack_snapshot(buf: np.ndarray) -> dict:
    """The inverse of :func:`pack_snapshot`: scalars as floats, vectors as arrays, states and NMT as names."""
    out: dict = {name: float(buf[i]) for i, name in enumerate(SCALARS)}
    i = len(SCALARS)
    for name in VECTORS:
        out[name] = buf[i:i + N].copy()
        i += N
    out["states"] = [ds.STATES[int(c)] for c in out["state"]]
    out["nmt_names"] = [NMT_NAMES[int(c)] for c in out["nmt"]]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="mock_core", description=__doc__.split("\n\n")[0])
    ap.add_argument("--shm", required=True, help="shared region created by the mock_drives node")
    ap.add_argument("--config", default="", help="drives.yaml (default: the installed config)")
    ap.add_argument("--overrides", default="", help="YAML mapping deep-merged over drives.yaml")
    ap.add_argument("--aero-model", default="none", choices=("none", "rotor_thrust"))
    ap.add_argument("--aero-params", default="{}", help="JSON parameters of the aero model")
    ap.add_argument("--rt-priority", type=int, default=0, help="SCHED_FIFO priority of the firmware thread")
    ap.add_argument("--parent-timeout", type=float, default=2.0, help="[s] stop when the node is silent this long")
    ap.add_argument("--sync-samples", action="store_true", help="push every SYNC's plant state to the samples ring")
    args = ap.parse_args(argv)
    region = attach_child(args.shm, mock_layout())
    log = logging.getLogger("hexaglide_drivers.mock")
    try:
        cfg = load_drive_config(args.config or None, overrides=parse_overrides(args.overrides) or None)
        aero = None
        if args.aero_model == "rotor_thrust":
            from .aero_model import RotorThrustModel
            aero = RotorThrustModel.from_params(json.loads(args.aero_params or "{}")).wrench
        precompile()                 # every plant kernel compiled (or loaded) before the drives answer a SYNC
        drives = MockDriveSet(cfg, aero=aero, rt_priority=args.rt_priority)
    except (ConfigError, ValueError, OSError) as e:
        log.error("configuration error: %s", e)
        return EXIT_CONFIG
    snap_slot, commands, beat = region["snapshot"], region["commands"], region["child_beat"]
    watch = ParentWatch(region["parent_beat"], args.parent_timeout)
    buf = np.zeros(SNAPSHOT_SIZE)
    sample, samples = np.zeros(SAMPLE_WIDTH), region["samples"]
    wall = ClockOffset()
    exit_code = [0]

    def keep_snapshot() -> None:
        pack_snapshot(drives, buf)
        snap_slot.write(buf)

    def after_sync() -> None:
        keep_snapshot()
        if args.sync_samples:
            pack_sample(drives, sample, wall)
            samples.push(sample)          # a full ring (node stalled > 4 s) drops and counts the rows

    def every_tick() -> None:
        beat.tick()
        for row in commands.pop():
            kind = FAULT_KINDS[int(row[1])]
            axis = None if row[2] < 0 else int(row[2])
            value = None if np.isnan(row[3]) else float(row[3])
            try:
                log.warning("%s", drives.inject(kind, axis, value))
            except ValueError as e:
                log.error("fault injection refused: %s", e)
        if drives.last_sync is None or time.monotonic() - drives.last_sync > 2.0 * cfg.cycle_period:
            keep_snapshot()                  # keep the snapshot fresh while no SYNC arrives
        why = watch.lost()
        if why:
            log.error("mock drives stop: %s", why)
            exit_code[0] = EXIT_PEER_LOST
            drives.request_stop()

    drives.sync_hook = after_sync
    drives.tick_hook = every_tick
    signal.signal(signal.SIGTERM, lambda *_: drives.request_stop())
    signal.signal(signal.SIGINT, lambda *_: drives.request_stop())
    drives.start(thread=False)
    try:
        drives.serve()
    finally:
        drives.stop()
    return exit_code[0]


if __name__ == "__main__":
    threading.current_thread().name = "mock-drives"
    sys.exit(main())
