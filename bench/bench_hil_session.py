#!/usr/bin/env python3
"""The README main command as a benchmark: a whole simulated HIL session, its figures against the targets.

Runs the installed ``hil_session`` (mock drives, controller adapter + real-time core, sea_state, recorder, each its
own process, in the session's private network namespace) and prints, from its ``--stats-json``:

- missed deadlines (target <= 0.05 %), cycle compute p99 (<= 1 ms), SYNC period jitter p99 (<= 0.5 ms),
  setpoint -> RPDO latency p99 (<= one cycle + 1 ms), TCP RMS with full feedforward (<= 0.2 mm) and the ratio to
  ``feedforward: none`` under the same sea (>= 5x);
- the CPU of every process of the session;
- the same at 500 Hz (the default mapping exceeds the bus budget there: RPDO2, the velocity offset, is dropped and
  bus.max_load raised to 0.9, as the budget check prints) and through the CAN hub, for comparison.

    source scripts/env.sh && ../shared/tools/quiet-run python bench/bench_hil_session.py            # 600 s + 120 s
    python bench/bench_hil_session.py --duration 60 --none-duration 30 --no-500 --no-hub            # quicker
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXE = REPO / "ros2_ws" / "install" / "hexaglide_hil" / "lib" / "hexaglide_hil" / "hil_session"
TARGETS = {"missed_pct": 0.05, "compute_p99_ms": 1.0, "jitter_p99_ms": 0.5, "rms_x_mm": 0.2, "ratio": 5.0}
RATE_500 = ("{cycle: {period: 0.002}, bus: {max_load: 0.9}, pdo: {rpdo: [[target_position, torque_offset, "
            "controlword]]}}")


def run(label: str, duration: float, *extra: str) -> dict:
    out = Path(tempfile.mkdtemp(prefix="bench_hil_")) / "stats.json"
    cmd = [str(EXE), "--duration", str(duration), "--no-record" if "--record" not in extra else "",
           "--stats-json", str(out), *[e for e in extra if e != "--record"]]
    cmd = [c for c in cmd if c]
    print(f"# {label}: {' '.join(cmd[1:])}  (load {os.getloadavg()[0]:.2f})", flush=True)
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=duration + 300)
    tail = "\n".join(r.stdout.splitlines()[-25:])
    if r.returncode != 0 or not out.is_file():
        print(tail)
        raise SystemExit(f"{label}: hil_session exited {r.returncode}")
    stats = json.loads(out.read_text())
    stats["label"] = label
    print(tail, flush=True)
    return stats


def f(d: dict, key: str) -> float:
    try:
        return float(d.get(key, "nan"))
    except (TypeError, ValueError):
        return float("nan")


def row(s: dict, rms_none: float | None = None) -> str:
    t, tr = s["timing"], s["tracking"]
    period = f(t, "period_ms")
    missed = 100 * f(t, "missed_fraction")
    rms = f(tr, "rms_x") * 1e3
    lat = f(t, "setpoint_to_rpdo_p99_ms")
    ratio = f"{rms_none / rms:5.1f}x" if rms_none else "   - "
    return (f"| {s['label']:<28} | {period:4.1f} | {int(f(t, 'cycles')):7d} | {missed:7.3f} % | "
            f"{f(t, 'compute_p99_ms'):6.3f} | {f(t, 'period_jitter_p99_ms'):6.3f} | {lat:6.2f} (<= {period + 1:.0f}) | "
            f"{rms:6.3f} | {ratio} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=600.0, help="[s] of the 250 Hz full-feedforward session")
    ap.add_argument("--none-duration", type=float, default=120.0, help="[s] of the feedforward-none session")
    ap.add_argument("--other-duration", type=float, default=120.0, help="[s] of the 500 Hz and hub sessions")
    ap.add_argument("--no-500", action="store_true")
    ap.add_argument("--no-hub", action="store_true")
    args = ap.parse_args()
    if not EXE.is_file():
        raise SystemExit(f"{EXE} is not installed: bash scripts/setup.sh")
    runs = [run("250 Hz, full feedforward", args.duration, "--feedforward", "full", "--record")]
    runs.append(run("250 Hz, feedforward none", args.none_duration, "--feedforward", "none"))
    if not args.no_500:
        runs.append(run("500 Hz, full feedforward", args.other_duration, "--feedforward", "full",
                        "--drive-overrides", RATE_500))
    if not args.no_hub:
        runs.append(run("250 Hz via the hub", args.other_duration, "--feedforward", "full", "--net", "hub"))
    rms_none = f(runs[1]["tracking"], "rms_x") * 1e3
    print("\n| session | SYNC ms | cycles | missed | compute p99 ms | jitter p99 ms | setpoint->RPDO p99 ms | "
          "TCP RMS x mm | none / full |")
    print("|---|---|---|---|---|---|---|---|---|")
    for s in runs:
        print(row(s, rms_none if "full" in s["label"] else None))
    print(f"\ntargets (250 Hz): missed <= {TARGETS['missed_pct']} %, compute p99 <= {TARGETS['compute_p99_ms']} ms, "
          f"jitter p99 <= {TARGETS['jitter_p99_ms']} ms, setpoint->RPDO p99 <= 5 ms, RMS <= {TARGETS['rms_x_mm']} mm, "
          f">= {TARGETS['ratio']}x better than none")
    print("\nCPU per process (% of one core) over the run:")
    for s in runs:
        print(f"  {s['label']:<28} " + ", ".join(f"{c['process']} {c['cpu']:.0f}" for c in s["cpu_percent"]))
    print(f"\nload average at the end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
