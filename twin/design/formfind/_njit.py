"""numba's ``njit`` for the compiled goal kernels, or a pass-through where numba is missing
or switched off (``TWIN_FORMFIND_JIT=0``): then the numpy references run instead."""

from __future__ import annotations

import os

__all__ = ["ENABLED", "njit"]

try:  # numba is a dependency; the numpy path stays as the reference and the fallback
    from numba import njit

    ENABLED = os.environ.get("TWIN_FORMFIND_JIT", "1") != "0"
except ImportError:  # pragma: no cover - only without numba
    ENABLED = False

    def njit(*a, **k):  # noqa: D103
        return (lambda f: f) if not a or not callable(a[0]) else a[0]
