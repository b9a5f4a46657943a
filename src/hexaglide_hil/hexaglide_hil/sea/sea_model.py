"""HIL sea model: the floater driven by waves and the measured aerodynamic wrench, as rig setpoints (no ROS).

The parameters live in :mod:`.sea_model_config`, the wave excitation in :mod:`.wave_excitation`, the stream's shapes
(TCP mapping, Hermite, continuity blend, aero low-pass, safe stop) in :mod:`.setpoint_shapes`, the pose-based lag
estimate in :mod:`.lag_estimator`.

Chain per step (real time = model-scale time):

    measured balance wrench --(inertial compensation, :mod:`inertial_compensation`)--> aerodynamic wrench [model]
      --(Froude: force * n^3, moment * n^4)--> full-scale F_aero
    F_exc(t) (regular / JONSWAP through the excitation coefficients, cosine ramp) + F_aero
      --> :class:`~hexaglide_hil.sea.floater.FloaterModel` (Cummins, full scale, dt_full = dt_model * sqrt(n))
      --> floater motion x at the SWL reference point --(Froude, TCP mapping)--> TCP pose/twist/accel [model]
      --> prediction (integrate ahead, input held / waves known) by the compensated delay, clamp, safe stop.

TCP mapping (documented in docs/sea_model.md): the rig TCP represents the floater's reference point on the still
water line, scaled 1:n; rotations are equal. ``p_tcp = p_mean + x[0:3] / n``, ``rpy = rpy_mean + x[3:6]``;
linear velocity / sqrt(n), linear acceleration * 1, Euler-angle rates * sqrt(n), angular acceleration * n; the twist
carries omega in the base frame (rotations.omega_from_rpy_rates), accel omega-dot.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from hexaglide_kinematics.configio import ConfigError

from . import waves
from .floater import FloaterModel, FloaterParams, load_floater
from .lag_estimator import LagEstimator
from .loop_supervisor import LoopSupervisor
from .sea_model_config import SeaModelConfig, fit_offset_box, load_sea_config, load_sea_params
from .setpoint_shapes import (LowPass2, butterworth2, decay_quintic, floater_to_tcp, plan_brake, rpy_rates_to_twist,
                              scalar_cosine_ramp, smoothstep5, stop_stream, trajectory_at, twist_to_rpy_rates)
from .wave_excitation import WaveExcitation

__all__ = ["SeaModelConfig", "SeaModel", "LagEstimator", "SetpointBatch", "floater_to_tcp", "smoothstep5", "butterworth2",
           "load_sea_params", "load_sea_config"]


@dataclass
class SetpointBatch:
    """What the node publishes: t_offsets (K,) after the stamp, and (K, 6) pose/twist/accel, model scale."""

    t: float                  # model time of the stamp [s]
    t_offsets: np.ndarray
    poses: np.ndarray
    twists: np.ndarray
    accels: np.ndarray
    delay: float              # compensated delay used [s]
    clamped: bool
    clamp_reason: str
    mode: str                 # running | safe_stop | stopped


# ----------------------------------------------------------------------------------------------- model
class SeaModel:
    """Real-time floater model and setpoint generator (module doc). Time ``t`` is model-scale seconds."""

    def __init__(self, cfg: SeaModelConfig | None = None, floater: FloaterParams | None = None,
                 workspace_check: Callable[[np.ndarray], np.ndarray] | None = None, check_every: int = 5,
                 force_check: Callable[[np.ndarray, np.ndarray, np.ndarray], float] | None = None,
                 force_check_every: int = 1):
        """``workspace_check(poses (K, 6)) -> ok (K,) bool`` is e.g. ``lambda p: robot.check(p).ok``. At start the
        clamp box ``max_offset`` is validated with it on a 3^6 grid (and shrunk until every grid pose passes);
        published points are checked every ``check_every``-th call and whenever the box clamp engaged.
        ``force_check(pose, twist, accel) -> peak slider force / drives.max_force`` of the first published point
        (every ``force_check_every``-th call) feeds the loop supervisor's force guard."""
        self.cfg = cfg or SeaModelConfig()
        c = self.cfg
        self.params = floater or load_floater(c.floater)
        # the model integrates the floater plus the emulator's stabilization damping (exact, in the linear part)
        self.model = FloaterModel(self.params.with_added_damping(c.stabilization_damping), c.dt_full,
                                  radiation=c.radiation)
        self.supervisor = LoopSupervisor(c.supervisor, self.params, c.dt_full, c.scale, c.stabilization_damping) \
            if c.supervisor.enabled else None
        self.force_check = force_check
        self.force_check_every = max(1, int(force_check_every))
        self._n_force_calls = 0
        self.last_twist = np.zeros(6)
        self.last_accel = np.zeros(6)
        self._brake: tuple | None = None       # (T_b, p0, v0, a0, c3, c4, c5, p1) of the jerk-limited stop
        self._published: tuple | None = None   # (times, pose, rpy rates, rpy accelerations) of the last running batch
        self._t_slew: float | None = None      # stamp of the last delay slew step
        self._last_stamp = 0.0                 # stamp of the last running batch (the brake starts there)
        self.aero_rate = np.zeros(6)           # d/dt of the aero input (full scale), for the prediction
        self._f_aero_prev = np.zeros(6)
        self._aero_fresh_prev = False
        fr = c.extrapolation_hz
        self._k_rate = 1.0 - math.exp(-2 * math.pi * fr * c.dt) if fr > 0 else 1.0    # low-pass of that slope
        self.workspace_check = workspace_check
        self.n = c.scale
        self.wave = WaveExcitation(c, self.params)
        self.t = 0.0
        self.steps = 0
        self.aero_model = np.zeros(6)          # latest compensated aero wrench, model scale
        self.aero_filtered = np.zeros(6)       # low-passed (model rate)
        self._aero_t0: float | None = None
        self.aero_t: float | None = None       # model time of that sample
        self.aero_stale = True
        self._init_aero_filter()
        self.delay = c.delay_fixed if c.delay_mode != "off" else 0.0
        self.delay_target: float | None = None  # where the estimators want the delay (None: self.delay is set
                                                # directly); self.delay follows it slew-limited
        self.mode = "running"
        self.diverged_reason = ""
        self._stop_t0 = 0.0
        self._stop_pose = c.mean_pose.copy()
        self.last_pose = c.mean_pose.copy()
        self.clamp_count = 0
        self.check_every = max(1, int(check_every))
        self._n_clamp_calls = 0
        self.box_scale = 1.0
        if workspace_check is not None:
            self.box_scale = fit_offset_box(c, workspace_check)
        lim = c.divergence_factor * c.max_offset
        self._div_lim_full = lim * np.array([self.n, self.n, self.n, 1.0, 1.0, 1.0])

    # ------------------------------------------------------------------ waves
    def excitation(self, t_full) -> np.ndarray:
        """Full-scale wave excitation (6,) (or (..., 6)) at full-scale time(s), with the cosine ramp."""
        return self.wave.at(t_full)

    def elevation(self, t_full: float) -> float:
        """Wave elevation at the reference point [m, full scale] (ramped like the excitation)."""
        return self.wave.elevation(t_full)

    # ------------------------------------------------------------------ inputs
    def set_aero(self, wrench_model: np.ndarray, t: float | None = None) -> bool:
        """Latest compensated aerodynamic wrench (model scale, about the TCP, base frame). False if rejected."""
        w = np.asarray(wrench_model, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            return False
        self.aero_model = w
        self.aero_t = self.t if t is None else float(t)
        if self._aero_t0 is None:
            self._aero_t0 = self.aero_t          # the ramp-in starts with the first accepted sample
        self.aero_stale = False
        return True

    def aero_full(self, t: float | None = None) -> np.ndarray:
        """Full-scale aero wrench entering the model now (gain, ramp-in, timeout applied)."""
        c = self.cfg
        t = self.t if t is None else t
        if not c.aero_enabled or self.aero_t is None or t - self.aero_t > c.aero_timeout:
            self.aero_stale = self.aero_t is None or t - self.aero_t > c.aero_timeout
            return np.zeros(6)
        g = c.aero_gain * scalar_cosine_ramp(float(t) - (self._aero_t0 or 0.0), c.aero_ramp_time)
        w = self.aero_filtered if self._filt is not None and self._filt.started else self.aero_model
        out = np.empty(6)
        out[0:3] = w[0:3] * (g * self.n ** 3)
        out[3:6] = w[3:6] * (g * self.n ** 4)
        return out

    def _init_aero_filter(self) -> None:
        """2nd-order Butterworth low-pass (bilinear transform, prewarped) run at the model rate on the aero input.

        Why: the rig's payload inertia exceeds the Froude-scaled floater's in pitch (``inertial_loop_gain``), so any
        compensation error of the angular acceleration is fed back with a gain > 1 through the algebraic path
        force -> model acceleration -> setpoint acceleration -> balance; the filter bounds that loop gain at high
        frequency. Its low-frequency group delay sqrt(2) / (2 pi f_c) is added to the compensated delay.
        """
        fc = self.cfg.filter_cutoffs()
        self._filt = None
        self.filter_delay = 0.0
        if not np.any(fc > 0):
            return
        fs = self.cfg.rate
        if np.any(fc >= 0.45 * fs):
            raise ConfigError(f"aero.filter_hz: expected numbers < 0.45 x rate = {0.45 * fs:g} Hz, got "
                              f"{fc.tolist() if np.ptp(fc) else float(fc[0])}")
        self._filt = LowPass2(fc, fs)
        self.filter_delay = self.cfg.filter_delay

    # ------------------------------------------------------------------ stepping
    @property
    def t_full(self) -> float:
        return waves.froude_scale(self.t, "time", self.n, inverse=True)

    def step(self) -> None:
        """Advance the model one fixed step (real-time model time += dt)."""
        if self.mode != "running":
            self.t += self.cfg.dt
            self.steps += 1
            return
        dtf = self.cfg.dt_full
        if self._filt is not None and self.aero_t is not None:
            self.aero_filtered = self._filt(self.aero_model)
        f_aero = self.aero_full()
        # slope of the (low-passed) aero input for the prediction's first-order extrapolation (0 across a gap)
        fresh = not self.aero_stale and self._filt is not None
        raw = (f_aero - self._f_aero_prev) / dtf if fresh and self._aero_fresh_prev else np.zeros(6)
        self.aero_rate = self.aero_rate + self._k_rate * (raw - self.aero_rate) if fresh else np.zeros(6)
        self._f_aero_prev = f_aero
        self._aero_fresh_prev = fresh
        sup = self.supervisor
        v0 = self.model.state[6:12].copy()
        f = self.wave.step(float(self.t_full + 0.5 * dtf)) + f_aero
        if sup is not None:
            f = f + sup.damping_force(v0)
        self.model.step(f)
        self.t += self.cfg.dt
        self.steps += 1
        if sup is not None:
            v1 = self.model.state[6:12]
            sup.observe(v1, (v1 - v0) / dtf, f_aero, armed=self._supervisor_armed())
            if sup.stop_reason:
                self._safe_stop(sup.stop_reason)
        self._check_divergence()

    def _supervisor_armed(self) -> bool:
        """The energy watch decides once the waves and the aero input are ramped in and settled."""
        c = self.cfg
        settle = c.supervisor.settle_time
        if self.t_full < c.wave_ramp_time or self.t < waves.froude_scale(c.wave_ramp_time, "time", self.n) + settle:
            return False
        if self._aero_t0 is not None and self.t < self._aero_t0 + c.aero_ramp_time + settle:
            return False
        return True

    def advance_to(self, t: float, max_steps: int = 1000) -> int:
        """Step until model time reaches ``t`` (at most ``max_steps``); returns the number of steps taken."""
        n = 0
        while self.t + 0.5 * self.cfg.dt <= t and n < max_steps:
            self.step()
            n += 1
        return n

    def _check_divergence(self) -> None:
        st = self.model.state
        if not math.isfinite(float(st.sum())):
            self._safe_stop("model state is not finite")
            return
        x = st[0:6]
        if not bool((np.abs(x) <= self._div_lim_full).all()):
            i = int(np.argmax(np.abs(x) / self._div_lim_full))
            off = x[i] / (self.n if i < 3 else 1.0)
            lim = self.cfg.divergence_factor * self.cfg.max_offset[i]
            self._safe_stop(f"model diverged: DoF {i} offset {off:.4g} beyond {lim:.4g} "
                            f"(divergence_factor x limits.max_offset)")

    def _safe_stop(self, reason: str) -> None:
        """Stop feeding motion: a jerk-limited brake from the last published state (pose, twist, accel of the first
        point, which the rig is executing) to rest, a hold, then a quintic ramp to the mean pose."""
        if self.mode == "running":
            self.mode = "safe_stop"
            self.diverged_reason = reason
            self._stop_t0 = self._last_stamp
            self._brake = plan_brake(self.cfg, self.last_pose, self.last_twist, self.last_accel)
            self._stop_pose = self._brake[7].copy()

    def trigger_safe_stop(self, reason: str) -> None:
        """External request (e.g. the node lost its inputs for good)."""
        self._safe_stop(reason)

    def reset(self) -> None:
        """Back to rest at the mean pose, waves restarted with their ramp (after a safe stop)."""
        self.model.reset()
        self.t = 0.0
        self.mode = "running"
        self.diverged_reason = ""
        self.last_pose = self.cfg.mean_pose.copy()
        self.last_twist = np.zeros(6)
        self.last_accel = np.zeros(6)
        self._brake = None
        self._published = None
        self._t_slew = None
        self._last_stamp = 0.0
        self.aero_t = None
        self._aero_t0 = None
        self._init_aero_filter()
        if self.supervisor is not None:
            self.supervisor.reset()

    # ------------------------------------------------------------------ outputs
    def floater_accel(self, state: np.ndarray, t_model: float) -> np.ndarray:
        tf = float(waves.froude_scale(float(t_model), "time", self.n, inverse=True))
        return self.model.acceleration(state, self.excitation(tf) + self.aero_full(t_model))

    def predict_states(self, times: np.ndarray) -> np.ndarray:
        """Floater states at future model times ``times`` (>= self.t), aero held, waves known (linear interp)."""
        times = np.asarray(times, dtype=float)
        dt = self.cfg.dt
        dtf = self.cfg.dt_full
        n_max = int(math.ceil((float(times.max()) - self.t) / dt - 1e-9)) if times.size else 0
        states = [self.model.state]
        st = self.model.state
        aero = self.aero_full()
        tf0 = self.t_full
        if n_max > 0:
            tk = (np.arange(n_max) + 0.5) * dtf
            exc = self.excitation(tf0 + tk) + aero
            if self.cfg.aero_extrapolation:
                exc = exc + np.outer(tk, self.aero_rate)
            damped = self.supervisor is not None and bool(np.any(self.supervisor.zeta_sup))
            for k in range(n_max):
                st = self.model.step_state(st, exc[k] + self.supervisor.damping_force(st[6:12]) if damped else exc[k])
                states.append(st)
        states = np.array(states)
        s = np.clip((times - self.t) / dt, 0.0, len(states) - 1)
        i0 = np.minimum(np.floor(s).astype(int), len(states) - 1)
        i1 = np.minimum(i0 + 1, len(states) - 1)
        w = (s - i0)[:, None]
        return states[i0] * (1 - w) + states[i1] * w

    def tcp_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Model-scale TCP pose/twist/accel (K, 6) at future model times (unclamped)."""
        return self._tcp(times, q_space=False)

    def tcp_q_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Model-scale TCP pose (K, 6) and its time derivatives (rpy rates / accelerations for the rotations)."""
        return self._tcp(times, q_space=True)

    def _tcp(self, times: np.ndarray, q_space: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        states = self.predict_states(times)
        tf = waves.froude_scale(np.asarray(times, dtype=float), "time", self.n, inverse=True)
        force = self.excitation(tf) + self.aero_full()
        if self.cfg.aero_extrapolation:
            force = force + np.outer(np.asarray(tf) - self.t_full, self.aero_rate)
        m = self.model
        v = states[:, 6:12]
        if self.supervisor is not None and np.any(self.supervisor.zeta_sup):
            force = force + self.supervisor.damping_force(v)
        if np.any(m.p.damping_quadratic != 0):
            force = force - m.p.damping_quadratic * v * np.abs(v)
        acc = states @ m.f_cont[6:12].T + force @ m.m_inv.T
        if q_space:
            sq = math.sqrt(self.n)
            x, v = states[:, 0:6], states[:, 6:12]
            pose = np.empty_like(x)
            pose[:, 0:3] = self.cfg.mean_pose[0:3] + x[:, 0:3] / self.n
            pose[:, 3:6] = self.cfg.mean_pose[3:6] + x[:, 3:6]
            qd = np.concatenate([v[:, 0:3] / sq, v[:, 3:6] * sq], axis=1)
            qdd = np.concatenate([acc[:, 0:3], acc[:, 3:6] * self.n], axis=1)
            return pose, qd, qdd
        return floater_to_tcp(states[:, 0:6], states[:, 6:12], acc, self.n, self.cfg.mean_pose)

    def _slew_delay(self, t_ref: float) -> None:
        """Move the prediction delay towards ``delay_target`` at most ``delay_slew`` per second of stamps: the
        prediction samples the model at t + D, so a step dD is a step v dD of the published pose (measured: the first
        estimate moved D by 54 ms, a 185 urad pitch step)."""
        c = self.cfg
        target = self.delay_target
        if target is not None:
            if c.delay_slew <= 0:
                self.delay = target
            elif self._t_slew is not None:
                step = c.delay_slew * max(t_ref - self._t_slew, 0.0)
                self.delay += min(max(target - self.delay, -step), step)
        self._t_slew = t_ref

    def setpoints(self, t_ref: float | None = None) -> SetpointBatch:
        """The trajectory to publish now: points at t_ref + delay + t_offsets, clamped; or the safe-stop ramp.

        ``t_ref`` (>= the model time, default the model time) is the stamp time: a node whose tick runs late predicts
        from the model state to the wall clock, so that the message is never older than its stamp says."""
        c = self.cfg
        t_ref = self.t if t_ref is None else max(float(t_ref), self.t)
        k = max(1, c.points)
        offs = np.linspace(0.0, c.horizon, k) if k > 1 else np.zeros(1)
        self._slew_delay(t_ref)
        delay = 0.0 if c.delay_mode == "off" else min(max(self.delay, 0.0), c.delay_max)
        if self.mode != "running":
            self._published = None
            poses, twists, accels = self._stop_ramp(t_ref + offs)
            self.last_pose = poses[0].copy()
            return SetpointBatch(t_ref, offs, poses, twists, accels, delay, False, "", self.mode)
        if c.blend_time > 0 and k > 1 and c.horizon > 0:     # (a one-point message cannot blend: no decay in it)
            poses, twists, accels = self._blended(t_ref, offs, delay)
        else:
            poses, twists, accels = self.tcp_at(t_ref + delay + offs)
        clamped, reason = self._clamp(poses, twists, accels)
        if clamped:
            self.clamp_count += 1
        self.last_pose = poses[0].copy()
        self.last_twist = twists[0].copy()
        self.last_accel = accels[0].copy()
        self._last_stamp = t_ref
        if c.blend_time > 0 and k > 1 and c.horizon > 0 and clamped:
            self._published = (t_ref + offs, *twist_to_rpy_rates(poses, twists, accels))
        if self.force_check is not None and self.supervisor is not None:
            self._n_force_calls += 1
            if self._n_force_calls % self.force_check_every == 0:
                self.supervisor.observe_forces(float(self.force_check(poses[0], twists[0], accels[0])))
                if self.supervisor.stop_reason:
                    self._safe_stop(self.supervisor.stop_reason)
        return SetpointBatch(t_ref, offs, poses, twists, accels, delay, clamped, reason, "running")

    def _blended(self, t_ref: float, offs: np.ndarray, delay: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The prediction, continuous with the previously published trajectory (docs/sea_model.md "Continuity").

        Each message is a fresh prediction (the model ``delay`` ahead, the aero input held). When the aero input has
        changed by dF since the last message, the two predictions differ at the same time by dF/M (D^2/2, D, 1) in
        pose, velocity and acceleration. The controller reproduces the sampled positions exactly, so that step
        becomes an acceleration impulse of the rig (measured in the multi-process loop: a 185 urad pitch step gave
        12 rad/s^2 for one cycle), which the balance measures and the 50 Hz command stream does not resolve: a
        feedback the linear analysis (rig acceleration = the prediction's) does not have.

        Here the message starts at ``t_ref`` exactly where the previous one says the rig is (pose, rate and
        acceleration, in rpy space) and a quintic correction (zero value, rate and acceleration at ``blend_time``)
        blends into the prediction. Successive messages chain: the correction of the innovation behaves like a
        third-order low-pass with its poles at about 4 / ``blend_time`` rad/s; the slow motion is the prediction.
        """
        pose, qd, qdd = self.tcp_q_at(t_ref + delay + offs)
        prev = self._continuation(t_ref)
        if prev is not None:
            e = (prev[0] - pose[0], prev[1] - qd[0], prev[2] - qdd[0])
            cc, cd, cdd = decay_quintic(offs, *e, self.cfg.blend_time)
            pose, qd, qdd = pose + cc, qd + cd, qdd + cdd
        self._published = (t_ref + offs, pose.copy(), qd, qdd)     # replaced below if the clamp changes it
        return rpy_rates_to_twist(pose, qd, qdd)

    def _continuation(self, t_ref: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Pose, rpy rates and rpy accelerations (6,) of the last published running trajectory at ``t_ref``, as the
        controller samples it: inside its points the quintic Hermite, beyond them a Taylor extrapolation of at most
        the controller's 50 ms (``supervisor.max_extrapolation``); None without one (first message, after a stop)."""
        pub = self._published
        if pub is None:
            return None
        tp, pose, qd, qdd = pub
        if t_ref <= tp[-1] + 1e-12:
            p, v, a = trajectory_at(np.array([max(t_ref, tp[0])]), tp, pose, qd, qdd)
            return p[0], v[0], a[0]
        h = t_ref - tp[-1]
        if h > 0.05:
            return None
        return pose[-1] + qd[-1] * h + 0.5 * qdd[-1] * h * h, qd[-1] + qdd[-1] * h, qdd[-1].copy()

    def _stop_ramp(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The safe-stop stream at stamp times (:func:`setpoint_shapes.stop_stream`); mode ``stopped`` at its end."""
        poses, twists, accels, done = stop_stream(self.cfg, self._brake, self._stop_pose,
                                                  np.asarray(times, dtype=float) - self._stop_t0)
        if done:
            self.mode = "stopped"
        return poses, twists, accels

    def _clamp(self, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray) -> tuple[bool, str]:
        c = self.cfg
        mean = c.mean_pose
        lim = c.max_offset
        off = poses - mean
        over = np.abs(off) > lim
        reasons = []
        if np.any(over):
            off = np.clip(off, -lim, lim)
            poses[:] = mean + off
            twists[over] = 0.0
            accels[over] = 0.0
            names = [n for n, o in zip(("x", "y", "z", "roll", "pitch", "yaw"), np.any(over, axis=0)) if o]
            reasons.append("limits.max_offset (" + ",".join(names) + ")")
        self._n_clamp_calls += 1
        if self.workspace_check is not None and (np.any(over) or self._n_clamp_calls % self.check_every == 0):
            ok = np.asarray(self.workspace_check(poses), dtype=bool).reshape(-1)
            bad = np.nonzero(~ok)[0]
            if bad.size:
                # batched bisection towards the mean pose for the failing points
                lo = np.zeros(bad.size)
                hi = np.ones(bad.size)
                d = poses[bad] - mean
                for _ in range(12):
                    mid = 0.5 * (lo + hi)
                    good = np.asarray(self.workspace_check(mean + mid[:, None] * d), dtype=bool).reshape(-1)
                    lo = np.where(good, mid, lo)
                    hi = np.where(good, hi, mid)
                poses[bad] = mean + lo[:, None] * d
                twists[bad] = 0.0
                accels[bad] = 0.0
                reasons.append("robot workspace (robot.check)")
        return bool(reasons), "; ".join(reasons)

    # ------------------------------------------------------------------ diagnostics
    def status(self) -> dict[str, str]:
        x = self.model.x
        return {
            "mode": self.mode, "reason": self.diverged_reason, "model_time": f"{self.t:.3f}",
            "steps": str(self.steps), "delay_compensation": f"{self.delay:.4f}",
            "aero_stale": str(self.aero_stale), "clamp_count": str(self.clamp_count),
            "surge_m_full": f"{x[0]:.4g}", "heave_m_full": f"{x[2]:.4g}", "pitch_deg": f"{math.degrees(x[4]):.4g}",
            "roll_deg": f"{math.degrees(x[3]):.4g}",
            "stabilization_damping_pct": " ".join(f"{100 * z:.2f}" for z in self.cfg.stabilization_damping),
            **(self.supervisor.status() if self.supervisor is not None else {"supervisor_state": "off"}),
        }
