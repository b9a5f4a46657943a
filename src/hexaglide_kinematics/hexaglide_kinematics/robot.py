"""The physics core's public API: ``load_robot()`` and the ``Robot`` facade (docs/CONTRACTS.md).

``Robot`` is the constant :class:`~.model.RobotModel` (all its attributes: home_pose, lam_min, v_max, ...) plus its
workspace ``data``; every method is one call of an algorithm function ``algo(model, data, ...)`` of
``kinematics``, ``dynamics`` or ``limits``. Arrays carry leading batch dimensions (..., 6); a single pose (6,)
runs the same compiled kernels. Call :func:`hexaglide_kinematics.warmup` before a real-time loop.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import dynamics as dyn
from . import kinematics as kin
from . import limits as lim
from .configio import ConfigError
from .data import Data
from .model import RobotModel
from .model_io import load_model


@dataclass(frozen=True)
class Robot(RobotModel):
    """A Hexaglide: constant model + workspace, with the kinematics, limits and dynamics as methods."""

    data: Data = field(init=False, default_factory=Data, repr=False, compare=False)

    # ------------------------------------------------------------------ kinematics (thesis Ch. 2)
    def ik(self, pose: np.ndarray) -> np.ndarray:
        """Slider positions lambda (..., 6) [m] of a pose (eq. 2.4-2.8); NaN where a leg cannot reach."""
        return kin.ik(self, self.data, pose)

    def jacobian_inv(self, pose: np.ndarray) -> np.ndarray:
        """Inverse Jacobian J^-1 = J_q^-1 J_p^-1 (eq. 2.13-2.17): lamd = J^-1 @ twist, shape (..., 6, 6)."""
        return kin.jacobian_inv(self, self.data, pose)

    def ik_velocity(self, pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """Slider velocities (eq. 2.18)."""
        return kin.slider_velocity(self, self.data, pose, twist)

    def ik_acceleration(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """Slider accelerations lamdd = J^-1 S-dd + d(J^-1)/dt S-d (eq. 2.19)."""
        return kin.slider_acceleration(self, self.data, pose, twist, accel)

    def slider_state(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> tuple:
        """(lambda, lambda-dot, lambda-ddot) in one pass (eq. 2.8, 2.18, 2.19)."""
        return kin.slider_state(self, self.data, pose, twist, accel)

    def twist_from_sliders(self, pose: np.ndarray, lamd: np.ndarray) -> np.ndarray:
        """Platform twist S-d = J lamd."""
        return kin.twist_from_sliders(self, self.data, pose, lamd)

    def accel_from_sliders(self, pose: np.ndarray, twist: np.ndarray, lamdd: np.ndarray) -> np.ndarray:
        """Platform acceleration S-dd = J (lamdd - d(J^-1)/dt S-d)."""
        return kin.accel_from_sliders(self, self.data, pose, twist, lamdd)

    def fk_solve(self, lam: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
                 max_iter: int = 30) -> kin.FKResult:
        """Forward kinematics by Newton-Raphson on the IK residual (warm start from ``guess``, default home)."""
        return kin.fk_solve(self, self.data, lam, guess, tol=tol, max_iter=max_iter)

    def fk(self, lam: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
           max_iter: int = 30) -> np.ndarray:
        """Pose from slider positions; raises :class:`~.kinematics.FKError` where Newton does not converge."""
        return kin.fk(self, self.data, lam, guess, tol=tol, max_iter=max_iter)

    # ------------------------------------------------------------------ limits (thesis 4.4.1)
    def passive_joint_angles(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(U-joint angle, platform-joint angle) per chain [rad]: leg misalignment from its home direction."""
        return lim.passive_joint_angles(self, self.data, pose)

    def leg_distances(self, pose: np.ndarray) -> np.ndarray:
        """Minimum distance between every pair of leg axes, (..., 15) in pair order of ``limits.LEG_PAIRS``."""
        return lim.leg_distances(self, self.data, pose)

    def jacobian_condition(self, pose: np.ndarray) -> np.ndarray:
        """2-norm condition number of J^-1."""
        return lim.jacobian_condition(self, self.data, pose)

    def limit_margins(self, pose: np.ndarray) -> dict[str, np.ndarray]:
        """Signed margins (>= 0 inside the limits) of every geometric limit."""
        return lim.limit_margins(self, self.data, pose)

    def check(self, pose: np.ndarray) -> lim.LimitReport:
        """Which limit a pose violates and by how much (stroke, reach, passive joints, clearance, conditioning)."""
        return lim.check(self, self.data, pose)

    # ------------------------------------------------------------------ dynamics (thesis Ch. 3)
    def inverse_dynamics(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray, model: str = "full",
                         wrench: np.ndarray | None = None) -> np.ndarray:
        """Actuating forces tau (..., 6) [N] along the rails; ``model`` = "full" or "merlet" (eq. 3.29)."""
        return dyn.inverse_dynamics(self, self.data, pose, twist, accel, wrench, model)

    def inverse_dynamics_detail(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                                wrench: np.ndarray | None = None) -> dyn.DynamicsResult:
        """Full model: tau plus slider constraint reactions (4.5-4.6) and U-joint forces."""
        return dyn.inverse_dynamics_detail(self, self.data, pose, twist, accel, wrench)

    def forward_dynamics_detail(self, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                                wrench: np.ndarray | None = None,
                                guess: np.ndarray | None = None) -> dyn.ForwardResult:
        """Full model forward dynamics in slider coordinates (pose by FK, warm-started from ``guess``)."""
        return dyn.forward_dynamics(self, self.data, lam, lamd, tau, wrench, guess)

    def forward_dynamics(self, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                         wrench: np.ndarray | None = None, guess: np.ndarray | None = None) -> np.ndarray:
        """Slider accelerations lamdd (..., 6) from lambda, lambda-dot, tau and an external TCP wrench."""
        return dyn.forward_dynamics(self, self.data, lam, lamd, tau, wrench, guess).lamdd

    def mass_matrix_platform(self, pose: np.ndarray, twist: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """tau = A(pose) S-dd + b(pose, twist): returns (A (..., 6, 6), b (..., 6)) of the full model."""
        return dyn.affine_terms(self, self.data, pose, twist)

    def energy(self, pose: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kinetic, potential) energy of the full model [J]."""
        return dyn.energy(self, self.data, pose, twist)

    def balance_wrench(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                       aero_wrench: np.ndarray | None = None, frame: str = "base") -> np.ndarray:
        """Wrench the payload exerts on the platform at the TCP, as a 6-axis balance between them measures it.

        = aerodynamic wrench on the payload - payload inertial and weight wrench. ``frame``: "base" or "platform".
        """
        return dyn.balance_wrench(self, self.data, pose, twist, accel, aero_wrench, frame)


def load_robot(path: str | os.PathLike | None = None, *, payload: bool = True) -> Robot:
    """Load and validate a robot (default: the repository's ``config/hexaglide.yaml``; model_io.py).

    Errors name the offending key, e.g. ``hexaglide.yaml: masses.legs.mass[2]: expected a number >= 0.0``; the
    home pose must lie inside every limit.
    """
    robot = load_model(path, payload=payload, cls=Robot)
    rep = robot.check(robot.home_pose)
    if not rep.ok:
        raise ConfigError(f"{Path(robot.source).name}: the home pose violates the limits: {rep.summary()}")
    return robot
