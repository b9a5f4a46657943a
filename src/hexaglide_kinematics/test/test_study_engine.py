"""Design-study engine against the physics core: per-pose reference, symmetry, sampling, thesis trends."""
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_kinematics import load_robot
from hexaglide_kinematics.study_aggregate import grid_map, law_maxima, out_of_reach, status_counts
from hexaglide_kinematics.study_engine import (ABS_QUANTITIES, STATUS_OK, STATUS_UNREACHABLE, evaluate_poses,
                                               geometry_mirror, mirror_case_index, model_is_mirror_symmetric,
                                               run_case_loop, run_study)
from hexaglide_kinematics.study_laws import LAWS, StudySpec, law_by_key, law_cases, sample_times, trajectory

MIRROR = [5, 4, 3, 2, 1, 0]        # chain i <-> 7 - i (thesis chain numbering 1..6)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def small(robot):
    """3x3 grid, all six laws, 16 samples per period."""
    spec = StudySpec(ny=3, nz=3, samples_per_period=16)
    res = run_study(robot, spec, LAWS, chunk_poses=700)   # small chunks: several chunks per law
    assert res.symmetry_used
    return spec, res


@pytest.fixture(scope="module")
def small_off(robot):
    """The same study evaluating every case (no mirror shortcut)."""
    spec = StudySpec(ny=3, nz=3, samples_per_period=16)
    res = run_study(robot, spec, LAWS, chunk_poses=700, symmetry="off")
    assert not res.symmetry_used
    return spec, res


def test_batch_matches_per_pose_core_calls(robot, small):
    """Every per-case maximum of the chunked batch equals a per-pose loop over the core's single-pose calls."""
    spec, res = small
    t = sample_times(spec)                         # both periods, literally
    rng = np.random.default_rng(3)
    for lr in res.laws:
        for c in rng.choice(lr.cases.n, size=4, replace=False):
            ref = run_case_loop(robot, lr.law, lr.cases.offsets[c], lr.cases.amplitude, spec.frequency, t)
            for k in ABS_QUANTITIES:
                np.testing.assert_allclose(lr.red.absmax[k][c], ref[k], rtol=1e-9, atol=1e-9, err_msg=k)
            np.testing.assert_allclose(lr.red.lam_min[c], ref["lam_min"], atol=1e-12)
            np.testing.assert_allclose(lr.red.lam_max[c], ref["lam_max"], atol=1e-12)
            np.testing.assert_allclose(lr.red.ang_max["ujoint_angle"][c], ref["ujoint_angle"], atol=1e-9)
            np.testing.assert_allclose(lr.red.ang_max["platform_angle"][c], ref["platform_angle"], atol=1e-9)
            np.testing.assert_allclose(lr.red.dist_min[c], ref["leg_distance"], atol=1e-9)
            assert (lr.red.status[c] == STATUS_OK) == ref["ok"]


def test_margins_and_derived_geometry_equal_core(robot):
    """The batch reads angles/distances off robot.limit_margins and mirrors pose-only quantities: check both."""
    law = law_by_key("alpha")
    spec = StudySpec(ny=3, nz=3, samples_per_period=16)
    lc = law_cases(law, spec)
    t = sample_times(spec)[:16]
    pose, twist, accel = trajectory(law, lc.offsets, lc.amplitude, spec.frequency, t)
    P, V, A = pose.reshape(-1, 6), twist.reshape(-1, 6), accel.reshape(-1, 6)
    q = evaluate_poses(robot, P, V, A, geometry=geometry_mirror(16), n_cases=lc.n)
    uj, pj = robot.passive_joint_angles(P)
    np.testing.assert_allclose(q["ujoint_angle"], uj, atol=1e-12)
    np.testing.assert_allclose(q["platform_angle"], pj, atol=1e-12)
    np.testing.assert_allclose(q["leg_distance"], robot.leg_distances(P), atol=1e-12)
    ref = robot.limit_margins(P)
    assert set(ref) == set(q["margins"])
    for k, v in ref.items():
        np.testing.assert_allclose(q["margins"][k], v, rtol=1e-9, atol=1e-9, err_msg=k)
    np.testing.assert_allclose(q["lam"], robot.ik(P))


def test_second_period_repeats_first(robot):
    """The default evaluates one period's distinct phases; evaluating both periods literally gives the same maxima."""
    spec = StudySpec(ny=3, nz=3, samples_per_period=16, periods=2)
    a = run_study(robot, spec, LAWS, periodic_shortcut=True)
    b = run_study(robot, spec, LAWS, periodic_shortcut=False)
    for la, lb in zip(a.laws, b.laws):
        for k in ABS_QUANTITIES:
            np.testing.assert_allclose(la.red.absmax[k], lb.red.absmax[k], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(la.red.dist_min, lb.red.dist_min, atol=1e-12)
        np.testing.assert_array_equal(la.red.status, lb.red.status)


def test_mirror_symmetry_per_pose(robot):
    """Chains 1<->6, 2<->5, 3<->4 mirror under y -> -y with alpha -> -alpha, gamma -> -gamma (xz-plane symmetry)."""
    rng = np.random.default_rng(0)
    n = 200
    pose = np.column_stack([rng.uniform(-0.4, 0.4, n), rng.uniform(-0.3, 0.3, n), rng.uniform(0.75, 1.2, n),
                            rng.uniform(-0.26, 0.26, (n, 3))])
    twist = rng.normal(0, 0.5, (n, 6))
    accel = rng.normal(0, 3.0, (n, 6))
    S = np.array([1, -1, 1, -1, 1, -1.0])               # (x, y, z, alpha, beta, gamma) -> mirrored
    Sv = np.array([1, -1, 1, -1, 1, -1.0])              # v and omega (pseudo-vector) mirror the same way here
    q = evaluate_poses(robot, pose, twist, accel)
    qm = evaluate_poses(robot, pose * S, twist * Sv, accel * Sv)
    for k in ("lam", "lamd", "lamdd", "tau", "F_Az", "T_Ay", "U_force", "UB_force", "ujoint_angle", "platform_angle"):
        np.testing.assert_allclose(qm[k], q[k][:, MIRROR], rtol=1e-9, atol=1e-8, err_msg=k)
    for k in ("F_Ay", "T_Ax", "T_Az"):                   # components normal to the symmetry plane flip sign
        np.testing.assert_allclose(qm[k], -q[k][:, MIRROR], rtol=1e-9, atol=1e-8, err_msg=k)


def test_mirror_symmetry_of_study_grid(small_off):
    """Grid maps computed case by case: chain i at +y equals chain 7-i at -y (the offset set is symmetric)."""
    _spec, res = small_off
    for lr in res.laws:
        for k in ("tau", "F_Ay", "F_Az", "T_Ax", "U_force", "stroke"):
            g = grid_map(lr, k, False)
            np.testing.assert_allclose(g[::-1, :, :][:, :, MIRROR], g, rtol=1e-9, atol=1e-9,
                                       err_msg=f"{lr.law.key} {k}")


def test_maxima_converge_with_sampling(robot):
    """Relative change of every per-chain maximum shrinks with sampling and is below 0.5 % from 128 to 256."""
    laws = [law_by_key(k) for k in ("x", "y", "alpha")]
    worst = []
    prev = None
    for n in (32, 64, 128, 256):
        spec = StudySpec(ny=3, nz=3, samples_per_period=n)
        res = run_study(robot, spec, laws)
        vals = np.concatenate([np.nanmax(lr.red.absmax[k], axis=0) for lr in res.laws for k in ABS_QUANTITIES])
        if prev is not None:
            rel = np.abs(vals - prev) / np.maximum(np.abs(vals), 1e-9)
            worst.append(float(np.max(rel)))
        prev = vals
    assert worst[-1] < 5e-3
    assert worst[-1] <= worst[0]
    assert worst[2] < worst[0]


def test_thesis_trends_mov_alpha(robot):
    """Thesis 4.5 trends under 4) mov. alpha on a 9x9 grid, tested as they hold in this model:
    - the largest actuating force of every chain is at the bottom of the WSd (Figs. 4-11..4-13): holds;
    - chains 3 and 4 carry the largest actuating force (thesis 4.5): holds;
    - F_Az grows with height (Figs. 4-16..4-18): holds as top row > bottom row for every chain, and for chains
      3 and 4 as a steady rise (the upper half of the rows above the lower half); for chains 1, 2, 5, 6 the growth
      is small and not monotone (reported in docs/design_study.md)."""
    spec = StudySpec(ny=9, nz=9, samples_per_period=32)
    res = run_study(robot, spec, [law_by_key("alpha")])
    lr = res.laws[0]
    tau = grid_map(lr, "tau", False)
    row_max = np.nanmax(tau, axis=0)                 # (nz, 6): max over y per height
    assert np.all(np.argmax(row_max, axis=0) == 0)   # bottom row
    per_chain = np.nanmax(tau, axis=(0, 1))
    assert set(np.argsort(per_chain)[-2:]) == {2, 3}
    faz = np.nanmax(grid_map(lr, "F_Az", False), axis=0)
    assert np.all(faz[-1] > faz[0])
    half = faz.shape[0] // 2
    assert np.all(faz[half + 1:, 2:4].min(axis=0) > faz[:half, 2:4].max(axis=0))


def test_unreachable_points_are_reported_not_crashed(robot):
    """A workspace far beyond reach: the cases are counted, listed and left out of the maxima."""
    spec = StudySpec(ny=3, nz=3, y_half=1.5, z_half=0.9, samples_per_period=8)
    res = run_study(robot, spec, [law_by_key("x")])
    lr = res.laws[0]
    c = status_counts(lr)
    assert c["unreachable"] > 0 and c["ok"] + c["limit_violated"] + c["unreachable"] == c["cases"]
    rows = out_of_reach(lr, res.margin_names)
    assert any(r["status"] == "unreachable" and "reach" in r["violations"] for r in rows)
    m = law_maxima(lr, False)
    usable = lr.red.status != STATUS_UNREACHABLE
    for e, ch in zip(m["tau"], range(6)):
        assert np.isfinite(e["value"]) and np.isclose(e["value"], np.nanmax(lr.red.absmax["tau"][usable, ch]))


def test_location_of_maximum_reproduces_value(robot, small):
    """The pose reported with a maximum (Appendix C form) gives that value when fed to the core."""
    spec, res = small
    lr = res.laws[3]
    m = law_maxima(lr, False)
    for ch in range(6):
        e = m["tau"][ch]
        w = e["where"]
        t = np.array([w["t"]])
        p, v, a = trajectory(lr.law, lr.cases.offsets[w["case"]][None], lr.cases.amplitude, spec.frequency, t)
        tau = robot.inverse_dynamics_detail(p[0, 0], v[0, 0], a[0, 0]).tau
        assert np.isclose(abs(tau[ch]), e["value"], rtol=1e-9)
        assert np.isclose(np.radians(w["pose"]["alpha_deg"]), p[0, 0, 3])


def test_jobs_give_same_result(robot):
    spec = StudySpec(ny=3, nz=3, samples_per_period=16)
    a = run_study(robot, spec, LAWS[3:4], chunk_poses=500)
    b = run_study(robot, spec, LAWS[3:4], chunk_poses=500, jobs=2)
    for k in ABS_QUANTITIES:
        np.testing.assert_array_equal(a.laws[0].red.absmax[k], b.laws[0].red.absmax[k])


def test_mirror_shortcut_equals_full_evaluation(robot, small, small_off):
    """The mirror shortcut (one case per y -> -y pair) reproduces every per-case maximum of the full evaluation;
    the instants may differ only between tied maxima, and every reported instant reproduces its value."""
    spec, a = small
    _, b = small_off
    t = sample_times(spec)
    for la, lb in zip(a.laws, b.laws):
        assert la.n_evaluated_poses < lb.n_evaluated_poses
        for k in ABS_QUANTITIES:
            np.testing.assert_allclose(la.red.absmax[k], lb.red.absmax[k], rtol=1e-9, atol=1e-7, err_msg=k)
        np.testing.assert_allclose(la.red.lam_min, lb.red.lam_min, atol=1e-12)
        np.testing.assert_allclose(la.red.dist_min, lb.red.dist_min, atol=1e-12)
        np.testing.assert_array_equal(la.red.status, lb.red.status)
        for k in la.red.worst_margin:
            np.testing.assert_allclose(la.red.worst_margin[k], lb.red.worst_margin[k], rtol=1e-9, atol=1e-9)
        mirror = mirror_case_index(la.cases)
        flipped = np.nonzero(mirror < np.arange(la.cases.n))[0][:3]     # cases filled in from their mirror
        for c in flipped:
            k_tau = la.red.absarg["tau"][c]                                  # (6,) instants, one per chain
            p, v, acc = trajectory(la.law, la.cases.offsets[c][None], la.cases.amplitude, spec.frequency, t[k_tau])
            tau = np.abs(robot.inverse_dynamics_detail(p[0], v[0], acc[0]).tau)   # (6 instants, 6 chains)
            np.testing.assert_allclose(np.diag(tau), la.red.absmax["tau"][c], rtol=1e-9)


def test_asymmetric_model_disables_mirror_shortcut(robot):
    masses = robot.slider_mass.copy()
    masses[0] += 1.0
    lopsided = replace(robot, slider_mass=masses)
    assert model_is_mirror_symmetric(robot)
    assert not model_is_mirror_symmetric(lopsided)
    res = run_study(lopsided, StudySpec(ny=3, nz=1, samples_per_period=8), [law_by_key("y")])
    assert not res.symmetry_used
