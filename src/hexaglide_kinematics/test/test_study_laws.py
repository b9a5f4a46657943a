"""Motion laws of thesis Table 4-1: case enumeration and analytic twist/acceleration (design study)."""
import math

import numpy as np
import pytest

from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.study_laws import (LAWS, StudySpec, law_by_key, law_cases, parse_laws, sample_times,
                                             trajectory)


def test_case_counts_follow_table_4_1():
    spec = StudySpec()
    n = {law.key: law_cases(law, spec).n for law in LAWS}
    assert n == {"mov_x": 17 * 17 * 27, "mov_y": 17 * 27, "mov_z": 17 * 27,
                 "mov_alpha": 17 * 17 * 9, "mov_beta": 17 * 17 * 9, "mov_gamma": 17 * 17 * 9}
    assert sum(n.values()) == 16524


def test_offsets_follow_table_4_1():
    spec = StudySpec()
    deg = np.radians([-15.0, 0.0, 15.0])
    for law in LAWS:
        lc = law_cases(law, spec)
        off = lc.offsets
        assert np.all(off[:, 0] == 0.0)                               # A0,x = 0 for every law
        if law.key == "mov_y":
            assert np.all(off[:, 1] == 0.0)                           # y offset 0
            assert np.allclose(np.unique(off[:, 2]), spec.grid_z)
        elif law.key == "mov_z":
            assert np.all(off[:, 2] == spec.z_home)                   # z about the home height
            assert np.allclose(np.unique(off[:, 1]), spec.grid_y)
        else:
            assert np.allclose(np.unique(off[:, 1]), spec.grid_y)
            assert np.allclose(np.unique(off[:, 2]), spec.grid_z)
        for ang in (3, 4, 5):
            vals = np.unique(off[:, ang])
            if law.axis == ang:
                assert np.all(vals == 0.0)                            # the moving angle has no offset
            else:
                assert np.allclose(vals, deg)
        # every (grid point, orientation) combination exactly once
        keys = {tuple(np.round(r, 12)) for r in off}
        assert len(keys) == lc.n
    assert np.isclose(spec.grid_y[0], -0.3) and np.isclose(spec.grid_y[-1], 0.3)
    assert np.isclose(spec.grid_z[0], 0.73) and np.isclose(spec.grid_z[-1], 1.23)


def test_law_parsing():
    assert parse_laws("all") == LAWS
    assert [l.number for l in parse_laws("alpha,3,mov_x")] == [1, 3, 4]
    assert law_by_key("gamma").key == "mov_gamma"
    with pytest.raises(ValueError, match="unknown motion law"):
        parse_laws("delta")


def test_sample_times_two_periods():
    spec = StudySpec(samples_per_period=64, periods=2, frequency=0.7)
    t = sample_times(spec)
    assert t.size == 128 and t[0] == 0.0
    assert np.isclose(t[64], 1 / 0.7)


@pytest.mark.parametrize("law", LAWS, ids=lambda l: l.key)
def test_twist_and_accel_match_finite_differences(law):
    """v, a of the moving coordinate and omega, omega-dot (base frame) against central differences of the pose
    and of R (Omega = dR/dt R^T, App. B eq. B.14)."""
    spec = StudySpec(ny=3, nz=3)
    lc = law_cases(law, spec)
    offs = lc.offsets[:: max(1, lc.n // 7)]
    t = np.linspace(0.05, 1.3, 11)
    h = 1e-5
    pose, twist, accel = trajectory(law, offs, lc.amplitude, spec.frequency, t)
    pp, tp, _ = trajectory(law, offs, lc.amplitude, spec.frequency, t + h)
    pm, tm, _ = trajectory(law, offs, lc.amplitude, spec.frequency, t - h)
    assert np.allclose(twist[..., :3], (pp[..., :3] - pm[..., :3]) / (2 * h), atol=1e-7)
    assert np.allclose(accel[..., :3], (tp[..., :3] - tm[..., :3]) / (2 * h), atol=1e-5)
    R, Rp, Rm = rot.rpy_to_matrix(pose[..., 3:]), rot.rpy_to_matrix(pp[..., 3:]), rot.rpy_to_matrix(pm[..., 3:])
    Om = np.einsum("...ij,...kj->...ik", (Rp - Rm) / (2 * h), R)
    omega_fd = np.stack([Om[..., 2, 1], Om[..., 0, 2], Om[..., 1, 0]], axis=-1)
    assert np.allclose(twist[..., 3:], omega_fd, atol=1e-7)
    assert np.allclose(accel[..., 3:], (tp[..., 3:] - tm[..., 3:]) / (2 * h), atol=1e-5)
    # amplitude of the moving coordinate
    w = 2 * math.pi * spec.frequency
    assert np.isclose(np.max(np.abs(twist[..., law.axis] if law.axis < 3 else
                                    (pp[..., law.axis] - pm[..., law.axis]) / (2 * h))),
                      lc.amplitude * w * np.max(np.abs(np.cos(w * t))), rtol=1e-6)


def test_invalid_spec_errors():
    with pytest.raises(ValueError, match="frequency"):
        StudySpec(frequency=0.0)
    with pytest.raises(ValueError, match="samples"):
        StudySpec(samples_per_period=2)
    with pytest.raises(ValueError, match="grid"):
        StudySpec(ny=0)
