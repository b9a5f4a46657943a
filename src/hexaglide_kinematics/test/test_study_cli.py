"""design_study command line: outputs, options, clear errors (small grids so it stays fast)."""
import csv
import json

import numpy as np
import pytest

from hexaglide_kinematics import design_study
from hexaglide_kinematics.study_actuator import load_actuator


def _run(tmp_path, *args):
    out = tmp_path / "out"
    rc = design_study.main(["--out", str(out), "--no-progress", "--jobs", "1", *args])
    return rc, out


def test_small_study_writes_every_output(tmp_path, capsys):
    rc, out = _run(tmp_path, "--grid", "3", "--samples", "16", "--laws", "alpha,z")
    assert rc == 0
    for name in ("summary.md", "appendix_c.md", "results.json", "table_4_6.csv", "law_maxima.csv", "passive_joints.csv",
                 "leg_clearance.csv", "out_of_reach.csv", "grid_mov_alpha.csv", "grid_mov_z.csv",
                 "actuator_check.csv"):
        assert (out / name).is_file(), name
    figs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert figs == ["mov_alpha_F_Az.png", "mov_alpha_U_force.png", "mov_alpha_tau.png", "mov_z_F_Az.png",
                    "mov_z_tau.png"]
    rep = json.loads((out / "results.json").read_text())
    assert set(rep["laws"]) == {"mov_alpha", "mov_z"}
    assert rep["laws"]["mov_alpha"]["counts"]["cases"] == 9 * 9
    assert rep["laws"]["mov_z"]["counts"]["cases"] == 3 * 27
    t46 = rep["table_4_6"]
    for key in ("stroke", "lamd", "lamdd", "tau", "F_Ay", "F_Az", "T_Ax", "T_Ay", "T_Az", "U_force", "UB_force", "travel"):
        assert len(t46[key]) == 6
    # the overall maximum is the max over the laws, and carries its location
    for ch in range(6):
        per_law = [rep["laws"][k]["maxima"]["tau"][ch]["value"] for k in rep["laws"]]
        assert t46["tau"][ch]["value"] == pytest.approx(max(per_law))
        w = t46["tau"][ch]["where"]
        assert w["law"] in (3, 4) and set(w["pose"]) == {"x", "y", "z", "alpha_deg", "beta_deg", "gamma_deg"}
    with open(out / "table_4_6.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["quantity"] for r in rows} >= {"tau", "F_Az", "travel"}
    with open(out / "actuator_check.csv") as fh:
        ac = list(csv.DictReader(fh))
    assert {r["pass"] for r in ac} <= {"PASS", "FAIL"} and all(r["source"] in ("datasheet", "placeholder") for r in ac)
    text = capsys.readouterr().out
    assert "Table 4-6" in text and "outputs:" in text


def test_mass_set_and_payload_change_forces(tmp_path):
    common = ["--grid", "1", "--samples", "16", "--laws", "z", "--actuator", "none", "--no-plots"]
    rc, out_a = _run(tmp_path / "a", *common)
    rc2, out_b = _run(tmp_path / "b", *common, "--payload", "off")
    rc3, out_c = _run(tmp_path / "c", *common, "--mass-set", "rough")
    assert rc == rc2 == rc3 == 0
    tau = [np.array([e["value"] for e in json.loads((o / "results.json").read_text())["table_4_6"]["tau"]])
           for o in (out_a, out_b, out_c)]
    assert np.all(tau[1] < tau[0])                 # removing the 10 kg prototype lowers every actuating force
    assert not np.allclose(tau[2], tau[0])
    rep = json.loads((out_c / "results.json").read_text())
    assert rep["robot"]["mass_set"] == "rough"


def test_convergence_option(tmp_path):
    rc, out = _run(tmp_path, "--grid", "1", "--laws", "alpha", "--samples", "16", "--convergence", "16,32,64",
                   "--no-plots")
    assert rc == 0
    rep = json.loads((out / "results.json").read_text())
    conv = rep["convergence"]
    assert conv["samples"] == [16, 32, 64] and len(conv["worst_rel_change"]) == 2
    assert conv["worst_rel_change"][1] < conv["worst_rel_change"][0]
    assert (out / "convergence.csv").is_file()


def test_out_of_reach_workspace_is_reported(tmp_path):
    rc, out = _run(tmp_path, "--grid", "3", "--samples", "8", "--laws", "x", "--workspace", "y=1.5,z=0.9",
                   "--no-plots")
    assert rc == 0
    rep = json.loads((out / "results.json").read_text())
    c = rep["laws"]["mov_x"]["counts"]
    assert c["unreachable"] > 0
    with open(out / "out_of_reach.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert sum(r["status"] == "unreachable" for r in rows) == c["unreachable"]


@pytest.mark.parametrize("args, msg", [
    (["--laws", "delta"], "unknown motion law"),
    (["--frequency", "-1"], "frequency"),
    (["--robot-config", "no_such_robot.yaml"], "not found"),
    (["--actuator", "no_such_axis.yaml"], "not found"),
    (["--workspace", "q=1"], "unknown key"),
    (["--samples", "2"], "samples"),
])
def test_clear_errors(tmp_path, capsys, args, msg):
    rc, _ = _run(tmp_path, *args)
    assert rc == 2
    assert msg in capsys.readouterr().err


def test_argparse_errors(capsys):
    with pytest.raises(SystemExit) as exc:
        design_study.main(["--grid", "0"])
    assert exc.value.code == 2
    assert "--grid" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        design_study.main(["--amplitudes", "x=abc"])


def test_help_explains_the_study(capsys):
    with pytest.raises(SystemExit) as exc:
        design_study.main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for word in ("Table 4-1", "mov_alpha", "out_of_reach.csv", "--convergence", "--mass-set", "--payload"):
        assert word in text


def test_default_catalogue_marks_placeholders():
    act = load_actuator()
    assert not act.all_datasheet
    assert {v.source for v in act.values.values()} <= {"datasheet", "placeholder"}
