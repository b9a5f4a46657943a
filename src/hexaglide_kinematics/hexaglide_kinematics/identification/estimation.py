"""Weighted least squares for y = A pi in blocks of equal noise, standard errors, and the physical-consistency
check of the payload's inertial parameters (docs/identification.md).

Each block (e.g. the force of one slider, the balance forces, the balance moments) gets the weight 1 / sigma_b,
sigma_b its residual RMS in the previous pass (start: the ordinary least squares of all blocks), so a block's
weight follows how well the model explains it. The covariance of the estimate is (A_w^T A_w)^-1 s^2 with
s^2 = |r_w|^2 / (n - p) of the weighted residual r_w; the standard errors are its diagonal's roots.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .regressor import payload_from_pi


@dataclass
class Block:
    """Rows of y = A pi with a common noise level."""

    name: str
    A: np.ndarray            # (n, p)
    y: np.ndarray            # (n,)


@dataclass
class Estimate:
    pi: np.ndarray
    se: np.ndarray                        # standard errors
    sigma: dict[str, float]               # residual RMS per block (the weights' 1 / w)
    rows: dict[str, int]
    condition: float                      # of the weighted, column-scaled regressor
    residuals: dict[str, np.ndarray] = field(default_factory=dict)


def wls(blocks: list[Block], passes: int = 3, floor: float = 1e-9) -> Estimate:
    """Weighted least squares over ``blocks`` (module docstring); ``floor`` bounds sigma from below."""
    sigma = {b.name: 1.0 for b in blocks}
    pi = None
    for _ in range(passes):
        Aw = np.concatenate([b.A / sigma[b.name] for b in blocks])
        yw = np.concatenate([b.y / sigma[b.name] for b in blocks])
        norms = np.linalg.norm(Aw, axis=0)
        norms[norms == 0] = 1.0
        sol, *_ = np.linalg.lstsq(Aw / norms, yw, rcond=None)
        pi = sol / norms
        sigma = {b.name: max(float(np.sqrt(np.mean((b.y - b.A @ pi) ** 2))), floor) for b in blocks}
    Aw = np.concatenate([b.A / sigma[b.name] for b in blocks])
    yw = np.concatenate([b.y / sigma[b.name] for b in blocks])
    norms = np.linalg.norm(Aw, axis=0)
    norms[norms == 0] = 1.0
    n, p = Aw.shape
    s2 = float(np.sum((yw - Aw @ pi) ** 2)) / max(n - p, 1)
    sv = np.linalg.svd(Aw / norms, compute_uv=False)
    cov_scaled = np.linalg.pinv((Aw / norms).T @ (Aw / norms)) * s2
    se = np.sqrt(np.maximum(np.diag(cov_scaled), 0.0)) / norms
    return Estimate(pi, se, sigma, {b.name: int(b.y.shape[0]) for b in blocks},
                    float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf,
                    {b.name: b.y - b.A @ pi for b in blocks})


@dataclass
class Consistency:
    """Physical consistency of a rigid body's inertial parameters."""

    mass: float
    com: np.ndarray
    inertia_com: np.ndarray
    principal: np.ndarray                 # principal moments about the COM, ascending
    axes: np.ndarray                      # their axes (columns), platform frame
    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems


def consistency(pi_payload: np.ndarray, rel_tol: float = 1e-9) -> Consistency:
    """Positive mass, positive-definite inertia about the COM, triangle inequalities of the principal moments."""
    p = np.asarray(pi_payload, dtype=float)[:10]
    problems: list[str] = []
    if not p[0] > 0:
        problems.append(f"mass {p[0]:.4g} kg is not positive")
        return Consistency(float(p[0]), np.full(3, math.nan), np.full((3, 3), math.nan), np.full(3, math.nan),
                           np.eye(3), problems)
    m, c, ic = payload_from_pi(p)
    ic = 0.5 * (ic + ic.T)
    ev, axes = np.linalg.eigh(ic)
    if ev[0] <= 0:
        problems.append(f"inertia about the COM is not positive definite (principal moments {np.round(ev, 5).tolist()}"
                        f" kg m^2)")
    for k in range(3):
        others = ev.sum() - ev[k]
        if ev[k] > others * (1 + rel_tol) + 1e-12:
            problems.append(f"principal moment {ev[k]:.4g} kg m^2 exceeds the sum of the other two ({others:.4g}): "
                            f"triangle inequality violated")
    return Consistency(m, c, ic, ev, axes, problems)
