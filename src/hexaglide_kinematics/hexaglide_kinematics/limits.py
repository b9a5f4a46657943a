"""Workspace limits: reach, slider stroke, passive-joint ranges (thesis 4.4.1), leg clearance, conditioning."""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from .kinematics import chain_state, jacobian_inv_from_state

if TYPE_CHECKING:  # pragma: no cover
    from .model import RobotModel

LEG_PAIRS: tuple[tuple[int, int], ...] = tuple(combinations(range(6), 2))
_PI, _PJ = np.array([p[0] for p in LEG_PAIRS]), np.array([p[1] for p in LEG_PAIRS])


def _angle_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Angle between unit vectors, robust near 0 (atan2 of |u x v| and u.v)."""
    c = np.einsum("...k,...k->...", u, v)
    s = np.linalg.norm(np.cross(u, v), axis=-1)
    return np.arctan2(s, c)


def passive_joint_angles(model: "RobotModel", pose: np.ndarray, cs=None) -> tuple[np.ndarray, np.ndarray]:
    """Misalignment of each leg from its home direction at the slider (U-joint, slider frame = base frame since the
    slider does not rotate) and at the platform (spherical-equivalent joint, platform frame). At home both are 0 by
    design (thesis 4.1: the joint axes at A_i and B_i lie along the legs at home)."""
    cs = chain_state(model, pose) if cs is None else cs
    ujoint = _angle_between(cs.n, model.home_leg_dir)
    n_plat = np.einsum("...kj,...ik->...ij", cs.R, cs.n)          # R^T n
    platform = _angle_between(n_plat, model.home_leg_dir)
    return ujoint, platform


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Minimum distance between segments p1-q1 and p2-q2 (vectorized; Ericson, Real-Time Collision Detection 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...k,...k->...", d1, d1)
    e = np.einsum("...k,...k->...", d2, d2)
    f = np.einsum("...k,...k->...", d2, r)
    c = np.einsum("...k,...k->...", d1, r)
    b = np.einsum("...k,...k->...", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-14 * a * e, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
        t = np.clip(t, 0.0, 1.0)
    diff = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    return np.linalg.norm(diff, axis=-1)


def leg_distances(model: "RobotModel", pose: np.ndarray, cs=None) -> np.ndarray:
    """Distance between the axes of every pair of legs (..., 15), pairs in LEG_PAIRS order."""
    cs = chain_state(model, pose) if cs is None else cs
    A0 = model.a + cs.lam[..., None] * model.u
    B = A0 + cs.e
    return segment_distance(A0[..., _PI, :], B[..., _PI, :], A0[..., _PJ, :], B[..., _PJ, :])


def limit_margins(model: "RobotModel", pose: np.ndarray, stroke_margin: float | None = None) -> dict[str, np.ndarray]:
    """Signed margins (>= 0 means inside) of every limit, vectorized.

    Keys: reach [m^2] (..., 6), stroke_low / stroke_high [m] (..., 6), ujoint / platform_joint [rad] (..., 6),
    leg_clearance [m] (..., 15), conditioning [-] (...,).
    """
    sm = model.slider_margin if stroke_margin is None else stroke_margin
    cs = chain_state(model, pose)
    lam = cs.lam
    uj, pj = passive_joint_angles(model, pose, cs)
    dist = leg_distances(model, pose, cs)
    Jinv = jacobian_inv_from_state(model, cs)
    finite = np.all(np.isfinite(Jinv), axis=(-2, -1))
    cond = np.full(finite.shape, np.inf)
    if np.any(finite):
        # 2-norm condition number from the eigenvalues of J^-T J^-1 (same value as np.linalg.cond, half the cost)
        ev = np.linalg.eigvalsh(np.einsum("...ki,...kj->...ij", Jinv[finite], Jinv[finite]))
        with np.errstate(divide="ignore", invalid="ignore"):
            cond[finite] = np.sqrt(ev[..., -1] / ev[..., 0])
        cond[finite] = np.where(ev[..., 0] > 0.0, cond[finite], np.inf)
    return {
        "reach": cs.disc,
        "stroke_low": lam - (model.lam_min + sm),
        "stroke_high": (model.lam_max - sm) - lam,
        "ujoint": model.ujoint_max_angle - uj,
        "platform_joint": model.platform_joint_max_angle - pj,
        "leg_clearance": dist - model.min_leg_distance,
        "conditioning": model.max_jacobian_condition - cond,
    }


_UNITS = {"reach": "m^2", "stroke_low": "m", "stroke_high": "m", "ujoint": "rad", "platform_joint": "rad",
          "leg_clearance": "m", "conditioning": ""}


@dataclass
class Violation:
    name: str            # which limit
    chain: str           # "slider_3", "legs 3-4" or "" (whole robot)
    excess: float        # how far beyond the limit, in the limit's unit (> 0)
    unit: str
    index: tuple = ()    # batch index for batched checks

    def __str__(self) -> str:
        where = f" {self.chain}" if self.chain else ""
        at = f" at {self.index}" if self.index else ""
        return f"{self.name}{where}: exceeded by {self.excess:.4g} {self.unit}{at}".rstrip()


@dataclass
class LimitReport:
    ok: bool | np.ndarray
    violations: list[Violation] = field(default_factory=list)
    margins: dict[str, np.ndarray] = field(default_factory=dict)

    def summary(self, limit: int = 6) -> str:
        if not self.violations:
            return "all limits respected"
        more = len(self.violations) - limit
        text = "; ".join(str(v) for v in self.violations[:limit])
        return text + (f"; ... {more} more" if more > 0 else "")


def _chain_label(name: str, k: int) -> str:
    if name == "leg_clearance":
        i, j = LEG_PAIRS[k]
        return f"legs {i + 1}-{j + 1}"
    if name == "conditioning":
        return ""
    return f"slider_{k + 1}"


def check(model: "RobotModel", pose: np.ndarray, stroke_margin: float | None = None,
          max_violations: int = 100) -> LimitReport:
    """Report which limit a pose (or batch of poses) violates and by how much."""
    pose = np.asarray(pose, dtype=float)
    margins = limit_margins(model, pose, stroke_margin)
    batch = pose.shape[:-1]
    ok = np.ones(batch, dtype=bool)
    if not np.all(np.isfinite(pose)):
        bad = ~np.all(np.isfinite(pose), axis=-1)
        ok &= ~bad
    violations: list[Violation] = []
    for name, m in margins.items():
        m_arr = np.asarray(m)
        bad = ~(m_arr >= 0.0)               # NaN counts as a violation
        if m_arr.ndim > len(batch):
            ok &= ~np.any(bad, axis=-1)
        else:
            ok &= ~bad
        for idx in np.argwhere(bad):
            if len(violations) >= max_violations:
                break
            idx = tuple(int(i) for i in idx)
            val = float(m_arr[idx])
            k = idx[-1] if m_arr.ndim > len(batch) else 0
            violations.append(Violation(name, _chain_label(name, k) if m_arr.ndim > len(batch) else "",
                                        float(-val) if np.isfinite(val) else float("inf"), _UNITS[name],
                                        idx[:len(batch)]))
    return LimitReport(bool(ok) if ok.ndim == 0 else ok, violations, margins)
