"""``sea_loop_analysis``: the closed HIL loop's poles and margins for a configuration, and its safe-region map and
plot (:mod:`.loop_analysis`; docs/sea_model.md "Stability of the closed loop")."""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace

import numpy as np

from .loop_analysis import LoopPlant, analyse, safe_region
from .loop_timing import LoopTiming, default_timing
from .sea_model_config import SeaModelConfig, load_sea_params

__all__ = ["main"]


def _plot(path: str, plant: LoopPlant, timing: LoopTiming, errors, factors, frozen_map, measured_map,
          marks: dict[str, tuple[float, float]], profile: str = "") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    e = 100 * np.asarray(errors)
    d = 1e3 * timing.resolved(plant.filter_delay).loop_delay * np.asarray(factors)
    cs = ax.contourf(e, d, np.log10(np.maximum(frozen_map, 1e-12)) , levels=[-1, 0.0, 1.0],
                     colors=["#d8f0d8", "#f4c8c8"], extend="both")
    ax.contour(e, d, frozen_map, levels=[1.0], colors="k", linewidths=1.8)
    ax.contour(e, d, measured_map, levels=[1.0], colors="tab:blue", linewidths=1.4, linestyles="--")
    d0 = 1e3 * timing.resolved(plant.filter_delay).loop_delay
    ax.axhline(2 * d0, color="gray", lw=0.8, ls=":")
    ax.axhline(0.5 * d0, color="gray", lw=0.8, ls=":")
    ax.axvline(-10, color="gray", lw=0.8, ls=":")
    ax.axvline(10, color="gray", lw=0.8, ls=":")
    for label, (ee, ff) in marks.items():
        ax.plot(100 * ee, 1e3 * timing.resolved(plant.filter_delay).loop_delay * ff, "o" if "default" in label else "x",
                color="k", ms=7)
        ax.annotate(label, (100 * ee, 1e3 * timing.resolved(plant.filter_delay).loop_delay * ff),
                    textcoords="offset points", xytext=(6, 4), fontsize=8)
    ax.set_xlabel("payload compensation error eps [%] (compensated = (1 + eps) x true)")
    ax.set_ylabel("true loop delay [ms, model scale]")
    ax.set_title(f"HIL loop safe region (green, compensation timing/prediction frozen; blue dashed: measured)\n"
                 f"1:{plant.cfg.scale:g}, aero low-pass {plant.cfg.filter_text()} Hz, {profile} timing; dotted: "
                 f"+-10 % payload error, 0.5x and 2x the loop delay", fontsize=9)
    del cs
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="sea_loop_analysis", description=__doc__.split("\n")[0].split(": ", 1)[1])
    ap.add_argument("--config", default="sea_model.yaml", help="sea model parameters (config/sea_model.yaml)")
    ap.add_argument("--profile", choices=("rig", "session"), default="rig",
                    help="timing: the rig's 4 ms SYNC (drives.yaml) or the simulated session (session.yaml)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a sea model parameter, e.g. aero.filter_hz=4 (repeatable)")
    ap.add_argument("--timing", action="append", default=[], metavar="FIELD=SECONDS",
                    help="override a LoopTiming field, e.g. balance_delay=0.005 (repeatable)")
    ap.add_argument("--error", type=float, default=0.0, help="payload compensation error eps of the operating point")
    ap.add_argument("--map", action="store_true", help="compute the safe-region map (eps x delay factor)")
    ap.add_argument("--plot", default="", help="PNG of the safe region (implies --map)")
    ap.add_argument("--check", action="store_true", help="exit 1 unless gain and delay margins are >= 2")
    a = ap.parse_args(argv)
    import yaml as _yaml
    overrides = {k.strip(): _yaml.safe_load(v) for k, _, v in (item.partition("=") for item in a.set)}
    flat = load_sea_params(a.config, overrides)
    cfg = SeaModelConfig.from_mapping(flat, where=a.config)
    timing = default_timing(a.profile, cfg, publish_rate=float(flat.get("publish_rate", 100.0)))
    for item in a.timing:
        k, _, v = item.partition("=")
        timing = replace(timing, **{k.strip(): float(v)})
    plant = LoopPlant.build(cfg)
    res = analyse(plant, timing, a.error)
    print(f"HIL loop stability, profile {a.profile}, {cfg.floater} 1:{cfg.scale:g}, rate {cfg.rate:g} Hz, aero "
          f"low-pass {cfg.filter_text()} Hz (delay {1e3 * plant.filter_delay:.0f} ms), eps {100 * a.error:+.0f} %")
    for line in res.lines():
        print("  " + line)
    if a.map or a.plot:
        errors = np.linspace(-0.5, 0.5, 41)
        factors = np.concatenate([np.linspace(0.2, 1.0, 9), np.linspace(1.25, 4.0, 12)])
        fm = safe_region(plant, timing, errors, factors, frozen=True)
        mm = safe_region(plant, timing, errors, factors, frozen=False)
        print("safe region (spectral radius < 1 marked '.', unstable '#'), rows: delay factor, columns: eps "
              f"{100 * errors[0]:+.0f} .. {100 * errors[-1]:+.0f} %")
        for i, f in enumerate(factors):
            print(f"  {f:5.2f}x frozen   " + "".join("." if r < 1 else "#" for r in fm[i][::2])
                  + "   measured " + "".join("." if r < 1 else "#" for r in mm[i][::2]))
        if a.plot:
            _plot(a.plot, plant, timing, errors, factors, fm, mm,
                  {"default": (a.error, 1.0), "+20 %, 2x delay": (0.2, 2.0), "-20 %, 2x delay": (-0.2, 2.0)},
                  profile=a.profile)
            print(f"plot: {a.plot}")
    if a.check and not (res.gain_margin >= 2.0 and res.delay_margin_frozen >= 2.0):
        print("margins below 2x", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
