"""Loop delay between the published setpoint stream and the measured platform pose (no ROS)."""
from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ["LagEstimator"]


class LagEstimator:
    """Loop delay between the published setpoint stream s(t) and the rig's motion m(t) ~= s(t - L).

    L minimizes the mean squared difference over a sliding window on a grid of candidate lags (resolution
    ``step``); it is only updated while the setpoint moves enough to be observable (std above ``min_std``) and when
    the best lag explains the data (relative misfit below ``max_residual``, not at the end of the search range).
    """

    def __init__(self, max_lag: float = 0.2, window: float = 4.0, step: float = 0.001, min_std: float = 1e-4,
                 max_residual: float = 0.05):
        self.max_residual = max_residual   # mean squared misfit per DoF relative to its variance
        self.max_lag = max_lag
        self.window = window
        self.step = step
        self.min_std = min_std
        self._sp: deque = deque()
        self._meas: deque = deque()
        self.lag: float | None = None
        self.residual: float = float("nan")

    def add_setpoint(self, t: float, pose: np.ndarray) -> None:
        self._sp.append((t, np.array(pose[:6], dtype=float)))
        while self._sp and self._sp[0][0] < t - self.window - self.max_lag - 1.0:
            self._sp.popleft()

    def add_measurement(self, t: float, pose: np.ndarray) -> None:
        self._meas.append((t, np.array(pose[:6], dtype=float)))
        while self._meas and self._meas[0][0] < t - self.window:
            self._meas.popleft()

    def update(self) -> float | None:
        if len(self._sp) < 10 or len(self._meas) < 10:
            return self.lag
        ts = np.array([p[0] for p in self._sp])
        ps = np.array([p[1] for p in self._sp])
        tm = np.array([p[0] for p in self._meas])
        pm = np.array([p[1] for p in self._meas])
        keep = tm >= ts[0] + self.max_lag
        tm, pm = tm[keep], pm[keep]
        if tm.size < 10:
            return self.lag
        # normalise each DoF by its spread so translations and rotations weigh alike
        spread = ps.std(axis=0)
        use = spread > self.min_std
        if not np.any(use):
            return self.lag
        lags = np.arange(0.0, self.max_lag + 1e-12, self.step)
        tq = (tm[None, :] - lags[:, None]).ravel()           # every lag at once (one interpolation per DoF)
        cost = np.zeros(lags.size)
        for d in np.nonzero(use)[0]:
            ref = np.interp(tq, ts, ps[:, d]).reshape(lags.size, tm.size)
            cost += np.mean((pm[None, :, d] - ref) ** 2, axis=1) / spread[d] ** 2
        i = int(np.argmin(cost))
        self.residual = float(cost[i] / np.count_nonzero(use))
        if self.residual > self.max_residual or i == lags.size - 1:
            return self.lag            # no delay explains the data (transient, not tracking): keep the last value
        self.lag = float(lags[i])
        return self.lag
