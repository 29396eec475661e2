"""The coupling law's direct form compiled (numba), with the arm's terms fused in where the arm
has compiled tree dynamics.

``direct_form`` solves ``[M_P; J_C] qdd = [-b_P; acc - (Jdot qd)_C]`` by LU with partial pivoting,
returns the scale-free singularity measure ``det(A) / prod ||A_i||`` and writes ``qdd`` and
``tau = M_A qdd + b_A`` (:mod:`passivearm.coupling` has the NumPy path it mirrors). ``spec`` is
the layout, an int64 array ``[n, k, r, passive[k], rows[r], active[r]]``: ``rows[i] < 6`` is a row
of the tip's spatial Jacobian (linear rows, then angular), ``rows[i] >= 6`` is joint
``rows[i] - 6``. A controlled row of ``J`` shorter than ``zero_row`` (linear) or
``zero_row_angular`` (angular) is a coordinate that does not move: measure 0. Where the measure is
0, ``tau`` and ``qdd`` are left as they were; a non-finite input gives a non-finite measure.

``tree_motion`` is the same with ``M, b, J, Jdot qd`` computed first by
:func:`passivearm.models.tree.terms_into`: the whole law as one call, which is what makes the law
on a 6-joint URDF arm cost little more than the dynamics it needs (issue 12). It is compiled for
one signature only (contiguous float64 arrays), so that anything else -- a list, another dtype, a
strided view -- raises TypeError at the call instead of compiling a new version, and the caller
checks and converts only then; shapes and finiteness it checks itself (a NaN measure).
"""

from __future__ import annotations

import numba
import numpy as np

from . import _numba_cache
from .models import tree

# The fused kernel compiles models/tree.py's recursions in: its cache is stale when either file changes.
_numba_cache.drop_stale(__file__, (__file__, tree.__file__))
_jit = numba.njit(cache=True, nogil=True, error_model="numpy")
TIP_ROWS = 6


@_jit
def eliminate(A, rhs, n):
    """Gaussian elimination with partial pivoting of ``A[:n, :n] x = rhs[:n]`` in place (``A``
    becomes its upper triangle, ``rhs`` the right side to match); returns the determinant (0 for a
    zero pivot, and the elimination stops there)."""
    det = 1.0
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(A[i, c]) > abs(A[p, c]):
                p = i
        if A[p, c] == 0.0:
            return 0.0
        if p != c:
            for j in range(n):
                A[c, j], A[p, j] = A[p, j], A[c, j]
            rhs[c], rhs[p] = rhs[p], rhs[c]
            det = -det
        det *= A[c, c]
        for i in range(c + 1, n):
            f = A[i, c] / A[c, c]
            if f == 0.0:
                continue
            for j in range(c + 1, n):
                A[i, j] -= f * A[c, j]
            rhs[i] -= f * rhs[c]
    return det


@_jit
def back_substitute(A, rhs, n, x):
    """``x[:n]`` from the upper triangle that :func:`eliminate` left."""
    for i in range(n - 1, -1, -1):
        total = rhs[i]
        for j in range(i + 1, n):
            total -= A[i, j] * x[j]
        x[i] = total / A[i, i]


@_jit
def direct_form(M, b, J, Jdqd, acc, spec, zero_row, zero_row_angular, tau, qdd):
    n, k, r = spec[0], spec[1], spec[2]
    A, rhs = np.empty((n, n)), np.empty(n)
    for i in range(k):
        for j in range(n):
            A[i, j] = M[spec[3 + i], j]
        rhs[i] = -b[spec[3 + i]]
    for i in range(r):
        row = spec[3 + k + i]
        if row < TIP_ROWS:
            for j in range(n):
                A[k + i, j] = J[row, j]
            rhs[k + i] = acc[i] - Jdqd[row]
        else:
            for j in range(n):
                A[k + i, j] = 0.0
            A[k + i, row - TIP_ROWS] = 1.0
            rhs[k + i] = acc[i]
    scale, degenerate = 1.0, False
    for i in range(n):
        total = 0.0
        for j in range(n):
            total += A[i, j] * A[i, j]
        norm = np.sqrt(total)
        scale *= norm
        if i >= k:
            row = spec[3 + i]  # spec[3 + k + (i - k)]
            if row < TIP_ROWS and norm <= (zero_row if row < 3 else zero_row_angular):
                degenerate = True
    det = eliminate(A, rhs, n)
    measure = 0.0 if (degenerate or scale <= 0.0 or det == 0.0) else det / scale
    if measure != 0.0:
        back_substitute(A, rhs, n, qdd)
        for i in range(r):
            a = spec[3 + k + r + i]
            total = b[a]
            for j in range(n):
                total += M[a, j] * qdd[j]
            tau[i] = total
    return measure


_VECTOR, _INTS = numba.float64[::1], numba.int64[::1]
_ARRAY3 = numba.float64[:, :, ::1]
_SIGNATURE = numba.float64(_VECTOR, _INTS, _ARRAY3, _ARRAY3, _ARRAY3, numba.float64[:, ::1], _INTS, numba.float64,
                           numba.float64, _VECTOR, _VECTOR, _VECTOR, _VECTOR, _VECTOR)


@numba.njit(_SIGNATURE, cache=True, nogil=True, error_model="numpy")
def tree_motion(P, I, R, V, X, Y, spec, zero_row, zero_row_angular, q, qd, acc, tau, qdd):
    n = I[0]
    if q.shape[0] != n or qd.shape[0] != n or acc.shape[0] != spec[2] or tau.shape[0] != spec[2] or qdd.shape[0] != n:
        return np.nan
    total = 0.0
    for i in range(n):
        total += q[i] + qd[i]
    for i in range(acc.shape[0]):
        total += acc[i]
    if not np.isfinite(total):
        return np.nan
    J, Jdqd = np.empty((6, n)), np.empty(6)
    tree.terms_into(P, I, R, V, X, Y, q, qd, J, Jdqd)
    return direct_form(Y[:n], Y[2 * n + 1], J, Jdqd, acc, spec, zero_row, zero_row_angular, tau, qdd)
