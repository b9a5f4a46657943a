"""Floater (Cummins model, full scale): config, natural periods by free decay, regular-wave response vs RAO."""
import copy
import math

import numpy as np
import pytest
import yaml

from hexaglide_hil.sea.floater import (FloaterModel, estimate_long_wave_tables, load_floater,
                                   rigid_body_mass_matrix)
from hexaglide_kinematics.configio import ConfigError, find_config


@pytest.fixture(scope="module")
def oc4():
    return load_floater()


def _zero_crossing_period(y: np.ndarray, dt: float, n_cycles: int = 6) -> float:
    s = np.sign(y)
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0][:n_cycles + 1]
    tc = (idx + (-y[idx]) / (y[idx + 1] - y[idx])) * dt
    assert tc.size >= 3, "too few oscillations in the free decay"
    return float(np.mean(np.diff(tc)))


def _free_decay(params, dof: int, x0: float, dt: float, t_end: float, radiation: bool = True) -> np.ndarray:
    m = FloaterModel(params, dt, radiation=radiation)
    st = np.zeros(m.n_states)
    st[dof] = x0
    out = np.empty(int(t_end / dt))
    f = np.zeros(6)
    for i in range(out.size):
        st = m.step_state(st, f)
        out[i] = st[dof]
    return out


def test_config_values_and_published_natural_frequencies(oc4):
    # [PUB] values (Robertson et al. 2014, docs/sea_model.md) must be in the model as given
    assert oc4.added_mass[0, 0] == 6.49e6 and oc4.added_mass[2, 2] == 1.47e7 and oc4.added_mass[4, 4] == 7.21e9
    assert oc4.mooring[0, 0] == 7.08e4 and oc4.mooring[2, 2] == 1.91e4 and oc4.mooring[4, 4] == 8.73e7
    assert oc4.hydrostatic[2, 2] == 3.836e6
    # gravity term added to pitch: C55 = -3.776e8 - m g z_G
    assert oc4.hydrostatic[4, 4] == pytest.approx(-3.776e8 - oc4.total_mass * oc4.g * oc4.com[2])
    # surge-pitch coupling of the rigid-body mass about the SWL point
    assert oc4.mass[0, 4] == pytest.approx(oc4.total_mass * oc4.com[2])
    f = 1.0 / oc4.natural_periods_diagonal()
    print("uncoupled natural frequencies [Hz]: surge %.4f heave %.4f pitch %.4f" % (f[0], f[2], f[4]))
    # published OC4 natural frequencies (Robertson et al. 2014): surge 0.0093, heave 0.0578, pitch 0.0373 Hz
    assert f[0] == pytest.approx(0.0093, rel=0.02)
    assert f[2] == pytest.approx(0.0578, rel=0.02)
    assert f[4] == pytest.approx(0.0373, rel=0.02)


def test_rigid_body_mass_matrix_parallel_axis():
    mm, m, com = rigid_body_mass_matrix([{"mass": 2.0, "com": [0.0, 0.0, -3.0], "inertia_com": [1.0, 1.0, 0.5]}])
    assert m == 2.0 and np.allclose(com, [0, 0, -3])
    assert mm[4, 4] == pytest.approx(1.0 + 2.0 * 9.0)
    assert mm[0, 4] == pytest.approx(2.0 * -3.0) and mm[1, 3] == pytest.approx(-2.0 * -3.0)
    assert np.allclose(mm, mm.T)


def test_tables_in_config_regenerate_from_their_estimate(oc4):
    """The illustrative tables in the YAML are exactly what estimate_long_wave_tables gives (reproducible)."""
    data = yaml.safe_load(open(find_config("floaters/oc4_deepcwind.yaml")))
    est = data["excitation"]["estimate"]
    exc, rad = estimate_long_wave_tables(oc4.exc_omega, **est)
    for dof, x in exc.items():
        assert np.allclose(oc4.excitation[dof], x, rtol=1e-4, atol=1e-6 * np.abs(x).max())
    for key, b in rad.items():
        assert np.allclose(oc4.radiation[key], b, rtol=1e-4, atol=1e-6 * np.abs(b).max())


@pytest.mark.parametrize("dof,x0", [(2, 1.0), (4, math.radians(3.0))])
def test_free_decay_reproduces_natural_period(oc4, dof, x0):
    """Heave and pitch free decay vs T = 2 pi sqrt((M + A) / K) (within 2 %)."""
    dt = 0.005 * math.sqrt(75.0)          # the model step at 200 Hz, 1:75, in full-scale seconds
    # (a) the period formula for the DoF alone: couplings removed, no radiation memory
    p = oc4.with_changes(mass=np.diag(np.diag(oc4.mass)))
    t_formula = float(p.natural_periods_diagonal()[dof])
    t_a = _zero_crossing_period(_free_decay(p, dof, x0, dt, 8 * t_formula, radiation=False), dt)
    # (b) the full model: radiation memory (A(w) differs slightly from A_inf) and surge-pitch coupling
    t_coupled = float(oc4.natural_periods_coupled()[0][dof])
    t_b = _zero_crossing_period(_free_decay(oc4, dof, x0, dt, 8 * t_coupled), dt)
    print(f"DoF {dof}: formula {t_formula:.3f} s, decay {t_a:.3f} s; coupled eigen {t_coupled:.3f} s, "
          f"full-model decay {t_b:.3f} s")
    assert t_a == pytest.approx(t_formula, rel=0.02)
    assert t_b == pytest.approx(t_coupled, rel=0.02)
    # (c) uncoupled pitch with radiation memory against the formula, too
    t_c = _zero_crossing_period(_free_decay(p, dof, x0, dt, 8 * t_formula), dt)
    assert t_c == pytest.approx(t_formula, rel=0.02)


@pytest.mark.parametrize("period", [8.0, 14.0, 25.0])
def test_regular_wave_response_matches_rao(oc4, period):
    """Steady regular-wave response of the time-domain model vs the frequency-domain RAO (fitted radiation)."""
    # linear model (no quadratic drag) with 5 % of critical damping per DoF so the transient dies out in the run
    p = oc4.with_changes(damping_quadratic=np.zeros(6))
    k = np.diag(p.stiffness)
    mdiag = np.diag(p.inertia_total)
    zeta = 0.05
    p = p.with_changes(damping_linear=p.damping_linear + np.diag(2 * zeta * np.sqrt(np.maximum(k, 0) * mdiag)))
    dt = 0.005 * math.sqrt(75.0)
    m = FloaterModel(p, dt)
    w = 2 * math.pi / period
    x_exc = p.excitation_at([w])[:, 0]
    t_end = 8.0 / (zeta * 2 * math.pi / 107.0) / 2.0     # ~4 e-folds of the slowest (surge) transient... x2
    t_ramp = 200.0
    n = int(t_end / dt)
    st = np.zeros(m.n_states)
    hist = np.empty((n, 6))
    for i in range(n):
        tm = (i + 0.5) * dt
        ramp = 0.5 * (1 - math.cos(math.pi * min(tm / t_ramp, 1.0)))
        st = m.step_state(st, (x_exc * np.exp(1j * w * tm)).real * ramp)
        hist[i] = st[0:6]
    t = (np.arange(n) + 1) * dt
    sel = t > t_end - 10 * period
    basis = np.stack([np.cos(w * t[sel]), -np.sin(w * t[sel]), np.ones(sel.sum())], axis=1)
    rao_fit = m.rao(w, use_fit=True)
    rao_tab = m.rao(w, use_fit=False)
    for dof in (0, 2, 4):
        coef, *_ = np.linalg.lstsq(basis, hist[sel, dof], rcond=None)
        sim = coef[0] + 1j * coef[1]
        print(f"T {period:5.1f} s DoF {dof}: |X| sim {abs(sim):.4g} RAO(fit) {abs(rao_fit[dof]):.4g} "
              f"RAO(table) {abs(rao_tab[dof]):.4g}; phase sim {math.degrees(np.angle(sim)):.1f} "
              f"RAO {math.degrees(np.angle(rao_fit[dof])):.1f} deg")
        assert abs(sim - rao_fit[dof]) <= 0.02 * abs(rao_fit[dof]) + 1e-9
        # the state-space fit against the table itself (Kramers-Kronig added mass): within 3 %
        assert abs(rao_fit[dof] - rao_tab[dof]) <= 0.03 * abs(rao_tab[dof]) + 1e-9


def test_config_errors_name_the_key(tmp_path):
    data = yaml.safe_load(open(find_config("floaters/oc4_deepcwind.yaml")))
    bad = copy.deepcopy(data)
    bad["mooring"]["diagonal"] = [1.0, 2.0]
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match=r"mooring\.diagonal"):
        load_floater(str(f))
    bad = copy.deepcopy(data)
    bad["radiation"]["entries"][0]["dofs"] = ["surge", "sideways"]
    f.write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match=r"radiation\.entries\[0\]\.dofs"):
        load_floater(str(f))
    bad = copy.deepcopy(data)
    bad["mass_properties"]["components"][0]["mass"] = -1.0
    f.write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match=r"components\[0\]\.mass"):
        load_floater(str(f))
