"""One source per limit: the drives' 0x607F / 0x607D limits derive from the robot config's slider limits, and a
drives.yaml that sets them is checked against those at load."""
import numpy as np
import pytest

from hexaglide_drivers.config import load_drive_config, robot_limits
from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import ConfigError


def test_drive_limits_derive_from_the_robot_config():
    cfg = load_drive_config()
    lim = robot_limits()
    robot = load_robot()
    assert np.allclose(cfg.max_velocity, robot.v_max) and np.allclose(cfg.max_velocity, lim.velocity_max)
    assert np.allclose(cfg.position_min, lim.slider_min + lim.slider_margin / 2)
    assert np.allclose(cfg.position_max, lim.slider_max - lim.slider_margin / 2)
    # the drive's software limits lie between the supervisor's commanded range and the stroke ends
    assert np.all(cfg.position_min > lim.slider_min) and np.all(cfg.position_max < lim.slider_max)
    assert np.all(cfg.position_min < lim.slider_min + lim.slider_margin)


@pytest.mark.parametrize("key, value, why", [
    ("position_max", 0.5, "slider_max - slider_margin"),      # would clip commanded motion
    ("position_max", 1.2, "slider_max - slider_margin"),      # beyond the end stop
    ("position_min", -1.2, "slider_min + slider_margin"),
    ("max_velocity", 2.0, ">= slider_velocity_max"),
])
def test_drive_limits_that_disagree_with_the_robot_are_refused(key, value, why):
    with pytest.raises(ConfigError) as exc:
        load_drive_config(overrides={"drives": {key: value}})
    text = str(exc.value)
    assert f"drives.{key}" in text and why in text and "hexaglide.yaml" in text


def test_drive_limits_set_explicitly_inside_the_band_are_kept():
    cfg = load_drive_config(overrides={"drives": {"position_max": 0.995, "max_velocity": 4.0}})
    assert np.allclose(cfg.position_max, 0.995) and np.allclose(cfg.max_velocity, 4.0)
