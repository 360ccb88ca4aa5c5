"""Layer 2: numba kernels (arrays and scalars in, arrays out) and their plain numpy twins."""

from __future__ import annotations

import os

#: how long the one-time compile of the kernels takes on a 2-core machine (s, measured: what
#: the console announces before the first simulation of a cold cache)
COMPILE_S = (30, 90)


def jit_cache_cold() -> bool:
    """True when a kernel has no numba cache yet: the next simulation compiles it first (once
    per installation and numba version, :data:`COMPILE_S`); False under NUMBA_DISABLE_JIT."""
    from numba.core.registry import CPUDispatcher

    from ..calibration import comparison
    from . import exact, newmark, signal

    for module in (newmark, exact, signal, comparison):
        for fn in vars(module).values():
            if not isinstance(fn, CPUDispatcher):
                continue
            index = getattr(getattr(getattr(fn, "_cache", None), "_cache_file", None),
                            "_index_path", None)  # fmt: skip
            if isinstance(index, str) and not os.path.exists(index):
                return True
    return False
