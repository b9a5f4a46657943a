"""hexaglide_kinematics.hermite5: the quintic segment matches position, rate and acceleration at both ends."""
import numpy as np

from hexaglide_kinematics import hermite5


def test_segment_matches_both_ends_and_its_own_derivatives():
    rng = np.random.default_rng(3)
    p0, v0, a0, p1, v1, a1 = rng.normal(size=(6, 4, 6))
    h = rng.uniform(0.005, 0.05, size=(4, 1))
    coef = hermite5.coefficients(p0, v0, a0, p1, v1, a1, h)
    assert coef.shape == (4, 6, 6)
    for s, (p, v, a) in ((0.0, (p0, v0, a0)), (1.0, (p1, v1, a1))):
        got = hermite5.evaluate(coef, np.full((4, 1), s), h)
        for g, want in zip(got, (p, v, a)):
            np.testing.assert_allclose(g, want, rtol=1e-9, atol=1e-9)
    # rate and acceleration are the derivatives in real time t = s h
    s, ds = 0.37, 1e-4
    pos = [hermite5.evaluate(coef, s + k * ds, h)[0] for k in (-1, 0, 1)]
    _, vel, acc = hermite5.evaluate(coef, s, h)
    np.testing.assert_allclose((pos[2] - pos[0]) / (2 * ds * h), vel, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose((pos[2] - 2 * pos[1] + pos[0]) / (ds * h) ** 2, acc, rtol=1e-4, atol=1e-3)


def test_a_scalar_segment_decays_to_rest():
    e, ev, ea = np.array([1.0, -2.0]), np.array([0.5, 0.0]), np.array([0.0, 3.0])
    z = np.zeros(2)
    coef = hermite5.coefficients(e, ev, ea, z, z, z, 0.2)
    pos, vel, acc = hermite5.evaluate(coef, np.array([[0.0], [1.0]]), 0.2)
    np.testing.assert_allclose(pos, [e, z], atol=1e-12)
    np.testing.assert_allclose(vel, [ev, z], atol=1e-9)
    np.testing.assert_allclose(acc, [ea, z], atol=1e-7)


def test_one_sample_of_one_segment_equals_the_batch_form():
    rng = np.random.default_rng(5)
    coef = hermite5.coefficients(*rng.normal(size=(6, 6)), 0.02)
    for s in (0.0, 0.25, 0.9, 1.3):
        one = hermite5.evaluate(coef, s, 0.02)
        batch = hermite5.evaluate(coef[None], np.array([[s]]), np.array([[0.02]]))
        for a, b in zip(one, batch):
            np.testing.assert_allclose(a, b[0], rtol=1e-12, atol=1e-9)
