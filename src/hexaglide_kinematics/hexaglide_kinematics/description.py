"""The Hexaglide's robot description (URDF) generated from the robot model, and the link poses TF carries.

A 6-PUS parallel robot is a closed chain; URDF is a tree. The description is therefore the usual open chains plus a
platform driven by TF (docs/ros_interfaces.md, "Frames"):

    hexaglide_base
    ├── hexaglide_rail_i          fixed: origin A_i, axes of the rail (x along u_i)            (i = 1..6)
    │   └── hexaglide_slider_i    prismatic joint ``slider_i`` along the rail, lambda_i [m]
    │       └── hexaglide_leg_i   floating: origin at the U-joint centre, z along the leg to B_i
    └── hexaglide_platform        floating: the TCP pose (thesis C-x'y'z'), FK of the measured sliders
        └── hexaglide_payload_*   fixed: the payload bodies (config masses.payload) at their COM

Every movable joint is a TF transform between exactly the parent and child the URDF names (what
robot_state_publisher would send), so RViz and Foxglove place every link from /tf, and the fixed joints are the
/tf_static transforms. Geometry (rails, carriages, legs, platform struts, payload shapes) and inertials come from
the same model the kinematics use, so the picture is the model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable
from xml.sax.saxutils import quoteattr

import numpy as np

from . import names
from . import rotations as rot
from .configio import ConfigError, load_yaml
from .model import RobotModel

RAIL, SLIDER, LEG = "hexaglide_rail_{}", "hexaglide_slider_{}", "hexaglide_leg_{}"
PAYLOAD = "hexaglide_payload_{}"
PLATFORM_JOINT = "hexaglide_platform_joint"
LEG_JOINT = "leg_{}"
LEG_RADIUS = 0.015                     # [m] the legs are ~30 mm bars (hexaglide.yaml limits.min_leg_distance)
CARRIAGE = (0.12, 0.08, 0.05)          # [m] carriage box drawn at the guide reference point
RAIL_SECTION = (0.05, 0.04)            # [m] width, height of the rail profile
COLORS = {"rail": (0.55, 0.55, 0.55, 1.0), "slider": (0.10, 0.40, 0.90, 1.0), "leg": (0.90, 0.60, 0.10, 1.0),
          "platform": (0.20, 0.70, 0.30, 1.0), "payload": (0.80, 0.80, 0.90, 1.0), "joint": (0.15, 0.15, 0.15, 1.0)}


@dataclass(frozen=True)
class Transform:
    """parent -> child: the child's origin and orientation (quaternion x, y, z, w) in the parent frame."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


def _frame(R: np.ndarray, p: np.ndarray, parent: str, child: str) -> Transform:
    return Transform(parent, child, np.asarray(p, dtype=float), rot.matrix_to_quat(np.asarray(R, dtype=float)))


def _rail_rotation(robot: RobotModel, i: int) -> np.ndarray:
    """Columns: the rail's x (u_i), y and z axes in the base frame (model.rail_frame holds them as rows)."""
    return np.asarray(robot.rail_frame[i], dtype=float).T


def _z_to(n: np.ndarray) -> np.ndarray:
    """The shortest rotations taking e_z to the unit vectors n (..., 3) (a leg has no meaningful twist about its
    axis): Rodrigues about e_z x n, R = I + K + K^2 / (1 + c) with c = n_z; the half turn about x for n = -e_z."""
    n = np.asarray(n, dtype=float)
    K = rot.skew(np.stack((-n[..., 1], n[..., 0], np.zeros_like(n[..., 0])), axis=-1))
    c = n[..., 2][..., None, None]
    flipped = c < -1.0 + 1e-12
    R = np.eye(3) + K + (K @ K) / np.where(flipped, 1.0, 1.0 + c)
    return np.where(flipped, np.diag([1.0, -1.0, -1.0]), R)


# ---------------------------------------------------------------------------------------------------------------
# transforms
# ---------------------------------------------------------------------------------------------------------------
def static_transforms(robot: RobotModel, prefix: str = "") -> list[Transform]:
    """The fixed joints: base -> each rail, platform -> each payload body (what /tf_static carries)."""
    base, platform = prefix + names.BASE_FRAME, prefix + names.PLATFORM_FRAME
    out = [_frame(_rail_rotation(robot, i), robot.a[i], base, prefix + RAIL.format(i + 1)) for i in range(robot.n)]
    for body in _payload_names(robot):
        com = next(b.com for b in robot.payload_bodies if b.name == body)
        out.append(_frame(np.eye(3), com, platform, prefix + PAYLOAD.format(body)))
    return out


def moving_transforms(robot: RobotModel, lam: np.ndarray, pose: np.ndarray, prefix: str = "") -> list[Transform]:
    """The movable joints at slider positions ``lam`` and TCP pose ``pose`` (the FK of ``lam``): rail -> slider
    (lambda along the rail), slider -> leg (z from the U-joint centre A_i0 to the platform joint B_i), base ->
    platform. The legs follow from both, so they close the chain exactly where the FK does."""
    lam = np.asarray(lam, dtype=float)
    pose = np.asarray(pose, dtype=float)
    R = rot.rpy_to_matrix(pose[3:6])
    B = pose[:3] + robot.b_body @ R.T
    d = B - (robot.a + lam[:, None] * robot.u)                       # U-joint centre A_i0 -> platform joint B_i
    legs = np.asarray(robot.rail_frame, dtype=float) @ _z_to(d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None])
    q = rot.matrix_to_quat(np.concatenate((legs, R[None]), axis=0))   # one batch: legs in their slider, platform
    out = []
    for i in range(robot.n):
        slider = prefix + SLIDER.format(i + 1)
        out.append(Transform(prefix + RAIL.format(i + 1), slider, np.array([lam[i], 0.0, 0.0]),
                             np.array([0.0, 0.0, 0.0, 1.0])))
        out.append(Transform(slider, prefix + LEG.format(i + 1), np.zeros(3), q[i]))
    out.append(Transform(prefix + names.BASE_FRAME, prefix + names.PLATFORM_FRAME, pose[:3].copy(), q[-1]))
    return out


def pose_transform(pose: np.ndarray, child: str, prefix: str = "") -> Transform:
    """base -> ``child`` at a TCP pose (e.g. the commanded pose as ``hexaglide_platform_reference``)."""
    pose = np.asarray(pose, dtype=float)
    return _frame(rot.rpy_to_matrix(pose[3:6]), pose[:3], prefix + names.BASE_FRAME, prefix + child)


def frames(robot: RobotModel) -> list[str]:
    """Every link of the description (TF frame names without a prefix), base first."""
    out = [names.BASE_FRAME]
    for i in range(robot.n):
        out += [RAIL.format(i + 1), SLIDER.format(i + 1), LEG.format(i + 1)]
    return out + [names.PLATFORM_FRAME] + [PAYLOAD.format(b) for b in _payload_names(robot)]


# ---------------------------------------------------------------------------------------------------------------
# URDF
# ---------------------------------------------------------------------------------------------------------------
def _payload_names(robot: RobotModel) -> list[str]:
    return [b.name for b in (robot.payload_bodies or ()) if b.mass > 0.0]


def _payload_shapes(robot: RobotModel) -> dict[str, dict]:
    """masses.payload entries of the robot's config file by name (shape, radius, length, axis)."""
    try:
        data, _ = load_yaml(robot.source) if robot.source and Path(robot.source).is_file() else ({}, None)
    except ConfigError:
        return {}
    entries = ((data.get("masses") or {}).get("payload") or []) if isinstance(data, dict) else []
    return {str(e.get("name")): e for e in entries if isinstance(e, dict)}


def _f(x: float) -> str:
    return f"{float(x):.9g}"


def _vec(v: Iterable[float]) -> str:
    return " ".join(_f(x) for x in v)


def _origin(xyz=(0.0, 0.0, 0.0), R: np.ndarray | None = None) -> str:
    rpy = (0.0, 0.0, 0.0) if R is None else rot.matrix_to_rpy(np.asarray(R, dtype=float))
    return f'<origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>'


def _visual(geometry: str, material: str, xyz=(0.0, 0.0, 0.0), R: np.ndarray | None = None) -> str:
    return (f"<visual>{_origin(xyz, R)}<geometry>{geometry}</geometry>"
            f'<material name="hexaglide_{material}"/></visual>')


def _inertial(mass: float, inertia: np.ndarray, com=(0.0, 0.0, 0.0)) -> str:
    if mass <= 0.0:
        return ""
    I = np.asarray(inertia, dtype=float)
    return (f"<inertial>{_origin(com)}<mass value=\"{_f(mass)}\"/>"
            f'<inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" iyy="{_f(I[1, 1])}" '
            f'iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/></inertial>')


def _box(size) -> str:
    return f'<box size="{_vec(size)}"/>'


def _cylinder(radius: float, length: float) -> str:
    return f'<cylinder radius="{_f(radius)}" length="{_f(length)}"/>'


def _sphere(radius: float) -> str:
    return f'<sphere radius="{_f(radius)}"/>'


def _link(name: str, *parts: str) -> str:
    return f"  <link name={quoteattr(name)}>{''.join(parts)}</link>"


def _joint(name: str, kind: str, parent: str, child: str, origin: str = "", extra: str = "") -> str:
    return (f"  <joint name={quoteattr(name)} type=\"{kind}\"><parent link={quoteattr(parent)}/>"
            f"<child link={quoteattr(child)}/>{origin}{extra}</joint>")


def _strut(p: np.ndarray, q: np.ndarray, radius: float, material: str) -> str:
    """A cylinder from p to q (in the link frame)."""
    d = np.asarray(q, dtype=float) - np.asarray(p, dtype=float)
    length = float(np.linalg.norm(d))
    return _visual(_cylinder(radius, max(length, 1e-6)), material, 0.5 * (p + q), _z_to(d / max(length, 1e-12)))


def urdf(robot: RobotModel, max_force: float | Iterable[float] = 0.0) -> str:
    """The URDF text of ``robot`` (link names without a frame prefix, as robot_state_publisher expects).

    ``max_force`` [N] fills the prismatic joints' effort limits (the drives' force clamp; 0 = not stated).
    """
    n = robot.n
    force = np.broadcast_to(np.asarray(max_force, dtype=float), (n,))
    base, platform = names.BASE_FRAME, names.PLATFORM_FRAME
    L = ['<?xml version="1.0"?>',
         f"<!-- generated by hexaglide_kinematics.description from {Path(robot.source).name or 'the robot model'}: "
         "edit config/hexaglide.yaml, not this text -->",
         f"<robot name={quoteattr(robot.name or 'hexaglide')}>"]
    for key, (r, g, b, a) in COLORS.items():
        L.append(f'  <material name="hexaglide_{key}"><color rgba="{_vec((r, g, b, a))}"/></material>')
    L.append(_link(base))
    width, height = RAIL_SECTION
    for i in range(n):
        k = i + 1
        lo, hi = float(robot.lam_min[i]), float(robot.lam_max[i])
        off = np.asarray(robot.rail_frame[i], dtype=float) @ np.asarray(robot.carriage_offset[i], dtype=float)
        rail_z = off[2] - 0.5 * CARRIAGE[2] - 0.5 * height
        L.append(_link(RAIL.format(k), _visual(_box((hi - lo + CARRIAGE[0], width, height)), "rail",
                                               (0.5 * (lo + hi), 0.0, rail_z))))
        L.append(_joint(f"rail_{k}_mount", "fixed", base, RAIL.format(k),
                        _origin(robot.a[i], _rail_rotation(robot, i))))
        slider_visuals = _visual(_box(CARRIAGE), "slider", off) + _visual(_sphere(1.5 * LEG_RADIUS), "joint")
        L.append(_link(SLIDER.format(k), slider_visuals,
                       _inertial(float(robot.slider_mass[i]), np.zeros((3, 3)), off)))
        L.append(_joint(names.SLIDER_NAMES[i], "prismatic", RAIL.format(k), SLIDER.format(k), _origin(),
                        f'<axis xyz="1 0 0"/><limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(force[i])}" '
                        f'velocity="{_f(robot.v_max[i])}"/>'))
        ell = float(robot.leg_length[i])
        c = float(robot.leg_com_fraction[i]) * ell
        I_leg = np.diag([robot.leg_inertia_perp[i], robot.leg_inertia_perp[i], robot.leg_inertia_axial[i]])
        L.append(_link(LEG.format(k), _visual(_cylinder(LEG_RADIUS, ell), "leg", (0.0, 0.0, 0.5 * ell)),
                       _inertial(float(robot.leg_mass[i]), I_leg, (0.0, 0.0, c))))
        L.append(_joint(LEG_JOINT.format(k), "floating", SLIDER.format(k), LEG.format(k), _origin()))
    # platform: struts from the centroid of the platform joints B'_i to each of them, the joints, the balance
    b = np.asarray(robot.b_body, dtype=float)
    centre = b.mean(axis=0)
    parts = [_strut(centre, b[i], 0.02, "platform") for i in range(n)]
    parts += [_visual(_sphere(1.5 * LEG_RADIUS), "joint", b[i]) for i in range(n)]
    parts += [_strut(centre, np.zeros(3), 0.025, "platform"), _visual(_box((0.08, 0.08, 0.04)), "joint")]
    pb = robot.platform
    parts.append(_inertial(float(pb.mass), pb.inertia, pb.com))
    L.append(_link(platform, *parts))
    L.append(_joint(PLATFORM_JOINT, "floating", base, platform, _origin()))
    shapes = _payload_shapes(robot)
    for body in (bb for bb in robot.payload_bodies or () if bb.mass > 0.0):
        spec = shapes.get(body.name, {})
        shape, axis = spec.get("shape"), str(spec.get("axis", "z"))
        R_axis = {"x": rot.rpy_to_matrix(np.array([0.0, math.pi / 2, 0.0])),
                  "y": rot.rpy_to_matrix(np.array([-math.pi / 2, 0.0, 0.0]))}.get(axis, np.eye(3))
        if shape == "cylinder":
            geom = _visual(_cylinder(float(spec["radius"]), float(spec["length"])), "payload", R=R_axis)
        elif shape == "disk":
            geom = _visual(_cylinder(float(spec["radius"]), 0.01), "payload", R=R_axis)
        else:       # the uniform box with the body's principal inertia (a^2 = 6 (Iy + Iz - Ix) / m, ...)
            I = np.diag(np.asarray(body.inertia, dtype=float))
            dims = [math.sqrt(max(6.0 * (I[(j + 1) % 3] + I[(j + 2) % 3] - I[j]) / body.mass, 1e-4)) for j in range(3)]
            geom = _visual(_box(dims), "payload")
        L.append(_link(PAYLOAD.format(body.name), geom, _inertial(float(body.mass), body.inertia)))
        L.append(_joint(f"payload_{body.name}_mount", "fixed", platform, PAYLOAD.format(body.name),
                        _origin(body.com)))
    L.append("</robot>")
    return "\n".join(L) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``hexaglide_urdf``: print (or write) the URDF of a robot config."""
    import argparse
    import sys

    from .robot import load_robot

    ap = argparse.ArgumentParser(prog="hexaglide_urdf", description="The Hexaglide's URDF generated from the robot "
                                 "config (open chains; the platform and legs are driven by TF, docs/ros_interfaces.md).")
    ap.add_argument("--config", default="", help="robot config (default: config/hexaglide.yaml)")
    ap.add_argument("--max-force", type=float, default=0.0, help="effort limit of the prismatic joints [N]")
    ap.add_argument("-o", "--output", default="", help="write to this file instead of stdout")
    a = ap.parse_args(argv)
    try:
        text = urdf(load_robot(a.config or None), a.max_force)
        if a.output:
            Path(a.output).write_text(text, encoding="utf-8")
        else:
            sys.stdout.write(text)
    except (ConfigError, OSError) as exc:
        print(f"hexaglide_urdf: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
