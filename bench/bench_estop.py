#!/usr/bin/env python3
"""E-stop latency in cycles, and the recovery time of a lost CAN transport (docs/faults.md, F8).

In a private network namespace of its own: the mock drives and the controller (adapter + real-time core) at the
rig's 4 ms cycle, a motion-law stream from this process, and a passive listener on the udp_multicast CAN bus.
Each trial publishes ``estop`` (std_msgs/Bool true) and counts the SYNCs from that moment until the TPDOs of all six
drives report QUICK STOP ACTIVE; then recover, arm, track again. Prints p50 / p99 / max over the trials, and the
time from ``recover`` (transport back) to tracking after an F8 outage.

    source scripts/env.sh && ../shared/tools/quiet-run python bench/bench_estop.py [--trials 100]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tests")]


class Sniffer(threading.Thread):
    """Every SYNC time and every TPDO statusword on the bus (udp_multicast, passive)."""

    def __init__(self, group: str, port: int):
        super().__init__(daemon=True)
        import can
        self.bus = can.Bus(interface="udp_multicast", channel=group, port=port, fd=False)
        self.syncs: list[float] = []
        self.status: list[tuple[float, int, int]] = []     # (time, node, statusword)
        self.stop_ev = threading.Event()

    def run(self) -> None:
        while not self.stop_ev.is_set():
            m = self.bus.recv(0.1)
            if m is None:
                continue
            now = time.monotonic()
            if m.arbitration_id == 0x80:
                self.syncs.append(now)
            elif 0x181 <= m.arbitration_id <= 0x186 and len(m.data) >= 6:
                self.status.append((now, m.arbitration_id - 0x180, int.from_bytes(m.data[4:6], "little")))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=100)
    args = ap.parse_args()
    from hexaglide_drivers import cia402 as ds
    from hexaglide_drivers.netns import enter_private_network
    why = enter_private_network()
    if why:
        raise SystemExit(f"bench_estop needs a private network namespace: {why}")
    import rosproc
    from hil_helpers import SetpointStream, diag, state, trigger
    from rosproc import BusSpec, ProcessManager, RosTestNode, allocate_domain, ros_env, udp_port, use_domain, wait_for
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Bool
    from hexaglide_kinematics import load_robot

    spec = BusSpec("udp_multicast", BusSpec.GROUP, udp_port())
    dom = allocate_domain()
    mgr = ProcessManager(ros_env(dom), Path(tempfile.mkdtemp(prefix="bench_estop_")))
    sniff = Sniffer(spec.channel, spec.port)
    sniff.start()
    latencies, recovery, faults = [], None, []
    print(f"# load before: {os.getloadavg()}", flush=True)
    try:
        with use_domain(dom):
            mgr.start("hexaglide_drivers", "mock_drives", ros_args=rosproc.params(**spec.mock_params(),
                                                                                   realtime_priority=30))
            mgr.start("hexaglide_hil", "controller", ros_args=rosproc.params(
                **spec.controller_params(), setpoint_publishers=["hexaglide_test_probe"]))
            with RosTestNode() as rt:
                rt.subscribe_collect("/diagnostics", DiagnosticArray)
                wait_for(lambda: diag(rt, "controller: state").get("homed") == "True", 90)
                stream = SetpointStream(rt, load_robot(), amp=0.05)
                stream.on.set()
                estop = rt.publisher("/hexaglide/estop", Bool)
                for k in range(args.trials):
                    _track(rt, faults, trigger, state, wait_for)
                    time.sleep(0.2)
                    t0 = time.monotonic()
                    estop.publish(Bool(data=True))
                    wait_for(lambda: _all_quick_stop(sniff, t0, ds) is not None, 10)
                    t1 = _all_quick_stop(sniff, t0, ds)
                    latencies.append(sum(1 for s in sniff.syncs if t0 <= s <= t1))
                    if not wait_for(lambda: state(rt) == "estop", 10, raise_on_timeout=False):
                        faults.append(f"trial {k + 1}: state {state(rt)} after the e-stop")
                    assert trigger(rt, "recover").success
                    if k % 10 == 9:
                        print(f"  {k + 1} trials, last latency {latencies[-1]} SYNCs", flush=True)
                recovery = _f8_recovery(rt, spec, trigger, state, wait_for)
                stream.stop()
    finally:
        sniff.stop_ev.set()
        sniff.join(1.0)                 # its recv() returns within 0.1 s
        sniff.bus.shutdown()
        mgr.stop_all()
        rosproc.release_domain(dom)
    lat = np.array(latencies)
    print(f"\ne-stop topic -> all six drives in QUICK STOP ACTIVE, in SYNC periods (4 ms), {lat.size} trials: "
          f"p50 {np.percentile(lat, 50):.0f}, p99 {np.percentile(lat, 99):.0f}, max {lat.max()}")
    if recovery is not None:
        print(f"F8: recover (transport back) -> tracking again: {recovery:.2f} s")
    print(f"faults between the trials (each recovered and the trial run again): {len(faults)}")
    for f in faults:
        print(f"  {f}")
    print(f"# load after: {os.getloadavg()}")
    return 0


def _track(rt, faults: list, trigger, state, wait_for) -> None:
    """Arm until tracking; a fault on the way (e.g. a drive's TPDO missing) is recorded with its reason, recovered."""
    from hil_helpers import diag
    for _ in range(5):
        st = state(rt)
        if st == "tracking":
            return
        if st == "fault":
            faults.append(diag(rt, "controller: state").get("reason") or "fault")
            trigger(rt, "recover")
            wait_for(lambda: state(rt) != "fault", 30, raise_on_timeout=False)
            continue
        trigger(rt, "arm")
        wait_for(lambda: state(rt) in ("tracking", "fault"), 30, raise_on_timeout=False)
        if state(rt) == "tracking":
            return
    raise SystemExit(f"controller not tracking after 5 attempts: state {state(rt)}")


def _all_quick_stop(sniff: Sniffer, t0: float, ds) -> float | None:
    """Time of the first TPDO after t0 at which every node's latest statusword is QUICK STOP ACTIVE."""
    last: dict[int, int] = {}
    for t, node, sw in list(sniff.status):
        if t < t0:
            continue
        last[node] = sw
        if len(last) == 6 and all(ds.decode_state(v) == ds.QUICK_STOP_ACTIVE for v in last.values()):
            return t
    return None


def _f8_recovery(rt, spec, trigger, state, wait_for) -> float:
    """Lose the transport (unreachable route for the bus's group) for 2 s, then time recover -> arm -> tracking."""
    if state(rt) != "tracking":
        assert trigger(rt, "arm").success
        wait_for(lambda: state(rt) == "tracking", 30)
    subprocess.run(["ip", "route", "add", "unreachable", f"{spec.channel}/32"], check=True)
    try:
        wait_for(lambda: state(rt) == "fault", 10)
        time.sleep(2.0)
    finally:
        subprocess.run(["ip", "route", "del", "unreachable", f"{spec.channel}/32"], check=True)
    t0 = time.monotonic()
    trigger(rt, "recover")                        # re-boots the bus
    wait_for(lambda: trigger(rt, "recover").success, 60)
    assert trigger(rt, "arm").success
    wait_for(lambda: state(rt) == "tracking", 30)
    return time.monotonic() - t0


if __name__ == "__main__":
    sys.exit(main())
