"""The constant model of a 6-PUS Hexaglide (thesis Table 2-1 notation): geometry, limits and masses.

Like Pinocchio's ``Model`` it is constant data, built once by :mod:`.model_io` and never changed by an algorithm.
The algorithms (``kinematics``, ``dynamics``, ``limits``) are functions of (model, data, arrays); the kernels read
the model through two tables built here (``chain_table``, ``const_table``, layout in ``kernels/layout.py``).
Pose = x, y, z [m], roll, pitch, yaw [rad] with R = Rz(yaw) Ry(pitch) Rx(roll); twist = TCP velocity and omega
in the base frame (the thesis' S-dot); accel = TCP acceleration and omega-dot.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np

from .kernels import layout as L

N_CHAINS = 6
M = TypeVar("M", bound="RobotModel")


@dataclass(frozen=True)
class RigidBody:
    """Mass, COM (platform frame, from the TCP) and inertia about the COM (platform axes)."""

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def combine_bodies(bodies: list[RigidBody], name: str) -> RigidBody:
    """Composite rigid body (parallel-axis theorem)."""
    m = sum(b.mass for b in bodies)
    if m <= 0.0:
        return RigidBody(name, 0.0, np.zeros(3), np.zeros((3, 3)))
    com = sum(b.mass * b.com for b in bodies) / m
    inertia = np.zeros((3, 3))
    for b in bodies:
        d = b.com - com
        inertia += b.inertia + b.mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return RigidBody(name, m, com, inertia)


@dataclass(frozen=True)
class RobotModel:
    """Constant model of a 6-PUS Hexaglide; per-chain arrays have shape (6,) or (6, 3)."""

    name: str
    a: np.ndarray              # (6,3) A_i, slider position at lambda = 0, base frame
    b_body: np.ndarray         # (6,3) b'_i = C B_i in the platform frame
    u: np.ndarray              # (6,3) rail unit vectors u_i
    leg_length: np.ndarray     # (6,) l_i
    branch: np.ndarray         # (6,) h_i = +-1 (eq. 2.8)
    home_pose: np.ndarray      # (6,)
    home_leg_dir: np.ndarray   # (6,3) n_i at home (base frame = platform frame at home)
    rail_frame: np.ndarray     # (6,3,3) rows: u_i, e_y, e_z (rail axes for reactions)
    carriage_offset: np.ndarray  # (6,3) carriage reference from the U-joint centre, base frame
    lam_min: np.ndarray
    lam_max: np.ndarray
    slider_margin: float
    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray
    ujoint_max_angle: float    # [rad]
    platform_joint_max_angle: float
    min_leg_distance: float
    max_jacobian_condition: float
    gravity: np.ndarray        # (3,)
    slider_mass: np.ndarray    # (6,)
    leg_mass: np.ndarray       # (6,)
    leg_inertia_perp: np.ndarray   # (6,) about the COM, perpendicular to the leg
    leg_inertia_axial: np.ndarray  # (6,)
    leg_com_fraction: np.ndarray   # (6,)
    platform: RigidBody        # platform alone (Table 4-3)
    payload: RigidBody         # composite payload above the balance (Table 4-5)
    payload_bodies: tuple = ()
    mass_set: str = ""
    source: str = ""
    extra: dict = field(default_factory=dict)

    n: int = N_CHAINS
    moving_body: RigidBody = field(init=False, repr=False, compare=False)  # platform + payload, what the legs carry
    chain_table: np.ndarray = field(init=False, repr=False, compare=False)  # (6, NCHAIN) for the kernels
    const_table: np.ndarray = field(init=False, repr=False, compare=False)  # (NCONST,) for the kernels

    def __post_init__(self) -> None:
        body = combine_bodies([self.platform, self.payload], "platform+payload")
        object.__setattr__(self, "moving_body", body)
        object.__setattr__(self, "chain_table", _chain_table(self))
        object.__setattr__(self, "const_table", _const_table(self, body))

    @property
    def slider_names(self) -> list[str]:
        return [f"slider_{i + 1}" for i in range(self.n)]

    def without_payload(self: M) -> M:
        return replace(self, payload=RigidBody("none", 0.0, np.zeros(3), np.zeros((3, 3))), payload_bodies=())

    def with_masses(self: M, *, slider_scale: float = 1.0, leg_scale: float = 1.0) -> M:
        """A copy with slider and leg mass/inertia scaled (e.g. 0 to compare with the massless-leg Merlet model)."""
        return replace(self, slider_mass=self.slider_mass * slider_scale, leg_mass=self.leg_mass * leg_scale,
                       leg_inertia_perp=self.leg_inertia_perp * leg_scale,
                       leg_inertia_axial=self.leg_inertia_axial * leg_scale)


def merlet_leg_inertia(model: RobotModel) -> np.ndarray:
    """J_i of eq. 3.1/3.21: leg inertia about its platform-joint end B_i (Table 3-1), by the parallel-axis theorem."""
    d = (1.0 - model.leg_com_fraction) * model.leg_length
    return model.leg_inertia_perp + model.leg_mass * d * d


def _chain_table(m: RobotModel) -> np.ndarray:
    t = np.zeros((N_CHAINS, L.NCHAIN))
    t[:, L.AX:L.AZ + 1] = m.a
    t[:, L.BPX:L.BPZ + 1] = m.b_body
    t[:, L.UX:L.UZ + 1] = m.u
    t[:, L.LEN], t[:, L.LEN2], t[:, L.BRANCH] = m.leg_length, m.leg_length ** 2, m.branch
    t[:, L.LEG_M], t[:, L.LEG_J], t[:, L.LEG_S] = m.leg_mass, m.leg_inertia_perp, m.leg_com_fraction
    t[:, L.MERLET_K] = -3.0 * merlet_leg_inertia(m) / m.leg_length ** 2
    t[:, L.SL_M], t[:, L.G_U] = m.slider_mass, m.u @ m.gravity
    t[:, L.HX:L.HZ + 1] = m.home_leg_dir
    t[:, L.LAM_MIN], t[:, L.LAM_MAX] = m.lam_min, m.lam_max
    t[:, L.RF:L.RF + 9] = np.asarray(m.rail_frame).reshape(N_CHAINS, 9)
    t[:, L.CO:L.CO + 3] = m.carriage_offset
    t[:, L.INV_LEN], t[:, L.INV_LEN2] = 1.0 / m.leg_length, 1.0 / m.leg_length ** 2
    t.setflags(write=False)
    return t


def _body_row(body: RigidBody) -> list[float]:
    I = np.asarray(body.inertia, dtype=float)
    return [float(body.mass), *np.asarray(body.com, dtype=float).tolist(), I[0, 0], I[0, 1], I[0, 2], I[1, 1],
            I[1, 2], I[2, 2]]


def _const_table(m: RobotModel, body: RigidBody) -> np.ndarray:
    t = np.zeros(L.NCONST)
    t[L.GX:L.GZ + 1] = m.gravity
    t[L.BODY:L.BODY + 10] = _body_row(body)
    t[L.PAYLOAD:L.PAYLOAD + 10] = _body_row(m.payload)
    t[L.SLIDER_MARGIN], t[L.UJ_MAX], t[L.PJ_MAX] = m.slider_margin, m.ujoint_max_angle, m.platform_joint_max_angle
    t[L.MIN_LEG_DIST], t[L.MAX_COND] = m.min_leg_distance, m.max_jacobian_condition
    t.setflags(write=False)
    return t
