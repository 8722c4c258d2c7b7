"""The least singular value of a small square matrix, signed by its determinant, in numba.

The workspace's SINGULAR test needs it per pose (`engine.workspace_kernel`): LAPACK's SVD costs
several µs a call from a compiled loop; this costs about as much as the other five tests
together. docs/workspace.md ("Parallel singularities") says why it is exact where it decides.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

SINGULAR_SQUARINGS = 3
"""(MᵀM)⁻¹ is squared this often before the power iteration: each step then counts for
2³ = 8 steps of plain power iteration on it."""
SINGULAR_ITERATIONS = 6
"""Power steps on ((MᵀM)⁻¹)⁸: 48 plain steps, each shrinking the estimate's excess over σₙ by
(σₙ/σₙ₋₁)⁴ or better. Near a singularity σₙ₋₁ is several times σₙ, so that the estimate is exact
there; where σₙ₋₁ ≈ σₙ it lies between them. tests/engine/test_singularity.py checks it against
LAPACK's SVD."""


@numba.njit(inline="always", error_model="numpy")
def signed_least_singular_value(
    matrix: FloatArray,
    lu: FloatArray,
    gram: FloatArray,
    square: FloatArray,
    order: IntArray,
    x: FloatArray,
) -> float:
    """σₙ of the (n, n) ``matrix`` M with the sign of det M; 0 where a pivot vanishes, NaN
    where M is not finite.

    LU with partial pivoting gives the sign and M⁻¹; power iteration on G = (MᵀM)⁻¹ = M⁻¹M⁻ᵀ
    (through its eighth power), started from the column of its largest diagonal entry, gives
    σₙ from above: xᵀGx ≤ 1/σₙ² for unit x. ``lu``, ``gram``, ``square`` (n, n), ``order`` and
    ``x`` (n,) are scratch."""
    sign = _factor(matrix, lu, order)
    if sign == 0.0 or math.isnan(sign):  # singular, or not finite
        return sign
    _invert(lu, order, square, x, gram[0])  # M⁻¹ in ``square``
    _gram(square, gram)  # G = M⁻¹M⁻ᵀ
    size = matrix.shape[0]
    trace = 0.0
    for i in range(size):
        trace += gram[i, i]
    # Over its trace G's powers stay ≤ 1; for a symmetric G, G² is the Gram matrix of G's rows.
    for i in range(size):
        for j in range(size):
            gram[i, j] /= trace
    _gram(gram, lu)
    for _ in range(SINGULAR_SQUARINGS - 1):
        _gram(lu, square)
        for i in range(size):
            for j in range(size):
                lu[i, j] = square[i, j]
    start = 0
    for i in range(size):
        if lu[i, i] > lu[start, start]:
            start = i
    for i in range(size):
        x[i] = lu[i, start]
    # G⁸'s eigenvalues lie in (0, 1] and its largest is ≥ 6⁻⁸: no normalising is needed on
    # the way, x shrinks by at most 6⁻⁴⁸ in all.
    for _ in range(SINGULAR_ITERATIONS):
        for i in range(size):
            v = 0.0
            for j in range(size):
                v += lu[i, j] * x[j]
            square[0, i] = v
        for i in range(size):
            x[i] = square[0, i]
    _normalise(x)
    rayleigh = 0.0  # xᵀGx of the unit x, G over its trace
    for i in range(size):
        v = 0.0
        for j in range(size):
            v += gram[i, j] * x[j]
        rayleigh += x[i] * v
    return sign / math.sqrt(rayleigh * trace)


@numba.njit(inline="always", error_model="numpy")
def determinant_sign(matrix: FloatArray, lu: FloatArray, order: IntArray) -> float:
    """The sign of det M of the (n, n) ``matrix``, the one `signed_least_singular_value`
    carries: 0 where a pivot vanishes, NaN where M is not finite. ``lu`` (n, n) and ``order``
    (n,) are scratch."""
    return _factor(matrix, lu, order)


@numba.njit(inline="always", error_model="numpy")
def _factor(matrix: FloatArray, lu: FloatArray, order: IntArray) -> float:
    """PM = LU in ``lu`` (L's unit diagonal implied), P in ``order`` (row k of PM is row
    order[k] of M); returns the sign of det M, 0 where a pivot vanishes, NaN if one is NaN."""
    size = matrix.shape[0]
    sign = 1.0
    for i in range(size):
        order[i] = i
        for j in range(size):
            lu[i, j] = matrix[i, j]
    for k in range(size):
        pivot = k
        for i in range(k + 1, size):
            if abs(lu[i, k]) > abs(lu[pivot, k]):
                pivot = i
        if not abs(lu[pivot, k]) > 0.0:
            return 0.0 if lu[pivot, k] == 0.0 else math.nan
        if pivot != k:
            for j in range(size):
                lu[k, j], lu[pivot, j] = lu[pivot, j], lu[k, j]
            order[k], order[pivot] = order[pivot], order[k]
            sign = -sign
        if lu[k, k] < 0.0:
            sign = -sign
        per_pivot = 1.0 / lu[k, k]
        for i in range(k + 1, size):
            f = lu[i, k] * per_pivot
            lu[i, k] = f
            for j in range(k + 1, size):
                lu[i, j] -= f * lu[k, j]
    return sign


@numba.njit(inline="always", error_model="numpy")
def _invert(
    lu: FloatArray, order: IntArray, out: FloatArray, x: FloatArray, per_pivot: FloatArray
) -> None:
    """M⁻¹ into ``out`` from `_factor`'s LU and order, a column at a time: Ly = Pe_c, Uz = y.
    ``x`` and ``per_pivot`` (n,) are scratch."""
    size = lu.shape[0]
    for i in range(size):
        per_pivot[i] = 1.0 / lu[i, i]
    for c in range(size):
        for i in range(size):
            v = 1.0 if order[i] == c else 0.0
            for j in range(i):
                v -= lu[i, j] * x[j]
            x[i] = v
        for i in range(size - 1, -1, -1):
            v = x[i]
            for j in range(i + 1, size):
                v -= lu[i, j] * x[j]
            x[i] = v * per_pivot[i]
        for i in range(size):
            out[i, c] = x[i]


@numba.njit(inline="always", error_model="numpy")
def _gram(a: FloatArray, out: FloatArray) -> None:
    """AAᵀ into ``out`` (symmetric: each entry computed once)."""
    size = a.shape[0]
    for i in range(size):
        for j in range(i, size):
            v = 0.0
            for k in range(size):
                v += a[i, k] * a[j, k]
            out[i, j] = v
            out[j, i] = v


@numba.njit(inline="always", error_model="numpy")
def _normalise(x: FloatArray) -> None:
    norm = 0.0
    for i in range(x.shape[0]):
        norm += x[i] * x[i]
    scale = 1.0 / math.sqrt(norm)
    for i in range(x.shape[0]):
        x[i] *= scale
