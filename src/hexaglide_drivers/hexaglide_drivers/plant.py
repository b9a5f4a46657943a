"""Plant behind the mock drives: six belt-driven servo axes coupled through the Hexaglide mechanism.

Per axis (slider coordinates, motor side reduced to the slider: x_m = theta * feed / (2 pi i))::

    drive:   v_dem = Kv (x_ref - x_m) + v_ff + v_off            (position loop + velocity offset 0x60B1)
             F     = sat_Fmax( Kp (v_dem - v_m) + I + F_off ),  I' = Kp / Ti (v_dem - v_m)   (PI, anti-windup)
    motor:   m_m x_m'' = F - F_belt - c_m v_m                   (rotor + pulley inertia reduced to the slider)
    belt:    F_belt = k_b (x_m - lambda) + c_b (v_m - lambda')
    carriage and mechanism:  tau = F_belt - c_v lambda' - F_c tanh(lambda' / eps)
             lambda'' = forward dynamics of the full model (sliders, legs, platform + payload, gravity, TCP wrench)

``tau`` is the rail force the mechanism model sees (its slider masses included). ``force_mean`` is F averaged over
the sub-steps of the last step (one SYNC period): what the drive reports as its torque actual value (0x6077). The
instantaneous F at the end of a period is the quietest sample of the cycle - the velocity demand steps with each
SYNC's velocity offset and the stiff velocity loop accelerates the motor within the first sub-step - so it missed
the motor's inertial force m_m x_m'' almost entirely (identified armature ~0 instead of 6 kg) and added the step
pattern as sample noise. Without power (any state other
than OPERATION ENABLED / QUICK STOP ACTIVE) the holding brake locks the motor shaft: v_m = 0, the belt stays elastic.
Integration: semi-implicit Euler with a fixed sub-step; every sub-step evaluates the EXACT coupled forward dynamics
of the full model (FK warm-started from the last pose, S-d = J lambda', S-dd = A^-1 (tau - b), lambda'' by
eq. 2.19: thesis eq. 3.28, hexaglide_kinematics/kernels/dynamics.py). The aerodynamic wrench (``aero``) is
evaluated once per step and held over its sub-steps. The whole step is one compiled kernel (docs/physics.md).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Optional

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section
from hexaglide_kinematics.jit import kernel
from hexaglide_kinematics.kernels import dynamics as KD
from hexaglide_kinematics.kernels import fk as KF
from hexaglide_kinematics.kernels.layout import SL_M

from .config import DriveConfig, per_axis

if TYPE_CHECKING:  # pragma: no cover
    from hexaglide_kinematics import Robot

FK_TOL, FK_ITER = 1e-12, 30                 # forward kinematics of the plant (as robot.fk_solve's defaults)
# rows of the plant state SliderPlant._x (6 values each)
LAM, LAMD, XM, VM, INTEG, FORCE, TAU, POSE, TWIST, ACCEL, WRENCH, FMEAN, BMEAN, BTMP = range(14)
STATE = ("lam", "lamd", "xm", "vm", "integ", "force", "tau", "pose", "twist", "accel", "wrench", "force_mean",
         "balance_mean", "balance_tmp")
# rows of the servo table SliderPlant._servo
S_KV, S_KP, S_KI, S_FLIM, S_MM, S_CM, S_KB, S_CB, S_CV, S_FC, S_IEPS, S_VMAX = range(12)
# status bits of the step kernel
FK_FAILED, END_STOP = 1, 2


class PlantError(RuntimeError):
    """The mechanism left the region where its forward kinematics converge (the rig would have crashed)."""


@dataclass
class PlantParams:
    kv: np.ndarray
    kp: np.ndarray
    ki: np.ndarray
    force_limit: np.ndarray
    vff: np.ndarray
    m_motor: np.ndarray
    c_motor: np.ndarray
    k_belt: np.ndarray
    c_belt: np.ndarray
    c_visc: np.ndarray
    f_coul: np.ndarray
    v_eps: np.ndarray
    substep: float
    mechanism: str
    robot_config: str
    initial_lambda: np.ndarray
    sync_timeout: float
    following_error_timeout: float
    encoder_offset: np.ndarray

    @classmethod
    def from_config(cls, cfg: DriveConfig) -> "PlantParams":
        where = cfg.path.rsplit("/", 1)[-1]
        m = Section(cfg.mock, where, "mock")
        if m.has("mechanism_refresh"):
            warnings.warn(f"{where}: mock.mechanism_refresh is obsolete and ignored: the plant evaluates the exact "
                          f"forward dynamics every sub-step", FutureWarning, stacklevel=2)
        sv, mo, be, fr = m.section("servo"), m.section("motor"), m.section("belt"), m.section("friction")
        sc = cfg.scaling
        red = (2.0 * math.pi / sc.feed_constant) ** 2      # pulley-side rotary inertia -> slider mass
        ti = per_axis(sv, "velocity_integral_time", 0.02, min=1e-4)
        kp = per_axis(sv, "velocity_gain", min=0.0, min_exclusive=True)
        p = cls(
            kv=per_axis(sv, "position_gain", min=0.0, min_exclusive=True), kp=kp, ki=kp / ti,
            force_limit=per_axis(sv, "force_limit", min=0.0, min_exclusive=True),
            vff=per_axis(sv, "velocity_feedforward", 0.0, min=0.0, max=1.0),
            m_motor=(per_axis(mo, "rotor_inertia", min=0.0, min_exclusive=True) * sc.gear_ratio ** 2
                     + per_axis(mo, "pulley_inertia", 0.0, min=0.0)) * red,
            c_motor=per_axis(mo, "viscous", 0.0, min=0.0),
            k_belt=per_axis(be, "stiffness", min=1.0), c_belt=per_axis(be, "damping", 0.0, min=0.0),
            c_visc=per_axis(fr, "viscous", 0.0, min=0.0), f_coul=per_axis(fr, "coulomb", 0.0, min=0.0),
            v_eps=per_axis(fr, "velocity_epsilon", 0.002, min=1e-6),
            substep=m.number("substep", 0.0005, min=1e-5, max=0.01),
            mechanism=m.string("mechanism", "full", choices=["full", "rigid"]),
            robot_config=m.string("robot_config", "hexaglide.yaml"),
            initial_lambda=per_axis(m, "initial_lambda", 0.0, min=-10.0, max=10.0),
            sync_timeout=m.number("sync_timeout", 0.1, min=0.001),
            following_error_timeout=m.number("following_error_timeout", 0.01, min=0.0),
            encoder_offset=per_axis(m, "encoder_offset", list(sc.offset)),
        )
        # stability of the explicit parts: the stiffest mode is the motor against the belt
        w = np.sqrt((p.k_belt) / p.m_motor)
        if np.any(w * p.substep > 1.0):
            raise ConfigError(f"{where}: mock.substep: expected <= {float(np.min(1.0 / w)):.2e} s for the belt mode "
                              f"(omega = {float(np.max(w)):.0f} rad/s), got {p.substep}")
        return p


@kernel(inline=True)
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@kernel(inline=True)
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@kernel
def plant_step(kc: np.ndarray, kg: np.ndarray, servo: np.ndarray, x: np.ndarray, x_ref: np.ndarray, v_ff: np.ndarray,
               v_off: np.ndarray, f_off: np.ndarray, powered: np.ndarray, h: float, t: float, full: bool,
               lam_lo: np.ndarray, lam_hi: np.ndarray, ws: np.ndarray) -> tuple:
    """Integrate len(x_ref) sub-steps of length h (module docstring); returns (status bits, plant time).

    x: the plant state rows (LAM .. WRENCH) updated in place; x_ref, v_ff (nsub, 6); v_off, f_off (6);
    powered (6) bool. FK_FAILED: the forward kinematics did not converge (state left at that sub-step)."""
    lam, lamd, xm, vm, integ, force, tau = x[LAM], x[LAMD], x[XM], x[VM], x[INTEG], x[FORCE], x[TAU]
    fmean, bmean = x[FMEAN], x[BMEAN]
    lamdd = ws[3, 2]
    status = 0
    if x_ref.shape[0] == 0:
        return status, t
    for k in range(6):
        fmean[k] = 0.0
        bmean[k] = 0.0
    for j in range(x_ref.shape[0]):
        for k in range(6):
            on = 1.0 if powered[k] else 0.0
            kp, kb, cm = servo[S_KP, k], servo[S_KB, k], servo[S_CM, k]
            a_m = h / servo[S_MM, k]
            vdem = _clip(servo[S_KV, k] * (x_ref[j, k] - xm[k]) + v_ff[j, k] + v_off[k], -servo[S_VMAX, k],
                         servo[S_VMAX, k])
            fb = kb * (xm[k] - lam[k]) + servo[S_CB, k] * (vm[k] - lamd[k])
            g = integ[k] + f_off[k]
            # velocity-loop P term implicit in v_m (stable for any gain); I term, belt and friction explicit
            vm_new = (vm[k] + a_m * (kp * vdem + g - fb)) / (1.0 + a_m * (kp + cm))
            f = kp * (vdem - vm_new) + g
            fs = _clip(f, -servo[S_FLIM, k], servo[S_FLIM, k])
            if fs != f:                       # force limit: explicit with the saturated force, no wind-up
                vm_new = vm[k] + a_m * (fs - fb - cm * vm[k])
                ev = vdem - vm_new
                if _sign(ev) != _sign(fs):
                    integ[k] += servo[S_KI, k] * h * on * ev
                f = fs
            else:
                integ[k] += servo[S_KI, k] * h * on * (vdem - vm_new)
            force[k] = f
            fmean[k] += f * on
            vm[k] = vm_new * on
            xm[k] += h * vm[k]
            tau[k] = fb - servo[S_CV, k] * lamd[k] - servo[S_FC, k] * math.tanh(lamd[k] * servo[S_IEPS, k])
        if full:
            if not KD.forward_dynamics(kc, kg, lam, lamd, tau, x[WRENCH], x[POSE], FK_TOL, FK_ITER, ws, lamdd,
                                       x[POSE], x[TWIST], x[ACCEL]):
                return FK_FAILED, t
            KD.balance_wrench(kc, kg, x[POSE], x[TWIST], x[ACCEL], x[WRENCH], True, x[BTMP])
            for k in range(6):
                bmean[k] += x[BTMP, k]
        else:
            for k in range(6):
                lamdd[k] = tau[k] / kc[k, SL_M]        # a free carriage
        for k in range(6):
            lamd[k] += h * lamdd[k]
            lam[k] += h * lamd[k]
        t += h
    for k in range(6):
        on = 1.0 if powered[k] else 0.0
        integ[k] *= on
        force[k] *= on
        fmean[k] /= x_ref.shape[0]
        bmean[k] /= x_ref.shape[0]
        if lam[k] < lam_lo[k] or lam[k] > lam_hi[k]:   # mechanical end stop of the rail
            status |= END_STOP
            lam[k] = _clip(lam[k], lam_lo[k], lam_hi[k])
            lamd[k] = 0.0
    if full:                                          # pose and twist of the state at the end of the step
        _, res = KF.fk_pose(kc, lam, x[POSE], FK_TOL, FK_ITER, ws, x[POSE])
        if not res <= FK_TOL:
            return status | FK_FAILED, t
        KD.twist_from_sliders(kc, x[POSE], lamd, ws, x[TWIST])
    return status, t


class _StateRow:
    """A row of the plant state as an attribute: reads give the live (6,) view, assignment copies into it."""

    def __init__(self, row: int):
        self.row = row

    def __get__(self, plant: "SliderPlant", owner=None) -> np.ndarray:
        return self if plant is None else plant._x[self.row]

    def __set__(self, plant: "SliderPlant", value) -> None:
        plant._x[self.row] = value


class SliderPlant:
    """State and integration of the six axes; ``robot`` is a hexaglide_kinematics Robot."""

    lam, lamd, xm, vm, integ, force, tau = (_StateRow(r) for r in (LAM, LAMD, XM, VM, INTEG, FORCE, TAU))
    force_mean = _StateRow(FMEAN)        # mean motor force over the sub-steps of the last step (the drive's 0x6077)
    balance_mean = _StateRow(BMEAN)      # mean balance wrench (platform frame, about the TCP) over those sub-steps
    pose, twist, accel, wrench = (_StateRow(r) for r in (POSE, TWIST, ACCEL, WRENCH))

    def __init__(self, params: PlantParams, robot: "Robot", aero: Optional[Callable] = None):
        self.p = params
        self.robot = robot
        self.aero = aero                     # aero(pose (6,), twist (6,), t) -> TCP wrench (6,) on the platform
        self.full = params.mechanism == "full"
        self._dyn = KD if self.full else None  # legacy flag read by mock_node (use .full)
        self._x = np.zeros((len(STATE), 6))  # lam .. wrench (STATE), one row each; the kernel updates it in place
        self._servo = np.stack([params.kv, params.kp, params.ki, params.force_limit, params.m_motor, params.c_motor,
                                params.k_belt, params.c_belt, params.c_visc, params.f_coul, 1.0 / params.v_eps,
                                np.full(6, 10.0)])
        self.t = 0.0                         # simulated time [s]
        self.end_stop_hits = 0
        self.lam_min = np.asarray(robot.lam_min, dtype=float)
        self.lam_max = np.asarray(robot.lam_max, dtype=float)
        self.lam = params.initial_lambda
        self.xm = params.initial_lambda      # belt unloaded at start; settles under the static leg loads
        self.pose = robot.home_pose
        if self.full:
            res = robot.fk_solve(self.lam, self.pose)
            if not np.all(res.converged):
                raise PlantError(f"initial slider positions {self.lam} have no forward-kinematics solution")
            self.pose = res.pose
            if aero is not None:
                self.wrench = aero(self.pose.copy(), self.twist.copy(), self.t)
            # start in static equilibrium: the belts carry the static rail forces (tau at rest) so nothing jumps
            tau0 = robot.inverse_dynamics(self.pose, np.zeros(6), np.zeros(6), wrench=self.wrench.copy())
            self.xm = self.lam + tau0 / params.k_belt
            self.integ = tau0
            self.force = tau0
            self.force_mean = tau0
            self.tau = tau0
        self._run(np.zeros((0, 6)), np.zeros((0, 6)), np.zeros(6), np.zeros(6), np.zeros(6, dtype=bool), 0.0)  # compile

    @property
    def vmax(self) -> np.ndarray:
        """Velocity-demand clamp [m/s] (the drive's 0x607F); a view, writes take effect."""
        return self._servo[S_VMAX]

    @vmax.setter
    def vmax(self, value) -> None:
        self._servo[S_VMAX] = value

    # ------------------------------------------------------------------ integration
    def _run(self, x_ref: np.ndarray, v_ff: np.ndarray, v_off: np.ndarray, f_off: np.ndarray, powered: np.ndarray,
             h: float) -> None:
        r = self.robot
        status, self.t = plant_step(r.chain_table, r.const_table, self._servo, self._x, x_ref, v_ff, v_off, f_off,
                                    powered, h, self.t, self.full, self.lam_min, self.lam_max, r.data.ws)
        if status & END_STOP:
            self.end_stop_hits += 1
        if status & FK_FAILED:
            raise PlantError(f"forward kinematics failed at lambda = {np.array2string(self.lam, precision=4)} m")

    def step(self, dt: float, x_ref: np.ndarray, v_ff: np.ndarray, v_off: np.ndarray, f_off: np.ndarray,
             powered: np.ndarray) -> None:
        """Integrate ``dt`` seconds in len(x_ref) equal sub-steps.

        x_ref, v_ff: (nsub, 6) reference position / internal velocity feed-forward per sub-step [m, m/s];
        v_off, f_off: (6,) velocity and force offsets; powered: (6,) bool (False: power stage off, brake locked).
        """
        x_ref = np.ascontiguousarray(x_ref, dtype=np.float64)
        if x_ref.shape[0] == 0:
            return
        if self.aero is not None:
            self.wrench = self.aero(self.pose.copy(), self.twist.copy(), self.t)
        self._run(x_ref, np.ascontiguousarray(v_ff, dtype=np.float64), np.asarray(v_off, dtype=np.float64),
                  np.asarray(f_off, dtype=np.float64), np.asarray(powered, dtype=np.bool_), dt / x_ref.shape[0])

    # ------------------------------------------------------------------ views of the mechanism
    def mechanism_accel(self, tau: np.ndarray) -> np.ndarray:
        """Slider accelerations lambda'' the mechanism gives for rail forces ``tau`` in the current state (the
        exact forward dynamics of the full model, or tau / m_slider for the rigid mechanism)."""
        if not self.full:
            return np.asarray(tau, dtype=float) / np.asarray(self.robot.slider_mass, dtype=float)
        return self.robot.forward_dynamics(self.lam, self.lamd, tau, wrench=self.wrench, guess=self.pose)

    def at_rest(self, tol: float = 1e-7) -> bool:
        """Motor and carriage velocities below ``tol`` [m/s] (and the aero wrench, if any, is not driving it)."""
        return self.aero is None and float(np.max(np.abs(self.lamd))) < tol and float(np.max(np.abs(self.vm))) < tol

    def balance_wrench(self, frame: str = "base") -> np.ndarray:
        """Wrench a 6-axis balance between platform and payload measures ("base" or "platform" frame), at the
        state of the last step (pose and twist at its end, the platform acceleration of its last sub-step).
        ``balance_mean`` is the same wrench averaged over the step's sub-steps (what a balance sampled at the SYNC
        rate behind an anti-aliasing filter reads): an instantaneous sample at a fixed phase of the SYNC cycle
        carries the cycle's velocity-offset step pattern (a share proportional to the motion) into the data."""
        return self.robot.balance_wrench(self.pose, self.twist, self.accel,
                                         self.wrench if self.aero is not None else None, frame)


def precompile() -> float:
    """Compile (or load from the cache) the plant kernel and the physics core; returns seconds. Run after an install
    (``python -m hexaglide_drivers.plant``) so the first mock start does not compile."""
    import time

    from hexaglide_kinematics import load_robot, warmup

    from .config import load_drive_config
    t0 = time.perf_counter()
    robot = load_robot()
    warmup(robot)
    for mechanism in ("full", "rigid"):
        cfg = load_drive_config(overrides={"mock": {"mechanism": mechanism}})
        plant = SliderPlant(PlantParams.from_config(cfg), robot)
        plant.step(0.004, np.tile(plant.xm, (4, 1)), np.zeros((4, 6)), np.zeros(6), np.zeros(6), np.zeros(6, bool))
    return time.perf_counter() - t0


if __name__ == "__main__":
    print(f"hexaglide_drivers.plant: kernels ready in {precompile():.2f} s")
