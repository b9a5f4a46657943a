"""Balance samples -> the compensated aerodynamic wrench the sea model takes (no ROS; the sea_model node feeds it).

A balance sample measures the aerodynamic load plus the payload's inertia and weight at the state the rig had when
it was taken: ``aero = measured - W_payload(state)`` (:class:`~.inertial_compensation.InertialCompensator`). The
state comes, in this order of preference (diagnostic ``inertial_compensation_source``, docs/sea_model.md):

* ``command`` -- the controller's ``platform/command`` at (stamp - compensation shift), interpolated; where its
  sampled acceleration disagrees with the interval mean (:class:`~.inertial_compensation.IntervalAccel`) by more
  than ``IMPULSE``, the mean (a one-cycle impulse of the 50 Hz stream counted once); a sample waits up to
  ``match_timeout`` for the command at its stamp;
* ``held (...)`` -- the command's inertia is not what the balance saw (the rig not tracking its command, or the
  streams stale), or the rig is not on the sea model's own setpoints (the controller's soft start onto them, a stop,
  a hold: measured, a soft start 1.7 s late because the controller refused the first setpoints moved the rig
  0.8 deg in 0.15 s, and the compensation residual of that transient drove the model away): the last tracked aero
  input is held instead (with a loop gain > 1 guessing would diverge);
* ``own_setpoints`` -- no controller streams at all: the sea model's own published points, filed at the time the rig
  is expected to be there; ``measured_pose`` / ``mean_pose`` without any motion information.

Clipped to ``aero_limit`` (implausible values, counted). **Spike gate:** a compensated sample that differs from the
last accepted one by more than ``max_step`` in any component *and* from the sample before it (two consecutive
samples that agree are a real change) is replaced by the last accepted value and counted (``aero_spikes``). Measured
why: a one-cycle glitch of the controller's command (velocity -39 -> -25 -> -58 mm/s in 40 ms on slider 1, no
missed deadline, not reproduced by the same setpoint stream replayed in-process) left residuals of 11 N / 16 N m
that the +-30 N / 60 N m clip let through; the loop then diverged in 0.3 s. The true aero input changes by well
under 1 N / 1 N m per 10 ms sample.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .inertial_compensation import InertialCompensator, IntervalAccel, StateHistory

__all__ = ["IntakeConfig", "WrenchIntake"]

IMPULSE = 1.0       # [m/s^2, rad/s^2] sampled command acceleration this far from the interval mean: an impulse


@dataclass
class IntakeConfig:
    """The ``compensation.*`` timing and tolerances of the node (config/sea_model.yaml)."""

    command_timeout: float = 0.2        # [s] a command stream older than this (and 2 s) counts as absent
    match_timeout: float = 0.03         # [s] a sample waits at most this long for its command
    tracking_tolerance: float = 0.003   # [m] measured pose vs command beyond this: the rig is not tracking
    tracking_tolerance_rot: float = 0.005   # [rad]
    aero_limit: tuple = (30.0, 30.0, 30.0, 60.0, 60.0, 60.0)   # [N, N m] clip of the compensated wrench
    mean_pose: tuple = (0.0, 0.0, 0.98, 0.0, 0.0, 0.0)          # the pose assumed without any motion information
    max_step: tuple = (5.0, 5.0, 5.0, 8.0, 8.0, 8.0)            # [N, N m] spike gate (0: off), see WrenchIntake


class WrenchIntake:
    """Pending balance samples, the command / measured / own-setpoint histories, and the compensation of each sample
    (module doc). :meth:`process` returns what the model should take: ``("apply", t_w, aero, header)`` for a
    compensated sample, ``("hold", aero)`` for the last tracked input held (``aero`` None: nothing to hold yet).
    The node reports back with :meth:`accepted` when the model took an applied sample."""

    def __init__(self, comp: InertialCompensator | None, cfg: IntakeConfig | None = None):
        self.comp = comp
        self.cfg = cfg or IntakeConfig()
        self.aero_limit = np.asarray(self.cfg.aero_limit, dtype=float)
        self.cmd_hist = StateHistory(span=2.0)
        self.cmd_accel = IntervalAccel(span=2.0)
        self.sp_hist = StateHistory(span=2.0)
        self.meas_hist = StateHistory(span=2.0)
        self.pub_hist = StateHistory(span=2.0)        # the published stream at its stamps (point 0)
        self.pending: deque = deque()
        self.servo_lag = 0.0                 # compensation shift in use [s] (the node's estimators set it)
        self.source = "none"                 # inertial_compensation_source
        self.n_held = 0
        self.n_clipped = 0
        self.n_spikes = 0
        self.n_impulses = 0                  # command samples replaced by the interval-mean acceleration
        self._max_step = np.asarray(self.cfg.max_step, dtype=float)
        self._last_ok: np.ndarray | None = None   # last sample the gate accepted
        self._prev_raw: np.ndarray | None = None  # the sample before this one, as compensated
        self.last_tracked: np.ndarray | None = None
        self.apply_delays: deque = deque(maxlen=101)    # sample stamp -> into the model [s]

    def clear(self) -> None:
        for h in (self.cmd_hist, self.cmd_accel, self.sp_hist, self.meas_hist, self.pub_hist):
            h.clear()

    # ------------------------------------------------------------------ streams
    def add_command(self, t_c: float, pose, twist, accel) -> None:
        self.cmd_hist.add(t_c, pose, twist, accel)
        self.cmd_accel.add(t_c, twist)

    def add_measured(self, t: float, pose) -> None:
        self.meas_hist.add(t, pose, np.zeros(6), np.zeros(6))

    def add_setpoint(self, t_target: float, pose, twist, accel) -> None:
        self.sp_hist.add(t_target, pose, twist, accel)

    def add_published(self, t_stamp: float, pose) -> None:
        """Point 0 of a published message at its stamp: where the rig should be then."""
        self.pub_hist.add(t_stamp, pose, np.zeros(6), np.zeros(6))

    def add_wrench(self, t_w: float, w: np.ndarray, header=None) -> None:
        self.pending.append((t_w, w, header))

    # ------------------------------------------------------------------ compensation
    def process(self, t_now: float, force: bool = False) -> list[tuple]:
        """Compensate the pending samples whose command is known (or that waited ``match_timeout``)."""
        out: list[tuple] = []
        latest = self.cmd_hist.latest_time
        fresh = latest is not None and t_now - latest < max(2.0, self.cfg.command_timeout)
        while self.pending:
            t_w, w, header = self.pending[0]
            if (self.comp is not None and fresh and latest < t_w - self.servo_lag and not force
                    and t_now - t_w < self.cfg.match_timeout):
                break                       # wait for the matching command
            self.pending.popleft()
            out.append(self._compensate(t_w, w, header, fresh))
        return out

    def accepted(self, t_w: float, aero: np.ndarray, t_now: float) -> None:
        """The model took the applied sample ``aero`` (stamp ``t_w``) at ``t_now``."""
        if not self.source.startswith("held"):
            self.last_tracked = aero
        self.apply_delays.append(t_now - t_w)

    def _hold(self, why: str) -> tuple:
        self.n_held += 1
        self.source = why
        return ("hold", self.last_tracked)

    def _compensate(self, t_w: float, w: np.ndarray, header, fresh: bool) -> tuple:
        aero = w
        if self.comp is not None:
            c = self.cfg
            t_c = t_w - self.servo_lag       # commanded states lead the balance by the servo lag + its own delay
            state = self.cmd_hist.at(t_c, tolerance=c.command_timeout) if fresh else None
            self.source = "command"
            meas = self.meas_hist.at(t_w, tolerance=0.1)
            if (state is None and self.cmd_hist.latest_time is not None) or \
                    (meas is None and self.meas_hist.latest_time is not None):
                # the controller's streams exist but do not cover this sample: the rig's state is unknown
                return self._hold("held (command/pose stream stale)")
            if state is None:
                state = self.sp_hist.at(t_w, tolerance=0.5)
                self.source = "own_setpoints"
            if state is not None and meas is not None:
                d = np.abs(state[0] - meas[0])
                if d[0:3].max() > c.tracking_tolerance or d[3:6].max() > c.tracking_tolerance_rot:
                    # soft start, hold, halt, fault: the command's inertia is not what the balance sees
                    return self._hold("held (rig not tracking its command)")
            if self.source == "command" and state is not None:
                ref = self.pub_hist.at(t_c, tolerance=0.05)
                if ref is not None:
                    d = np.abs(state[0] - ref[0])
                    if d[0:3].max() > c.tracking_tolerance or d[3:6].max() > c.tracking_tolerance_rot:
                        return self._hold("held (rig not on the sea model's setpoints)")
            if state is None and meas is not None:
                state = (meas[0], np.zeros(6), np.zeros(6))
                self.source = "measured_pose"
            if state is None:
                state = (np.asarray(c.mean_pose, dtype=float), np.zeros(6), np.zeros(6))
                self.source = "mean_pose"
            if self.source == "command":
                # the sampled acceleration, unless it disagrees with the interval mean (the twist difference) by
                # more than IMPULSE: a one-cycle impulse the 50 Hz stream caught. Not the mean everywhere: beyond
                # the last interval's midpoint it is an extrapolation, 7-28 % off at 6 Hz
                acc = self.cmd_accel.at(t_c)
                if acc is not None and np.any(np.abs(state[2] - acc) > IMPULSE):
                    self.n_impulses += 1
                    state = (state[0], state[1], acc)
            aero = self.comp.compensate(w, *state)
        return ("apply", t_w, self._gate(self._clip(aero)), header)

    def _gate(self, aero: np.ndarray) -> np.ndarray:
        """The spike gate (module doc)."""
        prev, self._prev_raw = self._prev_raw, aero
        if not np.any(self._max_step > 0) or self._last_ok is None:
            self._last_ok = aero
            return aero
        lim = np.where(self._max_step > 0, self._max_step, np.inf)
        if np.all(np.abs(aero - self._last_ok) <= lim) or (prev is not None and np.all(np.abs(aero - prev) <= lim)):
            self._last_ok = aero
            return aero
        self.n_spikes += 1
        return self._last_ok

    def _clip(self, aero: np.ndarray) -> np.ndarray:
        lim = self.aero_limit
        if np.any(np.abs(aero) > lim):
            self.n_clipped += 1
            aero = np.clip(aero, -lim, lim)
        return aero
