"""6-DoF linear floating-body model in the Cummins form, full scale, plain numpy (no ROS).

    (M + A_inf) x'' + C_r z + B_lin x' + B_quad x'|x'| + (C_hs + C_grav + K_moor) x = F_exc(t) + F_ext(t)
    z' = A_r z + B_r x'                  (radiation memory, fitted by :mod:`hexaglide_hil.sea.radiation`)

x = [surge, sway, heave, roll, pitch, yaw] of the floater's reference point (on the still water line, SWL), earth
axes = the rig's base axes (REP-103, z up); rotations are small angles, used as roll/pitch/yaw. Forces and moments
are about the reference point. Wave heading is fixed along +x (waves aligned with the wind tunnel's flow).

Integration: the linear part (everything except quadratic damping and inputs) is discretized *exactly* for the
fixed step dt (``Phi = expm(F dt)``, ``Gamma = int_0^dt expm(F s) ds G``, inputs held over the step); the
quadratic damping and the inputs enter as a zero-order hold evaluated at the start of the step (wave excitation is
sampled at mid-step, which makes the wave forcing second-order accurate). Unconditionally stable for the linear
part; a step is two small mat-vec products.

Parameters come from ``config/floaters/<name>.yaml`` (:func:`load_floater`), where each number is marked as
published (with its source) or as an estimate (with its derivation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from hexaglide_kinematics.configio import ConfigError, Section, load_yaml

from .radiation import RadiationFit, RadiationModel, expm, fit_radiation

__all__ = ["DOF_NAMES", "FloaterParams", "FloaterModel", "load_floater", "estimate_long_wave_tables",
           "rigid_body_mass_matrix"]

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
_DOF_INDEX = {n: i for i, n in enumerate(DOF_NAMES)}


def rigid_body_mass_matrix(components: list[dict[str, Any]]) -> tuple[np.ndarray, float, np.ndarray]:
    """6x6 rigid-body mass matrix about the reference point (origin) from point-mass/inertia components.

    Each component: ``mass`` [kg], ``com`` (3,) [m] from the reference point, ``inertia_com`` (3,) principal
    moments about its own COM, axes parallel to the earth axes [kg m^2]. Returns (M, total mass, system COM).
    """
    m_tot = 0.0
    first = np.zeros(3)
    inertia = np.zeros((3, 3))
    for c in components:
        m = float(c["mass"])
        r = np.asarray(c["com"], dtype=float)
        inertia += np.diag(np.asarray(c["inertia_com"], dtype=float)) + m * (r @ r * np.eye(3) - np.outer(r, r))
        m_tot += m
        first += m * r
    com = first / m_tot
    # [[m I, -m skew(r_G)], [m skew(r_G), I_O]]: F = m (a + alpha x r_G)  ->  F = m a - m skew(r_G) alpha
    sk = np.array([[0, -com[2], com[1]], [com[2], 0, -com[0]], [-com[1], com[0], 0]])
    mm = np.zeros((6, 6))
    mm[:3, :3] = m_tot * np.eye(3)
    mm[:3, 3:] = -m_tot * sk
    mm[3:, :3] = m_tot * sk
    mm[3:, 3:] = inertia
    return mm, m_tot, com


def estimate_long_wave_tables(omega: np.ndarray, rho: float, g: float, rho_v: float, a11: float, c33: float,
                              i_wp: float, d_surge: float, d_heave: float, z_surge: float
                              ) -> tuple[dict[int, np.ndarray], dict[tuple[int, int], np.ndarray]]:
    """ILLUSTRATIVE excitation coefficients and radiation damping of a semi-submersible (deep water, heading 0).

    Long-wave (G. I. Taylor / Froude-Krylov) estimates per unit wave amplitude, ``eta = Re(e^{i w t})`` at x = 0::

        X1 = i (rho V + A11) w^2 exp(-k d_surge)               surge: inertia force of the displaced water + added mass
        X3 = C33 exp(-k d_heave)                               heave: hydrostatic pressure decaying with depth
        X5 = z_surge X1 + i k rho g I_wp exp(-k d_heave)       pitch: surge force at its lever + tilted water plane

    and the radiation damping from them by the Haskind relation (Newman 1962; deep water, C_g = g / (2 w)):
    ``B33 = k w |X3|^2 / (2 rho g^2)`` (axisymmetric), ``B11 = k w |X1|^2 / (4 rho g^2)``,
    ``B55 = k w |X5|^2 / (4 rho g^2)``, ``B15 = k w Re(X1 conj(X5)) / (4 rho g^2)``; sway/roll by the platform's
    3-fold symmetry (B22 = B11, B44 = B55, B24 = -B15). These are estimates, NOT published hydrodynamic data
    (no diffraction, no interference between columns); they give excitation and damping that are mutually
    consistent and of a plausible order of magnitude.
    Returns ({dof: complex X(w)}, {(i, j): B_ij(w)}).
    """
    w = np.asarray(omega, dtype=float)
    k = w * w / g
    x1 = 1j * (rho_v + a11) * w ** 2 * np.exp(-k * d_surge)
    x3 = c33 * np.exp(-k * d_heave) + 0j
    x5 = z_surge * x1 + 1j * k * rho * g * i_wp * np.exp(-k * d_heave)
    b11 = k * w * np.abs(x1) ** 2 / (4 * rho * g ** 2)
    b33 = k * w * np.abs(x3) ** 2 / (2 * rho * g ** 2)
    b55 = k * w * np.abs(x5) ** 2 / (4 * rho * g ** 2)
    b15 = k * w * np.real(x1 * np.conj(x5)) / (4 * rho * g ** 2)
    exc = {0: x1, 2: x3, 4: x5}
    rad = {(0, 0): b11, (1, 1): b11, (2, 2): b33, (3, 3): b55, (4, 4): b55, (0, 4): b15, (1, 3): -b15}
    return exc, rad


@dataclass
class FloaterParams:
    """Full-scale floater parameters (SI, reference point on the SWL); see the config file for sources."""

    name: str
    source: str
    rho: float
    g: float
    water_depth: float
    mass: np.ndarray               # (6, 6) rigid-body mass matrix about the reference point
    total_mass: float
    com: np.ndarray                # (3,) system centre of mass from the reference point
    added_mass: np.ndarray         # (6, 6) infinite-frequency added mass A_inf
    hydrostatic: np.ndarray        # (6, 6) C_hs incl. the gravity term when configured
    mooring: np.ndarray            # (6, 6) linearized mooring stiffness
    damping_linear: np.ndarray     # (6, 6) additional linear damping
    damping_quadratic: np.ndarray  # (6,) quadratic drag coefficients [N s^2/m^2, N m s^2/rad^2]
    exc_omega: np.ndarray          # (n,) [rad/s]
    excitation: np.ndarray         # (6, n) complex force per unit wave amplitude [N/m, N m/m]
    rad_omega: np.ndarray          # (m,) [rad/s]
    radiation: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)   # (i, j) -> B_ij(w)
    radiation_tol: float = 0.02
    radiation_max_order: int = 10

    def with_changes(self, **kw) -> "FloaterParams":
        """A copy with some fields replaced (tests, studies)."""
        return replace(self, **kw)

    def with_added_damping(self, zeta) -> "FloaterParams":
        """A copy with linear damping added per DoF, ``zeta`` (6,) as a fraction of critical at the DoF's coupled
        natural frequency: ``B_jj += 2 zeta_j omega_j (M + A_inf)_jj`` (the emulator's stabilization,
        docs/sea_model.md; DoFs without a finite natural period get none)."""
        z = np.asarray(zeta, dtype=float).reshape(6)
        if not np.any(z):
            return self
        periods, _ = self.natural_periods_coupled()
        b = self.damping_linear.copy()
        for j in range(6):
            if z[j] > 0 and math.isfinite(periods[j]):
                b[j, j] += 2.0 * z[j] * (2 * math.pi / periods[j]) * self.inertia_total[j, j]
        return replace(self, damping_linear=b)

    @property
    def stiffness(self) -> np.ndarray:
        return self.hydrostatic + self.mooring

    @property
    def inertia_total(self) -> np.ndarray:
        return self.mass + self.added_mass

    def natural_periods_diagonal(self) -> np.ndarray:
        """T_i = 2 pi sqrt((M_ii + A_ii) / K_ii) per DoF (inf where K_ii <= 0)."""
        kd = np.diag(self.stiffness)
        md = np.diag(self.inertia_total)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(kd > 0, 2 * math.pi * np.sqrt(md / np.where(kd > 0, kd, 1.0)), np.inf)

    def natural_periods_coupled(self) -> tuple[np.ndarray, np.ndarray]:
        """Undamped coupled modes: periods and mode shapes of K v = w^2 (M + A_inf) v (periods sorted as DoFs:
        the mode whose largest normalized component is DoF i is reported at index i)."""
        lam, vec = np.linalg.eig(np.linalg.solve(self.inertia_total, self.stiffness))
        lam = lam.real
        vec = vec.real
        periods = np.full(6, np.inf)
        shapes = np.zeros((6, 6))
        scale = np.sqrt(np.diag(self.inertia_total))
        for m in range(6):
            dom = int(np.argmax(np.abs(vec[:, m]) * scale))
            if lam[m] > 0:
                periods[dom] = 2 * math.pi / math.sqrt(lam[m])
            shapes[:, dom] = vec[:, m]
        return periods, shapes

    def excitation_at(self, omega) -> np.ndarray:
        """(6, len(omega)) complex excitation per unit amplitude, linear interpolation (0 outside the table)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.zeros((6, omega.size), dtype=complex)
        for i in range(6):
            re = np.interp(omega, self.exc_omega, self.excitation[i].real, left=0.0, right=0.0)
            im = np.interp(omega, self.exc_omega, self.excitation[i].imag, left=0.0, right=0.0)
            out[i] = re + 1j * im
        return out


def _mat6(sec: Section, name: str, default: Any = ...) -> np.ndarray:
    """A 6x6 matrix given as ``{diagonal: [6], off_diagonal: [[i, j, value], ...]}`` (symmetric)."""
    if not sec.has(name) and default is not ...:
        return np.array(default, dtype=float)
    s = sec.section(name)
    m = np.diag(s.vector("diagonal", 6, default=[0.0] * 6))
    for n, item in enumerate(s.raw("off_diagonal", [])):
        if not (isinstance(item, (list, tuple)) and len(item) == 3 and all(isinstance(v, (int, float)) for v in item)
                and int(item[0]) in range(6) and int(item[1]) in range(6)):
            raise ConfigError(f"{s.where}: {s.key('off_diagonal')}[{n}]: expected [i, j, value] with i, j in 0..5, "
                              f"got {item!r}")
        i, j, v = int(item[0]), int(item[1]), float(item[2])
        m[i, j] = v
        m[j, i] = v
    return m


def _dof(sec: Section, key: str, name: Any) -> int:
    if isinstance(name, str) and name in _DOF_INDEX:
        return _DOF_INDEX[name]
    if isinstance(name, int) and 0 <= name < 6:
        return name
    raise sec.fail(key, f"a DoF name in {list(DOF_NAMES)} or an index 0..5", name)


def load_floater(name: str = "floaters/oc4_deepcwind.yaml") -> FloaterParams:
    """Load and validate a floater file (errors name the key and the expected value)."""
    if not name.endswith((".yaml", ".yml")):
        name = f"floaters/{name}.yaml"
    data, path = load_yaml(name)
    root = Section(data, path.name)
    env = root.section("environment")
    rho = env.number("rho_water", min=1.0)
    g = env.number("gravity", min=0.1)
    depth = env.number("water_depth", min=1.0)
    mp = root.section("mass_properties")
    comps = []
    raw_comps = mp.raw("components")
    if not isinstance(raw_comps, list) or not raw_comps:
        raise mp.fail("components", "a non-empty list of {name, mass, com, inertia_com}", raw_comps)
    for n, c in enumerate(raw_comps):
        cs = Section(c, path.name, f"mass_properties.components[{n}]")
        comps.append({"mass": cs.number("mass", min=0.0, min_exclusive=True), "com": cs.vector("com", 3),
                      "inertia_com": cs.vector("inertia_com", 3)})
    mass, m_tot, com = rigid_body_mass_matrix(comps)
    added = _mat6(root, "added_mass_inf")
    hydro = _mat6(root, "hydrostatic")
    if root.section("hydrostatic").boolean("add_gravity_restoring", default=True):
        # -m g z_G for roll and pitch (gravity term not contained in C_hs of a panel code; docs/sea_model.md, "Floater parameters")
        hydro[3, 3] += -m_tot * g * com[2]
        hydro[4, 4] += -m_tot * g * com[2]
    moor = _mat6(root, "mooring")
    blin = _mat6(root, "damping_linear")
    bq = np.array(root.section("damping_quadratic").vector("diagonal", 6))

    ex = root.section("excitation")
    ex_w = np.array(ex.vector("omega"))
    if ex_w.size < 2 or np.any(np.diff(ex_w) <= 0) or ex_w[0] <= 0:
        raise ex.fail("omega", "a strictly increasing list of >= 2 frequencies > 0 rad/s", ex.raw("omega"))
    excitation = np.zeros((6, ex_w.size), dtype=complex)
    dofs = ex.section("dofs")
    for key in dofs.data:
        i = _dof(dofs, key, key)
        d = dofs.section(key)
        amp = np.array(d.vector("amplitude", ex_w.size))
        ph = np.array(d.vector("phase", ex_w.size))
        excitation[i] = amp * np.exp(1j * ph)

    rad = root.section("radiation")
    rad_w = np.array(rad.vector("omega"))
    if rad_w.size < 3 or np.any(np.diff(rad_w) <= 0) or rad_w[0] < 0:
        raise rad.fail("omega", "a strictly increasing list of >= 3 frequencies >= 0 rad/s", rad.raw("omega"))
    tables: dict[tuple[int, int], np.ndarray] = {}
    entries = rad.raw("entries", [])
    if not isinstance(entries, list):
        raise rad.fail("entries", "a list of {dofs: [i, j], b: [...]}", entries)
    for n, e in enumerate(entries):
        es = Section(e, path.name, f"radiation.entries[{n}]")
        pair = es.raw("dofs")
        if not (isinstance(pair, list) and len(pair) == 2):
            raise es.fail("dofs", "a pair [i, j] of DoF names or indices", pair)
        i, j = _dof(es, "dofs", pair[0]), _dof(es, "dofs", pair[1])
        b = np.array(es.vector("b", rad_w.size))
        tables[(i, j)] = b
        if i != j:
            tables[(j, i)] = b
    return FloaterParams(
        name=root.string("name"), source=str(root.raw("source", "")), rho=rho, g=g, water_depth=depth,
        mass=mass, total_mass=m_tot, com=com, added_mass=added, hydrostatic=hydro, mooring=moor,
        damping_linear=blin, damping_quadratic=bq, exc_omega=ex_w, excitation=excitation, rad_omega=rad_w,
        radiation=tables, radiation_tol=rad.number("fit_tolerance", 0.02, min=1e-4, max=0.5),
        radiation_max_order=rad.integer("max_order", 10, min=2, max=30))


class FloaterModel:
    """The time-domain Cummins model with a fixed step ``dt`` [s, full scale] (module doc)."""

    def __init__(self, params: FloaterParams, dt: float, radiation: bool = True):
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"FloaterModel: dt: expected a finite step > 0 s, got {dt}")
        self.p = params
        self.dt = float(dt)
        fits: dict[tuple[int, int], RadiationFit] = {}
        if radiation:
            for key, b in params.radiation.items():
                if np.any(b != 0):
                    fits[key] = fit_radiation(params.rad_omega, b, tol=params.radiation_tol,
                                              max_order=params.radiation_max_order)
        self.rad = RadiationModel(fits)
        nr = self.rad.n
        self.n_states = 12 + nr
        mi = np.linalg.inv(params.inertia_total)
        self.m_inv = mi
        f = np.zeros((self.n_states, self.n_states))
        f[0:6, 6:12] = np.eye(6)
        f[6:12, 0:6] = -mi @ params.stiffness
        f[6:12, 6:12] = -mi @ params.damping_linear
        if nr:
            f[6:12, 12:] = -mi @ self.rad.c
            f[12:, 6:12] = self.rad.b
            f[12:, 12:] = self.rad.a
        gin = np.zeros((self.n_states, 6))
        gin[6:12] = mi
        self.f_cont = f
        self.g_cont = gin
        aug = np.zeros((self.n_states + 6, self.n_states + 6))
        aug[:self.n_states, :self.n_states] = f * self.dt
        aug[:self.n_states, self.n_states:] = gin * self.dt
        e = expm(aug)
        self.phi = np.ascontiguousarray(e[:self.n_states, :self.n_states])
        self.gamma = np.ascontiguousarray(e[:self.n_states, self.n_states:])
        self._bq = params.damping_quadratic.copy()
        self._quad = bool(np.any(self._bq != 0))
        self.state = np.zeros(self.n_states)

    # ------------------------------------------------------------------ state access
    @property
    def x(self) -> np.ndarray:
        return self.state[0:6]

    @property
    def v(self) -> np.ndarray:
        return self.state[6:12]

    def reset(self, x0=None, v0=None) -> None:
        self.state = np.zeros(self.n_states)
        if x0 is not None:
            self.state[0:6] = x0
        if v0 is not None:
            self.state[6:12] = v0

    def quadratic_force(self, v: np.ndarray) -> np.ndarray:
        return -self._bq * v * np.abs(v) if self._quad else np.zeros(6)

    def acceleration(self, state: np.ndarray, force: np.ndarray) -> np.ndarray:
        """x'' for a state and the total external force (excitation + external; quadratic drag added here)."""
        u = force + self.quadratic_force(state[6:12])
        return self.f_cont[6:12] @ state + self.m_inv @ u

    def step_state(self, state: np.ndarray, force: np.ndarray) -> np.ndarray:
        """One step from ``state`` with the external force held over the step (quadratic drag at step start)."""
        u = force + self.quadratic_force(state[6:12]) if self._quad else force
        return self.phi @ state + self.gamma @ u

    def step(self, force: np.ndarray) -> np.ndarray:
        self.state = self.step_state(self.state, force)
        return self.state

    # ------------------------------------------------------------------ frequency domain
    def rao(self, omega: float, use_fit: bool = True) -> np.ndarray:
        """(6,) complex linear response per unit wave amplitude at ``omega`` [rad/s] (quadratic drag ignored):
        ``[-w^2 (M + A_inf) + i w (K_r(i w) + B_lin) + K] X = F_exc(w)``, radiation from the fitted model
        (``use_fit``) or from the damping table with Kramers-Kronig added mass."""
        p = self.p
        if use_fit:
            kr = self.rad.transfer(omega)
        else:
            from .radiation import added_mass_from_damping
            kr = np.zeros((6, 6), dtype=complex)
            for (i, j), b in p.radiation.items():
                bb = float(np.interp(omega, p.rad_omega, b, left=0.0, right=0.0))
                da = float(added_mass_from_damping(p.rad_omega, b, [omega], 0.0)[0])
                kr[i, j] = bb + 1j * omega * da
        h = -omega ** 2 * p.inertia_total + 1j * omega * (kr + p.damping_linear) + p.stiffness
        return np.linalg.solve(h, p.excitation_at([omega])[:, 0])
