"""The estimates `identify` makes from a session's series (identify_data.Series): the payload and drive parameters
by weighted least squares on the regressor (hexaglide_kinematics.identification), the command -> feedback delay,
and the belt stiffness. No ROS, no plotting (docs/identification.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hexaglide_kinematics.identification import Regressor
from hexaglide_kinematics.identification.estimation import Block, Consistency, Estimate, consistency, wls

from .identify_data import IdentifyError, Series

DEAD_VELOCITY = 0.02      # [m/s] rows of a slider slower than this are left out (Coulomb sign undefined there)
GAP_WINDOW = (-1.0, 2.0)  # [s] rows this close to a feedback gap (dropped deadlines) are left out (identify_data)
FORCE_MARGIN = 0.95       # rows within 5 % of the drive force limit are left out (saturated)


@dataclass
class Fit:
    estimate: Estimate
    check: Consistency
    wrench_shift: float                    # [s] balance stamp - state of the slider grid it measured
    excitation_condition: float            # scaled condition number of the weighted regressor of the session
    force_shift: float = 0.0               # [s] the measured motor force's lag behind the slider state it goes with
    rows: dict = field(default_factory=dict)
    model: dict = field(default_factory=dict)     # predictions on the grid for the plots


def platform_states(robot, ser: Series) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose (FK of the carriage estimate, warm started along the grid), twist and acceleration (eq. 2.18-2.19)."""
    pose = np.empty((ser.t.size, 6))
    guess = np.asarray(robot.home_pose, float)
    chunk = 256
    for i in range(0, ser.t.size, chunk):               # FK warm-started from the last chunk's first pose
        sl = slice(i, i + chunk)
        pose[sl] = robot.fk(ser.lam[sl], guess=np.broadcast_to(guess, (ser.lam[sl].shape[0], 6)))
        guess = pose[sl][-1]
    twist = robot.twist_from_sliders(pose, ser.lamd)
    accel = robot.accel_from_sliders(pose, twist, ser.lamdd)
    return pose, twist, accel


def _shifted(ser: Series, shift: float) -> np.ndarray:
    """The balance read ``shift`` seconds after each grid time, filtered like the other series."""
    from .identify_data import lowpass
    r = ser.raw
    tw, w = r["wrench_t"], r["wrench"]
    res = np.stack([np.interp(r["grid"] + shift, tw, w[:, j]) for j in range(6)], -1)
    return lowpass(res, r["h"], r["f_pass"], r["f_stop"])[0][r["cut"]]


def _force_at(ser: Series, shift: float) -> np.ndarray:
    """The measured motor force read ``shift`` seconds after each grid time, filtered like the other series."""
    from .identify_data import lowpass
    r = ser.raw
    t = r.get("t_state", r["t"])
    res = np.stack([np.interp(r["grid"] + shift, t, r["force"][:, j]) for j in range(6)], -1)
    return lowpass(res, r["h"], r["f_pass"], r["f_stop"])[0][r["cut"]]


def force_shift(ser: Series, Y: np.ndarray, tau_known: np.ndarray, keep: np.ndarray, rows: list[np.ndarray],
                span: tuple[float, float] = (-0.004, 0.008), step: float = 0.0005) -> tuple[float, np.ndarray]:
    """(shift [s], force (N, 6) read at it): the lag of the measured force behind the state, by the least residual
    of each slider's own least squares on its regressor rows (grid + parabola). A drive's torque actual value is
    usually filtered (the mock's: the mean over the last SYNC period, half a period late); read at the wrong time,
    the slider inertia's force looks like viscous friction (m omega^2 per second of lag)."""
    qs = [np.linalg.qr(Y[ok, i, :])[0] for i, ok in enumerate(rows)]
    shifts = np.arange(span[0], span[1] + 0.5 * step, step)
    cost, forces = [], []
    for d in shifts:
        f = _force_at(ser, d)
        y = (f[keep] - tau_known)
        c = 0.0
        for i, (ok, q) in enumerate(zip(rows, qs)):
            yi = y[ok, i]
            c += float(np.sum((yi - q @ (q.T @ yi)) ** 2) / max(float(np.sum(yi * yi)), 1e-12))
        cost.append(c)
        forces.append(f)
    cost = np.asarray(cost)
    i = int(np.argmin(cost))
    d = float(shifts[i])
    if 0 < i < len(cost) - 1:
        c0, c1, c2 = cost[i - 1:i + 2]
        den = c0 - 2 * c1 + c2
        if den > 0:
            d = float(shifts[i] + 0.5 * (c0 - c2) / den * step)
    return d, _force_at(ser, d)


class _parallel_filter:
    """The series' low-pass applied along the grid to any (N, ...) array; ``keep`` drops its edge transients."""

    def __init__(self, ser: Series, trim: float = 1.5):
        from .identify_data import lowpass
        self.lowpass, self.r = lowpass, ser.raw
        n, m = ser.t.size, int(round(trim / ser.raw["h"]))
        self.keep = np.zeros(n, dtype=bool)
        self.keep[m:n - m] = True

    def __call__(self, a: np.ndarray) -> np.ndarray:
        flat = a.reshape(a.shape[0], -1)
        return self.lowpass(flat, self.r["h"], self.r["f_pass"], self.r["f_stop"])[0].reshape(a.shape)[self.keep]


def balance_shift(Yb: np.ndarray, ser: Series, keep: np.ndarray, span: float = 0.04, step: float = 0.002) -> float:
    """The time shift of the balance stamps that best fits a payload-only least squares (grid, parabolic refine)."""
    A = Yb[..., :10].reshape(-1, 10)
    shifts = np.arange(-span, span + 0.5 * step, step)
    cost = []
    for s in shifts:
        y = _shifted(ser, s)[keep].reshape(-1)
        sol, *_ = np.linalg.lstsq(A, y, rcond=None)
        cost.append(float(np.sum((y - A @ sol) ** 2)))
    cost = np.asarray(cost)
    i = int(np.argmin(cost))
    if 0 < i < len(cost) - 1:
        c0, c1, c2 = cost[i - 1:i + 2]
        den = c0 - 2 * c1 + c2
        return float(shifts[i] + (0.5 * (c0 - c2) / den * step if den > 0 else 0.0))
    return float(shifts[i])


def fit_parameters(robot, ser: Series, force_limit: float = 1000.0, use_balance: bool = True,
                   dead_velocity: float = DEAD_VELOCITY) -> Fit:
    """pi by WLS over the six slider-force blocks and the balance force / moment blocks (estimation.py)."""
    reg = Regressor(robot)
    pose, twist, accel = platform_states(robot, ser)
    tau_known, Y = reg.forces(pose, twist, accel, ser.lamd, ser.lamdd)
    # the regressor is nonlinear in the (filtered) state: its products carry content above the pass band that the
    # filtered measurements do not have, so it is filtered with the same low-pass (and both lose the new edges)
    lp = _parallel_filter(ser)
    tau_known, Y = lp(tau_known), lp(Y)
    keep = lp.keep
    blocks = []
    lamd, force = ser.lamd[keep], ser.force[keep]
    quiet = np.ones(lamd.shape[0], dtype=bool)
    for g in ser.raw.get("gaps", ()):
        quiet &= ~((ser.t[keep] > g + GAP_WINDOW[0]) & (ser.t[keep] < g + GAP_WINDOW[1]))
    rows = [quiet & (np.abs(lamd[:, i]) > dead_velocity) & (np.abs(force[:, i]) < FORCE_MARGIN * force_limit)
            for i in range(6)]
    f_shift, f_all = force_shift(ser, Y, tau_known, keep, rows)
    ser.force = f_all                      # the force at the time of the state it goes with (belt estimate too)
    force = ser.force[keep]
    for i, ok in enumerate(rows):
        blocks.append(Block(f"slider_{i + 1}", Y[ok, i, :], force[ok, i] - tau_known[ok, i]))
    shift = math.nan
    if use_balance:
        Yb = lp(reg.balance(pose, twist, accel, "platform"))
        shift = balance_shift(Yb, ser, keep)
        w = _shifted(ser, shift)[keep]
        blocks.append(Block("balance_force", Yb[quiet, 0:3, :].reshape(-1, Y.shape[-1]), w[quiet, 0:3].reshape(-1)))
        blocks.append(Block("balance_moment", Yb[quiet, 3:6, :].reshape(-1, Y.shape[-1]),
                            w[quiet, 3:6].reshape(-1)))
    if sum(b.y.size for b in blocks) < 10 * Y.shape[-1]:
        raise IdentifyError("not exciting: too few samples with the sliders moving faster than "
                            f"{DEAD_VELOCITY} m/s")
    est = wls(blocks)
    if not math.isfinite(est.condition) or est.condition > 1e4:
        raise IdentifyError(f"not exciting: the regressor of this session is rank deficient (condition number "
                            f"{est.condition:.3g}); run the identification excitation")
    model = {"t": ser.t[keep], "force": force, "tau_known": tau_known, "force_model": tau_known + Y @ est.pi}
    if use_balance:
        model["wrench"] = w
        model["wrench_model"] = Yb @ est.pi
    return Fit(est, consistency(est.pi[:10]), shift, est.condition, f_shift, est.rows, model)


# ----------------------------------------------------------------------------------------------- timing
def command_delay(ser: Series, max_delay: float = 0.05, step: float = 1e-4) -> tuple[float, float]:
    """(D, residual RMS [m]): the delay by which the motor-side position follows the motor-side command in the
    records, x_m(t) = x_cmd(t - D) + const per slider (Hermite interpolation of the command with its velocity)."""
    r = ser.raw
    tc, xc, vc = r["cmd_t"], r["cmd"], r["cmd_v"]
    t0, t1 = r["window"]
    keep = (r["t"] >= t0 + max_delay) & (r["t"] <= t1)
    t, xm = r["t"][keep], r["motor"][keep]
    if np.any(~np.isfinite(vc)) or vc.shape != xc.shape:
        vc = np.gradient(xc, tc, axis=0)

    def cmd_at(tq: np.ndarray) -> np.ndarray:
        k = np.clip(np.searchsorted(tc, tq) - 1, 0, tc.size - 2)
        h = (tc[k + 1] - tc[k])[:, None]
        s = ((tq - tc[k])[:, None] / h)
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * xc[k] + h10 * h * vc[k] + h01 * xc[k + 1] + h11 * h * vc[k + 1]

    def cost(d: float) -> float:
        e = xm - cmd_at(t - d)
        e = e - e.mean(axis=0)
        return float(np.mean(e * e))

    grid = np.arange(0.0, max_delay, 5e-4)
    c = np.array([cost(d) for d in grid])
    i = int(np.argmin(c))
    fine = np.arange(max(grid[i] - 1e-3, 0.0), grid[i] + 1e-3 + step / 2, step)
    cf = np.array([cost(d) for d in fine])
    j = int(np.argmin(cf))
    if 0 < j < len(cf) - 1:
        c0, c1, c2 = cf[j - 1:j + 2]
        den = c0 - 2 * c1 + c2
        d = float(fine[j] + (0.5 * (c0 - c2) / den * step if den > 0 else 0.0))
    else:
        d = float(fine[j])
    return d, math.sqrt(cost(d))


def belt_stiffness(ser: Series, armature: np.ndarray, sync_period: float) -> tuple[float, float, np.ndarray] | None:
    """(k [N/m], standard error, per-slider k) from the stretch x_m - lambda_c against the belt force, or None
    when no carriage-side position was recorded. A lambda_c stamped when it was published (not when it was sampled)
    is up to a SYNC off the motor-side samples: the shift is fitted too (a velocity column), and each row is
    weighted by the timing noise it may carry (|v| T / sqrt(12)) on top of a 5 um floor."""
    car = ser.raw["carriage"]
    if car is None:
        return None
    tcar, lc = car
    r = ser.raw
    t0, t1 = r["window"]
    keep = (tcar > t0 + 0.5) & (tcar < t1 - 0.5)
    tcar, lc = tcar[keep], lc[keep]
    if tcar.size < 50:
        return None
    t_state = r.get("t_state", r["t"])            # the motor side at its physical time (identify_data.load)
    xm = np.stack([np.interp(tcar, t_state, r["motor"][:, j]) for j in range(6)], -1)
    v = np.stack([np.interp(tcar, ser.t, ser.lamd[:, j]) for j in range(6)], -1)
    a = np.stack([np.interp(tcar, ser.t, ser.lamdd[:, j]) for j in range(6)], -1)
    f = np.stack([np.interp(tcar, ser.t, ser.force[:, j]) for j in range(6)], -1) - armature * a
    inv_k, se = np.empty(6), np.empty(6)
    for j in range(6):
        w = 1.0 / np.sqrt(5e-6 ** 2 + (v[:, j] * sync_period / math.sqrt(12.0)) ** 2)
        A = np.stack([np.ones_like(f[:, j]), v[:, j], f[:, j]], -1) * w[:, None]
        y = (xm[:, j] - lc[:, j]) * w
        sol, res, *_ = np.linalg.lstsq(A, y, rcond=None)
        dof = max(y.size - 3, 1)
        s2 = float(np.sum((y - A @ sol) ** 2)) / dof
        cov = np.linalg.inv(A.T @ A) * s2
        inv_k[j], se[j] = sol[2], math.sqrt(cov[2, 2])
    wts = 1.0 / se ** 2
    mean_inv = float(np.sum(wts * inv_k) / np.sum(wts))
    mean_se = float(1.0 / math.sqrt(np.sum(wts)))
    if not mean_inv > 0:
        return None
    return 1.0 / mean_inv, mean_se / mean_inv ** 2, 1.0 / inv_k
