"""Numbers a report draws from a :class:`~.session_data.Session`: the sea's own time, tracking statistics and
spectra, slider force usage, cycle intervals, and the balance wrench / setpoint of several sessions on one
sea-time grid (what a campaign compares run against run)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from .session_data import ERR_DOF, T_ERR, Limits, Session

MOTION_THRESHOLD = np.array([1e-4] * 3 + [1e-4] * 3)      # m, rad: "the setpoint has started to move"


# ---------------------------------------------------------------------------------------------------------
# the sea's own time
# ---------------------------------------------------------------------------------------------------------

@dataclass
class SeaTime:
    """t_sea = t_bag - offset (both in s; t_bag from the bag's first message)."""

    offset: float
    method: str


def sea_time(s: Session) -> SeaTime:
    """Where the sea's t = 0 lies in the bag: from the sea clock the sea-state / sea-model node reports on
    /diagnostics (median of t_bag - t_sea over its samples), else the first motion of the setpoint, else the bag
    start."""
    if s.sea_clock:
        d = np.array([t - ts for t, ts in s.sea_clock])
        return SeaTime(float(np.median(d)), f'sea clock on /diagnostics ({len(d)} samples, spread '
                                            f'{np.ptp(d) * 1e3:.1f} ms)')
    if s.setpoint is not None and len(s.setpoint[0]) > 1:
        t, p = s.setpoint
        moving = np.any(np.abs(p - p[0]) > MOTION_THRESHOLD, axis=1)
        if moving.any():
            return SeaTime(float(t[int(np.argmax(moving))]),
                           'first setpoint motion (> 0.1 mm / 0.1 mrad from the start pose; no sea clock recorded)')
    return SeaTime(0.0, 'bag start (no sea clock, no setpoint motion)')


# ---------------------------------------------------------------------------------------------------------
# per session
# ---------------------------------------------------------------------------------------------------------

def judged_error(s: Session) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """The tracking-error samples statistics are taken over: while the controller reports 'tracking' (when the
    topic carries its state), else all."""
    if s.error is None:
        return None
    t, e = s.error
    if s.error_source == T_ERR and 'tracking' in s.error_states:
        keep = np.array([st == 'tracking' for st in s.error_states])
        return t[keep], e[keep]
    return t, e


def tracking_stats(s: Session) -> Optional[dict[str, Any]]:
    got = judged_error(s)
    if got is None or not len(got[0]):
        return None
    _, e = got
    with np.errstate(all='ignore'):
        return {'rms': dict(zip(ERR_DOF, np.sqrt(np.nanmean(e ** 2, axis=0)).tolist())),
                'max': dict(zip(ERR_DOF, np.nanmax(np.abs(e), axis=0).tolist())), 'samples': int(len(e))}


def uniform(t: np.ndarray, y: np.ndarray, dt: Optional[float] = None) -> tuple[np.ndarray, np.ndarray]:
    """Resample (t, y[N, k]) on a uniform grid (median step unless given), linear interpolation."""
    if dt is None:
        dt = float(np.median(np.diff(t)))
    grid = np.arange(t[0], t[-1] + dt / 2, dt)
    return grid, np.stack([np.interp(grid, t, y[:, k]) for k in range(y.shape[1])], -1)


def spectrum(t: np.ndarray, y: np.ndarray, segment_s: float = 8.0) -> Optional[tuple[np.ndarray, np.ndarray]]:
    """One-sided power spectral density per column (Welch: Hann windows of `segment_s` (or N/2), 50 % overlap,
    mean removed per segment); (f [Hz], psd [unit^2/Hz] (nf, k))."""
    if len(t) < 16:
        return None
    grid, u = uniform(t, y)
    dt = grid[1] - grid[0]
    n = int(min(len(grid) // 2, max(16, round(segment_s / dt))))
    n = 1 << int(math.log2(n))
    win = np.hanning(n)
    scale = 1.0 / (np.sum(win ** 2) / dt)
    starts = range(0, len(grid) - n + 1, n // 2)
    acc = None
    for k, i in enumerate(starts):
        seg = u[i:i + n] - u[i:i + n].mean(0)
        p = np.abs(np.fft.rfft(seg * win[:, None], axis=0)) ** 2 * scale
        acc = p if acc is None else acc + p
    psd = acc / (k + 1)
    psd[1:-1] *= 2.0                     # one-sided
    return np.fft.rfftfreq(n, dt), psd


def cycle_intervals(s: Session) -> Optional[np.ndarray]:
    """Intervals [ms] between slider-state stamps (the controller publishes one per cycle)."""
    if s.state is None or len(s.state.t) < 3:
        return None
    dt = np.diff(s.state.t) * 1e3
    return dt[np.isfinite(dt)]


def force_stats(s: Session, lim: Limits) -> Optional[dict[str, Any]]:
    """Peak |force| per slider [N] and its share of the force limit."""
    if s.state is None or not np.isfinite(s.state.effort).any():
        return None
    with np.errstate(all='ignore'):
        peak = np.nanmax(np.abs(s.state.effort), 0)
        p99 = np.nanpercentile(np.abs(s.state.effort), 99, 0)
    out: dict[str, Any] = {'peak': peak.tolist(), 'p99': p99.tolist()}
    if lim.f_max is not None:
        out['usage'] = (peak / lim.f_max).tolist()
    return out


# ---------------------------------------------------------------------------------------------------------
# several sessions on one sea-time grid
# ---------------------------------------------------------------------------------------------------------

@dataclass
class Aligned:
    """Series of several sessions on one sea-time grid (NaN outside a session's span)."""

    t: np.ndarray                          # sea time [s]
    values: list[Optional[np.ndarray]]     # per session (len(t), k) or None when absent


def on_sea_grid(series: list[Optional[tuple[np.ndarray, np.ndarray]]], offsets: list[float],
                dt: Optional[float] = None, overlap_only: bool = True) -> Optional[Aligned]:
    """Put (t_bag, y) of each session on a common sea-time grid (step: the finest median step, or `dt`)."""
    present = []
    for k, item in enumerate(series):
        if item is not None and len(item[0]) > 1:
            present.append((k, item[0] - offsets[k], item[1]))
    if not present:
        return None
    if dt is None:
        dt = min(float(np.median(np.diff(t))) for _, t, _ in present)
    lo = [t[0] for _, t, _ in present]
    hi = [t[-1] for _, t, _ in present]
    a, b = (max(lo), min(hi)) if overlap_only else (min(lo), max(hi))
    if b - a < 2 * dt:
        return None
    grid = np.arange(a, b, dt)
    values: list[Optional[np.ndarray]] = [None] * len(series)
    for k, t, y in present:
        cols = [np.interp(grid, t, y[:, j], left=np.nan, right=np.nan) for j in range(y.shape[1])]
        values[k] = np.stack(cols, -1)
    return Aligned(grid, values)


def rms_difference(al: Aligned, ref: int = 0) -> list[Optional[list[float]]]:
    """Per session: RMS over the grid of (session - reference) per column; None when absent."""
    r = al.values[ref]
    out: list[Optional[list[float]]] = []
    for v in al.values:
        if v is None or r is None:
            out.append(None)
            continue
        with np.errstate(all='ignore'):
            out.append(np.sqrt(np.nanmean((v - r) ** 2, axis=0)).tolist())
    return out


def residual_lag(al: Aligned, ref: int = 0, max_lag_s: float = 1.0) -> list[Optional[float]]:
    """Lag [s] of each session's series against the reference that maximizes their normalized cross-correlation
    (all columns, each scaled to unit variance) within +-max_lag_s: ~0 when the sea-time alignment is right."""
    r = al.values[ref]
    dt = float(al.t[1] - al.t[0])
    m = int(max_lag_s / dt)
    out: list[Optional[float]] = []
    for v in al.values:
        if v is None or r is None:
            out.append(None)
            continue
        ok = np.all(np.isfinite(v), 1) & np.all(np.isfinite(r), 1)
        a, b = r[ok] - r[ok].mean(0), v[ok] - v[ok].mean(0)
        sd = a.std(0) * b.std(0)
        use = sd > 1e-12
        if len(a) < 4 * m + 4 or not use.any():
            out.append(None)
            continue
        a, b = a[:, use] / a[:, use].std(0), b[:, use] / b[:, use].std(0)
        best, lag = -np.inf, 0
        for k in range(-m, m + 1):
            x, y = (a[m + k:len(a) - m + k], b[m:len(b) - m])
            c = float(np.sum(x * y) / max(np.sqrt(np.sum(x * x) * np.sum(y * y)), 1e-300))   # normalized
            if c > best:
                best, lag = c, k
        out.append(-lag * dt)
    return out
