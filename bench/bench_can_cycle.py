#!/usr/bin/env python3
"""Cycle timing of DriveMaster.run against the six mock drives in their own process, over the CAN hub.

Starts the installed `can_hub` and `mock_drives` executables (ros2_ws/install, build first), runs the master in
this process at each rate for --duration seconds with a small sinusoid on all sliders, and prints:
deadline misses (SYNC later than cycle.deadline_tolerance x period after its absolute deadline, plus dropped
deadlines), SYNC period jitter |period - nominal| p50/p99/max as sent by the master and as received by a passive
listener on the hub, compute time (wake-up -> SYNC sent), TPDO freshness, and bus load (worst-case budget from the
mapping, and measured from the frames the listener saw, with worst-case stuffing).

    . .venv/bin/activate && (cd ros2_ws && colcon build) && python bench/bench_can_cycle.py            # 2 x 120 s
    python bench/bench_can_cycle.py --duration 10 --rates 250                                           # smoke run

At 500 Hz the default mapping (with the velocity-offset RPDO) needs 112 % of 1 Mbit/s; the benchmark then drops
velocity_offset (84 %) and raises bus.max_load to 0.9 for the run, and says so.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tests"), str(REPO / "src" / "hexaglide_drivers"), str(REPO / "src" / "hexaglide_kinematics")]


class Listener(threading.Thread):
    """Passive client on the hub: SYNC arrival times and worst-case bits of every frame."""

    def __init__(self, url: str):
        super().__init__(daemon=True)
        import can
        self.bus = can.Bus(interface="remote", channel=url)
        self.stop_ev = threading.Event()
        self.sync_t: list[float] = []
        self.bits = 0
        self.frames = 0
        self.t0 = None
        self.t1 = None
        self.counting = False

    def run(self) -> None:
        from hexaglide_drivers.budget import frame_bits
        while not self.stop_ev.is_set():
            msg = self.bus.recv(0.2)
            if msg is None or not self.counting:
                continue
            now = time.monotonic()
            if self.t0 is None:
                self.t0 = now
            self.t1 = now
            self.frames += 1
            self.bits += frame_bits(min(8, len(msg.data)))
            if msg.arbitration_id == 0x080:
                self.sync_t.append(now)

    def close(self) -> None:
        self.stop_ev.set()
        self.join(2.0)
        self.bus.shutdown()


def pct(a: np.ndarray) -> str:
    return f"p50 {np.percentile(a, 50):7.3f}  p99 {np.percentile(a, 99):7.3f}  max {np.max(a):8.3f}"


def run_rate(rate: float, duration: float, port: int, args) -> dict:
    from hexaglide_drivers.budget import bus_budget
    from hexaglide_drivers.config import load_drive_config
    from hexaglide_drivers.master import CycleCommand, DriveMaster
    period = 1.0 / rate
    over = {"bus": {"interface": "remote", "port": port}, "cycle": {"period": period, "max_missed_tpdo": 1000,
            "spin_margin": args.spin_margin, "realtime_priority": args.rt_priority},
            "master": {"sdo_timeout": 2.0, "state_timeout": 20.0, "boot_timeout": 20.0},
            "drives": {"heartbeat_period": 0.4, "master_heartbeat_timeout": 2.0}}
    note = ""
    cfg = load_drive_config(overrides=over)
    if not bus_budget(cfg).ok:
        over["pdo"] = {"rpdo": [["target_position", "torque_offset", "controlword"]]}
        over["bus"]["max_load"] = 0.9
        cfg = load_drive_config(overrides=over)
        note = " (velocity_offset RPDO dropped and bus.max_load raised to 90 % for this rate)"
    master = DriveMaster(cfg)
    listener = Listener(f"ws://127.0.0.1:{port}/") if args.listener else None
    if listener is not None:
        listener.start()
    try:
        budget = master.configure()
        master.home()
        master.enable()
        stop = threading.Event()
        n = int(round(duration * rate))
        fresh = np.zeros(n + 10, dtype=bool)
        state = {"i": 0, "p0": None}
        w = 2 * np.pi * 0.2

        def fn(fb):
            i = state["i"]
            if state["p0"] is None:
                state["p0"] = fb.position.copy()
            if i < fresh.size:
                fresh[i] = fb.fresh.all()
            state["i"] = i + 1
            if i + 1 >= n:
                stop.set()
            t = i * period
            return CycleCommand(position=state["p0"] + 0.002 * np.sin(w * t), velocity=np.full(6, 0.002 * w * np.cos(w * t)))

        if listener is not None:
            listener.counting = True
        th = threading.Thread(target=master.run, args=(fn, stop))
        th.start()
        th.join(duration * 3 + 60)
        if listener is not None:
            listener.counting = False
        st = master.timing.stats()
        faults = master.faults()
    finally:
        master.shutdown()
        if listener is not None:
            listener.close()
    if listener is not None:
        sync = np.asarray(listener.sync_t)
        lper = np.diff(sync) * 1e3 if sync.size > 2 else np.zeros(1)
        span = (listener.t1 - listener.t0) if listener.t0 and listener.t1 else float("nan")
        meas_load = listener.bits / span / cfg.bus.bitrate if span and span > 0 else float("nan")
        frames = listener.frames
    else:
        lper, span, meas_load, frames = None, float("nan"), float("nan"), 0
    print(f"\n=== {rate:g} Hz, {duration:g} s{note}")
    print(budget.table())
    tot = st["cycles"] + st["skipped"]
    print(f"cycles {st['cycles']}  missed deadlines {st['missed']} = {100 * st['missed'] / max(1, tot):.3f} % "
          f"(late > {st['tolerance_ms']:.2f} ms, incl. {st['skipped']} dropped deadlines)")
    if "jitter_ms" in st:
        print(f"SYNC period jitter at the master [ms]    {pct(np.abs(np.diff(master.timing.sync_ns[:min(st['cycles'], master.timing.size)]) / 1e6 - period * 1e3))}")
        if lper is not None:
            print(f"SYNC period jitter at a listener [ms]    {pct(np.abs(lper - period * 1e3))}")
        print(f"SYNC lateness vs deadline [ms]           {pct(master.timing.late_ns[:min(st['cycles'], master.timing.size)] / 1e6)}")
        print(f"compute (feedback+cycle+RPDOs) [ms]    {pct(master.timing.compute_ns[:min(st['cycles'], master.timing.size)] / 1e6)}")
    print(f"TPDO fresh in {100 * fresh[:min(n, state['i'])].mean():.2f} % of cycles; "
          f"bus load measured {100 * meas_load:.1f} % ({frames} frames in {span:.1f} s), "
          f"budget {100 * budget.load:.1f} %")
    if faults:
        print("faults during the run:", "; ".join(faults)[:400])
    return {"rate": rate, "stats": st, "load": budget.load, "measured_load": meas_load}


def run_loop_only(rate: float, duration: float, args) -> None:
    """The scheduling loop alone: DriveMaster.run on an in-process virtual bus without drives (no hub, no mock)."""
    from hexaglide_drivers.config import load_drive_config
    from hexaglide_drivers.master import CycleCommand, DriveMaster
    period = 1.0 / rate
    over = {"bus": {"interface": "virtual", "channel": "bench_loop", "max_load": 0.9},
            "pdo": {"rpdo": [["target_position", "torque_offset", "controlword"]]},
            "cycle": {"period": period, "max_missed_tpdo": 1000, "spin_margin": args.spin_margin,
                      "realtime_priority": args.rt_priority}}
    master = DriveMaster(load_drive_config(overrides=over))
    master.configured = master.homed = True        # no drives on this bus: measure the loop, not the devices
    n = int(round(duration * rate))
    stop = threading.Event()
    count = [0]

    def fn(fb):
        count[0] += 1
        if count[0] >= n:
            stop.set()
        return CycleCommand(position=fb.position)
    try:
        st = master.run(fn, stop)
    finally:
        master.configured = False
        master.shutdown()
    tot = st["cycles"] + st["skipped"]
    print(f"\n=== loop only (virtual bus, no drives), {rate:g} Hz, {duration:g} s, SCHED_FIFO {args.rt_priority}")
    print(f"cycles {st['cycles']}  missed deadlines {st['missed']} = {100 * st['missed'] / max(1, tot):.3f} % "
          f"(late > {st['tolerance_ms']:.2f} ms, incl. {st['skipped']} dropped)")
    for key, label in (("jitter_ms", "SYNC period jitter [ms]"), ("late_ms", "SYNC lateness [ms]"),
                       ("compute_ms", "compute [ms]")):
        if key in st:
            print(f"{label:<40} p50 {st[key]['p50']:7.3f}  p99 {st[key]['p99']:7.3f}  max {st[key]['max']:8.3f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0, help="seconds per rate (>= 120 for the figures)")
    ap.add_argument("--rates", type=float, nargs="+", default=[250.0, 500.0])
    ap.add_argument("--spin-margin", type=float, default=0.0004, help="cycle.spin_margin [s]")
    ap.add_argument("--rt-priority", type=int, default=20,
                    help="SCHED_FIFO priority of the master's cycle thread (its bus receive thread gets one less; 0 = off)")
    ap.add_argument("--mock-rt", type=int, default=15, help="SCHED_FIFO priority of the mock's SYNC thread (0 = off)")
    ap.add_argument("--hub-rt", type=int, default=0,
                    help="SCHED_FIFO priority of the hub's threads (default off: the pure-Python hub needs ~1.5 cores "
                         "here and at FIFO it starves the master and trips the kernel's RT throttling)")
    ap.add_argument("--listener", action=argparse.BooleanOptionalAction, default=True,
                    help="a passive hub client measuring bus load and SYNC arrival jitter (one more client to serve)")
    ap.add_argument("--mechanism", default="full", choices=["full", "rigid"], help="mock plant")
    ap.add_argument("--loop-only", action="store_true",
                    help="measure only the master's scheduling loop on an in-process virtual bus (no hub, no mock)")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    logging.getLogger("canopen").setLevel(logging.ERROR)
    if args.loop_only:
        logging.getLogger("hexaglide_drivers").setLevel(logging.CRITICAL)   # no drives: TPDO faults are expected
        load = os.getloadavg()
        print(f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
        for rate in args.rates:
            run_loop_only(rate, args.duration, args)
        return 0
    import rosproc
    load = os.getloadavg()
    print(f"SCHED_FIFO priorities: master cycle {args.rt_priority}, hub {args.hub_rt}, mock SYNC thread "
          f"{args.mock_rt} (0 = normal scheduling); mock plant: {args.mechanism}")
    print(f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start "
          f"(shared with other users: figures are pessimistic)")
    port = rosproc.free_port()
    env = rosproc.ros_env()
    hub = rosproc.start_installed("hexaglide_drivers", "can_hub", ["--port", port, "--channel", "bench",
                                                                   "--rt-priority", args.hub_rt], env=env)
    try:
        rosproc.wait_for(lambda: rosproc.port_open(port), 20, message="can_hub did not start")
        mock = rosproc.start_installed("hexaglide_drivers", "mock_drives", env=env,
                                       ros_args=rosproc.params(port=port, mechanism=args.mechanism,
                                                               realtime_priority=args.mock_rt)
                                       + ["-p", 'overrides:="{mock: {sync_timeout: 1.0}}"'])
        try:
            mock.wait_for_log(r"mock drives up", timeout=60)
            for rate in args.rates:
                run_rate(rate, args.duration, port, args)
        finally:
            mock.stop()
    finally:
        hub.stop()
    load = os.getloadavg()
    print(f"\nload average at the end {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
