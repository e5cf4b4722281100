"""The one decorator of the core's scalar kernels.

``@kernel`` compiles a function with ``numba.njit(cache=True)`` when numba imports and JIT is
not disabled (``NUMBA_DISABLE_JIT=1``); otherwise the function runs as plain Python.  Every
equation is written once, as a kernel; the public functions validate their input and call it.

``@kernel(inline=True)`` is for the small building blocks (3 x 3 products, a cross product, a
block of the geometry vector): numba inlines them into their callers, which then keep their
3 x 3 temporaries without a call, a reference count or a copy per use (the arithmetic is the
same operations in the same order, so the numbers are the same to the last bit).

``@kernel(python=f)`` is for the few linear-algebra primitives (3 x 3 products and solves)
whose loops are what numba compiles best but what Python runs worst: without the JIT the
numpy routine ``f`` that computes the same product is used instead.  No equation of the paper
is written that way.
"""
from __future__ import annotations

try:                                                   # pragma: no cover - depends on install
    import numba
    ENABLED = not numba.config.DISABLE_JIT
except ImportError:                                    # pragma: no cover
    numba = None
    ENABLED = False


def kernel(fun=None, *, python=None, inline=False):
    """Compile ``fun`` with numba (cached on disk) or return it (or ``python``) unchanged."""
    def wrap(f):
        if ENABLED:
            return numba.njit(cache=True, inline='always' if inline else 'never')(f)
        return f if python is None else python
    return wrap(fun) if fun is not None else wrap
