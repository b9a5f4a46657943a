"""Plant behind the mock drives: six belt-driven servo axes coupled through the Hexaglide mechanism.

Per axis (slider coordinates, motor side reduced to the slider: x_m = theta * feed / (2 pi i))::

    drive:   v_dem = Kv (x_ref - x_m) + v_ff + v_off            (position loop + velocity offset 0x60B1)
             F     = sat_Fmax( Kp (v_dem - v_m) + I + F_off ),  I' = Kp / Ti (v_dem - v_m)   (PI, anti-windup)
    motor:   m_m x_m'' = F - F_belt - c_m v_m                   (rotor + pulley inertia reduced to the slider)
    belt:    F_belt = k_b (x_m - lambda) + c_b (v_m - lambda')
    carriage and mechanism:  tau = F_belt - c_v lambda' - F_c tanh(lambda' / eps)
             lambda'' = forward dynamics of the full model (sliders, legs, platform + payload, gravity, TCP wrench)

``tau`` is the rail force the mechanism model sees (its slider masses included). Without power (any state other
than OPERATION ENABLED / QUICK STOP ACTIVE) the holding brake locks the motor shaft: v_m = 0, the belt stays elastic.
Integration: semi-implicit Euler with a fixed sub-step; the mechanism's forward dynamics are linearised in tau,
lambda'' = a0 + M^-1 tau (exact: the dynamics are affine in tau), with (a0, M^-1) refreshed every
``mechanism_refresh`` seconds from the pose (FK), twist and the full model's A, b (eq. 3.28 solved as in
``hexaglide_kinematics.dynamics.forward_dynamics``). Plain numpy, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section

from .config import DriveConfig, per_axis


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
    refresh: float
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
            refresh=m.number("mechanism_refresh", 0.008, min=1e-4, max=0.1),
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


class SliderPlant:
    """State and integration of the six axes; ``robot`` is a hexaglide_kinematics RobotModel."""

    def __init__(self, params: PlantParams, robot, aero: Optional[Callable] = None):
        self.p = params
        self.robot = robot
        self.aero = aero                     # aero(pose (6,), twist (6,), t) -> TCP wrench (6,) on the platform
        n = 6
        self.lam = params.initial_lambda.copy()
        self.lamd = np.zeros(n)
        self.xm = self.lam.copy()            # belt unloaded at start; settles under the static leg loads
        self.vm = np.zeros(n)
        self.integ = np.zeros(n)
        self.force = np.zeros(n)             # motor force [N] (torque actual)
        self.tau = np.zeros(n)
        self.t = 0.0                         # simulated time [s]
        self.end_stop_hits = 0
        self.vmax = np.full(n, 10.0)        # velocity-demand clamp [m/s] (the drive's 0x607F)
        self.lam_min = np.asarray(robot.lam_min, dtype=float)
        self.lam_max = np.asarray(robot.lam_max, dtype=float)
        self.pose = np.asarray(robot.home_pose, dtype=float).copy()
        self.twist = np.zeros(6)
        self.accel = np.zeros(6)
        self.wrench = np.zeros(6)
        self._accel0 = np.zeros(6)
        self._Ainv = np.eye(6)
        self._a0 = np.zeros(n)
        self._Minv = np.eye(n)
        self._next_refresh = 0.0
        self._slider_mass = np.asarray(robot.slider_mass, dtype=float)
        if params.mechanism == "full":
            from hexaglide_kinematics import dynamics as dyn
            self._dyn = dyn
            res = robot.fk_solve(self.lam, self.pose)
            if not np.all(res.converged):
                raise PlantError(f"initial slider positions {self.lam} have no forward-kinematics solution")
            self.pose = res.pose
            self._relinearise()
            # start in static equilibrium: pre-load the belts with the static rail forces so nothing jumps
            tau0 = np.linalg.solve(self._Minv, -self._a0)
            self.xm = self.lam + tau0 / params.k_belt
            self.integ = tau0.copy()
            self.force = tau0.copy()
            self.tau = tau0.copy()
        else:
            self._dyn = None
            self._a0 = np.zeros(n)
            self._Minv = np.diag(1.0 / self._slider_mass)

    # ------------------------------------------------------------------ mechanism
    def _relinearise(self) -> None:
        robot = self.robot
        res = robot.fk_solve(self.lam, self.pose)
        if not np.all(res.converged):
            raise PlantError(f"forward kinematics failed at lambda = {np.array2string(self.lam, precision=4)} m")
        pose = res.pose
        Jinv = robot.jacobian_inv(pose)
        twist = np.linalg.solve(Jinv, self.lamd)
        wrench = None
        if self.aero is not None:
            wrench = np.asarray(self.aero(pose, twist, self.t), dtype=float)
            self.wrench = wrench
        A, b = self._dyn.affine_terms(robot, pose, twist, wrench)
        Ainv = np.linalg.inv(A)
        accel0 = Ainv @ (-b)
        self._a0 = robot.ik_acceleration(pose, twist, accel0)
        self._Minv = Jinv @ Ainv
        self._Ainv = Ainv
        self._accel0 = accel0
        self.pose = pose
        self.twist = twist

    # ------------------------------------------------------------------ integration
    def step(self, dt: float, x_ref: np.ndarray, v_ff: np.ndarray, v_off: np.ndarray, f_off: np.ndarray,
             powered: np.ndarray) -> None:
        """Integrate ``dt`` seconds in len(x_ref) equal sub-steps.

        x_ref, v_ff: (nsub, 6) reference position / internal velocity feed-forward per sub-step [m, m/s];
        v_off, f_off: (6,) velocity and force offsets; powered: (6,) bool (False: power stage off, brake locked).
        """
        p = self.p
        nsub = x_ref.shape[0]
        h = dt / nsub
        full = self._dyn is not None
        lam, lamd, xm, vm, integ = self.lam, self.lamd, self.xm, self.vm, self.integ
        on = powered.astype(float)
        vmax = self.vmax
        a_m = h / p.m_motor
        inv_den = 1.0 / (1.0 + a_m * (p.kp + p.c_motor))
        kv, kp, kb, cb, flim = p.kv, p.kp, p.k_belt, p.c_belt, p.force_limit
        ki_h_on = p.ki * h * on
        cv, fcoul, inv_eps = p.c_visc, p.f_coul, 1.0 / p.v_eps
        vff = v_ff + v_off
        f = self.force
        tau = self.tau
        tanh, minimum, maximum = np.tanh, np.minimum, np.maximum
        for j in range(nsub):
            if full and self.t >= self._next_refresh:
                self.lam, self.lamd = lam, lamd
                self._relinearise()
                self._next_refresh = self.t + p.refresh
            vdem = minimum(maximum(kv * (x_ref[j] - xm) + vff[j], -vmax), vmax)
            fb = kb * (xm - lam) + cb * (vm - lamd)
            # velocity-loop P term implicit in v_m (stable for any gain); I term, belt and friction explicit
            g = integ + f_off
            vm_new = (vm + a_m * (kp * vdem + g - fb)) * inv_den
            f = kp * (vdem - vm_new) + g
            fs = minimum(maximum(f, -flim), flim)
            ev = vdem - vm_new
            if (fs != f).any():                   # force limit: explicit with the saturated force, no wind-up
                sat = fs != f
                vm_new = np.where(sat, vm + a_m * (fs - fb - p.c_motor * vm), vm_new)
                ev = vdem - vm_new
                integ = integ + np.where(sat & (np.sign(ev) == np.sign(fs)), 0.0, ki_h_on * ev)
                f = fs
            else:
                integ = integ + ki_h_on * ev
            vm = vm_new * on
            xm = xm + h * vm
            tau = fb - cv * lamd - fcoul * tanh(lamd * inv_eps)
            lamd = lamd + h * (self._a0 + self._Minv @ tau)
            lam = lam + h * lamd
            self.t += h
        integ = integ * on
        f = f * on
        if (lam < self.lam_min).any() or (lam > self.lam_max).any():   # mechanical end stop of the rail
            hit = (lam < self.lam_min) | (lam > self.lam_max)
            self.end_stop_hits += 1
            lam = np.clip(lam, self.lam_min, self.lam_max)
            lamd = np.where(hit, 0.0, lamd)
        self.lam, self.lamd, self.xm, self.vm, self.integ = lam, lamd, xm, vm, integ
        self.force = f
        self.tau = tau
        if full:
            self.accel = self._accel0 + self._Ainv @ tau

    def at_rest(self, tol: float = 1e-7) -> bool:
        """Motor and carriage velocities below ``tol`` [m/s] (and the aero wrench, if any, is not driving it)."""
        return self.aero is None and float(np.max(np.abs(self.lamd))) < tol and float(np.max(np.abs(self.vm))) < tol

    def balance_wrench(self) -> np.ndarray:
        """Wrench a 6-axis balance between platform and payload measures (base frame), at the last refresh."""
        return self.robot.balance_wrench(self.pose, self.twist, self.accel,
                                         self.wrench if self.aero is not None else None)
