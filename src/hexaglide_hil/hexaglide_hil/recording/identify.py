"""``identify BAG``: the payload's inertial parameters, the drives' friction, the servo lag and the belt stiffness from
a recorded session (docs/identification.md).

Reads the session (sliders/state: carriage estimate and motor force, sliders/command, balance/wrench and, when
recorded, the carriage-side positions), fits pi = [payload (10) | armature, viscous, Coulomb per slider (18)] by
weighted least squares on the full-model regressor (hexaglide_kinematics.identification) with standard errors and
the physical-consistency check, measures the command -> feedback delay and the belt stiffness, and writes into
``--out``: ``overlay.yaml`` (robot config with the identified payload + the sea model's payload overlay + friction +
the controller's ``command_lead`` and ``belt_stiffness``), ``report.md`` and the residual plots.

    identify bags/hil_20261215_145201
    identify bags/hil_20261215_145201 --out out/identify --controller-config controller.yaml

Exit codes: 0 done; 2 the bag cannot be used (one line says why: missing topics, too short, not exciting);
3 the estimate is not physically consistent (overlay written without the payload).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from hexaglide_kinematics.configio import ConfigError, load_yaml

EXIT_OK, EXIT_BAG, EXIT_INCONSISTENT, EXIT_ERROR = 0, 2, 3, 1


def controller_values(name: str) -> dict:
    """belt_stiffness, feedback_delay, command_lead of a controller config (controller.ros__parameters)."""
    data, _ = load_yaml(name)
    p = (data.get("controller") or {}).get("ros__parameters") or {}
    return {"belt_stiffness": float(p.get("belt_stiffness", 0.0)), "feedback_delay": float(p.get("feedback_delay", 0.004)),
            "command_lead": float(p.get("command_lead", 0.0035))}


def identify(bag: str, robot_config: str = "", controller_config: str = "controller.yaml",
             belt_stiffness: float | None = None, force_limit: float = 1000.0, min_duration: float = 20.0) -> dict:
    """Everything `identify` estimates, as a dict (see :func:`main` for what is written)."""
    from hexaglide_kinematics import load_robot

    from .identify_data import load
    from .identify_fit import belt_stiffness as fit_belt
    from .identify_fit import command_delay, fit_parameters
    t0 = time.perf_counter()
    ctl = controller_values(controller_config)
    k_c = ctl["belt_stiffness"] if belt_stiffness is None else float(belt_stiffness)
    robot = load_robot(robot_config or None)
    ser = load(bag, k_c, min_duration=min_duration)
    fit = fit_parameters(robot, ser, force_limit=force_limit)
    delay, delay_rms = command_delay(ser)
    est = fit.estimate
    belt = fit_belt(ser, est.pi[10:16], ser.sync_period)
    T = ser.sync_period
    # records: x_meas(k) is the position of the previous SYNC and x_cmd(k) is reached one SYNC after the next one,
    # so D = 2 T + servo lag; the controller's convention (controller.yaml): command_lead = T + servo lag
    lag = delay - 2.0 * T
    return {"bag": str(bag), "robot": robot, "series": ser, "fit": fit, "delay": delay, "delay_rms": delay_rms,
            "servo_lag": lag, "command_lead": T + lag, "sync_period": T, "belt": belt, "controller": ctl,
            "belt_stiffness_used": k_c, "seconds": time.perf_counter() - t0,
            "duration": float(ser.t[-1] - ser.t[0])}


def overlay_dict(res: dict, out_path: Path) -> dict:
    """The overlay YAML (module docstring) of an identification."""
    fit, est = res["fit"], res["fit"].estimate
    chk = fit.check
    pi, se = est.pi, est.se
    ctl = {"command_lead": round(float(res["command_lead"]), 6)}
    if res["belt"] is not None:
        ctl["belt_stiffness"] = float(round(res["belt"][0], -2))
    out: dict = {}
    if chk.ok:
        out["base"] = Path(res["robot"].source).name
        out["masses"] = {"payload": [{"name": "identified", "shape": "custom", "mass": float(chk.mass),
                                      "center": [float(x) for x in chk.com],
                                      "inertia_com": [[float(x) for x in row] for row in chk.inertia_com]}]}
        out["payload"] = {"mass": float(chk.mass), "com": [float(x) for x in chk.com],
                          "inertia": [[float(x) for x in row] for row in chk.inertia_com],
                          "pi": [float(x) for x in pi[:10]], "pi_standard_error": [float(x) for x in se[:10]]}
        ctl["robot_config"] = str(out_path.resolve())
    out["friction"] = {"viscous": [float(x) for x in pi[16:22]], "coulomb": [float(x) for x in pi[22:28]],
                       "armature": [float(x) for x in pi[10:16]],
                       "viscous_standard_error": [float(x) for x in se[16:22]],
                       "coulomb_standard_error": [float(x) for x in se[22:28]]}
    out["controller"] = {"ros__parameters": ctl}
    out["identification"] = {
        "bag": res["bag"], "seconds_of_data": round(res["duration"], 3), "condition_number": float(est.condition),
        "residual_rms": {k: float(v) for k, v in est.sigma.items()},
        "servo_lag_s": float(res["servo_lag"]), "command_to_feedback_delay_s": float(res["delay"]),
        "sync_period_s": float(res["sync_period"]), "balance_shift_s": float(fit.wrench_shift),
        "force_shift_s": float(fit.force_shift),
        "feedback_gaps_left_out": int(len(res["series"].raw.get("gaps", ()))),
        "belt_stiffness_standard_error": None if res["belt"] is None else float(res["belt"][1]),
        "physically_consistent": chk.ok, "problems": list(chk.problems)}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="identify", description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", help="bag directory, its metadata.yaml or an .mcap")
    ap.add_argument("--out", default="", help="output directory (default: out/identify/<bag name>)")
    ap.add_argument("--robot-config", default="", help="robot model of the session ('' = hexaglide.yaml)")
    ap.add_argument("--controller-config", default="controller.yaml",
                    help="the session's controller parameters (its belt_stiffness undoes the carriage estimate)")
    ap.add_argument("--belt-stiffness", type=float, default=None, help="[N/m] the session's controller "
                    "belt_stiffness, if not the one of --controller-config")
    ap.add_argument("--force-limit", type=float, default=1000.0, help="[N] drive force limit (saturated rows left out)")
    ap.add_argument("--min-duration", type=float, default=20.0, help="[s] least tracking time accepted")
    ap.add_argument("--no-plots", action="store_true", help="report without the PNG plots")
    a = ap.parse_args(argv)
    from .bagio import BagError
    from .identify_data import IdentifyError
    try:
        res = identify(a.bag, a.robot_config, a.controller_config, a.belt_stiffness, a.force_limit, a.min_duration)
    except (IdentifyError, BagError, ConfigError) as exc:
        print(f"identify: {exc}", file=sys.stderr)
        return EXIT_BAG
    except Exception as exc:  # noqa: BLE001 - one line, never a traceback, for anything a bag can provoke
        print(f"identify: {Path(a.bag).name}: cannot identify ({type(exc).__name__}: {exc})", file=sys.stderr)
        return EXIT_ERROR
    out = Path(a.out) if a.out else Path("out") / "identify" / Path(a.bag).resolve().name
    out.mkdir(parents=True, exist_ok=True)
    overlay = out / "overlay.yaml"
    import yaml
    data = overlay_dict(res, overlay)
    overlay.write_text(f"# identify {res['bag']} ({time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}); "
                       f"docs/identification.md\n" + yaml.safe_dump(data, sort_keys=False, width=118))
    from .identify_report import write_report
    report = write_report(res, out, plots=not a.no_plots)
    chk = res["fit"].check
    belt = "n/a" if res["belt"] is None else f"{res['belt'][0]:.3g} N/m"
    print(f"identify: {res['duration']:.0f} s of data identified in {res['seconds']:.1f} s; mass {chk.mass:.3f} kg, "
          f"COM [{', '.join(f'{x * 1e3:.1f}' for x in chk.com)}] mm, principal moments "
          f"[{', '.join(f'{x:.3f}' for x in chk.principal)}] kg m^2, servo lag {res['servo_lag'] * 1e3:.2f} ms, "
          f"belt {belt}; wrote {overlay} and {report}")
    if not chk.ok:
        print(f"identify: the estimate is not physically consistent: {'; '.join(chk.problems)} (overlay written "
              f"without the payload)", file=sys.stderr)
        return EXIT_INCONSISTENT
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
