#!/usr/bin/env python3
"""Benchmark of the physics core (issue 12): single-pose latency, limit check, batch throughput, mock plant step,
kernel start-up. Prints figures only; run it on a quiet machine (load average below 1: the figures are
latencies) and quote them with the load it prints.

Single pose, along motion law 1 (x = 0.5 sin(2 pi 0.7 t), the fastest thesis law, plus a yaw wobble) sampled at
the 250 Hz control rate: ik, ik_velocity + ik_acceleration, fk warm-started from the previous cycle's pose (the
controller's case), full inverse dynamics, and their sum per cycle; robot.check of one pose; batch full inverse
dynamics in poses/s on one core; SliderPlant.step at 250 Hz (4 sub-steps); the first cycle after warmup() against
the thousandth. Every figure is also measured, in the same run, on the numpy core of commit ``--baseline``
(extracted with ``git archive``) and printed as a ratio. Start-up: warmup() (core) and the plant kernel, in fresh
processes with an empty and then a filled kernel cache.

Usage: .venv/bin/python bench/bench_core.py [--cycles 5000] [--batch 200000] [--baseline a59ed9d] [--no-startup]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SRC = [REPO / "src" / "hexaglide_kinematics", REPO / "src" / "hexaglide_drivers"]
BASELINE = "a59ed9d"          # the numpy core before the compiled kernels
TARGETS = {"sum": 25.0, "check": 20.0, "plant": 50.0}     # p99 [us]
BATCH_TARGET = 2.0e6          # poses/s


def load() -> str:
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} ({os.cpu_count()} cores)"


# ----------------------------------------------------------------------------- measurement (runs in a worker)
def law1(robot, n: int, dt: float = 0.004):
    w = 2 * np.pi * 0.7
    t = np.arange(n + 1) * dt
    pose = np.tile(robot.home_pose, (len(t), 1))
    twist, accel = np.zeros_like(pose), np.zeros_like(pose)
    pose[:, 0], twist[:, 0], accel[:, 0] = 0.5 * np.sin(w * t), 0.5 * w * np.cos(w * t), -0.5 * w * w * np.sin(w * t)
    pose[:, 5] = 0.05 * np.sin(w * t)
    twist[:, 5], accel[:, 5] = 0.05 * w * np.cos(w * t), -0.05 * w * w * np.sin(w * t)
    return pose, twist, accel


def measure(cycles: int, batch: int) -> dict:
    """Every figure of this benchmark on the hexaglide_kinematics / hexaglide_drivers found on sys.path."""
    import hexaglide_kinematics as hk
    from hexaglide_kinematics import load_robot
    t0 = time.perf_counter()
    robot = load_robot()
    warm = getattr(hk, "warmup", None)
    if warm is not None:
        warm(robot)
    out: dict = {"startup_s": time.perf_counter() - t0, "compiled": warm is not None}
    pose, twist, accel = law1(robot, cycles)
    lam = robot.ik(pose)
    clock, cpu = time.perf_counter_ns, time.thread_time_ns
    names = ("ik", "ik_velocity+ik_acceleration", "fk warm (previous cycle)", "inverse_dynamics full", "sum", "check")
    rec: dict[str, list[int]] = {k: [] for k in names + ("sum cpu", "check cpu")}
    for k in range(1, len(pose)):
        p, tw, ac = pose[k], twist[k], accel[k]
        c0 = cpu()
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
        c1 = cpu()
        robot.check(p)
        c2 = cpu()
        t5 = clock()
        assert bool(res.converged)
        for name, v in zip(names + ("sum cpu", "check cpu"), (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0, t5 - t4,
                                                              c1 - c0, c2 - c1)):
            rec[name].append(v)
    out["single"] = {k: (np.asarray(v) / 1e3).tolist() for k, v in rec.items()}
    rng = np.random.default_rng(0)
    span = np.array([0.4, 0.25, 0.2, 0.2, 0.2, 0.2])
    P = robot.home_pose + rng.uniform(-1, 1, (batch, 6)) * span
    T, A = rng.normal(size=(batch, 6)), rng.normal(size=(batch, 6))
    robot.inverse_dynamics(P[:10], T[:10], A[:10])
    best = best_cpu = np.inf
    for _ in range(5):
        c0, t0 = time.thread_time(), time.perf_counter()
        robot.inverse_dynamics(P, T, A)
        best, best_cpu = min(best, time.perf_counter() - t0), min(best_cpu, time.thread_time() - c0)
    out["batch_per_s"], out["batch_per_cpu_s"] = batch / best, batch / best_cpu
    out["plant"], out["plant cpu"] = plant_steps(robot, cycles)
    return out


def plant_steps(robot, cycles: int) -> list[float]:
    """SliderPlant.step at 250 Hz, 4 sub-steps, servo tracking a 20 mm 0.5 Hz sinusoid [us per step]."""
    from hexaglide_drivers.config import load_drive_config
    from hexaglide_drivers.plant import PlantParams, SliderPlant
    plant = SliderPlant(PlantParams.from_config(load_drive_config()), robot)
    nsub, T = 4, 0.004
    x0 = plant.xm.copy()
    w = 2 * np.pi * 0.5
    z, on, vff = np.zeros(6), np.ones(6, bool), np.zeros((nsub, 6))
    out, out_cpu = [], []
    for k in range(min(cycles, 2500)):
        t = (k + np.arange(1, nsub + 1) / nsub) * T
        xr = x0 + (0.02 * np.sin(w * t))[:, None]
        voff = np.full(6, 0.02 * w * np.cos(w * (k + 1) * T))
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        plant.step(T, xr, vff, voff, z, on)
        t1 = time.perf_counter_ns()
        out.append((t1 - t0) / 1e3)
        out_cpu.append((time.thread_time_ns() - c0) / 1e3)
    return [out[1:], out_cpu[1:]]


def first_vs_thousandth(warm: bool = True) -> dict:
    """In a fresh process, with or without warmup(): the first control cycles (ik .. inverse dynamics) and the
    thousandth."""
    from hexaglide_kinematics import load_robot, warmup
    robot = load_robot()
    if warm:
        warmup(robot)
    pose, twist, accel = law1(robot, 1000)
    lam = robot.ik(pose)
    t = []
    for k in range(1, 1001):
        t0 = time.perf_counter_ns()
        p, tw, ac = pose[k], twist[k], accel[k]
        robot.ik(p)
        robot.ik_velocity(p, tw)
        robot.ik_acceleration(p, tw, ac)
        robot.fk_solve(lam[k], pose[k - 1])
        robot.inverse_dynamics(p, tw, ac)
        t.append((time.perf_counter_ns() - t0) / 1e3)
    return {"first": t[0], "second": t[1], "thousandth": t[999], "median": float(np.median(t))}


def startup(cache: str) -> dict:
    """warmup() of the core and the plant kernel in this (fresh) process, NUMBA_CACHE_DIR = ``cache``."""
    t0 = time.perf_counter()
    import hexaglide_kinematics as hk
    t_import = time.perf_counter() - t0
    info = hk.warmup()
    t1 = time.perf_counter()
    from hexaglide_drivers.plant import precompile
    precompile()
    return {"import": t_import, "core": info["seconds"], "plant": time.perf_counter() - t1,
            "cache": info["cache"], "kernels": info["kernels"]}


# ----------------------------------------------------------------------------- driver
def worker(mode: str, paths: list[Path], args: list[str], env_extra: dict | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(p) for p in paths), **(env_extra or {}))
    with tempfile.NamedTemporaryFile("r", suffix=".json") as fh:
        subprocess.run([sys.executable, __file__, "--worker", mode, "--json", fh.name, *args], env=env, check=True,
                       timeout=1800)
        return json.loads(Path(fh.name).read_text())


def baseline_tree(rev: str, into: Path) -> list[Path] | None:
    try:
        tar = subprocess.run(["git", "-C", str(REPO), "archive", rev, "src/hexaglide_kinematics",
                              "src/hexaglide_drivers", "config"], check=True, capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"baseline {rev}: not available ({exc}); no ratios")
        return None
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    return [into / "src" / "hexaglide_kinematics", into / "src" / "hexaglide_drivers"]


def pct(v, q) -> float:
    return float(np.percentile(np.asarray(v), q))


def row(name: str, new, old, unit: str = "us", target: float | None = None) -> str:
    tgt = f"  target p99 <= {target:g} {unit}: {'met' if pct(new, 99) <= target else 'MISSED'}" if target else ""
    ratio = f"   numpy {pct(old, 50):8.1f} / {pct(old, 99):8.1f}  ({pct(old, 50) / pct(new, 50):5.1f}x p50, " \
            f"{pct(old, 99) / pct(new, 99):5.1f}x p99)" if old is not None else ""
    return f"  {name:30s} p50 {pct(new, 50):7.1f}  p99 {pct(new, 99):7.1f} {unit}{ratio}{tgt}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=5000)
    ap.add_argument("--batch", type=int, default=200000)
    ap.add_argument("--baseline", default=BASELINE, help="git revision of the numpy core ('' = none)")
    ap.add_argument("--no-startup", action="store_true", help="skip the cold/warm start-up measurement")
    ap.add_argument("--startup-only", action="store_true", help="only the cold/warm start-up measurement")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--json", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        res = {"measure": lambda: measure(args.cycles, args.batch), "first": first_vs_thousandth,
               "first_cold": lambda: first_vs_thousandth(False),
               "startup": lambda: startup(os.environ.get("NUMBA_CACHE_DIR", ""))}[args.worker]()
        Path(args.json).write_text(json.dumps(res))
        return 0

    print(f"physics-core benchmark, {args.cycles} cycles of motion law 1 at 250 Hz (Python {sys.version.split()[0]}, "
          f"numpy {np.__version__}); before: {load()}")
    if args.startup_only:
        print_startup()
        print(f"after: {load()}")
        return 0
    common = ["--cycles", str(args.cycles), "--batch", str(args.batch)]
    new = worker("measure", SRC, common)
    old = None
    with tempfile.TemporaryDirectory() as tmp:
        paths = baseline_tree(args.baseline, Path(tmp)) if args.baseline else None
        if paths:
            old = worker("measure", paths, common, {"HEXAGLIDE_CONFIG_DIR": str(Path(tmp) / "config")})
    print(f"single pose (compiled kernels{'; numpy core ' + args.baseline + ' alongside' if old else ''}) [us]:")
    for name in ("ik", "ik_velocity+ik_acceleration", "fk warm (previous cycle)", "inverse_dynamics full"):
        print(row(name, new["single"][name], old["single"][name] if old else None))
    print(row("sum", new["single"]["sum"], old["single"]["sum"] if old else None, target=TARGETS["sum"]))
    print(row("sum, thread CPU time", new["single"]["sum cpu"], old["single"]["sum cpu"] if old else None))
    print(row("check() one pose", new["single"]["check"], old["single"]["check"] if old else None,
              target=TARGETS["check"]))
    print(row("check(), thread CPU time", new["single"]["check cpu"], old["single"]["check cpu"] if old else None))
    for key, label in (("batch_per_s", "wall"), ("batch_per_cpu_s", "CPU")):
        b_old = f"   numpy {old[key]:10.0f} poses/s ({new[key] / old[key]:.1f}x)" if old else ""
        print(f"  {'batch inverse dynamics, ' + label:30s} {new[key]:10.0f} poses/s on one core{b_old}  target >= "
              f"{BATCH_TARGET:.0f}: {'met' if new[key] >= BATCH_TARGET else 'MISSED'}")
    print(row("mock plant step (250 Hz, 4 sub)", new["plant"], old["plant"] if old else None, target=TARGETS["plant"]))
    print(row("plant step, thread CPU time", new["plant cpu"], old["plant cpu"] if old else None))
    print("  (thread CPU time: what the calls cost without the time the process waited for a core; wall p99 on "
          "this shared 2-core machine is set by preemption)")
    f, f0 = worker("first", SRC, []), worker("first_cold", SRC, [])
    print(f"  fresh process, first cycle after warmup(): {f['first']:.1f} us, second {f['second']:.1f} us, "
          f"thousandth {f['thousandth']:.1f} us (median of 1000: {f['median']:.1f} us); without warmup() the first "
          f"cycle takes {f0['first'] / 1e3:.1f} ms (kernels loaded from the cache on first use)")
    if not args.no_startup:
        print_startup()
    print(f"after: {load()}")
    return 0


def print_startup() -> None:
    """warmup() of the core and the plant kernel in fresh processes: an empty kernel cache, then the filled one."""
    with tempfile.TemporaryDirectory() as cache:
        cold = worker("startup", SRC, [], {"NUMBA_CACHE_DIR": cache})
        warm = worker("startup", SRC, [], {"NUMBA_CACHE_DIR": cache})
    for name, s in (("cold cache (compile)", cold), ("warm cache (load)", warm)):
        print(f"  start-up, {name:20s}: import {s['import']:.2f} s, core warmup() {s['core']:.2f} s "
              f"({s['kernels']} kernels), plant kernel {s['plant']:.2f} s")


if __name__ == "__main__":
    sys.exit(main())
