#!/usr/bin/env python3
"""Benchmark of the HIL controller (issue 4): prints figures, asserts nothing.

Part A (library, no ROS): per-cycle compute time of ``Controller.cycle`` (p50/p99/max, excluding CAN I/O) while
tracking motion law 1 (thesis Table 2-3: x = 0.5 sin(2 pi 0.7 t)) on the fast path, during the soft start (slow
path: FK + twist/accel + inverse dynamics in the cycle), and the cost of validating one setpoint message.

Part B (multi-process: CAN hub, mock drives, controller as installed executables; ``--duration`` seconds, default
600): missed deadlines at 250 Hz (from the controller's timing diagnostics, i.e. the master's SYNC timing),
setpoint-to-RPDO latency (a CAN listener on the hub timestamps the first RPDO that reflects a small setpoint
step), and motion law 1 TCP RMS tracking error with and without the full feedforward.

    python bench/bench_controller.py                 # both parts, 10 min of part B
    python bench/bench_controller.py --duration 60   # shorter
    python bench/bench_controller.py --library-only
"""
from __future__ import annotations

import argparse
import os
import struct
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

REPO = Path(__file__).resolve().parents[1]
for sub in ("src/hexaglide_kinematics", "src/hexaglide_drivers", "src/hexaglide_hil", "tests"):
    sys.path.insert(0, str(REPO / sub))

from hexaglide_drivers.cycle import CycleFeedback  # noqa: E402
from hexaglide_hil.control.controller import Controller  # noqa: E402
from hexaglide_hil.control.controller_config import ControllerConfig  # noqa: E402
from hexaglide_hil.control.supervisor import Setpoint  # noqa: E402
from hexaglide_kinematics import load_robot  # noqa: E402
from hexaglide_hil.sea.motion_laws import thesis_law  # noqa: E402

W = 2 * np.pi * 0.7
DT = 0.004


def law1(robot, t, amp=0.5):
    """Thesis motion law 1 (Table 2-3) with x amplitude ``amp``: pose, twist, acceleration (K, 6)."""
    return thesis_law("law1", robot.home_pose, amplitude=amp).sample(np.atleast_1d(np.asarray(t, dtype=float)))


def pct(a):
    a = np.asarray(a) * 1e6
    return f"p50 {np.percentile(a, 50):7.1f} us  p99 {np.percentile(a, 99):7.1f} us  max {a.max():8.1f} us"


def part_a(cycles: int) -> None:
    robot = load_robot()
    clock = SimpleNamespace(t=1000.0)
    for ff in ("full", "none"):
        ctl = Controller(robot, ControllerConfig(feedforward=ff), DT, clock=lambda: clock.t)
        t0 = clock.t
        lam = np.zeros(6)
        fb = lambda: CycleFeedback.simulated(lam)  # noqa: E731
        ctl.cycle(fb())
        ctl.arm()
        soft, track, submit = [], [], []
        for k in range(cycles + 1500):
            if k % 5 == 0:          # 50 Hz messages of 6 points, 10 ms apart (the sea_state default is 100 Hz)
                tt = clock.t + np.arange(6) * 0.01
                p, tw, ac = law1(robot, tt - t0)
                a = time.perf_counter()
                ctl.submit(Setpoint(clock.t, "hexaglide_base", tt, p, tw, ac, clock.t))
                submit.append(time.perf_counter() - a)
            a = time.perf_counter()
            cmd = ctl.cycle(fb())
            dt = time.perf_counter() - a
            lam = cmd.position
            (track if ctl.state == "tracking" else soft).append(dt)
            clock.t += DT
        print(f"[A] feedforward {ff:5s} tracking (fast path, {len(track)} cycles): {pct(track)}")
        print(f"[A] feedforward {ff:5s} soft start (slow path, {len(soft)} cycles): {pct(soft)}")
        print(f"[A] feedforward {ff:5s} setpoint validation + IK + dynamics of 6 points (ROS thread): {pct(submit)}")


def part_b(duration: float) -> None:
    import can
    from rosproc import ProcessManager, RosTestNode, allocate_domain, params, release_domain, ros_env, use_domain
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from hexaglide_hil import setpoint_msgs as spm

    robot = load_robot()
    dom = allocate_domain()
    import tempfile
    mgr = ProcessManager(ros_env(dom), Path(tempfile.mkdtemp(prefix="bench_controller_")))
    try:
        with use_domain(dom):
            hub = mgr.start_can_hub()
            mgr.start("hexaglide_drivers", "mock_drives", ros_args=params(interface="remote", channel=hub.channel,
                                                                          port=hub.port))
            mgr.start("hexaglide_hil", "controller", ros_args=params(bus_interface="remote", bus_channel=hub.channel,
                                                                       bus_port=hub.port))
            with RosTestNode("bench_controller") as rt:
                diags = rt.subscribe_collect("/diagnostics", DiagnosticArray)
                errs = rt.subscribe_collect("/hexaglide/tracking_error", TwistStamped)
                pub = rt.publisher(spm.TRAJECTORY_TOPIC, MultiDOFJointTrajectory)

                def diag(name):
                    for m in reversed(list(diags)):
                        for s in m.status:
                            if s.name == name:
                                return {kv.key: kv.value for kv in s.values}
                    return {}

                t_end = time.monotonic() + 120
                while diag("hexaglide/controller").get("homed") != "True":
                    if time.monotonic() > t_end:
                        raise RuntimeError("controller did not boot/home the mock drives:\n" +
                                           "\n".join(t for _, t in mgr.logs(20)))
                    time.sleep(0.2)
                mode = {"kind": "law", "amp": 0.5, "hold": None}
                t0 = time.time()
                alive = [True]
                sent = []

                def stream():
                    offs = np.arange(6) * 0.01
                    while alive[0]:
                        now = time.time()
                        if mode["kind"] == "law":
                            p, tw, ac = law1(robot, now - t0 + offs, mode["amp"])
                        else:
                            p = np.tile(mode["hold"], (6, 1))
                            tw = np.zeros_like(p)
                            ac = np.zeros_like(p)
                        pub.publish(spm.make_trajectory(int(now * 1e9), "hexaglide_base", offs, p, tw, ac))
                        sent.append((now, p[0, 0]))
                        time.sleep(0.01)
                th = threading.Thread(target=stream, daemon=True)
                th.start()
                r = rt.call_service(Trigger, "/hexaglide/controller/arm", Trigger.Request(), timeout=30)
                print(f"[B] arm: {r.success} {r.message}")

                def rms(seconds):
                    n0 = len(errs)
                    time.sleep(seconds)
                    e = np.array([[m.twist.linear.x] for m in list(errs)[n0:] if m.header.frame_id == "tracking"])
                    return (np.sqrt(np.mean(e ** 2)), np.max(np.abs(e)), len(e)) if len(e) else (np.nan, np.nan, 0)

                def set_ff(v):
                    req = SetParameters.Request()
                    req.parameters = [Parameter(name="feedforward", value=ParameterValue(
                        type=ParameterType.PARAMETER_STRING, string_value=v))]
                    rt.call_service(SetParameters, "/controller/set_parameters", req, timeout=20)

                time.sleep(4.0)
                timing0 = diag("hexaglide/controller/timing")
                t_run = max(duration - 40.0, duration * 0.5)
                r_full = rms(t_run)
                timing1 = diag("hexaglide/controller/timing")
                set_ff("none")
                time.sleep(3.0)
                r_none = rms(min(20.0, duration * 0.25))
                set_ff("full")
                # setpoint-to-RPDO latency: hold still, then 2 mm steps; a CAN listener timestamps the first RPDO1
                # of slider_1 whose target changes after each step is published
                mode["hold"] = np.asarray(robot.home_pose, dtype=float).copy()
                mode["kind"] = "hold"
                time.sleep(3.0)
                bus = can.Bus(interface="remote", channel=hub.url, receive_own_messages=False)
                lat = []
                try:
                    last = [None]
                    for i in range(40):
                        while bus.recv(0.0) is not None:
                            pass
                        h = mode["hold"].copy()
                        h[0] += 0.002 if i % 2 == 0 else -0.002
                        t_pub = time.time()
                        mode["hold"] = h
                        deadline = t_pub + 0.5
                        ref = None
                        while time.time() < deadline:
                            m = bus.recv(0.05)
                            if m is None or m.arbitration_id != 0x201 or len(m.data) < 4:
                                continue
                            tgt = struct.unpack_from("<i", bytes(m.data), 0)[0]
                            if ref is None:
                                ref = tgt
                            elif tgt != ref:
                                lat.append(time.time() - t_pub)
                                break
                        time.sleep(0.4)
                finally:
                    bus.shutdown()
                alive[0] = False
                th.join(2)
                t = timing1 or diag("hexaglide/controller/timing")
                cyc = int(t.get("cycles", 0)) - int(timing0.get("cycles", 0))
                miss = int(t.get("missed_deadlines", 0)) - int(timing0.get("missed_deadlines", 0))
                print(f"[B] 250 Hz over {t_run:.0f} s of motion law 1: {cyc} cycles, {miss} missed deadlines "
                      f"({100.0 * miss / max(cyc, 1):.3f} %), compute p50 {t.get('compute_p50_us')} us, "
                      f"p99 {t.get('compute_p99_us')} us, SYNC period jitter p99 {t.get('period_jitter_p99_us')} us")
                print(f"[B] motion law 1 TCP x error, full feedforward: RMS {r_full[0] * 1e3:.3f} mm, "
                      f"max {r_full[1] * 1e3:.3f} mm ({r_full[2]} samples)")
                print(f"[B] motion law 1 TCP x error, no feedforward:   RMS {r_none[0] * 1e3:.3f} mm, "
                      f"max {r_none[1] * 1e3:.3f} mm ({r_none[2]} samples); ratio {r_none[0] / r_full[0]:.1f}x")
                if lat:
                    la = np.array(lat) * 1e3
                    print(f"[B] setpoint publish -> first RPDO reflecting it: p50 {np.percentile(la, 50):.2f} ms, "
                          f"p99 {np.percentile(la, 99):.2f} ms, max {la.max():.2f} ms ({len(la)} steps)")
                else:
                    print("[B] setpoint-to-RPDO latency: no RPDO change observed")
    finally:
        mgr.stop_all()
        release_domain(dom)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=600.0, help="seconds of part B (default 600 = 10 min)")
    ap.add_argument("--cycles", type=int, default=5000, help="tracking cycles of part A")
    ap.add_argument("--library-only", action="store_true")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} (shared machine: figures are "
          f"upper bounds)")
    part_a(args.cycles)
    if not args.library_only:
        part_b(args.duration)


if __name__ == "__main__":
    main()
