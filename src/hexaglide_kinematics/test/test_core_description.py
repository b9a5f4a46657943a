"""The generated URDF (hexaglide_kinematics.description): a valid tree rooted at hexaglide_base with the prismatic
slider_1..6, legs and platform; and the TF poses it is driven with close the chain where the kinematics do."""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hexaglide_kinematics import load_robot, names
from hexaglide_kinematics import description as desc
from hexaglide_kinematics import rotations as rot


def _mat(t: desc.Transform) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot.quat_to_matrix(t.rotation)
    T[:3, 3] = t.translation
    return T


def _world(transforms: list[desc.Transform], root: str = names.BASE_FRAME) -> dict[str, np.ndarray]:
    by_child = {t.child: t for t in transforms}
    out = {root: np.eye(4)}

    def get(f: str) -> np.ndarray:
        if f not in out:
            t = by_child[f]
            out[f] = get(t.parent) @ _mat(t)
        return out[f]
    for f in by_child:
        get(f)
    return out


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def test_urdf_is_a_tree_with_the_expected_links_and_joints(robot):
    root = ET.fromstring(desc.urdf(robot, max_force=800.0))
    links = [e.get("name") for e in root.findall("link")]
    assert links[0] == names.BASE_FRAME and set(links) == set(desc.frames(robot))
    joints = {e.get("name"): e for e in root.findall("joint")}
    children = [j.find("child").get("link") for j in joints.values()]
    assert len(children) == len(set(children)) == len(links) - 1          # one parent per link: a tree
    assert names.BASE_FRAME not in children
    for i, s in enumerate(names.SLIDER_NAMES):
        j = joints[s]
        assert j.get("type") == "prismatic"
        assert j.find("parent").get("link") == desc.RAIL.format(i + 1)
        lim = j.find("limit")
        assert float(lim.get("lower")) == robot.lam_min[i] and float(lim.get("upper")) == robot.lam_max[i]
        assert float(lim.get("effort")) == 800.0 and float(lim.get("velocity")) == robot.v_max[i]
        assert joints[f"leg_{i + 1}"].get("type") == "floating"
    assert joints[desc.PLATFORM_JOINT].get("type") == "floating"
    masses = [float(m.get("value")) for m in root.iter("mass")]
    total = robot.slider_mass.sum() + robot.leg_mass.sum() + robot.platform.mass + robot.payload.mass
    assert sum(masses) == pytest.approx(total)


def test_static_transforms_equal_the_fixed_joints_of_the_urdf(robot):
    root = ET.fromstring(desc.urdf(robot))
    fixed = {j.find("child").get("link"): j for j in root.findall("joint") if j.get("type") == "fixed"}
    st = desc.static_transforms(robot)
    assert {t.child for t in st} == set(fixed)
    for t in st:
        o = fixed[t.child].find("origin")
        np.testing.assert_allclose([float(v) for v in o.get("xyz").split()], t.translation, atol=1e-8)
        R = rot.rpy_to_matrix(np.array([float(v) for v in o.get("rpy").split()]))
        np.testing.assert_allclose(R, rot.quat_to_matrix(t.rotation), atol=1e-8)


def test_moving_transforms_close_the_chain_at_the_platform_joints(robot):
    rng = np.random.default_rng(4)
    for _ in range(20):
        pose = robot.home_pose + rng.uniform(-1, 1, 6) * np.array([0.2, 0.1, 0.05, 0.1, 0.1, 0.15])
        if not robot.check(pose).ok:
            continue
        lam = robot.ik(pose)
        tf = desc.static_transforms(robot) + desc.moving_transforms(robot, lam, pose)
        pairs = {(t.parent, t.child) for t in tf}
        root = ET.fromstring(desc.urdf(robot))
        urdf_pairs = {(j.find("parent").get("link"), j.find("child").get("link")) for j in root.findall("joint")}
        assert pairs == urdf_pairs                      # TF drives exactly the URDF's joints
        W = _world(tf)
        np.testing.assert_allclose(W[names.PLATFORM_FRAME][:3, 3], pose[:3], atol=1e-12)
        R = rot.rpy_to_matrix(pose[3:])
        B = pose[:3] + robot.b_body @ R.T
        for i in range(robot.n):
            leg = W[desc.LEG.format(i + 1)]
            tip = leg[:3, 3] + robot.leg_length[i] * leg[:3, 2]     # leg z axis, one leg length from A_i0
            np.testing.assert_allclose(tip, B[i], atol=1e-9)
            np.testing.assert_allclose(W[desc.SLIDER.format(i + 1)][:3, 3], robot.a[i] + lam[i] * robot.u[i],
                                       atol=1e-12)


def test_prefix_applies_to_every_frame(robot):
    tf = desc.static_transforms(robot, "rig2/") + desc.moving_transforms(robot, np.zeros(6), robot.home_pose,
                                                                         "rig2/")
    assert all(t.parent.startswith("rig2/") and t.child.startswith("rig2/") for t in tf)
    ref = desc.pose_transform(robot.home_pose, names.PLATFORM_REFERENCE_FRAME, "rig2/")
    assert (ref.parent, ref.child) == ("rig2/hexaglide_base", "rig2/hexaglide_platform_reference")


def test_cli_writes_the_urdf_and_rejects_a_bad_config(tmp_path, capsys):
    out = tmp_path / "h.urdf"
    assert desc.main(["-o", str(out)]) == 0
    assert ET.parse(out).getroot().tag == "robot"
    assert desc.main(["--config", str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hexaglide_urdf: ") and err.count("\n") == 1


def test_tcp_wrench_in_base_from_either_frame(robot):
    from hexaglide_kinematics.wrench_frames import tcp_wrench_in_base

    pose = robot.home_pose + np.array([0.1, -0.05, 0.02, 0.05, -0.04, 0.1])
    acc = np.array([0.3, -0.2, 0.5, 0.1, 0.2, -0.1])
    w_base = robot.balance_wrench(pose, np.zeros(6), acc, frame="base")          # about the TCP, base axes
    w_plat = robot.balance_wrench(pose, np.zeros(6), acc, frame="platform")      # about the TCP, platform axes
    np.testing.assert_allclose(tcp_wrench_in_base("hexaglide_platform", w_plat, pose), w_base, atol=1e-9)
    about_origin = np.concatenate([w_base[:3], w_base[3:] + np.cross(pose[:3], w_base[:3])])
    np.testing.assert_allclose(tcp_wrench_in_base("hexaglide_base", about_origin, pose), w_base, atol=1e-9)
    with pytest.raises(ValueError, match="world"):
        tcp_wrench_in_base("world", w_base, pose)
