#!/usr/bin/env python3
"""Benchmark of the Chapter-4 design study (docs/design_study.md, issue 12). Prints figures only; run it on a quiet
machine and quote the figures with the load it prints.

In ONE run, on the compiled core and on the numpy core of commit ``--baseline`` (extracted with ``git archive``):
1. the complete default Table 4-1 study (all six laws, 17x17 grid, 2 periods x 64 samples): the computation
   (run_study) and the whole ``design_study`` command with every output file but no figures, in-process, for
   each ``--jobs`` value; the figures (``--plots default``) timed separately;
2. the whole command as a user runs it, ``python -m hexaglide_kinematics.design_study --plots none``, in a fresh
   process (interpreter start, imports and kernel loading included);
3. (compiled core only) the command's start-up in a fresh process with an empty kernel cache and then a filled one.

    python bench/bench_design_study.py [--jobs 1,2] [--baseline a59ed9d] [--no-startup]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src" / "hexaglide_kinematics"
BASELINE = "a59ed9d"          # the numpy core before the compiled kernels
TARGET = 2.0                  # whole default study incl. outputs [s wall]


def load() -> str:
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} ({os.cpu_count()} cores)"


def cpu_seconds() -> float:
    """CPU time of this process and its finished children (user + system) [s]."""
    me, ch = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + ch.ru_utime + ch.ru_stime


def timed(fn) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), cpu_seconds()
    fn()
    return time.perf_counter() - t0, cpu_seconds() - c0


def measure(jobs_list: list[int]) -> dict:
    """The in-process figures on the hexaglide_kinematics found on sys.path."""
    from hexaglide_kinematics import design_study, load_robot
    from hexaglide_kinematics.study_engine import run_study
    from hexaglide_kinematics.study_laws import LAWS, StudySpec
    robot = load_robot()
    spec = StudySpec(z_home=float(robot.home_pose[2]))
    run_study(robot, StudySpec(ny=1, nz=1, samples_per_period=8), LAWS[:1])      # kernels loaded, not timed
    out: dict = {"cases": None, "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for jobs in jobs_list:
            res = {}
            res["study"] = timed(lambda: res.__setitem__("r", run_study(robot, spec, LAWS, jobs=jobs)))
            out["cases"] = res.pop("r").n_cases
            common = ["--out", tmp, "--no-progress", "--quiet", "--jobs", str(jobs)]
            res["command"] = timed(lambda: design_study.main(common + ["--plots", "none"]))
            res["with_plots"] = timed(lambda: design_study.main(common))
            out["runs"][jobs] = res
    return out


def fresh_command(paths: list[Path], env_extra: dict, extra: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(map(str, paths)), **env_extra)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hexaglide_kinematics.design_study", "--out", tmp, "--no-progress",
                        "--quiet", "--plots", "none", *extra], env=env, check=True, timeout=1800,
                       stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0


def worker(paths: list[Path], env_extra: dict, jobs: str) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(map(str, paths)), **env_extra)
    with tempfile.NamedTemporaryFile("r", suffix=".json") as fh:
        subprocess.run([sys.executable, __file__, "--worker", "--jobs", jobs, "--json", fh.name], env=env, check=True,
                       timeout=3600)
        return json.loads(Path(fh.name).read_text())


def baseline_tree(rev: str, into: Path) -> Path | None:
    try:
        tar = subprocess.run(["git", "-C", str(REPO), "archive", rev, "src/hexaglide_kinematics", "config"],
                             check=True, capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"baseline {rev}: not available ({exc}); no ratios")
        return None
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    return into / "src" / "hexaglide_kinematics"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", default="1,2", help="comma list of worker counts to time [%(default)s]")
    ap.add_argument("--baseline", default=BASELINE, help="git revision of the numpy core ('' = none)")
    ap.add_argument("--no-startup", action="store_true", help="skip the cold/warm kernel-cache start-up")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--json", help=argparse.SUPPRESS)
    args = ap.parse_args()
    jobs_list = [int(j) for j in args.jobs.split(",") if j.strip()]
    if args.worker:
        Path(args.json).write_text(json.dumps(measure(jobs_list)))
        return 0

    print(f"design-study benchmark (complete Table 4-1 study, 17x17 grid, 2 x 64 samples); before: {load()}")
    new = worker([SRC], {}, args.jobs)
    fresh_new = fresh_command([SRC], {}, [])
    old = fresh_old = None
    with tempfile.TemporaryDirectory() as tmp:
        path = baseline_tree(args.baseline, Path(tmp)) if args.baseline else None
        if path is not None:
            env = {"HEXAGLIDE_CONFIG_DIR": str(Path(tmp) / "config")}
            old = worker([path], env, args.jobs)
            fresh_old = fresh_command([path], env, [])
    print(f"{new['cases']} cases; wall [s] (CPU [s]); numpy core {args.baseline} alongside with the ratio of wall times")
    for jobs in jobs_list:
        n = new["runs"][str(jobs)]
        o = old["runs"][str(jobs)] if old else None
        for key, label in (("study", "study computation"), ("command", "whole command, outputs, no figures"),
                           ("with_plots", "whole command with the figures")):
            ratio = f"   numpy {o[key][0]:6.2f} ({o[key][1]:6.2f})  {o[key][0] / n[key][0]:5.1f}x" if o else ""
            print(f"  jobs={jobs} {label:36s} {n[key][0]:6.2f} ({n[key][1]:6.2f}){ratio}")
        print(f"  jobs={jobs} {'figures alone':36s} {n['with_plots'][0] - n['command'][0]:6.2f}")
    best = min(new["runs"][str(j)]["command"][0] for j in jobs_list)
    print(f"  fresh process, python -m ...design_study --plots none: {fresh_new:.2f} s"
          + (f"   numpy {fresh_old:.2f} s ({fresh_old / fresh_new:.1f}x)" if fresh_old else ""))
    print(f"  target: whole default study incl. outputs <= {TARGET:g} s wall: in-process best {best:.2f} s "
          f"({'met' if best <= TARGET else 'MISSED'}), fresh process {fresh_new:.2f} s "
          f"({'met' if fresh_new <= TARGET else 'MISSED'})")
    if not args.no_startup:
        tiny = ["--grid", "1", "--samples", "8", "--laws", "x", "--jobs", "1"]
        with tempfile.TemporaryDirectory() as cache:
            cold = fresh_command([SRC], {"NUMBA_CACHE_DIR": cache}, tiny)
            warm = fresh_command([SRC], {"NUMBA_CACHE_DIR": cache}, tiny)
        print(f"  start-up of the command (1 case), empty kernel cache {cold:.2f} s, filled cache {warm:.2f} s")
    print(f"after: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
