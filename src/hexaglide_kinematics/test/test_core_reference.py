"""The compiled core reproduces the numpy core it replaced (reference results of commit a59ed9d, data/)."""
from pathlib import Path

import numpy as np
import pytest

from hexaglide_kinematics import load_robot
from hexaglide_kinematics.study_aggregate import law_maxima, overall_table, status_counts
from hexaglide_kinematics.study_engine import ABS_QUANTITIES, evaluate_poses, run_study
from hexaglide_kinematics.study_laws import LAWS, StudySpec, sample_times, trajectory

DATA = Path(__file__).parent / "data"
ROBOT = load_robot()


@pytest.fixture(scope="module")
def ref():
    return dict(np.load(DATA / "reference_core.npz"))


def close(a, b, rtol=1e-9, what=""):
    """Equal to rtol relative to the array's scale, NaN where the reference has NaN."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=what)
    fin = np.isfinite(b)
    scale = np.max(np.abs(b[fin]), initial=1.0)
    np.testing.assert_allclose(a[fin], b[fin], rtol=rtol, atol=rtol * scale, err_msg=what)


def test_kinematics_and_dynamics_equal_the_numpy_core(ref):
    P, T, A, W = ref["pose"], ref["twist"], ref["accel"], ref["wrench"]
    close(ROBOT.ik(P), ref["lam"], 1e-12, "ik")
    close(ROBOT.jacobian_inv(P), ref["jinv"], 1e-12, "jacobian_inv")
    close(ROBOT.ik_velocity(P, T), ref["lamd"], 1e-12, "ik_velocity")
    close(ROBOT.ik_acceleration(P, T, A), ref["lamdd"], 1e-12, "ik_acceleration")
    close(ROBOT.inverse_dynamics(P, T, A, wrench=W), ref["tau_full"], 1e-10, "tau full")
    close(ROBOT.inverse_dynamics(P, T, A, model="merlet", wrench=W), ref["tau_merlet"], 1e-10, "tau merlet")
    det = ROBOT.inverse_dynamics_detail(P, T, A, wrench=W)
    for k in ("tau", "rail_force", "rail_torque", "ujoint_force", "ujoint_force_norm", "platform_joint_force",
              "platform_joint_force_norm", "leg_axial_force"):
        close(getattr(det, k), ref["detail_" + k], 1e-10, k)
    close(ROBOT.balance_wrench(P, T, A, aero_wrench=W), ref["balance_base"], 1e-12, "balance")
    close(ROBOT.balance_wrench(P, T, A, frame="platform"), ref["balance_platform"], 1e-12, "balance platform")
    ke, pe = ROBOT.energy(P, T)
    close(ke, ref["kinetic"], 1e-12, "kinetic")
    close(pe, ref["potential"], 1e-12, "potential")
    close(ROBOT.twist_from_sliders(P, ref["lamd"]), ref["twist_from_sliders"], 1e-9, "twist_from_sliders")
    close(ROBOT.accel_from_sliders(P, T, ref["lamdd"]), ref["accel_from_sliders"], 1e-9, "accel_from_sliders")
    Am, bm = ROBOT.mass_matrix_platform(P, T)
    close(Am, ref["mass_A"], 1e-10, "A")
    close(bm, ref["mass_b"], 1e-10, "b")
    reach = ref["reach"]
    fk = ROBOT.fk_solve(np.where(reach[:, None], ref["lam"], 0.0))
    np.testing.assert_array_equal(fk.converged, ref["fk_converged"])
    close(fk.pose, ref["fk_pose"], 1e-9, "fk")
    i = ref["fd_index"]
    fd = ROBOT.forward_dynamics_detail(ref["lam"][i], ref["lamd"][i], ref["tau_full"][i], wrench=W[i], guess=P[i])
    close(fd.lamdd, ref["fd_lamdd"], 1e-9, "forward dynamics lamdd")
    close(fd.accel, ref["fd_accel"], 1e-9, "forward dynamics accel")


def test_limits_equal_the_numpy_core_batch_and_single_pose(ref):
    """Every margin and verdict of the compiled check (batch and the single-pose fast path) equals the old check."""
    P = ref["pose"]
    m = ROBOT.limit_margins(P)
    for k, v in m.items():
        close(v, ref["margin_" + k], 1e-9, k)
    uj, pj = ROBOT.passive_joint_angles(P)
    close(uj, ref["ujoint_angle"], 1e-12, "ujoint")
    close(pj, ref["platform_angle"], 1e-12, "platform joint")
    close(ROBOT.leg_distances(P), ref["leg_distances"], 1e-12, "leg distances")
    ok = ROBOT.check(P).ok
    np.testing.assert_array_equal(ok, ref["check_ok"])
    assert 30 < np.count_nonzero(~ok) < 100          # the set holds violations of every kind
    for k in range(len(P)):
        one = ROBOT.check(P[k])
        assert one.ok is bool(ref["check_ok"][k])
        names = {v.name for v in one.violations}
        expect = {name for name in m if not np.all(ref["margin_" + name][k] >= 0.0)}
        assert names == expect, k
        for name, v in one.margins.items():
            close(v, ref["margin_" + name][k], 1e-9, name)


@pytest.fixture(scope="module")
def study_ref():
    return dict(np.load(DATA / "reference_study.npz"))


def test_design_study_per_case_maxima_equal_the_numpy_core(study_ref):
    """3x3 grid, all laws, 16 samples: every per-case maximum to 1e-9 relative, every status; an instant of a
    maximum may differ only between tied samples, and then the new instant reproduces the maximum."""
    spec = StudySpec(ny=3, nz=3, samples_per_period=16)
    res = run_study(ROBOT, spec, LAWS, chunk_poses=700)
    t = sample_times(spec)
    for lr in res.laws:
        r, p = lr.red, f"law{lr.law.number}."
        np.testing.assert_array_equal(r.status, study_ref[p + "status"])
        for k in ABS_QUANTITIES:
            close(r.absmax[k], study_ref[p + "absmax." + k], 1e-9, p + k)
            moved = np.argwhere(r.absarg[k] != study_ref[p + "absarg." + k])
            for c, ch in moved[:5]:
                pose, tw, ac = trajectory(lr.law, lr.cases.offsets[c][None], lr.cases.amplitude, spec.frequency,
                                          t[[r.absarg[k][c, ch]]])
                q = evaluate_poses(ROBOT, pose[0], tw[0], ac[0])
                assert abs(abs(q[k][0, ch]) - r.absmax[k][c, ch]) <= 1e-9 * abs(r.absmax[k][c, ch]), (p, k)
        close(r.lam_min, study_ref[p + "lam_min"], 1e-12, "lam_min")
        close(r.lam_max, study_ref[p + "lam_max"], 1e-12, "lam_max")
        close(r.dist_min, study_ref[p + "dist_min"], 1e-9, "dist_min")
        for k in r.ang_max:
            close(r.ang_max[k], study_ref[p + "ang_max." + k], 1e-9, k)
            close(r.ang_min[k], study_ref[p + "ang_min." + k], 1e-9, k)
        for k in r.worst_margin:
            close(r.worst_margin[k], study_ref[p + "worst_margin." + k], 1e-9, k)


def test_default_design_study_maxima_equal_the_numpy_core(study_ref):
    """The whole Table 4-1 study (17x17 grid, 64 samples): every per-law maximum and Table 4-6 to 1e-9."""
    res = run_study(ROBOT, StudySpec(z_home=float(ROBOT.home_pose[2])), LAWS)
    per_law = {lr.law.number: law_maxima(lr, False) for lr in res.laws}
    for num, tab in per_law.items():
        for key, rows in tab.items():
            close([e["value"] for e in rows], study_ref[f"default.law{num}.{key}"], 1e-9, f"law {num} {key}")
    for key, rows in overall_table(res, per_law).items():
        close([e["value"] for e in rows], study_ref[f"default.table_4_6.{key}"], 1e-9, key)
    for lr in res.laws:
        np.testing.assert_array_equal(list(status_counts(lr).values()), study_ref[f"default.law{lr.law.number}.counts"])
