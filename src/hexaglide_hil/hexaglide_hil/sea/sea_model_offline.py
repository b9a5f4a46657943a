"""``sea_model --offline``: the offline truth of the closed loop (no ROS, no rig): the same sea, floater and
rotor-thrust model in numpy (:class:`hexaglide_hil.sea.loop_sim.OfflineTruth`), its statistics and, with
``--compare``, the table against a HIL session's platform motion (docs/sea_model.md "Offline truth")."""
from __future__ import annotations

import sys

import numpy as np

from hexaglide_kinematics.configio import ConfigError

from .sea_model_config import load_sea_config


def offline_main(argv: list[str]) -> int:
    """``sea_model --offline``: the offline truth (no ROS, no rig): the same sea, floater and rotor-thrust model in
    numpy; prints surge, heave and pitch std, spectral peak and mean offset (model scale, rig TCP) and, with
    ``--compare``, the table against a HIL session's platform motion."""
    import argparse
    import json

    import yaml

    from .loop_sim import OfflineTruth
    from .motion_stats import compare_motion
    ap = argparse.ArgumentParser(prog="sea_model --offline", description=offline_main.__doc__.split("\n")[0])
    ap.add_argument("--offline", action="store_true", required=True)
    ap.add_argument("--config", default="sea_model.yaml", help="sea model parameters (config/sea_model.yaml)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a parameter, e.g. waves.hs=6 (repeatable)")
    ap.add_argument("--aero-params", default="{}", help="RotorThrustModel parameters as JSON (as mock_drives' "
                    "aero_params); 'none' = no aerodynamic load")
    ap.add_argument("--duration", type=float, default=600.0, help="model-scale seconds (default 600)")
    ap.add_argument("--skip", type=float, default=60.0, help="seconds left out of the statistics (ramp-ins)")
    ap.add_argument("--json", default="", help="write the statistics (and the comparison) to this file")
    ap.add_argument("--compare", default="", help="CSV of a HIL session's platform motion: t, x, y, z, roll, "
                    "pitch, yaw per line (model scale, rad); prints the comparison table")
    a = ap.parse_args(argv)
    try:
        overrides = {k.strip(): yaml.safe_load(v) for k, _, v in (item.partition("=") for item in a.set)}
        cfg = load_sea_config(a.config, overrides)
        aero = False
        if a.aero_params.strip().lower() != "none":
            from hexaglide_drivers.aero_model import RotorThrustModel
            aero = RotorThrustModel.from_params(json.loads(a.aero_params))
        res = OfflineTruth(cfg, aero=aero).run(a.duration)
        stats = res.stats(skip=a.skip)
    except (ConfigError, ValueError) as e:
        print(f"sea_model --offline: {e}", file=sys.stderr)
        return 2
    print(f"offline truth: {cfg.floater} 1:{cfg.scale:g}, waves {cfg.wave_kind} Hs {cfg.wave_hs:g} m Tp "
          f"{cfg.wave_tp:g} s seed {cfg.wave_seed}, rotor thrust {'on' if aero is not False else 'off'}, "
          f"{a.duration:g} s (statistics after {a.skip:g} s), model scale, rig TCP about mean_pose:")
    print("\n".join(stats.lines()))
    out = {"offline": {"std": stats.std, "peak_hz": stats.peak_hz, "mean": stats.mean, "duration": stats.duration}}
    code = 0
    if a.compare:
        data = np.loadtxt(a.compare, delimiter=",", ndmin=2)
        if data.shape[1] < 7:
            print(f"sea_model --offline: {a.compare}: expected 7 columns t, x, y, z, roll, pitch, yaw", file=sys.stderr)
            return 2
        tab = compare_motion(stats, data[:, 0], data[:, 1:7], cfg.mean_pose, skip=a.skip)
        print("\n".join(tab.lines()))
        out["comparison"] = tab.rows()
        out["passed"] = tab.passed()
        code = 0 if tab.passed() else 1
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)
    return code
