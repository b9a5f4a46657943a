"""Radiation memory: kernel from the damping table, Kung state-space fit, fit vs direct convolution."""
import math

import numpy as np
import pytest

from hexaglide_hil.sea.floater import load_floater
from hexaglide_hil.sea.radiation import (added_mass_from_damping, convolve_kernel, expm, fit_radiation,
                                     retardation_kernel)


def test_expm_matches_eigen_exponential():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(7, 7)) * 3.0
    lam, v = np.linalg.eig(a)
    ref = (v @ np.diag(np.exp(lam)) @ np.linalg.inv(v)).real
    assert np.allclose(expm(a), ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_kernel_of_analytic_damping():
    # B(w) = b0 * a^2/(a^2 + w^2)  <->  K(t) = b0 * a * exp(-a t) (cosine transform pair)
    b0, a = 2.0e6, 0.5
    w = np.linspace(0.0, 200.0, 200001)
    b = b0 * a * a / (a * a + w * w)
    t = np.array([0.0, 1.0, 3.0, 6.0])
    k = retardation_kernel(w, b, t)
    ref = b0 * a * np.exp(-a * t)
    assert np.allclose(k[1:], ref[1:], rtol=1e-2)


@pytest.fixture(scope="module")
def oc4():
    return load_floater()


@pytest.mark.parametrize("dofs", [(2, 2), (4, 4), (0, 0), (0, 4)])
def test_state_space_fit_reproduces_kernel_and_damping(oc4, dofs):
    b = oc4.radiation[dofs]
    fit = fit_radiation(oc4.rad_omega, b, tol=oc4.radiation_tol)
    assert np.all(np.linalg.eigvals(fit.a).real < 0), "fitted radiation model must be stable"
    assert fit.kernel_nrmse < 0.02
    assert fit.damping_nrmse < 0.03
    # Kramers-Kronig: the fit's added-mass offset matches the one computed from the table
    w = np.array([0.3, 0.6, 1.0, 1.5])
    da_fit = fit.added_mass_offset(w)
    da_tab = added_mass_from_damping(oc4.rad_omega, b, w, 0.0)
    scale = np.max(np.abs(da_tab)) + 1e-30
    assert np.max(np.abs(da_fit - da_tab)) / scale < 0.05
    print(f"B{dofs[0] + 1}{dofs[1] + 1}: order {fit.order}, kernel NRMSE {fit.kernel_nrmse:.4f}, "
          f"damping NRMSE {fit.damping_nrmse:.4f}")


@pytest.mark.parametrize("dof", [2, 4])
def test_state_space_matches_direct_convolution(oc4, dof):
    """F_r(t) = int K(t - tau) v(tau) d tau: state-space model vs direct convolution of the table kernel."""
    b = oc4.radiation[(dof, dof)]
    fit = fit_radiation(oc4.rad_omega, b)
    dt = 0.05
    t = np.arange(0.0, 200.0, dt)
    # test input: a ramped multi-sine velocity with an impulsive kick
    v = (0.3 * np.sin(0.45 * t) + 0.2 * np.sin(1.1 * t + 0.4) + 0.1 * np.sin(2.0 * t)) * np.minimum(t / 20.0, 1.0)
    v[int(60 / dt)] += 2.0
    k_tab = retardation_kernel(oc4.rad_omega, b, np.arange(0.0, 150.0, dt))
    f_conv = convolve_kernel(k_tab, dt, v)
    # state space with a first-order-hold exact discretization
    n = fit.order
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n] = fit.a * dt
    aug[:n, n] = fit.b * dt
    aug[n, n + 1] = 1.0
    e = expm(aug)
    phi, g0, g1 = e[:n, :n], e[:n, n], e[:n, n + 1]
    z = np.zeros(n)
    f_ss = np.zeros_like(t)
    for i in range(1, t.size):
        z = phi @ z + g0 * v[i - 1] + g1 * (v[i] - v[i - 1])
        f_ss[i] = fit.c @ z
    err = np.linalg.norm(f_ss - f_conv) / np.linalg.norm(f_conv)
    print(f"DoF {dof}: state-space vs convolution NRMSE {err:.4f}")
    assert err < 0.03


def test_bad_tables_are_rejected():
    with pytest.raises(ValueError, match="strictly increasing"):
        fit_radiation([0.1, 0.1, 0.3], [1.0, 2.0, 0.0])
    with pytest.raises(ValueError, match="identically zero"):
        fit_radiation([0.1, 0.2, 0.3], [0.0, 0.0, 0.0])
