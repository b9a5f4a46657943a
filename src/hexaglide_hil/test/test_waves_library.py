"""hexaglide_hil.sea.waves: JONSWAP, components, dispersion, ramp, Froude scaling."""
import math

import numpy as np
import pytest

from hexaglide_hil.sea import waves
from hexaglide_hil.sea.waves import (FROUDE_EXPONENTS, cosine_ramp, cosine_ramp_derivs, default_gamma, froude_scale,
                                 hs_from_components, jonswap_spectrum, regular_component, spectral_moment,
                                 wave_components, wavenumber)

SEAS = [(2.0, 8.0, None), (6.0, 10.0, None), (4.0, 9.0, None), (3.0, 12.0, 3.3), (1.0, 6.0, 1.0), (8.0, 13.0, 7.0)]


@pytest.mark.parametrize("hs,tp,gamma", SEAS)
def test_hs_recovered_from_m0(hs, tp, gamma):
    f = np.linspace(1e-4, 20.0 / tp, 200_001)
    m0 = spectral_moment(f, jonswap_spectrum(f, hs, tp, gamma))
    assert 4 * math.sqrt(m0) == pytest.approx(hs, rel=0.02)


@pytest.mark.parametrize("hs,tp,gamma", SEAS)
def test_peak_at_fp(hs, tp, gamma):
    f = np.linspace(0.2 / tp, 3.0 / tp, 280_001)
    s = jonswap_spectrum(f, hs, tp, gamma)
    assert f[np.argmax(s)] == pytest.approx(1.0 / tp, rel=1e-4)


def test_default_gamma_rule():
    # Tp/sqrt(Hs) <= 3.6 -> 5 ; >= 5 -> 1 ; between: exp(5.75 - 1.15 r)
    assert default_gamma(4.0, 7.0) == 5.0          # r = 3.5
    assert default_gamma(4.0, 7.2) == 5.0          # r = 3.6 (boundary)
    assert default_gamma(1.0, 5.0) == 1.0          # r = 5 (boundary)
    assert default_gamma(1.0, 12.0) == 1.0
    assert default_gamma(4.0, 8.6) == pytest.approx(math.exp(5.75 - 1.15 * 4.3))
    # continuous at both ends of the interpolated band
    assert math.exp(5.75 - 1.15 * 3.6) == pytest.approx(5.0, rel=0.01)
    assert math.exp(5.75 - 1.15 * 5.0) == pytest.approx(1.0)
    f = np.linspace(0.05, 0.3, 50)
    np.testing.assert_array_equal(jonswap_spectrum(f, 4.0, 8.6), jonswap_spectrum(f, 4.0, 8.6, default_gamma(4.0, 8.6)))


def test_gamma_one_is_pierson_moskowitz_and_formula_pointwise():
    hs, tp = 3.0, 9.0
    fp = 1 / tp
    f = np.array([0.05, 0.1, fp, 0.2, 0.4])
    pm = 0.3125 * hs ** 2 * fp ** 4 * f ** -5 * np.exp(-1.25 * (fp / f) ** 4)
    np.testing.assert_allclose(jonswap_spectrum(f, hs, tp, 1.0), pm, rtol=1e-14)
    g = 3.3
    sig = np.where(f <= fp, 0.07, 0.09)
    js = (1 - 0.287 * math.log(g)) * pm * g ** np.exp(-0.5 * ((f * tp - 1) / sig) ** 2)
    np.testing.assert_allclose(jonswap_spectrum(f, hs, tp, g), js, rtol=1e-14)
    assert jonswap_spectrum(np.array([0.0]), hs, tp)[0] == 0.0


def test_spectrum_rejects_bad_input():
    with pytest.raises(ValueError, match="hs"):
        jonswap_spectrum([0.1], -1.0, 8.0)
    with pytest.raises(ValueError, match="gamma"):
        jonswap_spectrum([0.1], 1.0, 8.0, 0.5)


def test_dispersion_deep_and_shallow_limits():
    w = np.array([0.3, 1.0, 3.0])
    np.testing.assert_allclose(wavenumber(w), w ** 2 / waves.G, rtol=1e-15)
    np.testing.assert_allclose(wavenumber(w, depth=5000.0), w ** 2 / waves.G, rtol=1e-12)
    h = 0.5
    ws = np.array([0.01, 0.05, 0.1])
    np.testing.assert_allclose(wavenumber(ws, depth=h), ws / math.sqrt(waves.G * h), rtol=2e-3)
    # the dispersion relation itself, across regimes
    wa = np.linspace(0.01, 10.0, 300)
    for depth in (0.2, 3.0, 50.0, 320.0):
        k = wavenumber(wa, depth)
        np.testing.assert_allclose(k * np.tanh(k * depth), wa ** 2 / waves.G, rtol=1e-11)
    assert wavenumber(np.array([0.0]), 10.0)[0] == 0.0


def test_components_seeded_and_energy_consistent():
    hs, tp = 4.0, 9.0
    spec = lambda f: jonswap_spectrum(f, hs, tp)  # noqa: E731
    a = wave_components(spec, 0.3 / tp, 5.0 / tp, 400, seed=7, depth=200.0)
    b = wave_components(spec, 0.3 / tp, 5.0 / tp, 400, seed=7, depth=200.0)
    c = wave_components(spec, 0.3 / tp, 5.0 / tp, 400, seed=8, depth=200.0)
    np.testing.assert_array_equal(a.phase, b.phase)
    assert not np.allclose(a.phase, c.phase)
    assert np.all((a.phase >= 0) & (a.phase < 2 * math.pi))
    assert a.n == 400 and np.allclose(np.diff(a.freq_hz), a.df[0])
    np.testing.assert_allclose(a.k * np.tanh(a.k * 200.0), a.omega ** 2 / waves.G, rtol=1e-11)
    assert hs_from_components(a) == pytest.approx(hs, rel=0.02)
    # time-domain variance of one realisation over its envelope period equals m0 (near-orthogonality)
    t = np.arange(0, 1 / a.df[0], 0.25)
    eta = a.elevation(t)
    assert 4 * math.sqrt(np.mean(eta ** 2)) == pytest.approx(hs_from_components(a), rel=1e-3)


def test_elevation_derivatives_match_finite_differences():
    c = wave_components(lambda f: jonswap_spectrum(f, 2.0, 8.0), 0.05, 0.5, 60, seed=1)
    t = np.linspace(0, 100, 77)
    h = 1e-4
    d1 = (c.elevation(t + h) - c.elevation(t - h)) / (2 * h)
    d2 = (c.elevation(t + h) - 2 * c.elevation(t) + c.elevation(t - h)) / h ** 2
    np.testing.assert_allclose(c.elevation(t, deriv=1), d1, atol=1e-6)
    np.testing.assert_allclose(c.elevation(t, deriv=2), d2, atol=1e-4)


def test_regular_component():
    r = regular_component(2.0, 10.0, phase=0.0)
    assert r.elevation(0.0) == pytest.approx(1.0)
    assert r.elevation(5.0) == pytest.approx(-1.0)
    assert r.k[0] == pytest.approx((2 * math.pi / 10) ** 2 / waves.G)


def test_cosine_ramp():
    T = 4.0
    t = np.array([-1.0, 0.0, 1.0, 2.0, 3.0, 4.0, 10.0])
    np.testing.assert_allclose(cosine_ramp(t, T), [0, 0, 0.5 * (1 - math.cos(math.pi / 4)), 0.5,
                                                   0.5 * (1 - math.cos(3 * math.pi / 4)), 1, 1], atol=1e-15)
    tt = np.linspace(0.05, 3.95, 40)
    h = 1e-5
    r, rd, rdd = cosine_ramp_derivs(tt, T)
    np.testing.assert_allclose(rd, (cosine_ramp(tt + h, T) - cosine_ramp(tt - h, T)) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(rdd, (cosine_ramp_derivs(tt + h, T)[1] - cosine_ramp_derivs(tt - h, T)[1]) / (2 * h),
                               atol=1e-7)
    np.testing.assert_array_equal(cosine_ramp(t, 0.0), [0, 1, 1, 1, 1, 1, 1])


def test_froude_scaling_table_and_round_trips():
    assert froude_scale(10.0, "time", 75) == pytest.approx(1.1547, abs=1e-4)
    assert froude_scale(0.1, "frequency", 75) == pytest.approx(0.1 * math.sqrt(75))
    assert froude_scale(75.0, "length", 75) == pytest.approx(1.0)
    assert froude_scale(3.0, "acceleration", 75) == 3.0
    assert froude_scale(0.2, "angle", 75) == 0.2
    assert froude_scale(75.0 ** 3, "mass", 75) == pytest.approx(1.0)
    assert froude_scale(75.0 ** 5, "inertia", 75) == pytest.approx(1.0)
    # dimensional consistency: v = L/T, F = m a, M = F L
    n = 50.0
    assert froude_scale(1.0, "velocity", n) == pytest.approx(froude_scale(1.0, "length", n) / froude_scale(1.0, "time", n))
    assert froude_scale(1.0, "force", n) == pytest.approx(froude_scale(1.0, "mass", n) * froude_scale(1.0, "acceleration", n))
    assert froude_scale(1.0, "moment", n) == pytest.approx(froude_scale(1.0, "force", n) * froude_scale(1.0, "length", n))
    rng = np.random.default_rng(0)
    v = rng.normal(size=5)
    for q in FROUDE_EXPONENTS:
        np.testing.assert_allclose(froude_scale(froude_scale(v, q, 75), q, 75, inverse=True), v, rtol=1e-14)
    with pytest.raises(ValueError, match="quantity"):
        froude_scale(1.0, "colour", 75)
    with pytest.raises(ValueError, match="scale"):
        froude_scale(1.0, "length", 0)


def test_scaled_components_are_a_froude_model_of_the_same_sea():
    depth, n = 320.0, 75.0
    full = wave_components(lambda f: jonswap_spectrum(f, 6.0, 10.0), 0.05, 0.4, 50, seed=3, depth=depth)
    model = full.scaled(n)
    # dispersion still holds at model scale with the scaled depth
    np.testing.assert_allclose(model.k, wavenumber(model.omega, depth / n), rtol=1e-10)
    assert hs_from_components(model) == pytest.approx(hs_from_components(full) / n)
    t_full = np.linspace(0, 300, 31)
    np.testing.assert_allclose(model.elevation(froude_scale(t_full, "time", n)), full.elevation(t_full) / n, atol=1e-12)
