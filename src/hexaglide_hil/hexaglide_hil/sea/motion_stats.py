"""Statistics of a platform-motion record (model scale, rig TCP) and the fidelity comparison HIL vs offline truth
(no ROS): surge, heave and pitch standard deviation, spectral peak frequency (peak of the Welch PSD smoothed over
+-6 % in frequency) and mean offset (targets: std within 5 %, peak frequency within 2 %; docs/sea_model.md)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

__all__ = ["MotionStats", "ComparisonTable", "motion_stats", "compare_motion", "COMPARED_DOFS"]

#: DoFs of the fidelity comparison: name -> index in the rig pose (x, y, z, roll, pitch, yaw)
COMPARED_DOFS: dict[str, int] = {"surge": 0, "heave": 2, "pitch": 4}


@dataclass
class MotionStats:
    """Per compared DoF: standard deviation, spectral peak frequency [Hz] and mean offset from the mean pose, model
    scale (m, rad); ``duration`` of the analysed record [s]."""

    std: dict[str, float]
    peak_hz: dict[str, float]
    mean: dict[str, float]
    duration: float

    def lines(self, title: str = "") -> list[str]:
        out = [title] if title else []
        for d, i in COMPARED_DOFS.items():
            u, k = ("mm", 1e3) if i < 3 else ("deg", math.degrees(1.0))
            out.append(f"  {d:6s} std {k * self.std[d]:9.4f} {u}  peak {self.peak_hz[d]:.4f} Hz  mean "
                       f"{k * self.mean[d]:+9.4f} {u}")
        return out


def _peak_frequency(x: np.ndarray, fs: float, f_min: float, smooth: float = 0.06) -> float:
    """Spectral peak frequency: the maximum (parabolic interpolation on the log) of the Welch PSD (Hann, segments of
    2/5 of the record overlapping by half) smoothed over +-``smooth`` relative frequency, above ``f_min``.
    A sea of discrete wave components gives a PSD of close lines whose plain maximum jumps between two nearly equal
    lines (HIL vs offline -3.3 % on a 240 s record); the smoothed spectrum's peak agrees within ~1 %."""
    n = x.size
    seg = max(64, int(2 * n / 5))
    step = max(1, seg // 2)
    win = np.hanning(seg)
    psd = np.zeros(seg // 2 + 1)
    count = 0
    for i0 in range(0, n - seg + 1, step):
        s = x[i0:i0 + seg]
        s = (s - s.mean()) * win
        psd += np.abs(np.fft.rfft(s)) ** 2
        count += 1
    if count == 0:
        return math.nan
    f = np.fft.rfftfreq(seg, 1.0 / fs)
    csum = np.concatenate(([0.0], np.cumsum(psd)))
    lo = np.searchsorted(f, f / (1 + smooth), side="left")
    hi = np.searchsorted(f, f * (1 + smooth), side="right")
    ps = (csum[hi] - csum[lo]) / np.maximum(hi - lo, 1)
    idx = np.nonzero(f >= f_min)[0]
    if idx.size == 0:
        return math.nan
    i = int(idx[np.argmax(ps[idx])])
    if 0 < i < ps.size - 1 and np.all(ps[i - 1:i + 2] > 0):
        l0, l1, l2 = np.log(ps[i - 1:i + 2])
        den = l0 - 2 * l1 + l2
        d = 0.5 * (l0 - l2) / den if den < 0 else 0.0
        return float(f[i] + max(-0.5, min(0.5, d)) * (f[1] - f[0]))
    return float(f[i])


def motion_stats(t: Sequence[float], poses: np.ndarray, mean_pose: Sequence[float], skip: float = 0.0,
                 rate: float = 50.0, f_min: float = 0.05) -> MotionStats:
    """Statistics of a platform-motion record (rig TCP poses (N, 6) at times ``t``, model scale), resampled
    uniformly at ``rate`` after dropping the first ``skip`` seconds (ramp-ins)."""
    t = np.asarray(t, dtype=float)
    p = np.asarray(poses, dtype=float)
    order = np.argsort(t)
    t, p = t[order], p[order]
    keep = t >= t[0] + skip
    t, p = t[keep], p[keep]
    if t.size < 16 or t[-1] - t[0] <= 0:
        raise ValueError(f"motion_stats: expected a record longer than the skip ({skip} s), got {t.size} samples")
    tu = np.arange(t[0], t[-1], 1.0 / rate)
    mp = np.asarray(mean_pose, dtype=float)
    std, peak, mean = {}, {}, {}
    for name, i in COMPARED_DOFS.items():
        x = np.interp(tu, t, p[:, i]) - mp[i]
        std[name] = float(np.std(x))
        mean[name] = float(np.mean(x))
        peak[name] = _peak_frequency(x, rate, f_min)
    return MotionStats(std, peak, mean, float(tu[-1] - tu[0]))


@dataclass
class ComparisonTable:
    """HIL vs offline per compared DoF, with the errors against the targets."""

    offline: MotionStats
    hil: MotionStats
    std_tolerance: float = 0.05
    peak_tolerance: float = 0.02

    def std_error(self, dof: str) -> float:
        return self.hil.std[dof] / self.offline.std[dof] - 1.0 if self.offline.std[dof] > 0 else math.nan

    def peak_error(self, dof: str) -> float:
        return self.hil.peak_hz[dof] / self.offline.peak_hz[dof] - 1.0 if self.offline.peak_hz[dof] > 0 else math.nan

    def passed(self) -> bool:
        return all(abs(self.std_error(d)) <= self.std_tolerance and abs(self.peak_error(d)) <= self.peak_tolerance
                   for d in COMPARED_DOFS)

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for d, i in COMPARED_DOFS.items():
            out.append({"dof": d, "unit": "m" if i < 3 else "rad",
                        "std_offline": self.offline.std[d], "std_hil": self.hil.std[d],
                        "std_error": self.std_error(d), "peak_offline_hz": self.offline.peak_hz[d],
                        "peak_hil_hz": self.hil.peak_hz[d], "peak_error": self.peak_error(d),
                        "mean_offline": self.offline.mean[d], "mean_hil": self.hil.mean[d]})
        return out

    def lines(self) -> list[str]:
        out = [f"HIL vs offline truth (model scale; targets: std within {100 * self.std_tolerance:.0f} %, peak "
               f"frequency within {100 * self.peak_tolerance:.0f} %; HIL {self.hil.duration:.0f} s, offline "
               f"{self.offline.duration:.0f} s):",
               f"  {'DoF':6s} {'std HIL':>12s} {'offline':>12s} {'error':>8s}  {'peak HIL':>9s} {'offline':>9s} "
               f"{'error':>8s}  {'mean HIL':>11s} {'offline':>11s}"]
        for r in self.rows():
            k, u = (1e3, "mm") if r["unit"] == "m" else (math.degrees(1.0), "deg")
            out.append(f"  {r['dof']:6s} {k * r['std_hil']:8.3f} {u:3s} {k * r['std_offline']:8.3f} {u:3s} "
                       f"{100 * r['std_error']:+7.2f}%  {r['peak_hil_hz']:7.4f}Hz {r['peak_offline_hz']:7.4f}Hz "
                       f"{100 * r['peak_error']:+7.2f}%  {k * r['mean_hil']:+7.3f} {u:3s} {k * r['mean_offline']:+7.3f} {u}")
        out.append(f"  {'PASS' if self.passed() else 'FAIL'}")
        return out


def compare_motion(offline: MotionStats, t: Sequence[float], poses: np.ndarray, mean_pose: Sequence[float],
                   skip: float = 0.0, **kw) -> ComparisonTable:
    """The comparison table of a HIL session's platform motion (times [s] and measured rig poses (N, 6), e.g.
    /hexaglide/platform/pose) against the offline truth's statistics (:meth:`OfflineResult.stats`)."""
    return ComparisonTable(offline, motion_stats(t, poses, mean_pose, skip=skip), **kw)
