"""Hexaglide robot model: constant parameters loaded from YAML plus the kinematics/dynamics algorithms.

Like Pinocchio, the model is constant data; every algorithm is a vectorized function of arrays with leading batch
dimensions ``(..., 6)``. Pose = x, y, z [m], roll, pitch, yaw [rad] (R = Rz Ry Rx); twist = TCP linear velocity and
base-frame angular velocity omega (the thesis' S-dot); accel = TCP linear acceleration and omega-dot.
"""
from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import dynamics as _dyn
from . import kinematics as _kin
from . import limits as _lim
from .configio import ConfigError, Section, deep_merge, load_yaml

N_CHAINS = 6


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
    """Constant model of a 6-PUS Hexaglide (thesis Table 2-1 notation)."""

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

    # ------------------------------------------------------------------ derived
    @functools.cached_property
    def moving_body(self) -> RigidBody:
        """Platform + payload, the rigid body the legs carry."""
        return combine_bodies([self.platform, self.payload], "platform+payload")

    # Constants in the layouts the kernels use (see kernels.py): SoA arrays of shape (6,) and per-chain floats.
    @functools.cached_property
    def chain_const(self) -> tuple:
        return (self.a[:, 0], self.a[:, 1], self.a[:, 2], self.b_body[:, 0], self.b_body[:, 1], self.b_body[:, 2],
                self.u[:, 0], self.u[:, 1], self.u[:, 2], self.leg_length, self.branch)

    @functools.cached_property
    def chain_const_scalar(self) -> list[tuple]:
        return [tuple(float(x[i]) for x in self.chain_const) for i in range(self.n)]

    @functools.cached_property
    def leg_const(self) -> tuple:
        return (self.leg_mass, self.leg_inertia_perp, self.leg_com_fraction, self.leg_length ** 2)

    @functools.cached_property
    def leg_const_scalar(self) -> list[tuple]:
        return [tuple(float(x[i]) for x in self.leg_const) for i in range(self.n)]

    @staticmethod
    def _body_tuple(body: RigidBody) -> tuple:
        I = body.inertia
        return (float(body.mass), *(float(c) for c in body.com), float(I[0, 0]), float(I[0, 1]), float(I[0, 2]),
                float(I[1, 1]), float(I[1, 2]), float(I[2, 2]))

    @functools.cached_property
    def moving_body_tuple(self) -> tuple:
        return self._body_tuple(self.moving_body)

    @functools.cached_property
    def payload_tuple(self) -> tuple:
        return self._body_tuple(self.payload)

    @functools.cached_property
    def gravity_tuple(self) -> tuple:
        return tuple(float(x) for x in self.gravity)

    @functools.cached_property
    def gravity_along_rail(self) -> np.ndarray:
        return self.u @ self.gravity

    @functools.cached_property
    def gravity_along_rail_list(self) -> list[float]:
        return [float(x) for x in self.gravity_along_rail]

    @functools.cached_property
    def slider_mass_list(self) -> list[float]:
        return [float(x) for x in self.slider_mass]

    @property
    def slider_names(self) -> list[str]:
        return [f"slider_{i + 1}" for i in range(self.n)]

    def without_payload(self) -> "RobotModel":
        return replace(self, payload=RigidBody("none", 0.0, np.zeros(3), np.zeros((3, 3))), payload_bodies=())

    def with_masses(self, *, slider_scale: float = 1.0, leg_scale: float = 1.0) -> "RobotModel":
        """A copy with slider and leg mass/inertia scaled (e.g. 0 to compare with the massless-leg Merlet model)."""
        return replace(self, slider_mass=self.slider_mass * slider_scale, leg_mass=self.leg_mass * leg_scale,
                       leg_inertia_perp=self.leg_inertia_perp * leg_scale,
                       leg_inertia_axial=self.leg_inertia_axial * leg_scale)

    # ------------------------------------------------------------------ kinematics
    def ik(self, pose: np.ndarray) -> np.ndarray:
        """Slider positions lambda (..., 6) [m] of a pose (eq. 2.4-2.8); NaN where a leg cannot reach."""
        return _kin.ik(self, pose)

    def jacobian_inv(self, pose: np.ndarray) -> np.ndarray:
        """Inverse Jacobian J^-1 = J_q^-1 J_p^-1 (eq. 2.13-2.17): lamd = J^-1 @ twist, shape (..., 6, 6)."""
        return _kin.jacobian_inv(self, pose)

    def ik_velocity(self, pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """Slider velocities (eq. 2.18)."""
        return _kin.slider_velocity(self, pose, twist)

    def ik_acceleration(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """Slider accelerations lamdd = J^-1 S-dd + d(J^-1)/dt S-d (eq. 2.19)."""
        return _kin.slider_rates(self, pose, twist, accel)[2]

    def slider_state(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> tuple:
        """(lambda, lambda-dot, lambda-ddot) in one pass (eq. 2.8, 2.18, 2.19)."""
        return _kin.slider_rates(self, pose, twist, accel)

    def twist_from_sliders(self, pose: np.ndarray, lamd: np.ndarray) -> np.ndarray:
        """Platform twist S-d = J lamd."""
        return np.linalg.solve(self.jacobian_inv(pose), np.asarray(lamd, dtype=float)[..., None])[..., 0]

    def accel_from_sliders(self, pose: np.ndarray, twist: np.ndarray, lamdd: np.ndarray) -> np.ndarray:
        """Platform acceleration S-dd = J (lamdd - d(J^-1)/dt S-d)."""
        bias = self.ik_acceleration(pose, twist, np.zeros_like(np.asarray(twist, dtype=float)))
        return np.linalg.solve(self.jacobian_inv(pose),
                               (np.asarray(lamdd, dtype=float) - bias)[..., None])[..., 0]

    def fk_solve(self, lam: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
                 max_iter: int = 30) -> "_kin.FKResult":
        """Forward kinematics by Newton-Raphson on the IK residual (warm start from ``guess``, default home)."""
        return _kin.fk_solve(self, lam, guess, tol=tol, max_iter=max_iter)

    def fk(self, lam: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
           max_iter: int = 30) -> np.ndarray:
        """Pose from slider positions; raises :class:`FKError` where Newton does not converge."""
        res = self.fk_solve(lam, guess, tol=tol, max_iter=max_iter)
        if not np.all(res.converged):
            bad = int(np.size(res.converged) - np.count_nonzero(res.converged))
            raise _kin.FKError(f"forward kinematics did not converge for {bad} of {np.size(res.converged)} "
                               f"slider vectors (max residual {np.nanmax(res.residual):.3e} m)", res)
        return res.pose

    # ------------------------------------------------------------------ limits
    def passive_joint_angles(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(U-joint angle, platform-joint angle) per chain [rad]: leg misalignment from its home direction."""
        return _lim.passive_joint_angles(self, pose)

    def leg_distances(self, pose: np.ndarray) -> np.ndarray:
        """Minimum distance between every pair of leg axes, (..., 15) in pair order of ``limits.LEG_PAIRS``."""
        return _lim.leg_distances(self, pose)

    def jacobian_condition(self, pose: np.ndarray) -> np.ndarray:
        """2-norm condition number of J^-1."""
        return np.linalg.cond(self.jacobian_inv(pose))

    def limit_margins(self, pose: np.ndarray) -> dict[str, np.ndarray]:
        """Vectorized signed margins (>= 0 inside the limits) of every geometric limit."""
        return _lim.limit_margins(self, pose)

    def check(self, pose: np.ndarray) -> "_lim.LimitReport":
        """Which limit a pose violates and by how much (stroke, reach, passive joints, clearance, conditioning)."""
        return _lim.check(self, pose)

    # ------------------------------------------------------------------ dynamics
    def inverse_dynamics(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray, model: str = "full",
                         wrench: np.ndarray | None = None) -> np.ndarray:
        """Actuating forces tau (..., 6) [N] along the rails; ``model`` = "full" or "merlet" (eq. 3.29)."""
        if model == "full":
            return _dyn.tau_full(self, pose, twist, accel, wrench)
        if model == "merlet":
            return _dyn.inverse_dynamics_merlet(self, pose, twist, accel, wrench)
        raise ValueError(f"model: expected 'full' or 'merlet', got {model!r}")

    def inverse_dynamics_detail(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                                wrench: np.ndarray | None = None) -> "_dyn.DynamicsResult":
        """Full model: tau plus slider constraint reactions (4.5-4.6) and U-joint forces."""
        return _dyn.inverse_dynamics_full(self, pose, twist, accel, wrench)

    def forward_dynamics_detail(self, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                                wrench: np.ndarray | None = None,
                                guess: np.ndarray | None = None) -> "_dyn.ForwardResult":
        """Full model forward dynamics in slider coordinates (pose by FK, warm-started from ``guess``)."""
        return _dyn.forward_dynamics(self, lam, lamd, tau, wrench, guess)

    def forward_dynamics(self, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                         wrench: np.ndarray | None = None, guess: np.ndarray | None = None) -> np.ndarray:
        """Slider accelerations lamdd (..., 6) from lambda, lambda-dot, tau and an external TCP wrench."""
        return self.forward_dynamics_detail(lam, lamd, tau, wrench, guess).lamdd

    def mass_matrix_platform(self, pose: np.ndarray, twist: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """tau = A(pose) S-dd + b(pose, twist): returns (A (..., 6, 6), b (..., 6)) of the full model."""
        return _dyn.affine_terms(self, pose, twist)

    def energy(self, pose: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kinetic, potential) energy of the full model [J]."""
        return _dyn.energy(self, pose, twist)

    def balance_wrench(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                       aero_wrench: np.ndarray | None = None, frame: str = "base") -> np.ndarray:
        """Wrench the payload exerts on the platform at the TCP, as a 6-axis balance between them measures it.

        = aerodynamic wrench on the payload - payload inertial and weight wrench. ``frame``: "base" or "platform".
        """
        return _dyn.balance_wrench(self, pose, twist, accel, aero_wrench, frame)


# ---------------------------------------------------------------------- loading

def _load_merged(path: str | os.PathLike, depth: int = 0) -> tuple[dict, Path]:
    data, resolved = load_yaml(path)
    if "base" in data:
        if depth > 4:
            raise ConfigError(f"{resolved.name}: base: include chain too deep")
        base_name = data["base"]
        base_path = resolved.parent / base_name if (resolved.parent / str(base_name)).is_file() else base_name
        base, _ = _load_merged(base_path, depth + 1)
        data = deep_merge(base, {k: v for k, v in data.items() if k != "base"})
    return data, resolved


def _unit_rows(sec: Section, key: str) -> np.ndarray:
    rows = sec.per_item(key, N_CHAINS)
    out = np.array([Section({f"{key}[{i}]": r}, sec.where, sec.prefix).vector(f"{key}[{i}]", 3)
                    for i, r in enumerate(rows)])
    for i, r in enumerate(out):
        nrm = np.linalg.norm(r)
        if abs(nrm - 1.0) > 1e-6:
            raise ConfigError(f"{sec.where}: {sec.key(key)}[{i}]: expected a unit vector (|u| = 1 +- 1e-6), "
                              f"got |u| = {nrm:.6g}")
    return out


def _inertia(sec: Section, key: str) -> np.ndarray:
    raw = sec.raw(key)
    if isinstance(raw, (list, tuple)) and len(raw) == 3 and all(isinstance(x, (int, float)) for x in raw):
        mat = np.diag(sec.vector(key, 3))
    else:
        mat = np.array(sec.matrix(key, 3, 3))
    if not np.allclose(mat, mat.T, atol=1e-12):
        raise ConfigError(f"{sec.where}: {sec.key(key)}: expected a symmetric inertia matrix, got {mat.tolist()}")
    eig = np.linalg.eigvalsh(mat)
    if np.any(eig <= 0.0):
        raise ConfigError(f"{sec.where}: {sec.key(key)}: expected a positive definite inertia matrix, "
                          f"got eigenvalues {eig.tolist()}")
    e = np.sort(eig)
    if e[0] + e[1] < e[2] * (1 - 1e-9):
        raise ConfigError(f"{sec.where}: {sec.key(key)}: expected principal moments satisfying the triangle "
                          f"inequality, got {e.tolist()}")
    return mat


_AXES = {"x": 0, "y": 1, "z": 2}


def _payload_body(sec: Section) -> RigidBody:
    name = sec.string("name")
    shape = sec.string("shape", choices=("cylinder", "disk", "point", "custom"))
    m = sec.number("mass", min=0.0)
    center = np.array(sec.vector("center", 3))
    if shape == "custom":
        inertia = _inertia(sec, "inertia_com")
    elif shape == "point":
        inertia = np.zeros((3, 3))
    else:
        ax = _AXES[sec.string("axis", choices=tuple(_AXES))]
        r = sec.number("radius", min=0.0, min_exclusive=True)
        if shape == "cylinder":
            h = sec.number("length", min=0.0, min_exclusive=True)
            along, across = 0.5 * m * r * r, m * (3 * r * r + h * h) / 12.0
        else:
            along, across = 0.5 * m * r * r, 0.25 * m * r * r
        diag = np.full(3, across)
        diag[ax] = along
        inertia = np.diag(diag)
    return RigidBody(name, m, center, inertia)


def load_robot(path: str | os.PathLike | None = None, *, payload: bool = True) -> RobotModel:
    """Load and validate a robot model (default: the repository's ``config/hexaglide.yaml``).

    Errors name the offending key, e.g. ``hexaglide.yaml: masses.legs.mass[2]: expected a number >= 0.0``.
    """
    data, resolved = _load_merged(path if path is not None else "hexaglide.yaml")
    where = resolved.name
    root = Section(data, where)
    geo = root.section("geometry")
    a = np.array(geo.matrix("A", N_CHAINS, 3))
    B_home = np.array(geo.matrix("B", N_CHAINS, 3))
    tcp = np.array(geo.vector("tcp_home", 3))
    u = _unit_rows(geo, "rail_directions")
    carriage = np.array(geo.vector("carriage_reference_offset", 3, default=[0.0, 0.0, 0.0]))

    lim = root.section("limits")

    def per_chain(key: str, **kw: Any) -> np.ndarray:
        raw = lim.raw(key)
        if isinstance(raw, (int, float)) and not isinstance(raw, bool):
            return np.full(N_CHAINS, lim.number(key, **kw))
        vals = np.array(lim.vector(key, N_CHAINS))
        for i, v in enumerate(vals):
            if "min" in kw and kw["min"] is not None and v <= kw["min"]:
                raise ConfigError(f"{where}: {lim.key(key)}[{i}]: expected a number > {kw['min']}, got {v}")
        return vals

    lam_min = per_chain("slider_min")
    lam_max = per_chain("slider_max")
    for i in range(N_CHAINS):
        if not (lam_min[i] < 0.0 < lam_max[i]):
            raise ConfigError(f"{where}: limits.slider_min/slider_max[{i}]: expected min < 0 < max "
                              f"(lambda = 0 is home), got [{lam_min[i]}, {lam_max[i]}]")
    margin = lim.number("slider_margin", 0.0, min=0.0)
    v_max = per_chain("slider_velocity_max", min=0.0, min_exclusive=True)
    a_max = per_chain("slider_acceleration_max", min=0.0, min_exclusive=True)
    j_max = per_chain("slider_jerk_max", min=0.0, min_exclusive=True)
    uj = np.radians(lim.number("ujoint_max_angle_deg", min=0.0, max=90.0, min_exclusive=True))
    pj = np.radians(lim.number("platform_joint_max_angle_deg", min=0.0, max=90.0, min_exclusive=True))
    min_leg = lim.number("min_leg_distance", min=0.0)
    max_cond = lim.number("max_jacobian_condition", min=1.0)

    g = np.array(root.vector("gravity", 3))

    ms = root.section("masses")
    slider_mass = np.array(ms.vector("sliders", N_CHAINS))
    legs = ms.section("legs")
    leg_mass = np.array(legs.vector("mass", N_CHAINS))
    plat = ms.section("platform")
    for key, arr, sec in (("sliders", slider_mass, ms), ("mass", leg_mass, legs)):
        for i, v in enumerate(arr):
            if v < 0.0:
                raise ConfigError(f"{where}: {sec.key(key)}[{i}]: expected a number >= 0.0 (mass), got {v}")
    leg_I = np.array(legs.matrix("inertia_com", N_CHAINS, 3))
    for i, (ix, iy, iz) in enumerate(leg_I):
        if min(ix, iy, iz) < 0.0 or (leg_mass[i] > 0 and min(ix, iy, iz) <= 0.0):
            raise ConfigError(f"{where}: masses.legs.inertia_com[{i}]: expected a positive definite diagonal "
                              f"inertia, got {[ix, iy, iz]}")
        if abs(ix - iy) > 1e-9 * max(ix, 1e-12):
            raise ConfigError(f"{where}: masses.legs.inertia_com[{i}]: expected an axisymmetric leg (Ixx == Iyy; "
                              f"the leg's spin about its axis is a free joint DoF, thesis Fig. 4-6c), got {[ix, iy]}")
        if iz > ix + iy + 1e-12:
            raise ConfigError(f"{where}: masses.legs.inertia_com[{i}]: expected Izz <= Ixx + Iyy, got {[ix, iy, iz]}")
    com_frac = np.array(legs.vector("com_fraction", N_CHAINS, default=[0.5] * N_CHAINS))
    if np.any((com_frac < 0) | (com_frac > 1)):
        raise ConfigError(f"{where}: masses.legs.com_fraction: expected values in [0, 1], got {com_frac.tolist()}")
    plat_body = RigidBody("platform", plat.number("mass", min=0.0, min_exclusive=True),
                          np.array(plat.vector("com_offset_from_tcp", 3)), _inertia(plat, "inertia_com"))
    payload_raw = ms.raw("payload", default=[]) or []
    if not isinstance(payload_raw, list):
        raise ConfigError(f"{where}: masses.payload: expected a list of bodies, got {payload_raw!r}")
    bodies = tuple(_payload_body(Section(b, where, f"masses.payload[{i}]")) for i, b in enumerate(payload_raw))
    payload_body = combine_bodies(list(bodies), "payload") if payload else combine_bodies([], "payload")

    # Derived geometry: b'_i, leg lengths, branches (eq. 2.8 with lambda = 0 at home), home leg directions.
    b_body = B_home - tcp
    d = B_home - a
    dist = np.linalg.norm(d, axis=1)
    du = np.einsum("ij,ij->i", d, u)
    if geo.has("leg_lengths"):
        # Given leg lengths: put the slider where the leg reaches B_i at home (eq. 2.8, the branch that keeps the
        # slider on the same side as A_i) and move the rail origin A_i there, so lambda = 0 at home.
        leg_length = np.array(geo.vector("leg_lengths", N_CHAINS))
        reach = leg_length ** 2 - dist ** 2 + du ** 2
        for i in range(N_CHAINS):
            if reach[i] < 0.0:
                need = float(np.sqrt(max(dist[i] ** 2 - du[i] ** 2, 0.0)))
                raise ConfigError(f"{where}: {geo.key('leg_lengths')}[{i}]: leg {i + 1} cannot reach B_{i + 1} from "
                                  f"its rail: expected a length >= {need:.4f} m, got {leg_length[i]}")
        lam_home = du - np.sign(du) * np.sqrt(reach)
        a = a + lam_home[:, None] * u
        d = B_home - a
        du = np.einsum("ij,ij->i", d, u)
    else:
        leg_length = dist
    branch = np.where(du > 0.0, -1.0, 1.0)
    for i in range(N_CHAINS):
        if leg_length[i] < 1e-6:
            raise ConfigError(f"{where}: geometry.A[{i}]/geometry.B[{i}]: expected distinct points (leg length > 0)")
        if abs(du[i]) < 1e-9 * leg_length[i]:
            raise ConfigError(f"{where}: geometry.B[{i}]: leg {i + 1} is perpendicular to its rail at home "
                              f"(singular, eq. 2.14 n_i.u_i = 0)")
    home_dir = d / leg_length[:, None]
    # Rail frame: x' = u, z' = world z made orthogonal to u (or world y if the rail is vertical), y' = z' x x'.
    rail_frame = np.zeros((N_CHAINS, 3, 3))
    for i in range(N_CHAINS):
        ref = np.array([0.0, 0.0, 1.0]) if abs(u[i, 2]) < 0.9 else np.array([0.0, 1.0, 0.0])
        ez = ref - np.dot(ref, u[i]) * u[i]
        ez /= np.linalg.norm(ez)
        ey = np.cross(ez, u[i])
        rail_frame[i] = np.stack((u[i], ey, ez))
    carriage_base = np.einsum("ikj,k->ij", rail_frame, carriage)   # rail-frame vector -> base frame

    model = RobotModel(
        name=root.string("name", "hexaglide"), a=a, b_body=b_body, u=u, leg_length=leg_length, branch=branch,
        home_pose=np.concatenate([tcp, np.zeros(3)]), home_leg_dir=home_dir, rail_frame=rail_frame,
        carriage_offset=carriage_base, lam_min=lam_min, lam_max=lam_max, slider_margin=margin,
        v_max=v_max, a_max=a_max, j_max=j_max, ujoint_max_angle=float(uj), platform_joint_max_angle=float(pj),
        min_leg_distance=min_leg, max_jacobian_condition=max_cond, gravity=g, slider_mass=slider_mass,
        leg_mass=leg_mass, leg_inertia_perp=leg_I[:, 0].copy(), leg_inertia_axial=leg_I[:, 2].copy(),
        leg_com_fraction=com_frac, platform=plat_body, payload=payload_body, payload_bodies=bodies,
        mass_set=root.string("mass_set", ""), source=str(resolved),
    )
    # Every leg must reach at home (it does by construction) and the home pose must lie inside all limits.
    rep = model.check(model.home_pose)
    if not rep.ok:
        raise ConfigError(f"{where}: the home pose violates the limits: {rep.summary()}")
    return model
