"""config/sea_state.yaml and the sea_state node's embedded defaults agree, and the defaults are feasible."""
import yaml

from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import find_config
from hexaglide_kinematics.ros_node import flatten
from hexaglide_hil.sea.feasibility import check_feasibility
from hexaglide_hil.sea.sea_state_node import DEFAULTS, SEA_KEYS, deep_merge
from hexaglide_hil.sea.setpoint_sources import build_source


def test_config_file_equals_embedded_defaults():
    with open(find_config("sea_state.yaml")) as fh:
        data = yaml.safe_load(fh)
    params = data["sea_state"]["ros__parameters"]
    assert flatten(params) == flatten(DEFAULTS)


def test_embedded_default_sea_state_fits_the_workspace():
    robot = load_robot()
    spec = {k: DEFAULTS[k] for k in SEA_KEYS}
    spec["duration"] = 120.0          # the first 2 minutes of the 600 s default (whole default: bench / node start)
    src = build_source(spec, robot)
    rep = check_feasibility(robot, src)
    assert rep.ok, rep.message
    assert "JONSWAP Hs = 6 m, Tp = 10 s" in src.describe()


def test_preset_merge_replaces_only_given_keys():
    base = {k: DEFAULTS[k] for k in SEA_KEYS}
    merged = deep_merge(base, {"source": "regular", "regular": {"height": 2.0}})
    assert merged["regular"]["height"] == 2.0 and merged["regular"]["period"] == DEFAULTS["regular"]["period"]
    assert DEFAULTS["regular"]["height"] == 6.0        # defaults untouched


def test_preset_precedence_defaults_preset_then_given_parameters():
    from hexaglide_hil.sea.sea_state_node import sea_spec
    cfg = deep_merge(DEFAULTS, {"duration": 65.0, "jonswap": {"seed": 9}})      # as if given with -p
    preset = {"source": "regular", "duration": 120.0, "regular": {"height": 2.0, "period": 8.0}}
    spec = sea_spec(cfg, preset)
    assert spec["source"] == "regular" and spec["regular"]["height"] == 2.0     # from the preset
    assert spec["duration"] == 65.0 and spec["jonswap"]["seed"] == 9           # parameters win
    assert spec["ramp_time"] == DEFAULTS["ramp_time"]                          # defaults elsewhere
    import pytest
    with pytest.raises(ValueError, match="unknown key"):
        sea_spec(cfg, {"sorce": "regular"})


def test_controller_limits_follow_the_controller_config(tmp_path):
    import numpy as np
    from hexaglide_hil.sea.feasibility import controller_limits
    robot = load_robot()
    v, a, where = controller_limits(robot)                 # the repository's config/controller.yaml
    assert np.all(v <= robot.v_max) and np.all(a <= robot.a_max) and "controller.yaml" in where
    p = tmp_path / "ctl.yaml"
    p.write_text("controller:\n  ros__parameters:\n    limit_scale: 0.5\n    velocity_limit: [1, 1, 1, 1, 1, 0.2]\n")
    v, a, _ = controller_limits(robot, p)
    np.testing.assert_allclose(v, np.minimum(0.5 * robot.v_max, [1, 1, 1, 1, 1, 0.2]))
    np.testing.assert_allclose(a, 0.5 * robot.a_max)
