"""The algorithms' workspace (Pinocchio's ``Data``): what the kernels of one call write besides their results.

``ws`` holds, per chain, the intermediates of the pose evaluated last (lambda, e = l n, b, rates, leg forces;
columns in kernels/layout.py) and the 6x6 systems; ``values`` the raw limit quantities of a single-pose check.
Results are always returned in fresh arrays. One ``Data`` per Robot serves every thread: a kernel call holds the
GIL from start to end, and nothing reads the workspace between calls.
"""
from __future__ import annotations

import numpy as np

from .kernels.layout import NVALUES, NWORK, W_BX, W_BZ, W_DISC, W_EX, W_EZ, W_LAM, W_LAMD, W_LAMDD


class Data:
    """Workspace of the single-pose (and batch) algorithms."""

    def __init__(self) -> None:
        self.ws = np.zeros((4, 6, NWORK))
        self.values = np.zeros(NVALUES)

    def chains(self) -> dict[str, np.ndarray]:
        """Copies of the per-chain intermediates of the pose evaluated last (for inspection)."""
        w = self.ws[0]
        return {"lam": w[:, W_LAM].copy(), "e": w[:, W_EX:W_EZ + 1].copy(), "b": w[:, W_BX:W_BZ + 1].copy(),
                "disc": w[:, W_DISC].copy(), "lamd": w[:, W_LAMD].copy(), "lamdd": w[:, W_LAMDD].copy()}
