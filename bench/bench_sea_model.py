"""Benchmark: HIL sea model — step cost, real-time factor, end-to-end delay wrench sample -> setpoint.

Run after setup: ``.venv/bin/python bench/bench_sea_model.py [--steps 20000] [--n-steps 20] [--no-ros]``.
Prints figures; asserts nothing. The machine may be loaded by other work: quote the figures with that caveat.

1. Library (this process, single-threaded BLAS): FloaterModel step (exact-ZOH state update, 64 states),
   SeaModel.step (+ JONSWAP excitation of 200 components, aero input, divergence check), SeaModel.setpoints
   (prediction to t + delay + horizon, TCP mapping, clamp; robot.check batched every 5th call) -> p50/p99 [us],
   and the real-time factor of a node tick (2 model steps at 200 Hz + 1 setpoint message at 100 Hz).
2. Multi-process: the installed ``sea_model`` node; this process publishes /hexaglide/balance/wrench at 100 Hz
   and steps it; the delay is measured from the wrench sample's header stamp to (a) the compensated aero wrench
   the node republishes with that stamp, (b) the first /hexaglide/setpoint/trajectory whose acceleration reflects
   the step (the model acceleration is algebraic in the force, so it changes at the first model step that uses
   the sample), by receive time and by the setpoint's header stamp. The aero low-pass is off here
   (aero.filter_hz 0); with it on, its group delay sqrt(2)/(2 pi f_c) (150 ms at the default 1.5 Hz) adds.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
for sub in ("tests", "src/hexaglide_kinematics", "src/hexaglide_hil", "src/hexaglide_drivers"):
    sys.path.insert(0, str(ROOT / sub))


def _pct(x) -> str:
    x = np.asarray(x) * 1e6
    return f"p50 {np.percentile(x, 50):8.1f} us  p99 {np.percentile(x, 99):8.1f} us  mean {x.mean():8.1f} us"


def bench_library(steps: int) -> None:
    from hexaglide_hil.sea.floater import FloaterModel, load_floater
    from hexaglide_hil.sea.sea_model import SeaModel, SeaModelConfig
    from hexaglide_kinematics import load_robot

    p = load_floater()
    t0 = time.perf_counter()
    fm = FloaterModel(p, 0.005 * 75 ** 0.5)
    t_build = time.perf_counter() - t0
    print(f"floater model: {fm.n_states} states ({fm.rad.n} radiation), build incl. radiation fit {t_build:.2f} s")
    st = fm.state.copy()
    f = np.zeros(6)
    dts = np.empty(steps)
    for i in range(steps):
        t = time.perf_counter()
        st = fm.step_state(st, f)
        dts[i] = time.perf_counter() - t
    print(f"FloaterModel.step_state      {_pct(dts)}")

    robot = load_robot()
    sea = SeaModel(SeaModelConfig(), floater=p, workspace_check=lambda q: robot.check(q).ok)
    sea.set_aero(np.array([2.4, 0, 0, 0, 4.1, 0]), t=0.0)
    sea.aero_t = 1e12                       # keep the input fresh for the benchmark
    dts = np.empty(steps)
    for i in range(steps):
        t = time.perf_counter()
        sea.step()
        dts[i] = time.perf_counter() - t
    print(f"SeaModel.step (JONSWAP 200)  {_pct(dts)}")
    n_sp = max(200, steps // 20)
    dts = np.empty(n_sp)
    for i in range(n_sp):
        t = time.perf_counter()
        sea.setpoints()
        dts[i] = time.perf_counter() - t
    print(f"SeaModel.setpoints (6 pts)   {_pct(dts)}")
    # real-time factor of the node's work: per 10 ms tick two 5 ms steps and one setpoint message
    n_tick = max(200, steps // 10)
    t = time.perf_counter()
    for i in range(n_tick):
        sea.step()
        sea.step()
        sea.setpoints()
    wall = time.perf_counter() - t
    print(f"real-time factor (model time / compute time, 200 Hz steps + 100 Hz setpoints): "
          f"{n_tick * 0.01 / wall:.1f}x  ({1e6 * wall / n_tick:.0f} us per 10 ms tick)")


def bench_ros(n_steps: int) -> None:
    import rosproc
    from geometry_msgs.msg import WrenchStamped
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from hexaglide_hil import setpoint_msgs as spm

    dom = rosproc.allocate_domain()
    with rosproc.use_domain(dom):
        proc = rosproc.start_installed("hexaglide_hil", "sea_model", env=rosproc.ros_env(dom), ros_args=rosproc.params(
            **{"waves.kind": "none", "aero.ramp_time": 0.0, "aero.filter_hz": 0.0, "prediction.delay_mode": "off",
               "compensation.inertial": False, "diagnostics_period": 1.0}))
        try:
            proc.wait_for_log("sea_model ready", timeout=120)
            with rosproc.RosTestNode("bench_sea_probe", domain_id=dom) as rt:
                sp_times: list = []
                aero_lat: list = []

                def on_sp(msg):
                    now = time.time_ns()
                    _, _, _, _, _, acc = spm.parse_trajectory(msg)
                    sp_times.append((now, spm.stamp_to_ns(msg.header.stamp), acc[0, 0]))

                def on_aero(msg):
                    aero_lat.append((time.time_ns() - spm.stamp_to_ns(msg.header.stamp), msg.wrench.force.x))

                rt.node.create_subscription(MultiDOFJointTrajectory, "/hexaglide/setpoint/trajectory", on_sp, 50)
                rt.node.create_subscription(WrenchStamped, "/hexaglide/sea_model/aero_wrench", on_aero, 50)
                pub = rt.publisher("/hexaglide/balance/wrench", WrenchStamped)
                rt.wait_for_subscribers(pub, timeout=30)
                t_end = time.time() + 30
                while not sp_times and time.time() < t_end:
                    time.sleep(0.05)
                level = 0.0
                d_recv, d_stamp, steps_t = [], [], []
                rng = np.random.default_rng(1)
                for k in range(n_steps):
                    # hold the level for a while, then a step at a random phase of the 100 Hz stream
                    for _ in range(int(30 + rng.integers(0, 20))):
                        m = WrenchStamped()
                        m.header.stamp = spm.ns_to_stamp(time.time_ns())
                        m.header.frame_id = "hexaglide_base"
                        m.wrench.force.x = level
                        pub.publish(m)
                        time.sleep(0.01)
                    level = 5.0 if level == 0.0 else 0.0
                    t_w = time.time_ns()
                    m = WrenchStamped()
                    m.header.stamp = spm.ns_to_stamp(t_w)
                    m.header.frame_id = "hexaglide_base"
                    m.wrench.force.x = level
                    n0 = len(sp_times)
                    acc_before = sp_times[-1][2]
                    pub.publish(m)
                    steps_t.append((t_w, n0, acc_before, level))
                    # keep publishing the new level until the response shows up
                    t_lim = time.time() + 2.0
                    found = None
                    while time.time() < t_lim and found is None:
                        time.sleep(0.002)
                        for (recv, stamp, acc) in sp_times[n0:]:
                            if abs(acc - acc_before) > 1e-4:
                                found = (recv, stamp)
                                break
                    if found:
                        d_recv.append((found[0] - t_w) * 1e-9)
                        d_stamp.append((found[1] - t_w) * 1e-9)
                lat = np.array([a for a, _ in aero_lat]) * 1e-9
                print(f"multi-process ({n_steps} wrench steps, 100 Hz wrench stream, 100 Hz setpoints):")
                if lat.size:
                    print(f"  wrench stamp -> compensated aero wrench received: p50 {np.median(lat) * 1e3:.2f} ms, "
                          f"p99 {np.percentile(lat, 99) * 1e3:.2f} ms")
                if d_recv:
                    print(f"  wrench stamp -> first setpoint reflecting it, received: p50 "
                          f"{np.median(d_recv) * 1e3:.2f} ms, p99 {np.percentile(d_recv, 99) * 1e3:.2f} ms, "
                          f"max {np.max(d_recv) * 1e3:.2f} ms ({len(d_recv)}/{n_steps} steps detected)")
                    print(f"  wrench stamp -> that setpoint's header stamp (model time it was computed for): p50 "
                          f"{np.median(d_stamp) * 1e3:.2f} ms, p99 {np.percentile(d_stamp, 99) * 1e3:.2f} ms")
                else:
                    print("  no step response detected")
        finally:
            proc.stop()
            rosproc.release_domain(dom)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000, help="library steps")
    ap.add_argument("--n-steps", type=int, default=20, help="wrench steps in the multi-process part")
    ap.add_argument("--no-ros", action="store_true", help="library part only")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} (shared; figures are indicative)")
    bench_library(args.steps)
    if not args.no_ros:
        bench_ros(args.n_steps)
    return 0


if __name__ == "__main__":
    sys.exit(main())
