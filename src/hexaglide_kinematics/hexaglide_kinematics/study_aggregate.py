"""Aggregation of the design study: per-law maxima per chain with their location (Appendix C form), Table 4-6,
passive-joint angle ranges, leg clearance, grid maps for the heatmaps, and the list of cases out of reach."""
from __future__ import annotations

from typing import Any

import numpy as np

from .study_engine import (ABS_QUANTITIES, QUANTITY_INFO, STATUS_LIMIT, STATUS_NAMES, STATUS_OK,
                           STATUS_UNREACHABLE, LawResult, StudyResult)

__all__ = ["location", "law_maxima", "overall_table", "passive_joints", "leg_clearance", "grid_map",
           "out_of_reach", "requirements", "LEG_PAIRS", "status_counts", "travel_envelope"]

LEG_PAIRS: tuple[tuple[int, int], ...] = tuple((i, j) for i in range(6) for j in range(i + 1, 6))


def _deg(rad: float) -> float:
    """Degrees, rounded to 1e-9 deg (so -15 deg does not print as -14.999999999999998)."""
    return float(np.round(np.degrees(rad), 9)) + 0.0


def location(lr: LawResult, case: int, k: int) -> dict[str, Any]:
    """Where a maximum occurs: the case (grid point + orientation offsets) and the pose at that instant."""
    off = lr.cases.offsets[case]
    pose = lr.pose_at(case, k)
    return {
        "law": lr.law.number, "law_label": lr.law.label, "case": int(case),
        "y0": float(off[1]), "z0": float(off[2]),
        "alpha0_deg": _deg(off[3]), "beta0_deg": _deg(off[4]), "gamma0_deg": _deg(off[5]),
        "t": float(lr.t[k]),
        "pose": {"x": float(pose[0]), "y": float(pose[1]), "z": float(pose[2]),
                 "alpha_deg": _deg(pose[3]), "beta_deg": _deg(pose[4]), "gamma_deg": _deg(pose[5])},
    }


def _best(values: np.ndarray, usable: np.ndarray, mode: str = "max") -> int | None:
    v = np.where(usable & np.isfinite(values), values, -np.inf if mode == "max" else np.inf)
    if not np.any(np.isfinite(v)):
        return None
    return int(np.argmax(v) if mode == "max" else np.argmin(v))


def _nan_entry(key: str) -> dict:
    label, unit, ref = QUANTITY_INFO.get(key, (key, "", ""))
    return {"value": float("nan"), "unit": unit, "label": label, "ref": ref, "where": None}


def law_maxima(lr: LawResult, exclude: bool) -> dict[str, list[dict]]:
    """quantity -> 6 entries (one per chain): value, unit, where (case + instantaneous pose)."""
    use = lr.usable(exclude)
    red = lr.red
    out: dict[str, list[dict]] = {}
    stroke = red.lam_max - red.lam_min
    keys = ["stroke"] + list(ABS_QUANTITIES) + (["combined"] if "combined" in red.absmax else [])
    for key in keys:
        label, unit, ref = QUANTITY_INFO[key]
        rows = []
        for ch in range(6):
            vals = stroke[:, ch] if key == "stroke" else red.absmax[key][:, ch]
            c = _best(vals, use)
            if c is None:
                rows.append(_nan_entry(key))
                continue
            k = int(red.lam_argmax[c, ch]) if key == "stroke" else int(red.absarg[key][c, ch])
            entry = {"value": float(vals[c]), "unit": unit, "label": label, "ref": ref, "where": location(lr, c, k)}
            if key == "stroke":
                entry["lam_min"] = float(red.lam_min[c, ch])
                entry["lam_max"] = float(red.lam_max[c, ch])
            rows.append(entry)
        out[key] = rows
    return out


def travel_envelope(lr: LawResult, exclude: bool) -> tuple[np.ndarray, np.ndarray]:
    """(min lambda, max lambda) per chain over every usable case and instant of the law."""
    use = lr.usable(exclude)
    if not np.any(use):
        return np.full(6, np.nan), np.full(6, np.nan)
    return np.nanmin(lr.red.lam_min[use], axis=0), np.nanmax(lr.red.lam_max[use], axis=0)


def overall_table(res: StudyResult, per_law: dict[int, dict]) -> dict[str, list[dict]]:
    """Table 4-6: for every quantity and chain the maximum over all laws, with the law and location."""
    keys = list(next(iter(per_law.values())).keys()) if per_law else []
    out: dict[str, list[dict]] = {}
    for key in keys:
        rows = []
        for ch in range(6):
            best = None
            for num, tab in per_law.items():
                e = tab[key][ch]
                if e["where"] is not None and (best is None or e["value"] > best["value"]):
                    best = e
            rows.append(best if best is not None else _nan_entry(key))
        out[key] = rows
    lo = np.full(6, np.inf)
    hi = np.full(6, -np.inf)
    for lr in res.laws:
        a, b = travel_envelope(lr, res.exclude_limit_violations)
        lo = np.fmin(lo, a)
        hi = np.fmax(hi, b)
    out["travel"] = [{"value": float(hi[i] - lo[i]), "unit": "m", "lam_min": float(lo[i]), "lam_max": float(hi[i]),
                      "label": "rail travel envelope max(lambda)-min(lambda) over the whole study",
                      "ref": "eq. 4.2 over all laws", "where": None} for i in range(6)]
    return out


def passive_joints(lr: LawResult, exclude: bool) -> dict[str, list[dict]]:
    """Angle ranges [deg] of the U-joint and the platform joint per chain (leg misalignment from home)."""
    use = lr.usable(exclude)
    red = lr.red
    out = {}
    for key in ("ujoint_angle", "platform_angle"):
        rows = []
        for ch in range(6):
            c = _best(red.ang_max[key][:, ch], use)
            if c is None:
                rows.append({"min_deg": float("nan"), "max_deg": float("nan"), "where": None})
                continue
            mn = np.where(use, red.ang_min[key][:, ch], np.inf)
            rows.append({"min_deg": float(np.degrees(np.nanmin(mn))), "max_deg": float(np.degrees(red.ang_max[key][c, ch])),
                         "where": location(lr, c, int(red.ang_argmax[key][c, ch]))})
        out[key] = rows
    return out


def leg_clearance(lr: LawResult, exclude: bool) -> list[dict]:
    """Per chain: minimum distance of its leg axis to any other leg axis, the other chain and where."""
    use = lr.usable(exclude)
    red = lr.red
    rows = []
    for ch in range(6):
        pairs = [p for p, (i, j) in enumerate(LEG_PAIRS) if ch in (i, j)]
        d = red.dist_min[:, pairs]
        dd = np.where(use[:, None] & np.isfinite(d), d, np.inf)
        if not np.any(np.isfinite(dd)):
            rows.append({"value": float("nan"), "unit": "m", "other_chain": None, "where": None})
            continue
        c, pi = np.unravel_index(int(np.argmin(dd)), dd.shape)
        p = pairs[pi]
        i, j = LEG_PAIRS[p]
        rows.append({"value": float(dd[c, pi]), "unit": "m", "other_chain": int((j if i == ch else i) + 1),
                     "where": location(lr, int(c), int(red.dist_arg[c, p]))})
    return rows


def grid_map(lr: LawResult, key: str, exclude: bool, chain_axis: bool = True) -> np.ndarray:
    """(ny, nz, 6) maximum of ``key`` over the orientation cases at each grid point (NaN where nothing usable)."""
    use = lr.usable(exclude)
    red = lr.red
    if key == "stroke":
        vals = red.lam_max - red.lam_min
    elif key in ("ujoint_angle", "platform_angle"):
        vals = red.ang_max[key]
    else:
        vals = red.absmax[key]
    ny, nz = lr.cases.grid_shape
    out = np.full((ny, nz, 6), -np.inf)
    v = np.where(use[:, None] & np.isfinite(vals), vals, -np.inf)
    np.maximum.at(out, (lr.cases.iy, lr.cases.iz), v)
    out[np.isneginf(out)] = np.nan
    return out


def out_of_reach(lr: LawResult, margin_names: list[str]) -> list[dict]:
    """Every case that is unreachable or violates a limit, with the reason (the violated limits, worst margin)."""
    rows = []
    red = lr.red
    for c in np.nonzero(red.status != STATUS_OK)[0]:
        off = lr.cases.offsets[c]
        viol = {n: float(red.worst_margin[n][c]) for n in margin_names
                if np.isfinite(red.worst_margin[n][c]) and red.worst_margin[n][c] < 0.0}
        rows.append({"law": lr.law.number, "case": int(c), "status": STATUS_NAMES[int(red.status[c])],
                     "y0": float(off[1]), "z0": float(off[2]), "alpha0_deg": _deg(off[3]),
                     "beta0_deg": _deg(off[4]), "gamma0_deg": _deg(off[5]),
                     "violations": viol})
    return rows


def status_counts(lr: LawResult) -> dict[str, int]:
    st = lr.red.status
    return {"cases": int(st.size), "ok": int(np.sum(st == STATUS_OK)), "limit_violated": int(np.sum(st == STATUS_LIMIT)),
            "unreachable": int(np.sum(st == STATUS_UNREACHABLE))}


def requirements(overall: dict[str, list[dict]]) -> dict[str, np.ndarray]:
    """Per-chain requirement vectors for the actuator check."""
    keys = ["travel", "lamd", "lamdd", "tau", "F_Ay", "F_Az", "T_Ax", "T_Ay", "T_Az"]
    return {k: np.array([e["value"] for e in overall[k]]) for k in keys if k in overall}
