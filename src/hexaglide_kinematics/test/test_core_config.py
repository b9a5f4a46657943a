"""Robot-model config validation: every error names the key and the expected value."""
import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from hexaglide_kinematics import ConfigError, load_robot
from hexaglide_kinematics.configio import find_config

BASE = yaml.safe_load(find_config("hexaglide.yaml").read_text())


def write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "robot.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def mutate(fn):
    data = copy.deepcopy(BASE)
    fn(data)
    return data


@pytest.mark.parametrize("change, message", [
    (lambda d: d["geometry"].pop("A"), r"geometry\.A: missing required key"),
    (lambda d: d["geometry"]["rail_directions"].__setitem__(2, [0.5, 0, 0]),
     r"geometry\.rail_directions\[2\]: expected a unit vector .* got \|u\| = 0\.5"),
    (lambda d: d["masses"]["legs"]["mass"].__setitem__(3, -1.0), r"masses\.legs\.mass\[3\]: expected a number >= 0"),
    (lambda d: d["masses"]["sliders"].__setitem__(0, -2.0), r"masses\.sliders\[0\]: expected a number >= 0"),
    (lambda d: d["masses"]["platform"].__setitem__("inertia_com", [[1, 0, 0], [0, -1, 0], [0, 0, 1]]),
     r"masses\.platform\.inertia_com: expected a positive definite inertia"),
    (lambda d: d["masses"]["platform"].__setitem__("mass", "heavy"), r"masses\.platform\.mass: expected a finite number"),
    (lambda d: d["masses"]["legs"]["inertia_com"].__setitem__(0, [0.3, 0.4, 1e-4]),
     r"masses\.legs\.inertia_com\[0\]: expected an axisymmetric leg"),
    (lambda d: d["limits"].__setitem__("slider_min", [0.1] * 6), r"limits\.slider_min/slider_max\[0\]: expected min < 0 < max"),
    (lambda d: d["geometry"].__setitem__("leg_lengths", [0.2, 1.6, 1.34, 1.34, 1.6, 1.22]),
     r"geometry\.leg_lengths\[0\]: leg 1 cannot reach"),
    (lambda d: d["masses"]["payload"][0].__setitem__("shape", "cone"), r"masses\.payload\[0\]\.shape: expected one of"),
    (lambda d: d.__setitem__("gravity", [0, 0]), r"gravity: expected a list of 3 numbers"),
])
def test_invalid_configs_fail_naming_the_key(tmp_path, change, message):
    with pytest.raises(ConfigError, match=message):
        load_robot(write(tmp_path, mutate(change)))


def test_explicit_leg_lengths_keep_lambda_zero_at_home(tmp_path):
    longer = mutate(lambda d: d["geometry"].__setitem__("leg_lengths", [1.3, 1.65, 1.4, 1.4, 1.65, 1.3]))
    robot = load_robot(write(tmp_path, longer))
    np.testing.assert_allclose(robot.leg_length, [1.3, 1.65, 1.4, 1.4, 1.65, 1.3])
    np.testing.assert_allclose(robot.ik(robot.home_pose), 0.0, atol=1e-12)


def test_general_rail_direction_is_supported(tmp_path):
    data = mutate(lambda d: d["geometry"]["rail_directions"].__setitem__(0, [float(np.cos(0.05)), float(np.sin(0.05)), 0.0]))
    robot = load_robot(write(tmp_path, data))
    pose = robot.home_pose + np.array([0.05, 0.02, -0.03, 0.02, 0.01, -0.04])
    np.testing.assert_allclose(robot.ik(robot.home_pose), 0.0, atol=1e-12)
    np.testing.assert_allclose(robot.fk(robot.ik(pose)), pose, atol=1e-10)
    lam_d = robot.ik_velocity(pose, np.array([0.1, 0.2, 0.0, 0.0, 0.0, 0.1]))
    h = 1e-6
    fd = (robot.ik(pose + h * np.array([0.1, 0.2, 0.0, 0.0, 0.0, 0.1]))
          - robot.ik(pose - h * np.array([0.1, 0.2, 0.0, 0.0, 0.0, 0.1]))) / (2 * h)
    np.testing.assert_allclose(lam_d, fd, atol=1e-7)


def test_payload_can_be_switched_off():
    with_p, without = load_robot(), load_robot(payload=False)
    assert with_p.payload.mass == pytest.approx(10.0) and without.payload.mass == 0.0
