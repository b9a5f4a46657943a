#!/usr/bin/env python3
"""F9 set-up as a benchmark: the setpoint -> RPDO delay when the setpoints cross the link between two hosts.

Two hosts made here (tests/netlab.py: network namespaces on a bridge inside a private namespace of this script):
the "rig" runs the mock drives and the controller (adapter + real-time core) on a udp_multicast CAN bus routed to
its ``lo``; the "tunnel" runs sea_state. DDS crosses the veth with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET. After the
rig tracks, the controller's statistics are reset and read after ``--seconds``: setpoint (DDS source timestamp on
the tunnel host) -> RPDO p99 and max, received -> RPDO p99, missed deadlines. Then one partition: the time from the
cut to ``holding`` and from the restore to ``tracking`` again.

    source scripts/env.sh && ../shared/tools/quiet-run python bench/bench_partition.py [--seconds 60]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tests")]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="tracking time the statistics cover")
    args = ap.parse_args()
    from hexaglide_drivers.netns import enter_private_network
    why = enter_private_network()
    if why:
        raise SystemExit(f"bench_partition needs a private network namespace: {why}")
    import rosproc
    from diagnostic_msgs.msg import DiagnosticArray
    from hil_helpers import diag, state, trigger
    from netlab import NetLab
    from rosproc import ProcessManager, RosTestNode, installed_executable, params, udp_port, wait_for

    dom = rosproc.allocate_domain()
    mgr = ProcessManager(rosproc.ros_env(dom), Path(tempfile.mkdtemp(prefix="bench_f9_")))

    def start(host, pkg: str, exe: str, **values):
        cmd = [*host.prefix, str(installed_executable(pkg, exe)), "--ros-args", *params(**values)]
        return mgr.start_cmd(cmd, name=f"{host.name}_{exe}", env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})

    print(f"# load before: {os.getloadavg()}", flush=True)
    try:
        with NetLab() as lab:
            rig, tunnel = lab.add("rig"), lab.add("tunnel")
            group = "239.74.163.2"
            rig.ip("route", "add", f"{group}/32", "dev", "lo")
            rig.ip("link", "set", "lo", "multicast", "on")
            bus = {"interface": "udp_multicast", "channel": group, "port": udp_port()}
            start(rig, "hexaglide_drivers", "mock_drives", **bus, realtime_priority=30).wait_for_log(
                "mock drives up", timeout=60)
            start(rig, "hexaglide_hil", "controller", **{f"bus_{k}": v for k, v in bus.items()})
            start(tunnel, "hexaglide_hil", "sea_state", duration=args.seconds + 120.0, ramp_time=2.0)
            with rosproc.use_domain(dom), RosTestNode(netns_pid=rig.pid, discovery_range="SUBNET") as rt:
                rt.subscribe_collect("/diagnostics", DiagnosticArray)
                wait_for(lambda: diag(rt, "controller: state").get("homed") == "True", 90)
                assert trigger(rt, "arm").success
                wait_for(lambda: state(rt) == "tracking", 60)
                time.sleep(5.0)
                assert trigger(rt, "reset_statistics").success
                time.sleep(args.seconds)
                tim = diag(rt, "controller: timing")
                print(f"\nsetpoints across the link, {args.seconds:.0f} s at 4 ms: setpoint -> RPDO p99 "
                      f"{tim.get('setpoint_to_rpdo_p99_ms')} ms (max {tim.get('setpoint_to_rpdo_max_ms')} ms), "
                      f"received -> RPDO p99 {tim.get('received_to_rpdo_p99_ms')} ms, missed deadlines "
                      f"{tim.get('missed_deadlines')} of {tim.get('cycles')}", flush=True)
                t0 = time.monotonic()
                lab.cut("tunnel")
                wait_for(lambda: state(rt) == "holding", 10)
                t_hold = time.monotonic() - t0
                time.sleep(2.0)
                t0 = time.monotonic()
                lab.restore("tunnel")
                wait_for(lambda: state(rt) == "tracking", 60)
                t_back = time.monotonic() - t0
                print(f"partition: cut -> holding {t_hold:.2f} s; restore -> tracking again {t_back:.2f} s "
                      "(DDS rediscovery + soft start)")
    finally:
        mgr.stop_all()
        rosproc.release_domain(dom)
    print(f"# load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
