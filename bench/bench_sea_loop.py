"""Closed HIL loop figures of the sea model (no ROS, no rig): stability margins, HIL vs offline truth, supervisor.

    .venv/bin/python bench/bench_sea_loop.py [--duration 300] [--skip 60] [--profile rig|session|both]
        [--no-analysis] [--no-fidelity] [--no-injected]

1. the linear loop analysis of config/sea_model.yaml (hexaglide_hil.sea.loop_analysis): poles, gain and delay
   margins, the stable payload-error range (the plot: ``sea_loop_analysis --plot``);
2. the offline truth (the same sea, floater and rotor-thrust model, no rig) against the numpy HIL loop
   (hexaglide_hil.sea.loop_sim.HilLoopSim: the sea model with a stand-in rig at the profile's timing, measured
   compensation timing and prediction, balance noise): the comparison table (std within 5 %, peaks within 2 %);
3. the injected faults: 20 % payload error with the delays doubled (estimates frozen) and a 50 % error, with and
   without the supervisor: what it did, peak slider force, roll.

Figures are model-scale; the wall time depends on the machine (run through ../shared/tools/quiet-run).
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from hexaglide_hil.sea.inertial_compensation import RigidPayload  # noqa: E402
from hexaglide_hil.sea.loop_analysis import LoopPlant, analyse  # noqa: E402
from hexaglide_hil.sea.loop_timing import default_timing  # noqa: E402
from hexaglide_hil.sea.loop_sim import HilLoopSim, OfflineTruth, RigTiming  # noqa: E402
from hexaglide_hil.sea.motion_stats import compare_motion  # noqa: E402
from hexaglide_hil.sea.sea_model import SeaModel, load_sea_config  # noqa: E402
from hexaglide_kinematics import load_robot  # noqa: E402



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=300.0, help="model-scale seconds of the fidelity runs")
    ap.add_argument("--skip", type=float, default=60.0)
    ap.add_argument("--profile", choices=("rig", "session", "both"), default="both")
    ap.add_argument("--no-analysis", action="store_true")
    ap.add_argument("--no-fidelity", action="store_true")
    ap.add_argument("--no-injected", action="store_true")
    a = ap.parse_args()
    profiles = ("rig", "session") if a.profile == "both" else (a.profile,)
    robot = load_robot()
    cfg = load_sea_config()
    if not a.no_analysis:
        plant = LoopPlant.build(cfg, robot=robot)
        for prof in profiles:
            t0 = time.perf_counter()
            res = analyse(plant, default_timing(prof, cfg))
            print(f"== loop analysis, {prof} timing ({time.perf_counter() - t0:.1f} s)")
            print("\n".join("  " + s for s in res.lines()))
    if not a.no_fidelity:
        sim_cfg = replace(cfg, points=2, horizon=0.02)
        t0 = time.perf_counter()
        off = OfflineTruth(sim_cfg).run(a.duration)
        print(f"== offline truth: {a.duration:g} s in {time.perf_counter() - t0:.1f} s wall")
        off_stats = off.stats(skip=a.skip)
        for prof in profiles:
            t0 = time.perf_counter()
            sea = SeaModel(sim_cfg)
            sim = HilLoopSim(sea, robot, rig=RigTiming.from_config(prof), balance_noise=(0.02, 0.02), seed=1)
            rec = sim.run(a.duration)
            print(f"== HIL loop (numpy stand-in rig, {prof} timing): {a.duration:g} s in "
                  f"{time.perf_counter() - t0:.1f} s wall; measured compensation shift {1e3 * sim.comp_shift:.2f} ms "
                  f"(true {1e3 * (sim.rig.servo_lag + sim.rig.balance_delay):.2f}), prediction {1e3 * sea.delay:.1f} ms, "
                  f"supervisor {sea.supervisor.state}, peak slider force {np.nanmax(rec.slider_force[:, 1]):.0f} N")
            tab = compare_motion(off_stats, rec.t, rec.rig_pose, rec.mean_pose, skip=a.skip)
            print("\n".join("  " + s for s in tab.lines()))
    if not a.no_injected:
        nominal = RigTiming()
        payload = RigidPayload.from_robot(robot)
        for eps, factor, dur in ((0.2, 2.0, 120.0), (0.5, 1.0, 30.0)):
            for supervised in (True, False):
                c = replace(cfg, wave_components=80, wave_seed=2, wave_ramp_time=40.0, aero_ramp_time=3.0, points=2,
                            horizon=0.02, supervisor=replace(cfg.supervisor, settle_time=5.0, enabled=supervised))
                sea = SeaModel(c, force_check=lambda p, tw, ac: float(
                    np.max(np.abs(robot.inverse_dynamics(p, tw, ac)))) / 1000.0)
                sim = HilLoopSim(sea, robot, rig=nominal.scaled(factor), comp_payload=payload.scaled(1 + eps),
                                 comp_shift=nominal.servo_lag + nominal.balance_delay,
                                 prediction=default_timing("rig", c).resolved(c.filter_delay).prediction,
                                 balance_noise=(0.02, 0.02), seed=1)
                rec = sim.run(dur)
                f = np.nan_to_num(rec.slider_force[:, 1], nan=np.inf)
                print(f"== injected: payload error {eps:+.0%}, delays x{factor:g}, supervisor "
                      f"{'on' if supervised else 'off'} ({dur:g} s): peak slider force {f.max():.0f} N, roll max "
                      f"{math.degrees(np.abs(rec.x_full[:, 3]).max()):.3f} deg, last 10 s "
                      f"{math.degrees(np.abs(rec.x_full[rec.t > dur - 10, 3]).max()):.3f} deg")
                for t, e in rec.events[1:4]:
                    print(f"    t {t:6.2f} s  {e[:160]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
