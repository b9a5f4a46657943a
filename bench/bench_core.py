#!/usr/bin/env python3
"""Benchmark of the physics core (issue 2): single-pose latency and batch throughput. Prints figures only.

Single pose, along motion law 1 (x = 0.5 sin(2 pi 0.7 t), the fastest thesis law) sampled at the 250 Hz control
rate: ik, ik_velocity + ik_acceleration, fk warm-started from the previous cycle's pose (the controller's case) and
from a prediction pose + twist dt, full inverse dynamics, and the sum per cycle. Batch: full inverse dynamics in
poses/s on one core.

Usage: .venv/bin/python bench/bench_core.py [--cycles 5000] [--batch 100000]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "src", "hexaglide_kinematics"))
from hexaglide_kinematics import load_robot  # noqa: E402


def stats(ns: list[int]) -> str:
    us = np.asarray(ns) / 1e3
    return f"p50 {np.percentile(us, 50):7.1f} us   p99 {np.percentile(us, 99):7.1f} us   max {us.max():8.1f} us"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=5000)
    ap.add_argument("--batch", type=int, default=100000)
    args = ap.parse_args()
    robot = load_robot()
    dt, w = 0.004, 2 * np.pi * 0.7
    t = np.arange(args.cycles + 1) * dt
    pose = np.tile(robot.home_pose, (len(t), 1))
    twist, accel = np.zeros_like(pose), np.zeros_like(pose)
    # motion law 1 plus a small orientation wobble so that every term of the model is exercised
    pose[:, 0], twist[:, 0], accel[:, 0] = 0.5 * np.sin(w * t), 0.5 * w * np.cos(w * t), -0.5 * w * w * np.sin(w * t)
    pose[:, 5] = 0.05 * np.sin(w * t)
    twist[:, 5], accel[:, 5] = 0.05 * w * np.cos(w * t), -0.05 * w * w * np.sin(w * t)
    lam = robot.ik(pose)
    clock = time.perf_counter_ns
    rec: dict[str, list[int]] = {k: [] for k in ("ik", "ik_velocity+ik_acceleration", "fk warm (previous cycle)",
                                                 "fk warm (predicted)", "inverse_dynamics full", "sum")}
    iters_prev, iters_pred = [], []
    for k in range(1, len(t)):
        p, tw, ac = pose[k], twist[k], accel[k]
        t0 = clock()
        robot.ik(p)
        t1 = clock()
        robot.ik_velocity(p, tw)
        robot.ik_acceleration(p, tw, ac)
        t2 = clock()
        res = robot.fk_solve(lam[k], pose[k - 1])
        t3 = clock()
        robot.inverse_dynamics(p, tw, ac)
        t4 = clock()
        guess = pose[k - 1] + twist[k - 1] * dt
        t5 = clock()
        res2 = robot.fk_solve(lam[k], guess)
        t6 = clock()
        assert bool(res.converged) and bool(res2.converged)
        iters_prev.append(res.iterations)
        iters_pred.append(res2.iterations)
        rec["ik"].append(t1 - t0)
        rec["ik_velocity+ik_acceleration"].append(t2 - t1)
        rec["fk warm (previous cycle)"].append(t3 - t2)
        rec["fk warm (predicted)"].append(t6 - t5)
        rec["inverse_dynamics full"].append(t4 - t3)
        rec["sum"].append((t4 - t0))
    print(f"physics core, single pose, {args.cycles} cycles of motion law 1 at 250 Hz (Python {sys.version.split()[0]},"
          f" numpy {np.__version__}, load average {os.getloadavg()[0]:.2f})")
    for name, ns in rec.items():
        print(f"  {name:32s} {stats(ns)}")
    print(f"  fk iterations: previous-cycle guess mean {np.mean(iters_prev):.2f}, predicted guess mean "
          f"{np.mean(iters_pred):.2f}")
    pred_sum = np.array(rec["ik"]) + np.array(rec["ik_velocity+ik_acceleration"]) + np.array(
        rec["fk warm (predicted)"]) + np.array(rec["inverse_dynamics full"])
    print(f"  {'sum with predicted fk guess':32s} {stats(list(pred_sum))}")
    print("  target: sum <= 150 us p99")

    rng = np.random.default_rng(0)
    n = args.batch
    span = np.array([0.4, 0.25, 0.2, 0.2, 0.2, 0.2])
    P = robot.home_pose + rng.uniform(-1, 1, (n, 6)) * span
    T, A = rng.normal(size=(n, 6)), rng.normal(size=(n, 6))
    for chunk in (10000, n):
        reps = max(1, 200000 // chunk)
        best = np.inf
        for _ in range(reps):
            t0 = time.perf_counter()
            for i in range(0, n, chunk):
                robot.inverse_dynamics(P[i:i + chunk], T[i:i + chunk], A[i:i + chunk])
            best = min(best, time.perf_counter() - t0)
        print(f"batch full inverse dynamics, chunk {chunk:6d}: {n / best:10.0f} poses/s (target >= 300k/s)")


if __name__ == "__main__":
    main()
