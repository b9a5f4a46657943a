"""Linear stability analysis of the closed HIL loop (no ROS): poles, gain and delay margins, safe region.

The loop (docs/sea_model.md "Stability of the closed loop"), linearised about the mean pose, as the node runs it at
the model step h = 1 / rate (model-scale time)::

    X[k+1] = Phi X[k] + Gamma F[k]                         floater (Cummins + radiation states, exact ZOH, full scale)
    Z[k]   = P_X(H) X[k] + P_F(H) F[k] + P_R(H) R[k]       command: pose/twist/accel (18, model scale) predicted H
                                                           ahead, the aero input extrapolated with its slope
                                                           R = (F[k] - F[k-1]) / dt (SeaModel.tcp_at)
    u[k]   = R * K_rig Z(k h - T_A)  -  K_comp Z(k h - T_B) balance minus inertial compensation (model scale)
    F[k]   = g S_F LPF(u)[k]                               aero gain, Froude (force n^3, moment n^4), Butterworth

* ``K_rig = [dW/dpose, dW/dtwist, -M_p]``: what the balance measures of the rig's motion: the payload's weight
  moment (pose), the rotor-thrust model's aerodynamic damping and pose sensitivity (twist, pose) and the payload's
  inertia (accel), from ``robot.balance_wrench`` and ``hexaglide_drivers.aero_model.RotorThrustModel``;
* ``K_comp = (1 + eps) [dW_payload/dpose, 0, -M_p]``: the compensation with a relative payload error ``eps``
  (every inertial parameter of the payload scaled by 1 + eps: mass, first moment, inertia);
* ``R`` the rig's tracking of its command (position loop ``Kv`` with the velocity feedforward fraction ``beta``:
  ``R(s) = (beta s + Kv) / (s + Kv)``, 1 with full feedforward), applied to the measured path;
* the delays (LoopTiming): ``T_A = info + servo + balance + wrench`` (model state -> executed command -> rig ->
  balance sample -> model input) and ``T_B = info + comp_shift + wrench`` (the command the compensation subtracts).
  The horizon ``H = prediction + command_lead + info`` (the controller samples the setpoint ``command_lead`` ahead
  from a message ``info`` old whose points are the model ``prediction`` ahead).

Fractional delays are linear interpolations between the taps of a delay line at the model step (as the node
interpolates its histories). The closed loop is one matrix ``s[k+1] = A s[k]``; its eigenvalues are the loop's
poles (``log(lambda) / h``). Margins: **gain margin** = the factor on the whole feedback (F = k g S_F LPF(u)) at
which a pole reaches the unit circle; **delay margin** = the factor on the true loop delays at which a pole reaches
it, with the compensation's timing and the prediction either *frozen* at their nominal values (an unmeasured delay:
the worst case) or *measured* (they follow, as the node's estimators make them). Quadratic drag, clipping and the
ramp-ins are left out (linear analysis at small amplitude: the least damped case).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from hexaglide_kinematics.configio import load_yaml

from .floater import DOF_NAMES, FloaterModel, FloaterParams, load_floater
from .loop_timing import LoopTiming
from .sea_model_config import SeaModelConfig
from .setpoint_shapes import butterworth2

__all__ = ["LoopPlant", "LoopResult", "Pole", "poles", "closed_loop_matrix", "analyse", "spectral_radius",
           "gain_margin", "delay_margin", "error_range", "safe_region"]


# ----------------------------------------------------------------------------------------------- plant
@dataclass
class LoopPlant:
    """The linearised parts of the loop that do not depend on the timing (built once, reused for a map)."""

    cfg: SeaModelConfig
    floater: FloaterParams
    model: FloaterModel
    payload_mass: np.ndarray        # (6, 6) M_p = -d W / d accel about the TCP (base frame, model scale)
    payload_pose: np.ndarray        # (6, 6) d W_payload / d pose (weight moment as the platform tilts)
    aero_pose: np.ndarray           # (6, 6) d W_aero / d pose
    aero_twist: np.ndarray          # (6, 6) d W_aero / d twist (aerodynamic damping, negative)
    rig_kv: float = 40.0            # [1/s] drives.yaml mock.servo.position_gain
    rig_beta: float = 1.0           # velocity feedforward fraction (1: controller velocity_feedforward on)
    _pow_cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, cfg: SeaModelConfig | None = None, floater: FloaterParams | None = None, robot=None,
              aero=None, rig_kv: float | None = None, rig_beta: float = 1.0) -> "LoopPlant":
        """From the configs: ``robot`` (hexaglide_kinematics.load_robot()), ``aero`` (a RotorThrustModel; None
        = the default rotor-thrust model of the mock drives; False = no aerodynamic model)."""
        cfg = cfg or SeaModelConfig()
        floater = floater or load_floater(cfg.floater)
        # as the sea model integrates it: the floater plus the emulator's stabilization damping
        model = FloaterModel(floater.with_added_damping(cfg.stabilization_damping), cfg.dt_full,
                             radiation=cfg.radiation)
        if robot is None:
            from hexaglide_kinematics import load_robot
            robot = load_robot()
        pose0 = np.asarray(cfg.mean_pose, dtype=float)
        z = np.zeros(6)
        mp = np.empty((6, 6))
        kp = np.empty((6, 6))
        for j in range(6):
            e = np.zeros(6)
            e[j] = 1.0
            mp[:, j] = -(robot.balance_wrench(pose0, z, e) - robot.balance_wrench(pose0, z, -e)) / 2.0
            dp = 1e-6 * e
            kp[:, j] = (robot.balance_wrench(pose0 + dp, z, z) - robot.balance_wrench(pose0 - dp, z, z)) / 2e-6
        ap = np.zeros((6, 6))
        at = np.zeros((6, 6))
        if aero is None:
            from hexaglide_drivers.aero_model import RotorThrustModel
            aero = RotorThrustModel.from_params({})
        if aero is not False:
            for j in range(6):
                e = np.zeros(6)
                e[j] = 1e-6
                ap[:, j] = (aero.wrench(pose0 + e, z) - aero.wrench(pose0 - e, z)) / 2e-6
                at[:, j] = (aero.wrench(pose0, e) - aero.wrench(pose0, -e)) / 2e-6
        if rig_kv is None:
            drv, _ = load_yaml("drives.yaml")
            rig_kv = float(drv.get("mock", {}).get("servo", {}).get("position_gain", 40.0))
        return cls(cfg=cfg, floater=floater, model=model, payload_mass=mp, payload_pose=kp, aero_pose=ap,
                   aero_twist=at, rig_kv=float(rig_kv), rig_beta=float(rig_beta))

    @property
    def h(self) -> float:
        return self.cfg.dt

    @property
    def filter_delay(self) -> float:
        """Low-frequency group delay of the aero low-pass in the wave-driven DoFs (surge, heave, pitch) [s]."""
        return self.cfg.filter_delay

    def inertial_loop_gain(self) -> float:
        """Spectral radius of (M + A)^-1 M_payload,full (docs/sea_model.md "Inertial compensation")."""
        from .inertial_compensation import inertial_loop_gain
        return inertial_loop_gain(self.payload_mass, self.floater.inertia_total, self.cfg.scale)

    def _powers(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Phi^m, sum_{i<m} Phi^(m-1-i) Gamma, sum_{i<m} Phi^(m-1-i) Gamma t_i) of the floater model, cached:
        the state m steps ahead from X with the input F + t R (t_i = (i + 1/2) dt_full, R the input's slope)."""
        if m not in self._pow_cache:
            if m == 0:
                n = self.model.n_states
                self._pow_cache[0] = (np.eye(n), np.zeros((n, 6)), np.zeros((n, 6)))
            else:
                p, g, gr = self._powers(m - 1)
                phi, gam = self.model.phi, self.model.gamma
                t_i = (m - 0.5) * self.cfg.dt_full
                self._pow_cache[m] = (phi @ p, phi @ g + gam, phi @ gr + gam * t_i)
        return self._pow_cache[m]

    def command_map(self, horizon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P_X, P_F, P_R): the published TCP pose/twist/accel (18, model scale) predicted ``horizon`` ahead from the
        model state X, the full-scale input F and its slope R (``prediction.aero_extrapolation``; else R is not
        used), linearised at small angles (SeaModel.tcp_at)."""
        s = max(horizon, 0.0) / self.h
        i0 = int(math.floor(s + 1e-9))
        w = s - i0
        p0, g0, r0 = self._powers(i0)
        p1, g1, r1 = self._powers(i0 + 1)
        phi_h = (1 - w) * p0 + w * p1
        gam_h = (1 - w) * g0 + w * g1
        rat_h = (1 - w) * r0 + w * r1
        m = self.model
        n = self.cfg.scale
        sq = math.sqrt(n)
        t_pos = np.array([1 / n, 1 / n, 1 / n, 1.0, 1.0, 1.0])
        t_vel = np.array([1 / sq, 1 / sq, 1 / sq, sq, sq, sq])
        t_acc = np.array([1.0, 1.0, 1.0, n, n, n])

        def tcp(state_map: np.ndarray, direct: np.ndarray) -> np.ndarray:
            return np.vstack([t_pos[:, None] * state_map[0:6], t_vel[:, None] * state_map[6:12],
                              t_acc[:, None] * (m.f_cont[6:12] @ state_map + direct)])
        px = tcp(phi_h, np.zeros((6, phi_h.shape[1])))
        pf = tcp(gam_h, m.m_inv)
        pr = tcp(rat_h, m.m_inv * (max(horizon, 0.0) * sq)) if self.cfg.aero_extrapolation else np.zeros_like(pf)
        return px, pf, pr

    def filter_cutoffs(self) -> np.ndarray:
        """(6,) cutoff of the aero low-pass per DoF [Hz] (0: off), as SeaModelConfig.filter_cutoffs."""
        return self.cfg.filter_cutoffs()

    def filter_coefficients(self) -> tuple[np.ndarray, ...] | None:
        """(b0, b1, b2, a1, a2), each (6,), of the aero low-pass as SeaModel (None: off in every DoF; a DoF whose
        cutoff is 0 passes unfiltered: b0 = 1)."""
        fc = self.filter_cutoffs()
        if not np.any(fc > 0):
            return None
        return butterworth2(fc, self.cfg.rate)


# ----------------------------------------------------------------------------------------------- closed loop
def _tap_weights(delay: float, h: float, spread: float = 0.0) -> dict[int, float]:
    """Weights w_j (j >= 1) with out[k] = sum_j w_j v[k - j]: a delay ``delay`` (linear interpolation between taps),
    smeared by a triangular kernel of half-width ``spread`` (a stream sampled every ``spread`` seconds and linearly
    interpolated, on average over the sampling phase: frequency response sinc^2(f spread))."""
    if spread <= 0:
        taus = np.array([delay])
        ker = np.array([1.0])
    else:
        taus = np.linspace(delay - spread, delay + spread, 81)
        ker = 1.0 - np.abs(taus - delay) / spread
        ker /= ker.sum()
    out: dict[int, float] = {}
    for tau, k in zip(taus, ker):
        d = max(tau / h, 1.0)
        j0 = int(math.floor(d + 1e-9))
        f = d - j0
        out[j0] = out.get(j0, 0.0) + k * (1 - f)
        out[j0 + 1] = out.get(j0 + 1, 0.0) + k * f
    return out


def closed_loop_matrix(plant: LoopPlant, timing: LoopTiming, inertia_error: float = 0.0, gain: float = 1.0
                       ) -> np.ndarray:
    """The loop's state-transition matrix per model step (module doc). State: floater X, filter (2 x 6), rig lag
    (6, only with rig_beta < 1), the previous input (6), delay line A (measured path), delay line B (compensation)."""
    t = timing.resolved(plant.filter_delay)
    h = plant.h
    nx = plant.model.n_states
    wa = _tap_weights(t.loop_delay, h)
    wb = _tap_weights(t.info_delay + t.comp_shift + t.wrench_delay, h, t.command_period)
    na, nb = max(wa), max(wb)
    rig_lag = plant.rig_beta < 1.0
    nr = 6 if rig_lag else 0
    coef = plant.filter_coefficients()
    nf = 12 if coef is not None else 0
    i_x, i_f, i_r = 0, nx, nx + nf
    i_p = i_r + nr                     # previous input F[k-1] and the low-passed slope of the aero input (prediction)
    i_q = i_p + 6
    i_a = i_q + 6
    i_b = i_a + 6 * na
    n = i_b + 6 * nb
    # u = line A at its delay - line B at its delay (taps hold v[k-1] .. v[k-N])
    u = np.zeros((6, n))
    for j, wgt in wa.items():
        u[:, i_a + 6 * (j - 1): i_a + 6 * j] += wgt * np.eye(6)
    for j, wgt in wb.items():
        u[:, i_b + 6 * (j - 1): i_b + 6 * j] -= wgt * np.eye(6)
    # filter (direct form II transposed per channel): y = b0 u + z1; z1' = b1 u - a1 y + z2; z2' = b2 u - a2 y
    a_cl = np.zeros((n, n))
    if coef is None:
        y = u
    else:
        b0, b1, b2, a1, a2 = (c[:, None] for c in coef)
        z1 = np.zeros((6, n))
        z2 = np.zeros((6, n))
        z1[:, i_f:i_f + 6] = np.eye(6)
        z2[:, i_f + 6:i_f + 12] = np.eye(6)
        y = b0 * u + z1
        a_cl[i_f:i_f + 6] = b1 * u - a1 * y + z2
        a_cl[i_f + 6:i_f + 12] = b2 * u - a2 * y
    s_f = np.array([1.0, 1.0, 1.0, plant.cfg.scale, plant.cfg.scale, plant.cfg.scale]) * plant.cfg.scale ** 3
    f_in = (gain * plant.cfg.aero_gain * s_f)[:, None] * y
    xsel = np.zeros((nx, n))
    xsel[:, i_x:i_x + nx] = np.eye(nx)
    px, pf, pr = plant.command_map(t.prediction + t.command_lead + t.info_delay)
    f_prev = np.zeros((6, n))
    f_prev[:, i_p:i_p + 6] = np.eye(6)
    fr = plant.cfg.extrapolation_hz
    k_r = 1.0 - math.exp(-2 * math.pi * fr * h) if fr > 0 else 1.0
    r_prev = np.zeros((6, n))
    r_prev[:, i_q:i_q + 6] = np.eye(6)
    rate = r_prev + k_r * ((f_in - f_prev) / plant.cfg.dt_full - r_prev)
    z = px @ xsel + pf @ f_in + pr @ rate                            # (18, n) command
    a_cl[i_p:i_p + 6] = f_in
    a_cl[i_q:i_q + 6] = rate
    k_rig = np.hstack([plant.payload_pose + plant.aero_pose, plant.aero_twist, -plant.payload_mass])
    k_comp = (1.0 + inertia_error) * np.hstack([plant.payload_pose, np.zeros((6, 6)), -plant.payload_mass])
    v_a = k_rig @ z
    if rig_lag:                        # R(s) = beta + (1 - beta) Kv / (s + Kv), ZOH at the model step
        a = math.exp(-plant.rig_kv * h)
        r = np.zeros((6, n))
        r[:, i_r:i_r + 6] = np.eye(6)
        a_cl[i_r:i_r + 6] = a * r + (1 - a) * v_a
        v_a = plant.rig_beta * v_a + (1 - plant.rig_beta) * r
    v_b = k_comp @ z
    a_cl[i_x:i_x + nx] = plant.model.phi @ xsel + plant.model.gamma @ f_in
    a_cl[i_a:i_a + 6] = v_a
    a_cl[i_a + 6:i_a + 6 * na, i_a:i_a + 6 * (na - 1)] = np.eye(6 * (na - 1))
    a_cl[i_b:i_b + 6] = v_b
    a_cl[i_b + 6:i_b + 6 * nb, i_b:i_b + 6 * (nb - 1)] = np.eye(6 * (nb - 1))
    return a_cl


def spectral_radius(plant: LoopPlant, timing: LoopTiming, inertia_error: float = 0.0, gain: float = 1.0) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(closed_loop_matrix(plant, timing, inertia_error, gain)))))


@dataclass
class Pole:
    """A closed-loop pole as a continuous-time equivalent, with the floater DoF that dominates its mode."""

    s: complex                 # [1/s] model-scale time
    freq_hz: float
    damping: float             # damping ratio (negative: growing)
    dof: str


def poles(plant: LoopPlant, timing: LoopTiming, inertia_error: float = 0.0, gain: float = 1.0,
          count: int = 8) -> list[Pole]:
    """The ``count`` least damped poles (largest growth rate first), each with its dominant floater DoF."""
    a = closed_loop_matrix(plant, timing, inertia_error, gain)
    lam, vec = np.linalg.eig(a)
    order = np.argsort(-np.abs(lam))
    out: list[Pole] = []
    seen: set = set()
    nx = plant.model.n_states
    scale = np.sqrt(np.diag(plant.floater.inertia_total))
    for i in order:
        lm = lam[i]
        key = (round(abs(lm), 9), round(abs(np.angle(lm)), 9))
        if key in seen or abs(lm) < 1e-12:
            continue
        seen.add(key)
        s = complex(np.log(lm) / plant.h)
        wn = abs(s)
        v = vec[:nx, i]
        dof = DOF_NAMES[int(np.argmax(np.abs(v[6:12]) * scale))] if np.any(v[6:12]) else "-"
        out.append(Pole(s=s, freq_hz=abs(s.imag) / (2 * math.pi), damping=-s.real / wn if wn > 0 else 1.0, dof=dof))
        if len(out) >= count:
            break
    return out


def _bisect(fun, lo: float, hi: float, iters: int = 30) -> float:
    """x in [lo, hi] where fun changes from True (stable) to False; fun(lo) must be True."""
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if fun(mid):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def gain_margin(plant: LoopPlant, timing: LoopTiming, inertia_error: float = 0.0, k_max: float = 64.0) -> float:
    """Factor on the whole feedback at which the loop becomes unstable (inf beyond ``k_max``; < 1: unstable)."""
    stable = lambda k: spectral_radius(plant, timing, inertia_error, k) < 1.0   # noqa: E731
    if not stable(1.0):
        return _bisect(lambda k: stable(k), 0.0, 1.0) if stable(1e-6) else 0.0
    if stable(k_max):
        return math.inf
    lo = 1.0
    hi = 2.0
    while stable(hi):
        lo, hi = hi, 2 * hi
    return _bisect(stable, lo, hi, iters=20)


def delay_margin(plant: LoopPlant, timing: LoopTiming, inertia_error: float = 0.0, frozen: bool = True,
                 f_max: float = 16.0) -> float:
    """Factor on the true loop delays at which the loop becomes unstable (inf beyond ``f_max``)."""
    fd = plant.filter_delay

    def stable(f: float) -> bool:
        return spectral_radius(plant, timing.scaled(f, fd, frozen), inertia_error) < 1.0
    if not stable(1.0):
        return 0.0
    lo, hi = 1.0, 1.5
    while stable(hi):
        lo, hi = hi, hi * 1.5
        if hi > f_max:
            return math.inf
    return _bisect(stable, lo, hi, iters=14)


def delay_margin_low(plant: LoopPlant, timing: LoopTiming, inertia_error: float = 0.0) -> float:
    """Factor on the true loop delays *below* which the loop is unstable with the compensation's timing and the
    prediction frozen (a compensation that subtracts a command later than the balance saw removes damping);
    0 when it stays stable down to a tenth."""
    fd = plant.filter_delay

    def stable(f: float) -> bool:
        return spectral_radius(plant, timing.scaled(f, fd, True), inertia_error) < 1.0
    if not stable(1.0):
        return math.inf
    if stable(0.1):
        return 0.0
    return 1.0 / _bisect(lambda g: stable(1.0 / g), 1.0, 10.0, iters=14)


def error_range(plant: LoopPlant, timing: LoopTiming, limit: float = 2.0) -> tuple[float, float]:
    """(eps_min, eps_max): the payload compensation errors between which the loop is stable (+-limit: none found)."""
    stable = lambda e: spectral_radius(plant, timing, e) < 1.0   # noqa: E731
    if not stable(0.0):
        return (math.nan, math.nan)
    hi = limit if stable(limit) else _bisect(stable, 0.0, limit, iters=16)
    lo = -limit if stable(-limit) else -_bisect(lambda e: stable(-e), 0.0, limit, iters=16)
    return lo, hi


def safe_region(plant: LoopPlant, timing: LoopTiming, errors: Sequence[float], factors: Sequence[float],
                frozen: bool = True) -> np.ndarray:
    """Spectral radius on the grid (len(factors), len(errors)): delay factor x payload compensation error."""
    out = np.empty((len(factors), len(errors)))
    for i, f in enumerate(factors):
        t = timing.scaled(f, plant.filter_delay, frozen)
        for j, e in enumerate(errors):
            out[i, j] = spectral_radius(plant, t, e)
    return out


@dataclass
class LoopResult:
    """Margins of one configuration."""

    timing: LoopTiming
    loop_delay: float
    radius: float
    gain_margin: float
    delay_margin_frozen: float
    delay_margin_measured: float
    delay_margin_low: float
    error_range: tuple[float, float]
    error_range_2x: tuple[float, float]
    poles: list[Pole]
    inertial_loop_gain: float

    @property
    def stable(self) -> bool:
        return self.radius < 1.0

    def lines(self) -> list[str]:
        t = self.timing
        out = [f"loop delay (model scale) {1e3 * self.loop_delay:.1f} ms = info {1e3 * t.info_delay:.1f} + servo "
               f"{1e3 * t.servo_lag:.1f} + balance {1e3 * t.balance_delay:.1f} + wrench {1e3 * t.wrench_delay:.1f}; "
               f"compensation shift {1e3 * t.comp_shift:.1f} ms, prediction {1e3 * t.prediction:.1f} ms",
               f"inertial loop gain {self.inertial_loop_gain:.2f}; spectral radius {self.radius:.6f} "
               f"({'stable' if self.stable else 'UNSTABLE'})",
               f"gain margin {self.gain_margin:.2f}x; delay margin {self.delay_margin_frozen:.2f}x (estimates frozen), "
               f"{self.delay_margin_measured:.2f}x (measured); a true delay below {self.delay_margin_low:.2f}x of the "
               f"frozen estimate is unstable",
               f"stable payload compensation error: {100 * self.error_range[0]:+.1f} % .. "
               f"{100 * self.error_range[1]:+.1f} %; at 2x delay (frozen) {100 * self.error_range_2x[0]:+.1f} % .. "
               f"{100 * self.error_range_2x[1]:+.1f} %",
               "least damped poles (model scale):"]
        for p in self.poles:
            out.append(f"  {p.dof:6s} {p.freq_hz:8.4f} Hz  damping {100 * p.damping:+7.3f} %  "
                       f"s = {p.s.real:+.4f} {p.s.imag:+.4f}j")
        return out


def analyse(plant: LoopPlant, timing: LoopTiming, inertia_error: float = 0.0) -> LoopResult:
    """Margins and poles of one configuration (a few seconds)."""
    t = timing.resolved(plant.filter_delay)
    t2 = timing.scaled(2.0, plant.filter_delay, True)
    return LoopResult(
        timing=t, loop_delay=t.loop_delay, radius=spectral_radius(plant, t, inertia_error),
        gain_margin=gain_margin(plant, t, inertia_error),
        delay_margin_frozen=delay_margin(plant, timing, inertia_error, frozen=True),
        delay_margin_measured=delay_margin(plant, timing, inertia_error, frozen=False),
        delay_margin_low=delay_margin_low(plant, timing, inertia_error),
        error_range=error_range(plant, t), error_range_2x=error_range(plant, t2),
        poles=poles(plant, t, inertia_error), inertial_loop_gain=plant.inertial_loop_gain())
