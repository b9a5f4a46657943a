#!/usr/bin/env python3
"""Benchmark of the Chapter-4 design study (docs/design_study.md, issue 6).

In ONE run it measures
1. the complete Table 4-1 study (all six laws, every grid point and orientation the table assigns, 17x17 grid,
   default sampling) with the batch engine, for each --jobs value given (wall time of the computation and of the
   whole command including every output file and figure);
2. a straightforward per-pose Python loop over the core's single-pose calls (study_engine.run_case_loop: ik,
   ik_velocity, ik_acceleration, inverse_dynamics_detail, passive_joint_angles, leg_distances, check per pose) on
   a random sample of cases of every law, timed and extrapolated to the full study by the number of cases;
and prints the speed-up. The machine's load average is printed before and after: this 2-core machine is shared,
so figures vary with what else runs.

    python bench/bench_design_study.py [--jobs 1,2] [--loop-cases 4] [--samples N]
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src" / "hexaglide_kinematics"))

from hexaglide_kinematics import design_study, load_robot  # noqa: E402
from hexaglide_kinematics.study_engine import run_case_loop, run_study  # noqa: E402
from hexaglide_kinematics.study_laws import LAWS, StudySpec, law_cases, sample_times  # noqa: E402


def load() -> str:
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} ({os.cpu_count()} cores)"


def cpu_seconds() -> float:
    """CPU time of this process and its finished children (user + system) [s]."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", default="1,2", help="comma list of worker counts to time [%(default)s]")
    ap.add_argument("--loop-cases", type=int, default=4, help="cases per law timed in the per-pose loop")
    ap.add_argument("--samples", type=int, default=None, help="samples per period (default: the study default)")
    args = ap.parse_args()
    jobs_list = [int(j) for j in args.jobs.split(",") if j.strip()]

    robot = load_robot()
    spec = StudySpec(z_home=float(robot.home_pose[2]))
    if args.samples:
        from dataclasses import replace
        spec = replace(spec, samples_per_period=args.samples)
    n_cases = sum(law_cases(law, spec).n for law in LAWS)
    n_t = spec.samples_per_period * spec.periods
    print(f"design-study benchmark: {n_cases} cases (Table 4-1, grid {spec.ny}x{spec.nz}), "
          f"{spec.periods} periods x {spec.samples_per_period} samples = {n_t} samples per case")
    print(f"before: {load()}")

    results = {}
    cpu = {}
    for jobs in jobs_list:
        t0, c0 = time.perf_counter(), cpu_seconds()
        res = run_study(robot, spec, LAWS, jobs=jobs)
        t_study, c_study = time.perf_counter() - t0, cpu_seconds() - c0
        with tempfile.TemporaryDirectory() as tmp:
            t0, c0 = time.perf_counter(), cpu_seconds()
            rc = design_study.main(["--out", tmp, "--no-progress", "--quiet", "--jobs", str(jobs),
                                    "--samples", str(spec.samples_per_period)])
            t_cmd, c_cmd = time.perf_counter() - t0, cpu_seconds() - c0
            n_files = sum(1 for _ in Path(tmp).rglob("*") if _.is_file())
        assert rc == 0
        poses = sum(lr.n_evaluated_poses for lr in res.laws)
        results[jobs] = (t_study, t_cmd)
        cpu[jobs] = (c_study, c_cmd)
        print(f"batch, jobs={jobs}: study computation {t_study:6.2f} s wall, {c_study:6.2f} s CPU "
              f"({poses} poses evaluated, {t_study / poses * 1e6:.1f} us/pose wall); whole command incl. "
              f"{n_files} output files {t_cmd:6.2f} s wall, {c_cmd:6.2f} s CPU   [{load()}]")

    # straightforward per-pose loop on a sample of cases, extrapolated
    rng = np.random.default_rng(1)
    t_all = sample_times(spec)
    loop_time_2p = 0.0
    loop_cpu_2p = 0.0
    loop_cases = 0
    per_law_case_time = {}
    per_law_case_cpu = {}
    for law in LAWS:
        lc = law_cases(law, spec)
        pick = rng.choice(lc.n, size=min(args.loop_cases, lc.n), replace=False)
        t0, c0 = time.perf_counter(), time.process_time()
        for c in pick:
            run_case_loop(robot, law, lc.offsets[c], lc.amplitude, spec.frequency, t_all)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        per_law_case_time[law.number] = dt / len(pick)
        per_law_case_cpu[law.number] = dc / len(pick)
        loop_time_2p += dt
        loop_cpu_2p += dc
        loop_cases += len(pick)
    extrap_2p = sum(per_law_case_time[law.number] * law_cases(law, spec).n for law in LAWS)
    extrap_1p = extrap_2p / spec.periods
    cpu_2p = sum(per_law_case_cpu[law.number] * law_cases(law, spec).n for law in LAWS)
    cpu_1p = cpu_2p / spec.periods
    print(f"per-pose loop: {loop_cases} cases x {n_t} samples timed in {loop_time_2p:.2f} s wall, "
          f"{loop_cpu_2p:.2f} s CPU ({loop_time_2p / (loop_cases * n_t) * 1e6:.0f} us/pose wall, "
          f"{loop_cpu_2p / (loop_cases * n_t) * 1e6:.0f} us/pose CPU); extrapolated to the {n_cases} cases: "
          f"{extrap_2p:.0f} s wall / {cpu_2p:.0f} s CPU for both periods ({cpu_2p / 60:.1f} CPU-min), "
          f"{extrap_1p:.0f} s wall / {cpu_1p:.0f} s CPU for one period   [{load()}]")
    for jobs, (t_study, t_cmd) in results.items():
        c_study, c_cmd = cpu[jobs]
        print(f"speed-up, jobs={jobs}, wall: {extrap_2p / t_study:6.0f}x vs the loop over both periods, "
              f"{extrap_1p / t_study:6.0f}x vs one period; whole command {extrap_2p / t_cmd:.0f}x / "
              f"{extrap_1p / t_cmd:.0f}x (wall times were taken at different loads)")
        print(f"speed-up, jobs={jobs}, CPU:  {cpu_2p / c_study:6.0f}x vs the loop over both periods, "
              f"{cpu_1p / c_study:6.0f}x vs one period (same samples as the batch); whole command "
              f"{cpu_2p / c_cmd:.0f}x / {cpu_1p / c_cmd:.0f}x")
    print(f"after: {load()}")
    best = min(t for t, _ in results.values())
    print(f"target: complete Table 4-1 study <= 30 s wall -> best study computation {best:.1f} s, "
          f"best whole command {min(c for _, c in results.values()):.1f} s (CPU seconds above: the wall time "
          f"of jobs=1 on an idle core)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
