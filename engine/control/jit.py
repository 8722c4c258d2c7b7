"""numba's compilation for the control kernels, and the plain tuples they take."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar, cast

import numba

_F = TypeVar("_F", bound=Callable[..., object])
_T = TypeVar("_T", bound=tuple[object, ...])


def jit(func: _F) -> _F:
    """numba's nopython compilation, cached on disk: the kernels of `engine.control`.

    `loop_kernel.advance`, which calls into `estimator_kernel` from another file, is compiled
    its own way (it says why).
    """
    # numba ships no type information; keep the Python signature visible to mypy.
    return cast(_F, numba.njit(cache=True, nogil=True, error_model="numpy")(func))


def plain(values: _T) -> _T:
    """`values`, named tuples nested or not, as plain tuples, the form the kernels take.

    numba's dispatcher types a plain tuple in C but a named one in Python, at about 1 µs an
    element on every call: that would triple the cost of a `WheelLoop` step. The kernels only
    unpack the tuples, so the names stay for Python and the documentation.
    """
    return cast(_T, tuple(plain(v) if isinstance(v, tuple) else v for v in values))
