"""Workspace limits as functions of (model, data, poses): reach, slider stroke, passive-joint ranges (thesis 4.4.1),
leg clearance, Jacobian conditioning, and the report of which limit a pose violates (kernels/limits.py)."""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from .batching import batch_shape, c_array, count
from .data import Data
from .kernels import entry as K
from .kernels import layout as L
from .kernels import limits as KL
from .model import RobotModel

LEG_PAIRS: tuple[tuple[int, int], ...] = tuple(combinations(range(6), 2))
# margin name -> (first column, width) in the kernels' margin row; in this order in every report
MARGINS: dict[str, tuple[int, int]] = {"reach": (L.M_REACH, 6), "stroke_low": (L.M_LOW, 6),
                                       "stroke_high": (L.M_HIGH, 6), "ujoint": (L.M_UJ, 6),
                                       "platform_joint": (L.M_PJ, 6), "leg_clearance": (L.M_DIST, 15),
                                       "conditioning": (L.M_COND, 1)}
ONE = (6,)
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


def limit_values(model: RobotModel, data: Data, pose: np.ndarray) -> tuple[tuple[int, ...], np.ndarray]:
    """(batch shape, raw limit quantities (n, NVALUES)) in the layout V_* of kernels/layout.py."""
    p = c_array(pose)
    shape = batch_shape(p)
    out = np.empty((count(shape), L.NVALUES))
    K.limit_values(model.chain_table, p.reshape(-1, 6), data.ws, out)
    return shape[:-1], out


def passive_joint_angles(model: RobotModel, data: Data, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(U-joint angle, platform-joint angle) per chain [rad]: the leg's misalignment from its home direction."""
    lead, v = limit_values(model, data, pose)
    return v[:, L.V_UJ:L.V_UJ + 6].reshape(lead + (6,)), v[:, L.V_PJ:L.V_PJ + 6].reshape(lead + (6,))


def leg_distances(model: RobotModel, data: Data, pose: np.ndarray) -> np.ndarray:
    """Minimum distance between every pair of leg axes, (..., 15) in the pair order of LEG_PAIRS."""
    lead, v = limit_values(model, data, pose)
    return v[:, L.V_DIST:L.V_DIST + 15].reshape(lead + (15,))


def jacobian_condition(model: RobotModel, data: Data, pose: np.ndarray) -> np.ndarray:
    """2-norm condition number of J^-1 (inf where it is singular or a leg cannot reach)."""
    lead, v = limit_values(model, data, pose)
    return v[:, L.V_COND].reshape(lead)


def _margins(model: RobotModel, data: Data, pose: np.ndarray, stroke_margin: float | None):
    """(batch dims, margins by name, ok (...,), number of poses violating a limit)."""
    sm = model.slider_margin if stroke_margin is None else float(stroke_margin)
    p = np.asarray(pose, np.float64)
    if p.shape == ONE:                                  # one pose: the single-pose kernel, no batch arrays
        m = np.empty(L.NMARGINS)
        try:
            ok = KL.limit_margins(model.chain_table, model.const_table, p, sm, data.ws, data.values, m)
        except TypeError:                    # an unusual array after warmup() (kinematics.py)
            ok = KL.limit_margins(model.chain_table, model.const_table, c_array(p), sm, data.ws, data.values, m)
        margins = {name: m[c:c + w] if w > 1 else m[c:c + 1].reshape(()) for name, (c, w) in MARGINS.items()}
        return (), margins, np.array(ok), 0 if ok else 1
    p = c_array(p)
    shape = batch_shape(p)
    n = count(shape)
    m, v, ok = np.empty((n, L.NMARGINS)), np.empty((n, L.NVALUES)), np.empty(n, dtype=np.bool_)
    bad = K.limit_margins(model.chain_table, model.const_table, p.reshape(-1, 6), sm, data.ws, v, m, ok)
    lead = shape[:-1]
    margins = {name: m[:, c:c + w].reshape(lead + ((w,) if w > 1 else ())) for name, (c, w) in MARGINS.items()}
    return lead, margins, ok.reshape(lead), bad


def limit_margins(model: RobotModel, data: Data, pose: np.ndarray,
                  stroke_margin: float | None = None) -> dict[str, np.ndarray]:
    """Signed margins (>= 0 means inside) of every limit: reach [m^2] (..., 6), stroke_low / stroke_high [m]
    (..., 6), ujoint / platform_joint [rad] (..., 6), leg_clearance [m] (..., 15), conditioning [-] (...,)."""
    return _margins(model, data, pose, stroke_margin)[1]


def _chain_label(name: str, k: int) -> str:
    if name == "leg_clearance":
        i, j = LEG_PAIRS[k]
        return f"legs {i + 1}-{j + 1}"
    if name == "conditioning":
        return ""
    return f"slider_{k + 1}"


def check(model: RobotModel, data: Data, pose: np.ndarray, stroke_margin: float | None = None,
          max_violations: int = 100) -> LimitReport:
    """Which limit a pose (or batch of poses) violates and by how much. A non-finite pose is a violation."""
    lead, margins, ok, bad = _margins(model, data, pose, stroke_margin)
    if bad == 0:
        return LimitReport(True if ok.ndim == 0 else ok, [], margins)
    violations: list[Violation] = []
    for name, m_arr in margins.items():
        per_chain = m_arr.ndim > len(lead)
        for idx in np.argwhere(~(m_arr >= 0.0)):           # NaN counts as a violation
            if len(violations) >= max_violations:
                break
            idx = tuple(int(i) for i in idx)
            val = float(m_arr[idx])
            violations.append(Violation(name, _chain_label(name, idx[-1]) if per_chain else "",
                                        float(-val) if np.isfinite(val) else float("inf"), _UNITS[name],
                                        idx[:len(lead)]))
    return LimitReport(bool(ok) if ok.ndim == 0 else ok, violations, margins)
