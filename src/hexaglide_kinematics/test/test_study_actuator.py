"""Actuator catalogue check of the design study."""
import numpy as np
import pytest
import yaml

from hexaglide_kinematics.configio import ConfigError
from hexaglide_kinematics.study_actuator import (CRITERIA, check_actuator, combined_load_factor, load_actuator)


def _req(scale=1.0):
    return {"travel": np.full(6, 1.5) * scale, "lamd": np.full(6, 2.0) * scale, "lamdd": np.full(6, 20.0) * scale,
            "tau": np.full(6, 300.0) * scale, "F_Ay": np.full(6, 500.0) * scale, "F_Az": np.full(6, 600.0) * scale,
            "T_Ax": np.full(6, 10.0) * scale, "T_Ay": np.full(6, 50.0) * scale, "T_Az": np.zeros(6)}


def test_pass_fail_and_margin():
    act = load_actuator("actuators/festo_egc_80_tb_kf.yaml")
    rows = check_actuator(act, _req())
    by = {(r["criterion"], r["chain"]): r for r in rows}
    assert len(rows) == 6 * (len(CRITERIA) + 1)
    r = by[("max_feed_force", 1)]
    assert r["pass"] and r["margin"] == pytest.approx(1 - 300.0 / act.limit("max_feed_force"))
    rows2 = check_actuator(act, _req(3.0))
    by2 = {(r["criterion"], r["chain"]): r for r in rows2}
    assert not by2[("max_feed_force", 1)]["pass"] and by2[("max_feed_force", 1)]["margin"] < 0
    # without simultaneous values the combined load is the (conservative) sum of the separate maxima
    fv = by[("combined_load", 1)]["required"]
    assert fv == pytest.approx(500 / 1850 + 600 / 1850 + 10 / 40 + 50 / 120 + 0.0)
    assert "conservative" in by[("combined_load", 1)]["label"]


def test_combined_factor_simultaneous():
    act = load_actuator()
    loads = {"F_Ay": np.array([[185.0]]), "F_Az": np.array([[-185.0]]), "T_Ax": np.array([[4.0]]),
             "T_Ay": np.array([[0.0]]), "T_Az": np.array([[-12.0]])}
    assert combined_load_factor(act, loads)[0, 0] == pytest.approx(0.1 + 0.1 + 0.1 + 0.0 + 0.1)


def test_bad_catalogue_names_the_key(tmp_path):
    data = yaml.safe_load(open(load_actuator().path))
    data["actuator"]["max_speed"]["value"] = -1
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"actuator\.max_speed\.value"):
        load_actuator(str(p))
    data["actuator"]["max_speed"]["value"] = 5.0
    data["actuator"]["max_speed"]["source"] = "guess"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"actuator\.max_speed\.source"):
        load_actuator(str(p))
    del data["actuator"]["max_moment_z"]
    data["actuator"]["max_speed"]["source"] = "datasheet"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"actuator\.max_moment_z"):
        load_actuator(str(p))
