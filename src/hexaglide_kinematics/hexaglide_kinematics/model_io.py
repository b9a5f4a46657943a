"""Loading and validating the robot model from YAML (config/hexaglide.yaml): the only way a RobotModel is built.

Errors are ConfigError naming the key, e.g. ``hexaglide.yaml: masses.legs.mass[2]: expected a number >= 0.0``.
A file may name a ``base:`` file it overrides (config/hexaglide_rough.yaml). The derived geometry (leg lengths,
branches of eq. 2.8, home leg directions, rail frames) is computed here so that lambda = 0 at the home pose.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .configio import ConfigError, Section, deep_merge, load_yaml
from .model import N_CHAINS, RigidBody, RobotModel, combine_bodies

M = TypeVar("M", bound=RobotModel)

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


def load_model(path: str | os.PathLike | None = None, *, payload: bool = True, cls: type[M] = RobotModel) -> M:
    """Load and validate a robot model (default: the repository's ``config/hexaglide.yaml``) as ``cls``.

    ``payload=False`` leaves the Table 4-5 payload out. The home-pose limit check is the facade's (robot.py).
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

    return cls(
        name=root.string("name", "hexaglide"), a=a, b_body=b_body, u=u, leg_length=leg_length, branch=branch,
        home_pose=np.concatenate([tcp, np.zeros(3)]), home_leg_dir=home_dir, rail_frame=rail_frame,
        carriage_offset=carriage_base, lam_min=lam_min, lam_max=lam_max, slider_margin=margin,
        v_max=v_max, a_max=a_max, j_max=j_max, ujoint_max_angle=float(uj), platform_joint_max_angle=float(pj),
        min_leg_distance=min_leg, max_jacobian_condition=max_cond, gravity=g, slider_mass=slider_mass,
        leg_mass=leg_mass, leg_inertia_perp=leg_I[:, 0].copy(), leg_inertia_axial=leg_I[:, 2].copy(),
        leg_com_fraction=com_frac, platform=plat_body, payload=payload_body, payload_bodies=bodies,
        mass_set=root.string("mass_set", ""), source=str(resolved),
    )
