"""``design_study``: the Chapter-4 workspace / actuator sizing study of the thesis in one command.

Runs the six motion laws of thesis Table 4-1 (sinusoids of x, y, z, alpha, beta, gamma, eq. 4.1) at every point
of the desired workspace grid and every orientation offset the table assigns, on the FULL rigid-body model of the
physics core (sliders, legs with mass and inertia, platform, prototype payload), and reports per chain the
quantities an actuator is chosen by (thesis 4.4.2, eq. 4.2-4.6): stroke, slider speed and acceleration, actuating
force tau, slider constraint reactions F_Ay, F_Az, T_Ax, T_Ay, T_Az, U-joint force, passive-joint angle ranges and
leg clearance, each with the workspace point and orientation where it occurs (Appendix C form), the overall
maxima (Table 4-6 form), heatmaps like Figs. 4-11..4-21 and a pass/fail check against an actuator catalogue entry.

Outputs: out/design_study/ (summary.md, results.json, *.csv, figures/*.png); see docs/design_study.md.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from .configio import ConfigError, Section, load_yaml

DESCRIPTION = __doc__.split("\n\n", 1)[1].split("\n\nOutputs")[0] if __doc__ else ""

EPILOG = """\
motion laws (Table 4-1; offsets from {-15, 0, +15} deg):
  1 mov_x      x = 0.5 sin(2 pi f t)        over the y-z grid, 27 orientation offsets (alpha, beta, gamma)
  2 mov_y      y = 0.3 sin(...)             over z only (y offset 0), 27 offsets
  3 mov_z      z = z0 + 0.25 sin(...)       over y only (z offset = home height), 27 offsets
  4 mov_alpha  alpha = 15 deg sin(...)      over the y-z grid, alpha offset 0, 9 (beta, gamma) offsets
  5 mov_beta   beta  = 15 deg sin(...)      over the y-z grid, beta offset 0, 9 (alpha, gamma) offsets
  6 mov_gamma  gamma = 15 deg sin(...)      over the y-z grid, gamma offset 0, 9 (alpha, beta) offsets

examples:
  design_study                                   # the whole Table 4-1 study, thesis defaults
  design_study --laws alpha,z --grid 9           # two laws on a 9x9 grid
  design_study --mass-set rough --payload off    # Table 3-2 masses, no prototype
  design_study --actuator actuators/festo_egc_120_tb_kf.yaml
  design_study --convergence 64,128,256,512      # show that the maxima converge with sampling

Grid points out of reach (a leg cannot reach, IK sqrt of a negative number) are counted, listed in
out_of_reach.csv and left out of the maxima; cases that violate a limit (stroke, passive-joint angle, leg
clearance, conditioning) are kept and flagged unless --exclude-violations is given.
"""

MASS_SETS = {"prototype": "hexaglide.yaml", "rough": "hexaglide_rough.yaml"}


def _parse_grid(text: str) -> tuple[int, int]:
    t = str(text).lower().replace(" ", "")
    parts = t.split("x") if "x" in t else [t, t]
    try:
        ny, nz = int(parts[0]), int(parts[1])
    except (ValueError, IndexError):
        raise argparse.ArgumentTypeError(f"--grid: expected N or NYxNZ (e.g. 17 or 17x9), got {text!r}")
    if len(parts) != 2 or ny < 1 or nz < 1:
        raise argparse.ArgumentTypeError(f"--grid: expected positive sizes, got {text!r}")
    return ny, nz


def _parse_amplitudes(text: str) -> dict[str, float]:
    """``x=0.5,y=0.3,z=0.25,angle=15`` (angle in deg; alpha/beta/gamma may be given one by one) or four numbers."""
    out: dict[str, float] = {}
    toks = [t for t in str(text).replace(" ", "").split(",") if t]
    names = ("x", "y", "z", "angle")
    try:
        if all("=" not in t for t in toks):
            if len(toks) != 4:
                raise ValueError
            return {n: float(v) for n, v in zip(names, toks)}
        for t in toks:
            k, v = t.split("=", 1)
            k = k.lower()
            if k not in ("x", "y", "z", "angle", "alpha", "beta", "gamma"):
                raise ValueError
            out[k] = float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--amplitudes: expected 'x=0.5,y=0.3,z=0.25,angle=15' (m, m, m, deg) or four numbers, got {text!r}")
    for k, v in out.items():
        if not math.isfinite(v) or v < 0:
            raise argparse.ArgumentTypeError(f"--amplitudes: {k} must be a finite number >= 0, got {v}")
    return out


def _int_list(text: str) -> list[int]:
    try:
        vals = [int(t) for t in str(text).split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma list of integers, got {text!r}")
    if len(vals) < 2 or any(v < 4 for v in vals) or sorted(vals) != vals:
        raise argparse.ArgumentTypeError(f"expected >= 2 increasing sample counts >= 4, got {text!r}")
    return vals


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="design_study", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default="design_study.yaml",
                   help="study defaults (YAML, key design_study); command-line options override it [%(default)s]")
    p.add_argument("--laws", help="motion laws: 'all' or a comma list of 1..6 / mov_x.. / x,y,z,alpha,beta,gamma")
    p.add_argument("--grid", type=_parse_grid, help="grid points along y and z: N or NYxNZ (thesis: 17)")
    p.add_argument("--frequency", type=float, help="motion frequency f [Hz] (thesis: 0.7)")
    p.add_argument("--amplitudes", type=_parse_amplitudes,
                   help="sinusoid amplitudes 'x=0.5,y=0.3,z=0.25,angle=15' [m, m, m, deg]")
    p.add_argument("--workspace", help="WSd half-lengths 'y=0.3,z=0.25' [m]")
    p.add_argument("--offsets", help="orientation offset set [deg], comma list; write --offsets=-15,0,15 (a leading "
                                     "minus needs the =) [thesis: -15,0,15]")
    p.add_argument("--mass-set", choices=sorted(MASS_SETS),
                   help="prototype = Tables 4-2..4-5 (hexaglide.yaml), rough = Table 3-2 (hexaglide_rough.yaml)")
    p.add_argument("--robot-config", help="robot model YAML (overrides --mass-set)")
    p.add_argument("--payload", choices=("on", "off"), help="include the Table 4-5 wind-turbine prototype")
    p.add_argument("--samples", type=int, help="samples per period (default from the config)")
    p.add_argument("--periods", type=int, help="simulated periods (thesis: 2)")
    p.add_argument("--full-periods", action="store_true",
                   help="evaluate every sample of every period (default: the distinct phases of one period only, "
                        "which is exact because the motion is periodic and the model has no state)")
    p.add_argument("--symmetry", choices=("auto", "off"), default="auto",
                   help="auto: when a numerical probe confirms the model is mirror-symmetric about the xz plane, "
                        "evaluate one case of every mirror pair and obtain the other by chain permutation "
                        "(1<->6, 2<->5, 3<->4); off: evaluate every case [%(default)s]")
    p.add_argument("--actuator", help="actuator catalogue YAML for the pass/fail check, or 'none'")
    p.add_argument("--exclude-violations", action="store_true",
                   help="leave cases that violate a limit out of the maxima (default: keep and flag them)")
    p.add_argument("--convergence", type=_int_list, metavar="N1,N2,...",
                   help="also rerun the study at these samples per period and report the relative change of "
                        "every maximum (e.g. 64,128,256,512)")
    p.add_argument("--out", default="out/design_study", help="output directory [%(default)s]")
    p.add_argument("--plots", choices=("default", "all", "none"), default="default",
                   help="PNG figures: default = max tau and max F_Az per chain for every law + U-joint force for "
                        "mov. alpha (Figs. 4-11..4-21); all = every quantity; none")
    p.add_argument("--no-plots", action="store_true", help="same as --plots none")
    p.add_argument("--jobs", type=int, help="worker processes for the study and the figures "
                                            "(default from the config: 2, the cores of the target machine)")
    p.add_argument("--chunk", type=int, help="poses per call of the physics core (memory bound)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-q", "--quiet", action="store_true", help="print only errors and the output directory")
    return p


def _load_defaults(name: str) -> Section:
    data, path = load_yaml(name)
    return Section(data, path.name).section("design_study")


def _kv(text: str, allowed: tuple[str, ...], what: str) -> dict[str, float]:
    out = {}
    for tok in str(text).replace(" ", "").split(","):
        if not tok:
            continue
        if "=" not in tok:
            raise ConfigError(f"{what}: expected key=value items with keys {allowed}, got {tok!r}")
        k, v = tok.split("=", 1)
        if k not in allowed:
            raise ConfigError(f"{what}: unknown key {k!r}, expected one of {allowed}")
        try:
            out[k] = float(v)
        except ValueError:
            raise ConfigError(f"{what}: {k}: expected a number, got {v!r}")
    return out


def make_spec(args: argparse.Namespace, cfg: Section, z_home: float):
    """StudySpec from the config defaults and the command line."""
    from .study_laws import StudySpec

    ws = cfg.section("workspace")
    y_half, z_half = ws.number("y_half", 0.3, min=0.0), ws.number("z_half", 0.25, min=0.0)
    if args.workspace:
        kv = _kv(args.workspace, ("y", "z"), "--workspace")
        y_half, z_half = kv.get("y", y_half), kv.get("z", z_half)
        if y_half < 0 or z_half < 0:
            raise ConfigError(f"--workspace: half-lengths must be >= 0, got y={y_half}, z={z_half}")
    grid = args.grid
    if grid is None:
        g = ws.raw("grid", [17, 17])
        if isinstance(g, int):
            g = [g, g]
        gv = Section({"grid": g}, cfg.where, ws.prefix).vector("grid", 2)
        if any(v < 1 or v != int(v) for v in gv):
            raise ws.fail("grid", "two positive integers [ny, nz]", g)
        grid = (int(gv[0]), int(gv[1]))
    amp = cfg.section("amplitudes")
    a = {"x": amp.number("x", 0.5, min=0.0), "y": amp.number("y", 0.3, min=0.0), "z": amp.number("z", 0.25, min=0.0)}
    ang = amp.number("angle_deg", 15.0, min=0.0)
    angles = {"alpha": ang, "beta": ang, "gamma": ang}
    if args.amplitudes:
        for k, v in args.amplitudes.items():
            if k == "angle":
                angles = {n: v for n in angles}
            elif k in angles:
                angles[k] = v
            else:
                a[k] = v
    freq = args.frequency if args.frequency is not None else cfg.number("frequency", 0.7, min=0.0, min_exclusive=True)
    if not (freq > 0 and math.isfinite(freq)):
        raise ConfigError(f"--frequency: expected a positive number [Hz], got {freq}")
    if args.offsets:
        try:
            offs = tuple(float(t) for t in args.offsets.split(",") if t.strip())
        except ValueError:
            raise ConfigError(f"--offsets: expected a comma list of angles in deg, got {args.offsets!r}")
    else:
        offs = tuple(cfg.vector("orientation_offsets_deg", default=[-15.0, 0.0, 15.0]))
    if not offs:
        raise ConfigError("orientation offsets: expected at least one angle")
    samples = args.samples if args.samples is not None else cfg.integer("samples_per_period", 64, min=4)
    if samples < 4:
        raise ConfigError(f"--samples: expected an integer >= 4, got {samples}")
    periods = args.periods if args.periods is not None else cfg.integer("periods", 2, min=1)
    if periods < 1:
        raise ConfigError(f"--periods: expected an integer >= 1, got {periods}")
    return StudySpec(z_home=z_home, y_half=y_half, z_half=z_half, ny=grid[0], nz=grid[1], angle_offsets_deg=offs,
                     frequency=freq, amplitudes=(a["x"], a["y"], a["z"], math.radians(angles["alpha"]),
                                                 math.radians(angles["beta"]), math.radians(angles["gamma"])),
                     samples_per_period=samples, periods=periods)


def convergence_table(results: list, samples: list[int]) -> dict:
    """Relative change of every maximum (Table 4-6 quantities and per-law maxima) between successive samplings."""
    from .study_aggregate import law_maxima, overall_table

    tabs = []
    for res in results:
        per_law = {lr.law.number: law_maxima(lr, res.exclude_limit_violations) for lr in res.laws}
        flat = {}
        for num, tab in per_law.items():
            for key, rows in tab.items():
                flat[f"law{num}.{key}"] = [r["value"] for r in rows]
        for key, rows in overall_table(res, per_law).items():
            flat[f"overall.{key}"] = [r["value"] for r in rows]
        tabs.append(flat)
    keys = list(tabs[0].keys())
    values = {k: [[t[k][ch] for t in tabs] for ch in range(6)] for k in keys}
    rel = {}
    worst, worst_where = [], []
    for j in range(len(samples) - 1):
        w, ww = 0.0, ""
        for k in keys:
            for ch in range(6):
                a, b = values[k][ch][j], values[k][ch][j + 1]
                r = abs(b - a) / abs(b) if (np.isfinite(a) and np.isfinite(b) and abs(b) > 1e-12) else 0.0
                rel.setdefault(k, [[None] * (len(samples) - 1) for _ in range(6)])[ch][j] = r
                if r > w:
                    w, ww = r, f"{k} chain {ch + 1}"
        worst.append(w)
        worst_where.append(ww)
    return {"samples": samples, "values": values, "rel_change": rel, "worst_rel_change": worst,
            "worst_where": worst_where}


def console_summary(report: dict) -> str:
    """Short text for the terminal: case counts, Table 4-6, actuator verdict."""
    lines = []
    for ld in report["laws"].values():
        c = ld["counts"]
        lines.append(f"  {ld['label']:<15} {c['cases']:6d} cases: {c['ok']} ok, {c['limit_violated']} limit "
                     f"violated, {c['unreachable']} unreachable")
    t46 = report["table_4_6"]
    lines.append("Table 4-6 (max over all laws)      " + "".join(f"{'chain ' + str(i):>10}" for i in range(1, 7)))
    for k, rows in t46.items():
        lines.append(f"  {k:<10} [{rows[0]['unit']:>5}]" + " " * 17 +
                     "".join(f"{r['value']:10.4g}" if r['value'] is not None and np.isfinite(r['value']) else f"{'-':>10}"
                             for r in rows))
    if "actuator_check" in report:
        ac = report["actuator_check"]
        fails = sorted({r["criterion"] for r in ac["rows"] if not r["pass"]})
        lines.append(f"actuator {ac['actuator'].get('name', '')}: {'PASS' if ac['all_pass'] else 'FAIL'}"
                     + (f" ({', '.join(fails)})" if fails else "")
                     + ("" if ac["actuator"].get("all_datasheet") else " [catalogue has placeholder values]"))
    if "convergence" in report:
        conv = report["convergence"]
        for (a, b), w, ww in zip(zip(conv["samples"][:-1], conv["samples"][1:]), conv["worst_rel_change"],
                                 conv["worst_where"]):
            lines.append(f"convergence {a:4d} -> {b:4d} samples/period: largest relative change {w * 100:.4f} % ({ww})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point (console script and ``ros2 run hexaglide_kinematics design_study``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    say = (lambda *a, **k: None) if args.quiet else (lambda *a, **k: print(*a, **k, flush=True))
    try:
        from . import load_robot
        from .study_actuator import check_actuator, load_actuator
        from .study_aggregate import law_maxima, overall_table, requirements
        from .study_engine import run_study
        from .study_laws import parse_laws
        from .study_report import build_report, write_outputs

        cfg = _load_defaults(args.config)
        if args.robot_config:
            robot_cfg = args.robot_config
        elif args.mass_set:
            robot_cfg = MASS_SETS[args.mass_set]
        elif cfg.raw("robot_config", None):
            robot_cfg = cfg.string("robot_config")
        else:
            robot_cfg = MASS_SETS[cfg.string("mass_set", "prototype", choices=tuple(MASS_SETS))]
        payload = (args.payload == "on") if args.payload else cfg.boolean("payload", True)
        robot = load_robot(robot_cfg, payload=payload)
        try:
            laws = parse_laws(args.laws if args.laws is not None else str(cfg.raw("laws", "all")))
        except ValueError as exc:
            raise ConfigError(f"--laws: {exc}")
        spec = make_spec(args, cfg, float(robot.home_pose[2]))
        act_name = args.actuator if args.actuator is not None else cfg.raw("actuator", None)
        actuator = None if act_name in (None, "", "none") else load_actuator(str(act_name))
        chunk = args.chunk if args.chunk else cfg.integer("chunk_poses", 100000, min=1)
        exclude = args.exclude_violations or cfg.boolean("exclude_limit_violations", False)
        jobs = args.jobs if args.jobs is not None else cfg.integer("jobs", 2, min=1)
        if jobs < 1:
            raise ConfigError(f"--jobs: expected an integer >= 1, got {jobs}")
    except (ConfigError, ValueError) as exc:
        print(f"design_study: error: {exc}", file=sys.stderr)
        return 2

    from .study_actuator import combined_weights
    weights = combined_weights(actuator) if actuator is not None and actuator.combined_load else None
    n_cases = 0
    from .study_laws import law_cases
    for law in laws:
        n_cases += law_cases(law, spec).n
    say(f"design study: {len(laws)} law(s), {n_cases} cases, grid {spec.ny}x{spec.nz}, f={spec.frequency} Hz, "
        f"{spec.periods} periods x {spec.samples_per_period} samples; robot {robot.source} "
        f"(mass set {robot.mass_set or '?'}, payload {robot.payload.mass:.2f} kg)")
    res = run_study(robot, spec, laws, chunk_poses=chunk, periodic_shortcut=not args.full_periods,
                    exclude_limit_violations=exclude, combined_weights=weights,
                    progress=not (args.no_progress or args.quiet), jobs=jobs, symmetry=args.symmetry)
    say(f"study done in {res.elapsed:.1f} s ({sum(lr.n_evaluated_poses for lr in res.laws)} poses evaluated"
        f"{', mirror symmetry used' if res.symmetry_used else ''})")

    conv = None
    if args.convergence:
        from dataclasses import replace
        runs = []
        for n in args.convergence:
            if n == spec.samples_per_period:
                runs.append(res)
                continue
            say(f"convergence run: {n} samples per period")
            runs.append(run_study(robot, replace(spec, samples_per_period=n), laws, chunk_poses=chunk,
                                  periodic_shortcut=not args.full_periods, exclude_limit_violations=exclude,
                                  combined_weights=weights, progress=not (args.no_progress or args.quiet),
                                  jobs=jobs, symmetry=args.symmetry))
        conv = convergence_table(runs, list(args.convergence))

    rows = info = None
    if actuator is not None:
        per_law = {lr.law.number: law_maxima(lr, exclude) for lr in res.laws}
        overall = overall_table(res, per_law)
        comb = np.array([e["value"] for e in overall["combined"]]) if "combined" in overall else None
        rows = check_actuator(actuator, requirements(overall), comb)
        info = {"name": actuator.name, "ref": actuator.ref, "path": actuator.path,
                "all_datasheet": actuator.all_datasheet,
                "values": {k: {"value": v.value, "unit": v.unit, "source": v.source, "note": v.note}
                           for k, v in actuator.values.items()}}
    report = build_report(res, rows, info, conv)
    t0 = time.perf_counter()
    plots = "none" if args.no_plots else args.plots
    from .study_report import GRID_QUANTITIES
    try:
        written = write_outputs(report, args.out, plots=plots != "none",
                                plot_quantities=GRID_QUANTITIES if plots == "all" else None, jobs=jobs)
    except OSError as exc:
        print(f"design_study: error: cannot write the outputs to {args.out}: {exc}", file=sys.stderr)
        return 2
    say(f"wrote {len(written)} files in {time.perf_counter() - t0:.1f} s")
    say(console_summary(report))
    print(f"outputs: {Path(args.out).resolve()} (summary.md, results.json, *.csv, figures/)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
