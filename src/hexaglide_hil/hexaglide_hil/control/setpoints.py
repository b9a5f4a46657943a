"""Setpoint preparation outside the cycle, and the setpoint's form in shared memory.

:class:`SetpointValidator` runs in the controller adapter (ROS side): it validates a setpoint message with the
safety supervisor (frame, NaN, stamps, reach, stroke, passive joints, clearance, conditioning, v/a/step limits,
every point), evaluates the inverse dynamics of every point for the feedforward and the quintic slider
polynomials the cycle interpolates; :class:`PoseDifferentiator` gives a ``PoseStamped`` stream the twist and
acceleration a trajectory message carries. :func:`pack_setpoint` / :class:`SetpointReader` carry the result through a
:class:`hexaglide_drivers.shm.LatestSlot` to the real-time core, which only samples it.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Callable

import numpy as np

from hexaglide_kinematics import hermite5
from hexaglide_kinematics import rotations as rot

from .supervisor import Setpoint, Supervisor, Verdict

N = 6
MAX_POINTS = 64                              # points of one setpoint message the core can hold
SOURCES = ("trajectory", "pose")
FEEDFORWARD_MODES = ("none", "merlet", "full")
_HEAD = 7                          # K, stamp, received, source, feedforward mode, message id, published


def setpoint_capacity(max_points: int = MAX_POINTS) -> int:
    """float64 values of a packed setpoint of ``max_points`` points."""
    k = max_points
    return _HEAD + k + 18 * k + 24 * k + 36 * (k - 1)


def quintic(sp: Setpoint) -> np.ndarray:
    """Quintic Hermite coefficients (K-1, 6, 6) of the slider IK between points: C2, consistent pos/vel/acc."""
    return hermite5.coefficients(sp.lam[:-1], sp.lamd[:-1], sp.lamdd[:-1], sp.lam[1:], sp.lamd[1:], sp.lamdd[1:],
                                 np.diff(sp.t)[:, None])


def feedforward_forces(robot: Any, mode: str, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray
                       ) -> np.ndarray:
    """Slider forces of the inverse dynamics ``mode`` (none | merlet | full, thesis Ch. 3) for a batch of points."""
    if mode == "none":
        return np.zeros(np.shape(poses)[:-1] + (N,))
    with np.errstate(all="ignore"):
        return np.asarray(robot.inverse_dynamics(poses, twists, accels, model=mode), dtype=float)


class SetpointValidator:
    """Adapter side: turns a setpoint message into a validated, precomputed :class:`Setpoint` (or a refusal)."""

    def __init__(self, robot: Any, supervisor: Supervisor, cfg: Any, clock: Callable[[], float]):
        self.robot = robot
        self.supervisor = supervisor
        self.cfg = cfg                        # ControllerConfig
        self.clock = clock
        self.feedforward = cfg.feedforward
        self.latest: Setpoint | None = None   # the last setpoint handed to the core

    def validate(self, sp: Setpoint) -> Verdict:
        """Verdict with the prepared setpoint (ok) or the reason of the refusal."""
        now = self.clock()
        latest = self.latest
        sv = self.cfg.supervisor
        if (sp.source == "pose" and latest is not None and latest.source == "trajectory"
                and now - latest.received <= sv.stall_timeout):
            self.supervisor._count("pose_ignored")
            return Verdict(False, "ignored: trajectory setpoints take precedence")
        mi = sv.min_message_interval
        if (mi > 0.0 and latest is not None and sp.source == latest.source and 0.0 <= now - latest.received < mi
                and latest.t_end > now + self.cfg.command_lead + mi):
            self.supervisor._count("skipped_rate")      # the latest one still covers the next cycles
            return Verdict(False, "skipped: the latest setpoint still covers the next cycles")
        if np.shape(sp.t)[0] > MAX_POINTS:
            self.supervisor._count("rejected")
            self.supervisor.last_reason = f"{np.shape(sp.t)[0]} points, at most {MAX_POINTS} per message"
            return Verdict(False, self.supervisor.last_reason)
        verdict = self.supervisor.validate_setpoint(sp, latest, now)
        if not verdict.ok:
            return verdict
        good = verdict.setpoint
        tau = feedforward_forces(self.robot, self.feedforward, good.poses, good.twists, good.accels)
        if not np.all(np.isfinite(tau)):
            self.supervisor._count("rejected")
            self.supervisor.last_reason = "inverse dynamics of the setpoint not finite"
            return Verdict(False, self.supervisor.last_reason)
        lin = np.concatenate([tau, good.poses, good.twists, good.accels], axis=1)
        good = replace(good, tau=lin[:, 0:6], poses=lin[:, 6:12], twists=lin[:, 12:18], accels=lin[:, 18:24],
                       lin=lin, coef=quintic(good) if good.t.shape[0] > 1 else np.zeros((0, 6, 6)))
        self.latest = good
        return Verdict(True, "", good)

    def set_feedforward(self, mode: str) -> None:
        if mode not in FEEDFORWARD_MODES:
            raise ValueError(f"feedforward: expected one of {FEEDFORWARD_MODES}, got {mode!r}")
        self.feedforward = mode
        self.latest = None


def pack_setpoint(sp: Setpoint, feedforward: str, message_id: int, out: np.ndarray) -> np.ndarray:
    """A prepared setpoint as one float64 vector (a view of ``out``) for :class:`LatestSlot`."""
    k = sp.t.shape[0]
    out[:_HEAD] = (k, sp.stamp, sp.received, SOURCES.index(sp.source), FEEDFORWARD_MODES.index(feedforward),
                   message_id, sp.published)
    i = _HEAD
    for arr in (sp.t, sp.lam, sp.lamd, sp.lamdd, sp.lin, sp.coef):
        flat = np.asarray(arr, dtype=float).reshape(-1)
        out[i:i + flat.shape[0]] = flat
        i += flat.shape[0]
    return out[:i]


class SetpointReader:
    """Core side: the latest setpoint from the slot, double-buffered so the one in use is never overwritten."""

    def __init__(self, slot, max_points: int = MAX_POINTS):
        self.slot = slot
        cap = setpoint_capacity(max_points)
        self._bufs = (np.zeros(cap), np.zeros(cap))
        self._next = 0
        self._seq = 0
        self.message_id = 0

    def poll(self) -> tuple[Setpoint, str] | None:
        """(setpoint, feedforward mode it was prepared for) when a new one arrived, else None.

        The setpoint lives in a buffer that the next poll overwrites unless :meth:`commit` is called (the
        caller took it into use, so the next poll fills the other buffer)."""
        if self.slot.sequence == self._seq:
            return None
        buf = self._bufs[self._next]
        n, seq = self.slot.read(buf)
        if n <= 0:
            return None
        self._seq = seq
        k = int(buf[0])
        i = _HEAD
        views = []
        for width in (1, N, N, N, 24):
            views.append(buf[i:i + k * width].reshape(k, width) if width > 1 else buf[i:i + k])
            i += k * width
        coef = buf[i:i + 36 * (k - 1)].reshape(k - 1, 6, 6) if k > 1 else np.zeros((0, 6, 6))
        t, lam, lamd, lamdd, lin = views
        self.message_id = int(buf[5])
        sp = Setpoint(float(buf[1]), "hexaglide_base", t, lin[:, 6:12], lin[:, 12:18], lin[:, 18:24],
                      float(buf[2]), SOURCES[int(buf[3])], lam, lamd, lamdd, lin[:, 0:6], coef, lin, float(buf[6]))
        return sp, FEEDFORWARD_MODES[int(buf[4])]

    def commit(self) -> None:
        """The setpoint of the last poll is in use: keep its buffer, fill the other one next."""
        self._next ^= 1


class PoseDifferentiator:
    """Velocity/acceleration estimate for ``PoseStamped`` setpoints (backward differences of the stamps)."""

    def __init__(self, max_gap: float = 0.1):
        self.max_gap = max_gap
        self._prev: tuple[float, np.ndarray, np.ndarray, bool] | None = None

    def __call__(self, t: float, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(twist, accel) at ``t``; zero until two (twist) / three (accel) samples within ``max_gap`` exist."""
        pose = np.asarray(pose, dtype=float)
        twist = np.zeros(N)
        accel = np.zeros(N)
        prev = self._prev
        valid = False
        if prev is not None and 0.0 < t - prev[0] <= self.max_gap and np.all(np.isfinite(pose)):
            h = t - prev[0]
            rates = (pose - prev[1]) / h
            rates[3:] = (rates[3:] * h + math.pi) % (2 * math.pi) / h - math.pi / h   # wrap angle steps
            twist[:3] = rates[:3]
            twist[3:] = rot.omega_from_rpy_rates(pose[3:], rates[3:])
            valid = True
            if prev[3]:                      # the previous twist was an estimate too: difference it
                accel = (twist - prev[2]) / h
        self._prev = (t, pose, twist, valid)
        # the backward difference is the velocity half a sample ago: bring it to t with the acceleration
        return twist + accel * (0.5 * (t - prev[0]) if valid else 0.0), accel
