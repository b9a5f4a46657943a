"""config/sea_state.yaml and the sea_state node's embedded defaults agree, and the defaults are feasible."""
import yaml

from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import find_config
from hexaglide_hil.sea_state_node import DEFAULTS, SEA_KEYS, _deep_merge, _flatten
from hexaglide_hil.setpoint_sources import build_source, check_feasibility


def test_config_file_equals_embedded_defaults():
    with open(find_config("sea_state.yaml")) as fh:
        data = yaml.safe_load(fh)
    params = data["sea_state"]["ros__parameters"]
    assert _flatten(params) == _flatten(DEFAULTS)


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
    merged = _deep_merge(base, {"source": "regular", "regular": {"height": 2.0}})
    assert merged["regular"]["height"] == 2.0 and merged["regular"]["period"] == DEFAULTS["regular"]["period"]
    assert DEFAULTS["regular"]["height"] == 6.0        # defaults untouched
