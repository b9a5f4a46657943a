"""Dense 6x6 linear algebra of the kernels: Gaussian elimination and the extreme eigenvalues of a symmetric matrix.

No LAPACK (numba's np.linalg needs SciPy): the systems are 6x6, written out here in loops.
"""
from __future__ import annotations

import math

import numpy as np

from ..jit import kernel


@kernel
def solve(M: np.ndarray, nrhs: int) -> bool:
    """Solve M[:, :6] X = M[:, 6:6+nrhs] in place (Gaussian elimination, partial pivoting); X replaces the
    right-hand sides. False for a singular matrix (a zero pivot); NaN entries give NaN."""
    for k in range(6):
        piv = k
        best = abs(M[k, k])
        for r in range(k + 1, 6):
            v = abs(M[r, k])
            if v > best:
                piv, best = r, v
        if best == 0.0:
            return False
        if piv != k:
            for j in range(k, 6 + nrhs):
                tmp = M[k, j]
                M[k, j] = M[piv, j]
                M[piv, j] = tmp
        inv = 1.0 / M[k, k]
        for r in range(k + 1, 6):
            f = M[r, k] * inv
            for j in range(k + 1, 6 + nrhs):
                M[r, j] -= f * M[k, j]
    for c in range(6, 6 + nrhs):
        for k in range(5, -1, -1):
            s = M[k, c]
            for j in range(k + 1, 6):
                s -= M[k, j] * M[j, c]
            M[k, c] = s / M[k, k]
    return True


@kernel
def solve_into(M: np.ndarray, out: np.ndarray) -> bool:
    """:func:`solve` with the one right-hand side M[:, 6]; the solution into ``out`` (NaN for a singular matrix)."""
    ok = solve(M, 1)
    for i in range(6):
        out[i] = M[i, 6] if ok else math.nan
    return ok


@kernel
def gram_extreme_eigenvalues(J: np.ndarray, S: np.ndarray, d: np.ndarray, e: np.ndarray) -> tuple:
    """(smallest, largest) eigenvalue of S = J^T J for a 6x6 J (the 2-norm condition number of J is
    sqrt(largest / smallest)). Householder tridiagonalisation and implicit QL (Numerical Recipes tred2/tqli,
    eigenvalues only); S (6x6), d, e (6) are scratch. NaN when QL does not converge."""
    n = 6
    for i in range(n):
        for j in range(i + 1):
            s = 0.0
            for k in range(n):
                s += J[k, i] * J[k, j]
            S[i, j] = s
            S[j, i] = s
    for i in range(n - 1, 0, -1):               # tred2: S -> tridiagonal (d, e), lower triangle used
        l = i - 1
        h = 0.0
        if l > 0:
            scale = 0.0
            for k in range(l + 1):
                scale += abs(S[i, k])
            if scale == 0.0:
                e[i] = S[i, l]
            else:
                for k in range(l + 1):
                    S[i, k] /= scale
                    h += S[i, k] * S[i, k]
                f = S[i, l]
                g = -math.sqrt(h) if f >= 0.0 else math.sqrt(h)
                e[i] = scale * g
                h -= f * g
                S[i, l] = f - g
                f = 0.0
                for j in range(l + 1):
                    g = 0.0
                    for k in range(j + 1):
                        g += S[j, k] * S[i, k]
                    for k in range(j + 1, l + 1):
                        g += S[k, j] * S[i, k]
                    e[j] = g / h
                    f += e[j] * S[i, j]
                hh = f / (h + h)
                for j in range(l + 1):
                    f = S[i, j]
                    g = e[j] - hh * f
                    e[j] = g
                    for k in range(j + 1):
                        S[j, k] -= f * e[k] + g * S[i, k]
        else:
            e[i] = S[i, l]
        d[i] = h
    for i in range(n):
        d[i] = S[i, i]
    for i in range(1, n):                        # tqli: e[i] couples d[i] and d[i + 1]
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    for l in range(n):
        it = 0
        while True:
            m = l
            while m < n - 1:
                dd = abs(d[m]) + abs(d[m + 1])
                if abs(e[m]) + dd == dd:
                    break
                m += 1
            if m == l:
                break
            it += 1
            if it > 60:
                return math.nan, math.nan
            g = (d[l + 1] - d[l]) / (2.0 * e[l])
            r = math.sqrt(g * g + 1.0) if abs(g) < 1e150 else abs(g)     # hypot, without its cost
            g = d[m] - d[l] + e[l] / (g + math.copysign(r, g))
            s = 1.0
            c = 1.0
            p = 0.0
            i = m - 1
            deflated = False
            while i >= l:
                f = s * e[i]
                b = c * e[i]
                r = math.sqrt(f * f + g * g)
                e[i + 1] = r
                if r == 0.0:
                    d[i + 1] -= p
                    e[m] = 0.0
                    deflated = True
                    break
                s = f / r
                c = g / r
                g = d[i + 1] - p
                r = (d[i] - g) * s + 2.0 * c * b
                p = s * r
                d[i + 1] = g + p
                g = c * r - b
                i -= 1
            if deflated:
                continue
            d[l] -= p
            e[l] = g
            e[m] = 0.0
    lo = d[0]
    hi = d[0]
    for i in range(1, n):
        lo = min(lo, d[i])
        hi = max(hi, d[i])
    return lo, hi
