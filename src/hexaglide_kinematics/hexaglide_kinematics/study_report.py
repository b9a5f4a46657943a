"""Outputs of the design study: JSON (everything), CSV tables, a Markdown summary and heatmaps (PNG, Agg).

Files written to the output directory:

- ``results.json``           everything below in one machine-readable document
- ``table_4_6.csv``          overall maxima per chain over all laws (thesis Table 4-6 form) with law and location
- ``law_maxima.csv``         per law, chain and quantity: maximum and where (Appendix C form)
- ``passive_joints.csv``     U-joint / platform-joint angle ranges per law and chain
- ``leg_clearance.csv``      minimum leg-axis distance per law and chain
- ``grid_<law>.csv``         per grid point and chain: max over orientations of every quantity (heatmap data)
- ``out_of_reach.csv``       every case out of reach or violating a limit, with the reason
- ``actuator_check.csv``     pass/fail per chain and criterion with margin (when an actuator is given)
- ``convergence.csv``        relative change of every maximum with sampling (``--convergence``)
- ``summary.md``             readable summary
- ``appendix_c.md``          per law and load: maximum per chain with the platform configuration (App. C form)
- ``figures/*.png``          heatmaps like thesis Figs. 4-11..4-21
"""
from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .study_aggregate import (grid_map, law_maxima, leg_clearance, out_of_reach, overall_table, passive_joints,
                              status_counts)
from .study_engine import ABS_QUANTITIES, QUANTITY_INFO, StudyResult

__all__ = ["build_report", "write_outputs", "plot_heatmaps", "GRID_QUANTITIES"]

GRID_QUANTITIES = ("stroke",) + ABS_QUANTITIES + ("ujoint_angle", "platform_angle")
# figures drawn by default: tau and F_Az for every law (Figs. 4-11..4-13, 4-16..4-18, 4-20, 4-21) and the U-joint
# force for 4) mov. alpha (Fig. 4-14); ``--plots all`` draws every quantity of GRID_QUANTITIES for every law.
PLOT_QUANTITIES = ("tau", "F_Az")
EXTRA_PLOTS = (("mov_alpha", "U_force"),)
_PLOT_INFO = {"ujoint_angle": ("max U-joint misalignment angle", "deg", "4.4.1"),
              "platform_angle": ("max platform-joint misalignment angle", "deg", "4.4.1")}


def _clean(obj: Any) -> Any:
    """JSON-safe: numpy -> python, NaN/inf -> None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "f" and np.all(np.isfinite(obj)):
            return obj.tolist()
        if obj.dtype.kind in "iub":
            return obj.tolist()
        return _clean(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def build_report(res: StudyResult, actuator_rows: list[dict] | None = None, actuator_info: dict | None = None,
                 convergence: dict | None = None) -> dict:
    """All tables as one nested dict (the content of results.json)."""
    ex = res.exclude_limit_violations
    per_law = {lr.law.number: law_maxima(lr, ex) for lr in res.laws}
    overall = overall_table(res, per_law)
    spec = res.spec
    report = {
        "study": {
            "thesis": "Chapter 4, sec. 4.1-4.5, Table 4-1 motion laws, Table 4-6 overall maxima, Appendix C form",
            "grid": [spec.ny, spec.nz], "y_half": spec.y_half, "z_half": spec.z_half, "z_home": spec.z_home,
            "y_values": spec.grid_y, "z_values": spec.grid_z,
            "orientation_offsets_deg": list(spec.angle_offsets_deg), "frequency": spec.frequency,
            "amplitudes": {"x": spec.amplitudes[0], "y": spec.amplitudes[1], "z": spec.amplitudes[2],
                           "alpha_deg": math.degrees(spec.amplitudes[3]), "beta_deg": math.degrees(spec.amplitudes[4]),
                           "gamma_deg": math.degrees(spec.amplitudes[5])},
            "periods": spec.periods, "samples_per_period": spec.samples_per_period,
            "periodic_shortcut": res.periodic_shortcut,
            "mirror_symmetry_used": res.symmetry_used,
            "exclude_limit_violations": ex,
            "laws": [lr.law.label for lr in res.laws],
            "cases": res.n_cases,
            "evaluated_poses": sum(lr.n_evaluated_poses for lr in res.laws),
            "elapsed_s": res.elapsed,
        },
        "robot": res.robot_info,
        "laws": {},
        "table_4_6": overall,
    }
    for lr in res.laws:
        report["laws"][lr.law.key] = {
            "number": lr.law.number, "label": lr.law.label,
            "counts": status_counts(lr),
            "grid_shape": list(lr.cases.grid_shape),
            "y_values": lr.cases.y_values, "z_values": lr.cases.z_values,
            "orientation_offsets_deg": np.degrees(lr.cases.orientations),
            "maxima": per_law[lr.law.number],
            "passive_joints": passive_joints(lr, ex),
            "leg_clearance": leg_clearance(lr, ex),
            "out_of_reach": out_of_reach(lr, res.margin_names),
            "grid": {k: (np.degrees(grid_map(lr, k, ex)) if k in _PLOT_INFO else grid_map(lr, k, ex))
                     for k in GRID_QUANTITIES + (("combined",) if "combined" in lr.red.absmax else ())},
        }
    if actuator_rows is not None:
        report["actuator_check"] = {"actuator": actuator_info or {}, "rows": actuator_rows,
                                    "all_pass": all(r["pass"] for r in actuator_rows)}
    if convergence is not None:
        report["convergence"] = convergence
    return report


def _loc_cols(where: dict | None) -> list:
    if not where:
        return [""] * 13
    p = where["pose"]
    return [where["law"], f"{where['y0']:.4f}", f"{where['z0']:.4f}", f"{where['alpha0_deg']:.1f}",
            f"{where['beta0_deg']:.1f}", f"{where['gamma0_deg']:.1f}", f"{where['t']:.4f}",
            f"{p['x']:.4f}", f"{p['y']:.4f}", f"{p['z']:.4f}", f"{p['alpha_deg']:.2f}", f"{p['beta_deg']:.2f}"] + [
        f"{p['gamma_deg']:.2f}"]


_LOC_HDR = ["law", "y0", "z0", "alpha0_deg", "beta0_deg", "gamma0_deg", "t", "x", "y", "z", "alpha_deg", "beta_deg",
            "gamma_deg"]


def _fmt(v: float) -> str:
    return "" if v is None or not math.isfinite(v) else f"{v:.6g}"


def write_outputs(report: dict, out_dir: str | os.PathLike, *, plots: bool = True,
                  plot_quantities: Sequence[str] | None = None, jobs: int = 1) -> list[Path]:
    """Write every output file; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def w(name: str) -> Path:
        p = out / name
        written.append(p)
        return p

    def table(name: str, header: list[str], rows: Iterable[list]) -> None:
        with open(w(name), "w", newline="", encoding="utf-8") as fh:
            cw = csv.writer(fh)
            cw.writerow(header)
            cw.writerows(rows)

    with open(w("results.json"), "w", encoding="utf-8") as fh:
        fh.write(json.dumps(_clean(report), separators=(",", ":")))   # dumps: the C encoder (dump is pure Python)

    laws = report["laws"]
    table("table_4_6.csv", ["quantity", "chain", "value", "unit", "label"] + _LOC_HDR,
          ([key, ch + 1, _fmt(e["value"]), e["unit"], e.get("label", "")] + _loc_cols(e.get("where"))
           for key, rows in report["table_4_6"].items() for ch, e in enumerate(rows)))
    table("law_maxima.csv", ["law_key", "quantity", "chain", "value", "unit"] + _LOC_HDR,
          ([lk, key, ch + 1, _fmt(e["value"]), e["unit"]] + _loc_cols(e["where"])
           for lk, lawd in laws.items() for key, rows in lawd["maxima"].items() for ch, e in enumerate(rows)))
    table("passive_joints.csv", ["law_key", "joint", "chain", "min_deg", "max_deg"] + _LOC_HDR,
          ([lk, joint, ch + 1, _fmt(e["min_deg"]), _fmt(e["max_deg"])] + _loc_cols(e["where"])
           for lk, lawd in laws.items() for joint, rows in lawd["passive_joints"].items() for ch, e in enumerate(rows)))
    table("leg_clearance.csv", ["law_key", "chain", "min_distance_m", "other_chain"] + _LOC_HDR,
          ([lk, ch + 1, _fmt(e["value"]), e["other_chain"] or ""] + _loc_cols(e["where"])
           for lk, lawd in laws.items() for ch, e in enumerate(lawd["leg_clearance"])))
    table("out_of_reach.csv", ["law_key", "case", "status", "y0", "z0", "alpha0_deg", "beta0_deg", "gamma0_deg",
                               "violations (limit: worst margin)"],
          ([lk, r["case"], r["status"], f"{r['y0']:.4f}", f"{r['z0']:.4f}", f"{r['alpha0_deg']:.1f}",
            f"{r['beta0_deg']:.1f}", f"{r['gamma0_deg']:.1f}",
            "; ".join(f"{k}: {v:.4g}" for k, v in r["violations"].items())]
           for lk, lawd in laws.items() for r in lawd["out_of_reach"]))

    for lk, lawd in report["laws"].items():
        with open(w(f"grid_{lk}.csv"), "w", newline="", encoding="utf-8") as fh:
            cw = csv.writer(fh)
            keys = list(lawd["grid"].keys())
            cw.writerow(["iy", "iz", "y [m]", "z [m]", "chain"] +
                        [f"{k} [{(_PLOT_INFO.get(k) or QUANTITY_INFO[k])[1]}]" for k in keys])
            ys, zs = lawd["y_values"], lawd["z_values"]
            cells = np.stack([np.asarray(lawd["grid"][k], dtype=float) for k in keys], axis=-1).tolist()
            for iy in range(len(ys)):
                for iz in range(len(zs)):
                    for ch in range(6):
                        cw.writerow([iy, iz, f"{ys[iy]:.4f}", f"{zs[iz]:.4f}", ch + 1] +
                                    [_fmt(v) for v in cells[iy][iz][ch]])

    if "actuator_check" in report:
        with open(w("actuator_check.csv"), "w", newline="", encoding="utf-8") as fh:
            cw = csv.writer(fh)
            cw.writerow(["chain", "criterion", "required", "allowed", "unit", "margin", "pass", "source"])
            for r in report["actuator_check"]["rows"]:
                cw.writerow([r["chain"], r["criterion"], _fmt(r["required"]), _fmt(r["allowed"]), r["unit"],
                             _fmt(r["margin"]), "PASS" if r["pass"] else "FAIL", r["source"]])

    if "convergence" in report:
        with open(w("convergence.csv"), "w", newline="", encoding="utf-8") as fh:
            cw = csv.writer(fh)
            conv = report["convergence"]
            cw.writerow(["quantity", "chain"] + [f"N={n}" for n in conv["samples"]] +
                        [f"rel_change_{a}_to_{b}" for a, b in zip(conv["samples"][:-1], conv["samples"][1:])])
            for key, per_chain in conv["values"].items():
                for ch, vals in enumerate(per_chain):
                    rel = conv["rel_change"][key][ch]
                    cw.writerow([key, ch + 1] + [_fmt(v) for v in vals] + [_fmt(r) for r in rel])

    with open(w("summary.md"), "w", encoding="utf-8") as fh:
        fh.write(summary_markdown(report))
    with open(w("appendix_c.md"), "w", encoding="utf-8") as fh:
        fh.write(appendix_c_markdown(report))

    if plots:
        written += plot_heatmaps(report, out / "figures", plot_quantities, jobs)
    return written


def _table(rows: list[list[str]], header: list[str]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _where_short(where: dict | None) -> str:
    if not where:
        return "-"
    return (f"law {where['law']}, y0={where['y0']:+.3f}, z0={where['z0']:.3f}, "
            f"(a,b,g)0=({where['alpha0_deg']:+.0f},{where['beta0_deg']:+.0f},{where['gamma0_deg']:+.0f}) deg, "
            f"t={where['t']:.3f} s")


APPENDIX_C_QUANTITIES = ("tau", "F_Ay", "F_Az", "T_Ax", "T_Ay", "T_Az", "U_force", "UB_force")


def appendix_c_markdown(report: dict) -> str:
    """Thesis Appendix C form: per law and load, the maximum of every chain with the platform configuration
    [x y z] [alpha beta gamma] at which it occurs (and the case it belongs to)."""
    lines = ["# Maximum dynamic loads per chain with the platform configuration (thesis Appendix C form)", "",
             "Position [x_TCP y_TCP z_TCP] in the base frame [m], orientation [alpha beta gamma] about the fixed x, y, z "
             "axes [deg], at the instant t of the maximum; case = grid point (y0, z0) and orientation offsets.", ""]
    for ld in report["laws"].values():
        lines.append(f"## {ld['label']}")
        for q in APPENDIX_C_QUANTITIES:
            if q not in ld["maxima"]:
                continue
            label, unit, ref = QUANTITY_INFO[q]
            lines.append(f"### {label} [{unit}] ({ref})")
            rows = []
            for ch, e in enumerate(ld["maxima"][q]):
                w = e["where"]
                if not w:
                    rows.append([str(ch + 1), "-", "-", "-", "-", "-"])
                    continue
                p = w["pose"]
                rows.append([str(ch + 1), _fmt(e["value"]),
                             f"[{p['x']:.3f} {p['y']:.3f} {p['z']:.3f}]",
                             f"[{p['alpha_deg']:.1f} {p['beta_deg']:.1f} {p['gamma_deg']:.1f}]",
                             f"{w['t']:.3f}",
                             f"y0={w['y0']:+.3f} z0={w['z0']:.3f} ({w['alpha0_deg']:+.0f},{w['beta0_deg']:+.0f},"
                             f"{w['gamma0_deg']:+.0f})"])
            lines.append(_table(rows, ["chain", f"max [{unit}]", "[x y z] m", "[alpha beta gamma] deg", "t [s]",
                                       "case"]))
    return "\n".join(lines) + "\n"


def summary_markdown(report: dict) -> str:
    st = report["study"]
    lines = ["# Hexaglide design study (thesis Chapter 4)", ""]
    lines.append(f"Robot: `{report['robot'].get('source', '')}` (mass set `{report['robot'].get('mass_set', '')}`, "
                 f"payload mass {report['robot'].get('payload_mass', float('nan')):.2f} kg). "
                 f"Grid {st['grid'][0]}x{st['grid'][1]} (y +-{st['y_half']} m, z {st['z_home']} +- {st['z_half']} m), "
                 f"f = {st['frequency']} Hz, {st['periods']} periods x {st['samples_per_period']} samples"
                 f"{' (one period evaluated: the motion is exactly periodic)' if st['periodic_shortcut'] else ''}"
                 f"{'; mirror symmetry used (one case of every y -> -y pair evaluated)' if st.get('mirror_symmetry_used') else ''}. "
                 f"{st['cases']} cases, {st['evaluated_poses']} poses evaluated in {st['elapsed_s']:.1f} s.")
    lines.append("")
    lines.append("## Cases per law")
    rows = []
    for lk, ld in report["laws"].items():
        c = ld["counts"]
        rows.append([ld["label"], str(c["cases"]), str(c["ok"]), str(c["limit_violated"]), str(c["unreachable"])])
    lines.append(_table(rows, ["law", "cases", "ok", "limit violated", "unreachable"]))
    lines.append("Unreachable cases are left out of every maximum; cases that violate a limit are "
                 + ("left out" if st["exclude_limit_violations"] else "kept (flagged)")
                 + ". Every such case is listed in `out_of_reach.csv`.\n")
    lines.append("## Table 4-6: maxima over all motion laws")
    t46 = report["table_4_6"]
    keys = [k for k in t46 if k != "travel"]
    hdr = ["quantity", "unit"] + [f"chain {i}" for i in range(1, 7)]
    rows = []
    for k in ["travel"] + keys:
        e = t46[k]
        rows.append([k, e[0]["unit"]] + [_fmt(x["value"]) for x in e])
    lines.append(_table(rows, hdr))
    lines.append("`travel` = rail travel envelope over the whole study; `stroke` = eq. 4.2 per simulation.\n")
    taz = [e["value"] for e in t46.get("T_Az", []) if e["value"] is not None and np.isfinite(e["value"])]
    if taz and max(taz) < 1e-9:
        lines.append("T_Az is identically zero in this model: the carriage reference point of the slider torques lies "
                     "on the vertical through the U-joint centre (robot config `geometry.carriage_reference_offset`, "
                     "an assumption; see docs/design_study.md).\n")
    lines.append("Where the overall maxima occur:\n")
    rows = []
    for k in keys:
        for ch, e in enumerate(t46[k]):
            rows.append([k, str(ch + 1), _fmt(e["value"]), _where_short(e.get("where"))])
    lines.append(_table(rows, ["quantity", "chain", "value", "where (case, instant)"]))
    for lk, ld in report["laws"].items():
        lines.append(f"## {ld['label']}")
        rows = []
        for k, e in ld["maxima"].items():
            rows.append([k, e[0]["unit"]] + [_fmt(x["value"]) for x in e])
        for joint, e in ld["passive_joints"].items():
            rows.append([f"{joint} range", "deg"] + [
                (f"{x['min_deg']:.1f}..{x['max_deg']:.1f}" if x["where"] else "-") for x in e])
        rows.append(["min leg distance", "m"] + [
            (f"{x['value']:.3f} (leg {x['other_chain']})" if x["where"] else "-") for x in ld["leg_clearance"]])
        lines.append(_table(rows, hdr))
    if "actuator_check" in report:
        ac = report["actuator_check"]
        info = ac["actuator"]
        lines.append(f"## Actuator check: {info.get('name', '')}")
        lines.append(f"Catalogue `{info.get('path', '')}`; numbers marked `placeholder` are NOT datasheet values.\n")
        crit = []
        for r in ac["rows"]:
            if r["criterion"] not in crit:
                crit.append(r["criterion"])
        rows = []
        for cname in crit:
            rs = [r for r in ac["rows"] if r["criterion"] == cname]
            rows.append([cname, f"{_fmt(rs[0]['allowed'])} {rs[0]['unit']} ({rs[0]['source']})"] +
                        [f"{'PASS' if r['pass'] else 'FAIL'} {r['margin'] * 100:+.0f}%" for r in rs])
        lines.append(_table(rows, ["criterion", "allowed"] + [f"chain {i}" for i in range(1, 7)]))
        lines.append(f"Overall: **{'PASS' if ac['all_pass'] else 'FAIL'}** (margin = 1 - required/allowed).\n")
    if "convergence" in report:
        conv = report["convergence"]
        lines.append("## Convergence of the maxima with sampling")
        rows = []
        for (a, b), worst in zip(zip(conv["samples"][:-1], conv["samples"][1:]), conv["worst_rel_change"]):
            rows.append([f"{a} -> {b}", f"{worst * 100:.4f} %", conv["worst_where"][len(rows)]])
        lines.append(_table(rows, ["samples per period", "largest relative change of any maximum", "which"]))
    return "\n".join(lines) + "\n"


_PLOT_REPORT: dict | None = None


def plot_tasks(report: dict, quantities: Sequence[str] | None = None) -> list[tuple[str, str]]:
    """(law key, quantity) pairs to draw: the defaults, or every given quantity for every law."""
    tasks = []
    for lk, ld in report["laws"].items():
        for q in (quantities or PLOT_QUANTITIES):
            if q in ld["grid"]:
                tasks.append((lk, q))
    if quantities is None:
        tasks += [t for t in EXTRA_PLOTS if t[0] in report["laws"] and t not in tasks]
    return tasks


def _plot_worker(args) -> list[str]:
    fig_dir, tasks = args
    return [str(p) for p in _draw(_PLOT_REPORT, Path(fig_dir), tasks)]


def plot_heatmaps(report: dict, fig_dir: str | os.PathLike, quantities: Sequence[str] | None = None,
                  jobs: int = 1) -> list[Path]:
    """Per law and quantity one PNG: 2x3 heatmaps over the y-z grid (one per chain), or max-vs-coordinate lines
    for the laws whose grid is one-dimensional (2: mov. y over z, 3: mov. z over y; like Figs. 4-20, 4-21).
    ``jobs`` > 1 draws in forked worker processes (matplotlib needs ~1 s per figure on a loaded machine)."""
    global _PLOT_REPORT
    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    tasks = plot_tasks(report, quantities)
    if jobs > 1 and len(tasks) > 1:
        import multiprocessing as mp
        _PLOT_REPORT = report
        try:
            with mp.get_context("fork").Pool(min(jobs, len(tasks))) as pool:
                parts = pool.map(_plot_worker, [(str(fig_dir), tasks[i::jobs]) for i in range(jobs)])
        finally:
            _PLOT_REPORT = None
        return sorted(Path(p) for part in parts for p in part)
    return _draw(report, fig_dir, tasks)


def _draw(report: dict, fig_dir: Path, tasks: Sequence[tuple[str, str]]) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for lk, q in tasks:
        ld = report["laws"][lk]
        ys = np.asarray(ld["y_values"], dtype=float)
        zs = np.asarray(ld["z_values"], dtype=float)
        g = np.asarray(ld["grid"][q], dtype=float)
        label, unit, _ref = _PLOT_INFO.get(q) or QUANTITY_INFO[q]
        if len(ys) > 1 and len(zs) > 1:
            # fixed layout (constrained_layout costs ~1 s per figure here)
            fig = plt.figure(figsize=(12, 7))
            fin = np.isfinite(g)
            vmin, vmax = (float(np.min(g[fin])), float(np.max(g[fin]))) if np.any(fin) else (0.0, 1.0)
            dy = (ys[1] - ys[0]) / 2
            dz = (zs[1] - zs[0]) / 2
            extent = (ys[0] - dy, ys[-1] + dy, zs[0] - dz, zs[-1] + dz)
            for ch in range(6):
                r, c = divmod(ch, 3)
                ax = fig.add_axes((0.06 + c * 0.28, 0.53 - r * 0.45, 0.23, 0.36))
                im = ax.imshow(g[:, :, ch].T, origin="lower", extent=extent, vmin=vmin, vmax=vmax,
                               cmap="viridis", aspect="auto", interpolation="nearest")
                ax.set_title(f"chain {ch + 1}", fontsize=10)
                ax.set_xlabel("y [m]", fontsize=9)
                ax.set_ylabel("z [m]", fontsize=9)
                ax.tick_params(labelsize=8)
            cax = fig.add_axes((0.91, 0.12, 0.015, 0.72))
            fig.colorbar(im, cax=cax, label=f"{label} [{unit}]")
            fig.suptitle(f"{ld['label']}: {label}, max over orientation offsets and time")
        else:
            fig, ax = plt.subplots(figsize=(8, 5))
            xv, xl = (zs, "z [m]") if len(ys) == 1 else (ys, "y [m]")
            for ch in range(6):
                ax.plot(xv, g[:, :, ch].ravel(), marker="o", ms=3, label=f"chain {ch + 1}")
            ax.set_xlabel(xl)
            ax.set_ylabel(f"{label} [{unit}]")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
            ax.set_title(f"{ld['label']}: {label}, max over orientation offsets and time", fontsize=10)
        p = fig_dir / f"{lk}_{q}.png"
        fig.savefig(p, dpi=80)
        plt.close(fig)
        written.append(p)
    return written
