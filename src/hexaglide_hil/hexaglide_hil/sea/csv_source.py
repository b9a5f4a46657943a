"""CSV playback source: a motion time series (columns t, x, y, z, roll, pitch, yaw; optional derivative columns)
played back as displacements about the base pose, derivatives by Savitzky-Golay smoothing differentiation when not
given.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from . import waves
from .source_base import POSE_NAMES, SetpointSource

__all__ = ["CsvSource", "savgol_derivatives"]


def savgol_derivatives(y: np.ndarray, dt: float, window: int, order: int = 3) -> tuple[np.ndarray, ...]:
    """Savitzky-Golay smoothed value, first and second derivative of uniformly sampled columns y (N, m)."""
    y = np.asarray(y, dtype=float)
    n = y.shape[0]
    window = int(window) | 1
    window = min(window, n if n % 2 else n - 1)
    if window < order + 2:
        raise ValueError(f"savgol: need at least {order + 2} samples for order {order}, got {n}")
    h = window // 2
    tau = np.arange(-h, h + 1) * dt
    V = np.vander(tau, order + 1, increasing=True)            # (W, p+1)
    P = np.linalg.pinv(V)                                      # coefficients = P @ y_window
    out = [np.empty_like(y) for _ in range(3)]
    fac = (1.0, 1.0, 2.0)
    # interior by correlation with the kernels of c0, c1, 2 c2
    for d in range(3):
        ker = P[d] * fac[d]
        for j in range(y.shape[1]):
            out[d][h:n - h, j] = np.correlate(y[:, j], ker, mode="valid")
    # edges: the polynomial of the first / last window evaluated at the edge samples
    for sl, centre in ((slice(0, window), h), (slice(n - window, n), n - 1 - h)):
        c = P @ y[sl]                                          # (p+1, m)
        idx = np.arange(sl.start, sl.stop)
        edge = idx[:h] if centre == h else idx[-h:]
        s = ((edge - centre) * dt)[:, None]
        powers = np.arange(order + 1)
        val = (s[..., None] ** powers * c.T[None]).sum(-1)
        d1 = (powers[1:] * s[..., None] ** (powers[1:] - 1) * c[1:].T[None]).sum(-1)
        d2 = (powers[2:] * (powers[2:] - 1) * s[..., None] ** (powers[2:] - 2) * c[2:].T[None]).sum(-1)
        out[0][edge], out[1][edge], out[2][edge] = val, d1, d2
    return out[0], out[1], out[2]


class CsvSource(SetpointSource):
    """Playback of a motion time series (displacements about the base pose).

    Columns (header row, case-insensitive): ``t, x, y, z, roll, pitch, yaw``; optional first-derivative columns
    ``dx, dy, dz, droll, dpitch, dyaw`` and second-derivative columns ``ddx ... ddyaw`` (Euler-coordinate rates).
    Missing derivatives come from Savitzky-Golay smoothing differentiation (cubic, ``smoothing_window`` s) of the
    series resampled to its median step; values between samples are interpolated linearly. ``scale`` > 1 treats the
    file as full scale and Froude-scales it to 1:scale. ``angle_unit``: rad or deg.
    """

    kind = "csv"

    def __init__(self, path: str | Path, base_pose, ramp_in: float = 0.0, ramp_out: float | None = None,
                 scale: float = 1.0, angle_unit: str = "rad", smoothing_window: float = 0.05):
        path = Path(path)
        t, cols = self._read(path)
        if angle_unit not in ("rad", "deg"):
            raise ValueError(f"{path.name}: angle_unit: expected 'rad' or 'deg', got {angle_unit!r}")
        if not (scale >= 1.0):
            raise ValueError(f"{path.name}: scale: expected a Froude length scale n >= 1, got {scale}")
        t = t - t[0]
        t = waves.froude_scale(t, "time", scale)
        lin = np.array([1.0 / scale] * 3 + [math.radians(1.0) if angle_unit == "deg" else 1.0] * 3)
        tscale = math.sqrt(scale)                            # d/dt_model = sqrt(n) d/dt_full
        q = cols["q"] * lin
        qd = None if cols["qd"] is None else cols["qd"] * lin * tscale
        qdd = None if cols["qdd"] is None else cols["qdd"] * lin * scale
        dt = float(np.median(np.diff(t)))
        grid = np.arange(0.0, t[-1] + 0.5 * dt, dt)
        grid = grid[grid <= t[-1] + 1e-12]

        def resample(a):
            return np.stack([np.interp(grid, t, a[:, j]) for j in range(6)], axis=1)

        qg = resample(q)
        window = max(5, int(round(smoothing_window / dt)) | 1)
        if qd is None or qdd is None:
            s0, s1, s2 = savgol_derivatives(qg, dt, window)
            qd_g = resample(qd) if qd is not None else s1
            qdd_g = resample(qdd) if qdd is not None else (s2 if qd is None else savgol_derivatives(qd_g, dt, window)[1])
        else:
            qd_g, qdd_g = resample(qd), resample(qdd)
        self.grid, self.q, self.qd, self.qdd = grid, qg, qd_g, qdd_g
        self.path = path
        super().__init__(base_pose, float(grid[-1]), ramp_in, ramp_out, name=f"CSV {path.name}")

    @staticmethod
    def _read(path: Path) -> tuple[np.ndarray, dict[str, Any]]:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
        if len(rows) < 3:
            raise ValueError(f"{path.name}: expected a header row and at least 2 data rows")
        header = [h.strip().lower() for h in rows[0]]
        need = ["t", *POSE_NAMES]
        missing = [c for c in need if c not in header]
        if missing:
            raise ValueError(f"{path.name}: missing column(s) {missing}; expected header t,x,y,z,roll,pitch,yaw "
                             f"(optional dx..dyaw, ddx..ddyaw), got {header}")
        try:
            data = np.array([[float(v) for v in r] for r in rows[1:]])
        except ValueError as exc:
            raise ValueError(f"{path.name}: non-numeric value in the data rows: {exc}") from None
        if data.shape[1] != len(header) or not np.all(np.isfinite(data)):
            raise ValueError(f"{path.name}: every row needs {len(header)} finite numbers")
        col = {h: data[:, i] for i, h in enumerate(header)}
        t = col["t"]
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise ValueError(f"{path.name}: column t must increase strictly (row {k + 3}: {t[k + 1]} after {t[k]})")

        def block(prefix):
            names = [prefix + n for n in POSE_NAMES]
            if all(n in col for n in names):
                return np.stack([col[n] for n in names], axis=1)
            return None

        return t, {"q": block(""), "qd": block("d"), "qdd": block("dd")}

    def _raw(self, t):
        def interp(a):
            return np.stack([np.interp(t, self.grid, a[:, j]) for j in range(6)], axis=1)
        return interp(self.q), interp(self.qd), interp(self.qdd)

    def describe(self) -> str:
        return f"{self.name}: {self.grid.size} samples, {self.duration:.3f} s"
