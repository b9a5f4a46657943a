"""Radiation memory of a floating body: retardation kernel from a damping table and its state-space realization.

Cummins (1962): the radiation force is ``A_inf x'' + int_0^t K(t - tau) x'(tau) d tau`` with the retardation kernel

    K(t) = (2 / pi) int_0^inf B(omega) cos(omega t) d omega                                   (1)

(Cummins 1962; docs/sea_model.md, "Radiation memory"). The convolution is replaced by a linear state-space model ``z' = A z + B u``,
``F_r = C z`` whose impulse response is ``K(t) = C exp(A t) B``. Method used here (impulse-invariant Kung /
Hankel-SVD realization, Kung 1978; see Taghipour, Perez & Moan 2008 for its use on radiation kernels):

1. K(t) is sampled at ``t_k = k Ts`` from the table by (1), B linear between table points (exact per-segment
   cosine transform, no aliasing), 0 at omega = 0 and beyond the table.
2. Hankel matrix ``H_ij = K((i + j) Ts)``; SVD ``H = U S V^T``; for order n the observability and controllability
   factors ``O = U_n S_n^1/2``, ``Q = S_n^1/2 V_n^T`` give ``C = O[0]``, ``B = Q[:, 0]`` and
   ``A_d = pinv(O[:-1]) O[1:]`` (shift invariance), so that ``K(k Ts) = C A_d^k B``.
3. Continuous ``A = log(A_d) / Ts`` (eigen-decomposition; the realization is impulse-invariant, no bilinear warp).
4. The order is the smallest n in [2, max_order] whose continuous realization is stable and whose normalized RMS
   kernel error ``||K_fit - K||_2 / ||K||_2`` on the sample grid is below ``tol``; otherwise the best valid order.

The frequency response of the fit ``K(i w) = C (i w I - A)^-1 B = B_fit(w) + i w (A_fit(w) - A_inf)`` gives the
damping and (Kramers-Kronig) frequency-dependent added mass the fit implies; :class:`RadiationFit` reports both
errors (``kernel_nrmse``, ``damping_nrmse``). Plain numpy, no ROS.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["retardation_kernel", "added_mass_from_damping", "expm", "hankel_svd", "kung_realization", "fit_radiation",
           "RadiationFit", "RadiationModel", "convolve_kernel"]


def _table(omega, b) -> tuple[np.ndarray, np.ndarray]:
    w = np.asarray(omega, dtype=float).ravel()
    bb = np.asarray(b, dtype=float).ravel()
    if w.shape != bb.shape or w.size < 3:
        raise ValueError(f"radiation table: expected omega and B of the same length >= 3, got {w.size} and {bb.size}")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(bb))) or np.any(np.diff(w) <= 0) or w[0] < 0:
        raise ValueError("radiation table: expected finite values and strictly increasing omega >= 0 rad/s")
    if w[0] > 0:  # B(0) = 0 for a body with a free surface (no radiation at zero frequency)
        w = np.concatenate(([0.0], w))
        bb = np.concatenate(([0.0], bb))
    return w, bb


def retardation_kernel(omega, b, t) -> np.ndarray:
    """K(t) by eq. (1) from a damping table B(omega), B linear between the table points and 0 outside.

    The cosine transform of the piecewise-linear B is evaluated exactly per segment (no time aliasing, which a
    trapezoidal sum on the table grid would cause with period 2 pi / d omega)::

        int_w0^w1 B cos(w t) dw = [B sin(w t) / t + s cos(w t) / t^2]_w0^w1,   s = (b1 - b0) / (w1 - w0)
    """
    w, bb = _table(omega, b)
    if bb[-1] != 0.0:  # close the table: B falls linearly to 0 over one more interval
        w = np.concatenate((w, [w[-1] + (w[-1] - w[-2])]))
        bb = np.concatenate((bb, [0.0]))
    t = np.asarray(t, dtype=float)
    tt = np.abs(t).reshape(-1)
    out = np.empty(tt.shape)
    w0, w1, b0, b1 = w[:-1], w[1:], bb[:-1], bb[1:]
    slope = (b1 - b0) / (w1 - w0)
    small = tt * w[-1] < 1e-6
    out[small] = np.sum(0.5 * (b0 + b1) * (w1 - w0))
    ts = tt[~small][:, None]
    if ts.size:
        sin_part = (b1 * np.sin(w1 * ts) - b0 * np.sin(w0 * ts)) / ts
        # cos(w1 t) - cos(w0 t) = -2 sin((w1 + w0) t / 2) sin((w1 - w0) t / 2), stable for small t
        cos_diff = -2.0 * np.sin(0.5 * (w1 + w0) * ts) * np.sin(0.5 * (w1 - w0) * ts)
        out[~small] = np.sum(sin_part + slope * cos_diff / ts ** 2, axis=1)
    return (2.0 / math.pi) * out.reshape(t.shape)


def added_mass_from_damping(omega_tab, b_tab, omega, a_inf: float, t_max: float = 600.0,
                            dt: float | None = None) -> np.ndarray:
    """Frequency-dependent added mass from the damping table (Kramers-Kronig, Ogilvie 1964):
    ``A(w) = A_inf - (1/w) int_0^inf K(t) sin(w t) dt`` (trapezoidal rule up to ``t_max``)."""
    w_tab, _ = _table(omega_tab, b_tab)
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if dt is None:
        dt = math.pi / (8.0 * max(w_tab[-1], float(omega.max())))
    t = np.arange(0.0, t_max + dt, dt)
    k = retardation_kernel(omega_tab, b_tab, t)
    s = np.sin(np.multiply.outer(omega, t)) * k
    integral = np.sum(0.5 * (s[:, 1:] + s[:, :-1]) * dt, axis=1)
    return a_inf - integral / omega


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a degree-18 Taylor series (||A/2^s||_1 <= 0.5)."""
    a = np.asarray(a, dtype=float)
    norm = np.linalg.norm(a, 1)
    s = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    x = a / (2.0 ** s)
    n = a.shape[0]
    term = np.eye(n)
    out = np.eye(n)
    for k in range(1, 19):
        term = term @ x / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def hankel_svd(k_samples: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SVD of the Hankel matrix H_ij = K[i + j] (i, j < len / 2)."""
    h = np.asarray(k_samples, dtype=float)
    m = h.size // 2
    idx = np.arange(m)
    return np.linalg.svd(h[idx[:, None] + idx[None, :]])


def kung_realization(k_samples: np.ndarray, ts: float, order: int, svd=None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete realization (A_d, B, C) of order ``order`` with ``k_samples[j] ~= C A_d^j B`` (Hankel SVD)."""
    m = np.asarray(k_samples).size // 2
    if order < 1 or order >= m:
        raise ValueError(f"kung_realization: order: expected 1 <= order < {m}, got {order}")
    u, s, vt = svd if svd is not None else hankel_svd(k_samples)
    sq = np.sqrt(s[:order])
    obs = u[:, :order] * sq
    ctr = sq[:, None] * vt[:order]
    c = obs[0].copy()
    b = ctr[:, 0].copy()
    ad = np.linalg.lstsq(obs[:-1], obs[1:], rcond=None)[0]
    return ad, b, c


def _d2c(ad: np.ndarray, ts: float) -> np.ndarray | None:
    """A = log(A_d) / Ts; None when A_d has an eigenvalue on/outside the unit circle or on the negative real axis."""
    lam, vec = np.linalg.eig(ad)
    if np.any(np.abs(lam) >= 1.0 - 1e-9) or np.any((np.abs(lam.imag) < 1e-12) & (lam.real <= 0)):
        return None
    a = (vec @ np.diag(np.log(lam)) @ np.linalg.inv(vec)) / ts
    if np.max(np.abs(a.imag)) > 1e-6 * max(1.0, np.max(np.abs(a.real))):
        return None
    a = a.real
    if np.any(np.linalg.eigvals(a).real >= 0):
        return None
    return a


@dataclass
class RadiationFit:
    """One fitted kernel K_ij(t) = C exp(A t) B with its fit diagnostics."""

    a: np.ndarray            # (n, n) continuous state matrix [1/s]
    b: np.ndarray            # (n,) input vector (input: velocity of DoF j)
    c: np.ndarray            # (n,) output vector (output: radiation force of DoF i)
    ts: float                # kernel sampling period used by the fit [s]
    t: np.ndarray            # sample times [s]
    k_table: np.ndarray      # K(t) from the table by eq. (1)
    kernel_nrmse: float      # ||K_fit - K_table|| / ||K_table|| on t
    damping_nrmse: float     # ||B_fit - B_table|| / ||B_table|| on the table's frequencies
    omega_table: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    b_table: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))

    @property
    def order(self) -> int:
        return int(self.a.shape[0])

    def kernel(self, t) -> np.ndarray:
        """K_fit(t) = C exp(A t) B (eigen-decomposition, vectorized over t)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        lam, vec = np.linalg.eig(self.a)
        cl = self.c @ vec
        br = np.linalg.solve(vec, self.b)
        return (np.exp(np.multiply.outer(t, lam)) @ (cl * br)).real

    def transfer(self, omega) -> np.ndarray:
        """K(i w) = C (i w I - A)^-1 B, complex (...,)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        n = self.order
        out = np.empty(omega.shape, dtype=complex)
        for i, w in enumerate(omega.ravel()):
            out.ravel()[i] = self.c @ np.linalg.solve(1j * w * np.eye(n) - self.a, self.b)
        return out

    def damping(self, omega) -> np.ndarray:
        """Radiation damping implied by the fit, B_fit(w) = Re K(i w)."""
        return self.transfer(omega).real

    def added_mass_offset(self, omega) -> np.ndarray:
        """A_fit(w) - A_inf = Im K(i w) / w."""
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        return self.transfer(omega).imag / omega


def fit_radiation(omega, b, ts: float | None = None, t_max: float | None = None, max_order: int = 12,
                  tol: float = 0.02) -> RadiationFit:
    """Fit the state-space radiation model of one damping table B(omega) (module doc, steps 1-4).

    ``ts`` defaults to pi / (4 omega_max) of the table (4 samples per period of the highest tabulated frequency),
    ``t_max`` to the time where |K| has decayed below 0.1 % of its peak (at most 200 samples). Results are cached
    per table (the same table is often fitted for several couplings and runs).
    """
    key = (np.asarray(omega, float).tobytes(), np.asarray(b, float).tobytes(), ts, t_max, max_order, tol)
    hit = _FIT_CACHE.get(key)
    if hit is not None:
        return copy.deepcopy(hit)
    fit = _fit_radiation(omega, b, ts, t_max, max_order, tol)
    if len(_FIT_CACHE) > 64:
        _FIT_CACHE.clear()
    _FIT_CACHE[key] = copy.deepcopy(fit)
    return fit


_FIT_CACHE: dict = {}


def _fit_radiation(omega, b, ts, t_max, max_order, tol) -> RadiationFit:
    w, bb = _table(omega, b)
    if np.all(bb == 0):
        raise ValueError("fit_radiation: the damping table is identically zero (no radiation to fit)")
    if ts is None:
        ts = math.pi / (4.0 * w[-1])
    if t_max is None:
        t_probe = np.arange(0, 2000) * ts
        kp = np.abs(retardation_kernel(w, bb, t_probe))
        above = np.nonzero(kp > 1e-3 * kp.max())[0]
        t_max = t_probe[min(above[-1] + 1, t_probe.size - 1)] * 1.5
    n_s = int(min(200, max(40, math.ceil(t_max / ts))))
    n_s += n_s % 2
    t = np.arange(n_s) * ts
    k = retardation_kernel(w, bb, t)
    knorm = float(np.linalg.norm(k))
    best: RadiationFit | None = None
    svd = hankel_svd(k)
    for order in range(2, min(max_order, n_s // 2 - 1) + 1):
        ad, bv, cv = kung_realization(k, ts, order, svd)
        a = _d2c(ad, ts)
        if a is None:
            continue
        fit = RadiationFit(a=a, b=bv, c=cv, ts=ts, t=t, k_table=k, kernel_nrmse=0.0, damping_nrmse=0.0,
                           omega_table=w, b_table=bb)
        fit.kernel_nrmse = float(np.linalg.norm(fit.kernel(t) - k) / knorm)
        if best is None or fit.kernel_nrmse < best.kernel_nrmse - 1e-12:
            best = fit
        if fit.kernel_nrmse < tol:
            best = fit
            break
    if best is None:
        raise ValueError("fit_radiation: no stable realization found up to order "
                         f"{max_order}; check the damping table (smooth, decaying to 0 at the highest frequency)")
    bt = bb[1:] if w[0] == 0 else bb
    wt = w[1:] if w[0] == 0 else w
    best.damping_nrmse = float(np.linalg.norm(best.damping(wt) - bt) / np.linalg.norm(bt))
    return best


class RadiationModel:
    """All fitted kernels of a body assembled into one state-space block (6-DoF in, 6-DoF force out).

    ``z' = A z + B v``, ``F_rad = C z`` (the radiation-memory force on the left-hand side of the Cummins equation).
    ``fits`` maps (i, j) -> RadiationFit: force in DoF i from velocity of DoF j.
    """

    def __init__(self, fits: dict[tuple[int, int], RadiationFit], ndof: int = 6):
        self.fits = dict(fits)
        self.ndof = ndof
        n = sum(f.order for f in self.fits.values())
        self.n = n
        self.a = np.zeros((n, n))
        self.b = np.zeros((n, ndof))
        self.c = np.zeros((ndof, n))
        o = 0
        for (i, j), f in sorted(self.fits.items()):
            r = slice(o, o + f.order)
            self.a[r, r] = f.a
            self.b[r, j] = f.b
            self.c[i, r] = f.c
            o += f.order

    def transfer(self, omega: float) -> np.ndarray:
        """(6, 6) complex K(i w) of the assembled model."""
        out = np.zeros((self.ndof, self.ndof), dtype=complex)
        for (i, j), f in self.fits.items():
            out[i, j] = f.transfer(omega)[0]
        return out

    def steady_state(self, omega: float, v_complex: np.ndarray) -> np.ndarray:
        """Complex radiation state amplitude for a harmonic velocity ``Re(v e^{i w t})``."""
        if self.n == 0:
            return np.zeros(0, dtype=complex)
        return np.linalg.solve(1j * omega * np.eye(self.n) - self.a, self.b @ v_complex)


def convolve_kernel(kernel_samples: np.ndarray, dt: float, u: np.ndarray) -> np.ndarray:
    """Direct convolution ``y(t_n) = int_0^t_n K(t_n - tau) u(tau) d tau`` by the trapezoidal rule (reference)."""
    k = np.asarray(kernel_samples, dtype=float)
    u = np.asarray(u, dtype=float)
    n = u.size
    y = np.zeros(n)
    for i in range(1, n):
        m = min(i, k.size - 1)
        seg = k[:m + 1] * u[i - np.arange(m + 1)]
        y[i] = dt * (seg.sum() - 0.5 * (seg[0] + seg[-1]))
    return y
