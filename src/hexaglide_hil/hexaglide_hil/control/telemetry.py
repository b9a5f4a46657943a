"""Statistics of the real-time core's per-cycle records, kept by the controller adapter (pure numpy, no ROS).

:class:`TimingStats` sees every cycle: SYNC period jitter, lateness against the deadline, compute time of the
controller and of the whole cycle (receive -> RPDOs), skipped deadlines, setpoint -> RPDO latency.
:class:`TrackingStats` accumulates the TCP tracking error (measured pose against the delay-aligned commanded pose)
while tracking, and the peak slider forces.
"""
from __future__ import annotations

import math

import numpy as np

from hexaglide_kinematics import rotations as rot

from .channels import Records

DOF = ("x", "y", "z", "roll", "pitch", "yaw")


class _Window:
    """The last ``size`` values of a series (a ring) for percentiles."""

    def __init__(self, size: int):
        self.buf = np.zeros(size)
        self.n = 0

    def add(self, values: np.ndarray) -> None:
        size = self.buf.shape[0]
        values = values[-size:]
        k = values.shape[0]
        i = self.n % size
        first = min(k, size - i)
        self.buf[i:i + first] = values[:first]
        self.buf[:k - first] = values[first:]
        self.n += k

    def values(self) -> np.ndarray:
        return self.buf[:min(self.n, self.buf.shape[0])]

    def percentile(self, q: float) -> float:
        v = self.values()
        return float(np.percentile(v, q)) if v.shape[0] else math.nan

    def max(self) -> float:
        v = self.values()
        return float(v.max()) if v.shape[0] else math.nan


class TimingStats:
    """Deadline and latency statistics over every cycle record (window: the last ``window`` cycles)."""

    def __init__(self, period: float, tolerance: float, window: int = 1 << 18):
        self.period = period
        self.tolerance = tolerance * period          # a SYNC later than this after its deadline is a miss
        self.cycles = 0
        self.missed = 0
        self.skipped = 0
        self._last_sync: float | None = None
        self._last_received = math.nan
        self.jitter, self.late, self.compute, self.io = (_Window(window) for _ in range(4))
        self.setpoint_latency = _Window(window // 16)     # DDS source timestamp -> RPDO [s]
        self.setpoint_age = _Window(window // 16)         # adapter reception -> RPDO [s]

    def add(self, recs: Records) -> None:
        if not len(recs):
            return
        sync = recs.col("sync_mono_s")
        late = recs.col("sync_late_s")
        skipped = recs.col("skipped")
        prev = np.concatenate([[self._last_sync], sync[:-1]]) if self._last_sync is not None else None
        if prev is not None:
            self.jitter.add(np.abs(sync - prev - self.period * (1.0 + skipped)))
        elif sync.shape[0] > 1:
            self.jitter.add(np.abs(np.diff(sync) - self.period * (1.0 + skipped[1:])))
        self._last_sync = float(sync[-1])
        self.late.add(late)
        self.compute.add(recs.col("compute_s"))
        self.io.add(recs.col("io_s"))
        self.cycles += len(recs)
        self.skipped += int(skipped.sum())
        self.missed += int(np.count_nonzero(late > self.tolerance)) + int(skipped.sum())
        rec_t = recs.col("setpoint_received")
        new = np.flatnonzero(np.isfinite(rec_t) & (rec_t != np.concatenate([[self._last_received], rec_t[:-1]])))
        if new.shape[0]:
            rpdo = recs.col("rpdo_wall_s")[new]
            self.setpoint_latency.add(rpdo - recs.col("setpoint_published")[new])
            self.setpoint_age.add(rpdo - rec_t[new])
        self._last_received = float(rec_t[-1])

    @property
    def missed_fraction(self) -> float:
        return self.missed / max(1, self.cycles + self.skipped)

    def summary(self) -> dict[str, float]:
        """Figures for /diagnostics and the session summary (times in ms)."""
        ms = 1e3
        return {"cycles": self.cycles, "missed_deadlines": self.missed, "skipped": self.skipped,
                "missed_fraction": self.missed_fraction, "period_ms": self.period * ms,
                "period_jitter_p99_ms": self.jitter.percentile(99) * ms, "period_jitter_max_ms": self.jitter.max() * ms,
                "sync_late_p99_ms": self.late.percentile(99) * ms, "sync_late_max_ms": self.late.max() * ms,
                "compute_p50_ms": self.compute.percentile(50) * ms, "compute_p99_ms": self.compute.percentile(99) * ms,
                "compute_max_ms": self.compute.max() * ms, "cycle_io_p99_ms": self.io.percentile(99) * ms,
                "setpoint_to_rpdo_p99_ms": self.setpoint_latency.percentile(99) * ms,
                "setpoint_to_rpdo_max_ms": self.setpoint_latency.max() * ms,
                "received_to_rpdo_p99_ms": self.setpoint_age.percentile(99) * ms}


def pose_error(measured: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(6,) position error [m] and rotation-vector error [rad] of ``measured`` relative to ``reference`` (base)."""
    err = np.empty(6)
    err[:3] = measured[:3] - reference[:3]
    err[3:] = rot.matrix_to_rotvec(rot.rpy_to_matrix(measured[3:]) @ rot.rpy_to_matrix(reference[3:]).T)
    return err


class TrackingStats:
    """RMS and max of the TCP tracking error per DoF while tracking; peak measured and feedforward forces."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.sq = np.zeros(6)
        self.max = np.zeros(6)
        self.samples = 0
        self.peak_force = np.zeros(6)
        self.peak_feedforward = np.zeros(6)
        self.tracking_time = 0.0

    def add_error(self, err: np.ndarray) -> None:
        self.sq += err * err
        self.max = np.maximum(self.max, np.abs(err))
        self.samples += 1

    def add_forces(self, recs: Records) -> None:
        if len(recs):
            self.peak_force = np.maximum(self.peak_force, np.abs(recs.vec("force_meas")).max(axis=0))
            self.peak_feedforward = np.maximum(self.peak_feedforward, np.abs(recs.vec("force_ff")).max(axis=0))

    @property
    def rms(self) -> np.ndarray:
        return np.sqrt(self.sq / max(1, self.samples))

    def summary(self) -> dict[str, float]:
        out: dict[str, float] = {"samples": self.samples}
        for i, name in enumerate(DOF):
            out[f"rms_{name}"] = float(self.rms[i])
            out[f"max_{name}"] = float(self.max[i])
        for k in range(6):
            out[f"peak_force_slider_{k + 1}"] = float(self.peak_force[k])
            out[f"peak_feedforward_slider_{k + 1}"] = float(self.peak_feedforward[k])
        return out
