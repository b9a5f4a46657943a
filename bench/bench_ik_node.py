"""Benchmark: ik_solver as an installed process — start-up time and PoseStamped -> JointState round trip.

Run after setup: ``.venv/bin/python bench/bench_ik_node.py [--n 500]``. Prints figures; asserts nothing.
The machine may be loaded by other work: quote the figures with that caveat.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src" / "hexaglide_kinematics"))

import rosproc  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=500, help="round trips")
    args = ap.parse_args()
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from hexaglide_kinematics import load_robot
    from hexaglide_kinematics import rotations as rot

    robot = load_robot()
    dom = rosproc.allocate_domain()
    with rosproc.use_domain(dom):
        t0 = time.monotonic()
        proc = rosproc.start_installed("hexaglide_kinematics", "ik_solver", env=rosproc.ros_env(dom))
        try:
            proc.wait_for_log("ik_solver ready", timeout=120)
            t_ready = time.monotonic() - t0
            with rosproc.RosTestNode("bench_ik_probe", domain_id=dom) as rt:
                got = rt.subscribe_collect("/hexaglide/ik/joint_states", JointState)
                pub = rt.publisher("/hexaglide/setpoint/pose", PoseStamped)
                rt.wait_for_subscribers(pub, timeout=60)
                rt.wait_for_publishers("/hexaglide/ik/joint_states", timeout=60)
                t_disc = time.monotonic() - t0
                msg = PoseStamped()
                msg.header.frame_id = "hexaglide_base"
                q = rot.rpy_to_quat(robot.home_pose[3:])
                msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z, msg.pose.orientation.w = q
                lat = []
                for k in range(args.n):
                    msg.pose.position.x = 0.05 * np.sin(k / 20.0)
                    msg.pose.position.z = float(robot.home_pose[2])
                    before = len(got)
                    ts = time.perf_counter()
                    pub.publish(msg)
                    rosproc.wait_for(lambda: len(got) > before, 10.0, 0.0002)
                    lat.append(time.perf_counter() - ts)
            lat_us = np.array(lat) * 1e6
            print(f"ik_solver start to 'ready' log: {t_ready:.2f} s; to matched pub/sub: {t_disc:.2f} s")
            print(f"pose -> joint_state round trip over {args.n}: median {np.median(lat_us):.0f} us, "
                  f"p99 {np.percentile(lat_us, 99):.0f} us, max {lat_us.max():.0f} us "
                  f"(includes this process's 0.2 ms polling)")
        finally:
            rc = proc.stop()
            print(f"ik_solver stopped by {proc.stopped_by}, rc {rc}")
    rosproc.release_domain(dom)
    return 0


if __name__ == "__main__":
    sys.exit(main())
