"""BLAS threads: one policy for the whole package (threadpoolctl).

The toolkit's linear algebra is many small dense factorisations, where BLAS
threads cost more than they give and make the last bits depend on the thread
count.  :func:`blas_capped` caps them around an entry point.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

from threadpoolctl import ThreadpoolController  # type: ignore[import-untyped]

__all__ = ["BLAS_THREADS", "blas_capped"]

#: Package policy: the solvers factor and solve dense systems of ~50 to
#: ~1000 unknowns, where BLAS threads only add synchronisation (issue 11: with
#: numpy/scipy's default threads on a loaded 2-core machine the Fr sweep ran
#: up to 7x slower), and the threads' reduction order changes the last bits,
#: so a run is reproducible only at a fixed thread count.  Inside the solvers'
#: public entry points (steady and its Newton, continuation, eigen and the
#: one-mesh eigenvalues, folds, method of lines and its rate fits) and the
#: command line BLAS is capped
#: at this many threads with threadpoolctl; the environment variable
#: ``NGF_SPECTRAL_BLAS_THREADS`` overrides it, 0 leaves BLAS alone.
BLAS_THREADS = int(os.environ.get("NGF_SPECTRAL_BLAS_THREADS", "1"))
_F = TypeVar("_F", bound=Callable[..., Any])
_controller: ThreadpoolController | None = None
_blas_libraries: list[Any] = []  # the controller's BLAS libraries (threadpoolctl LibController)
_controller_modules = -1  # len(sys.modules) when sys.modules was last looked at
_known_modules: set[str] = set()  # the names in sys.modules then
_capped_depth = 0
_restore: list[tuple[Any, int]] = []  # (library, its threads before the cap), restored by the outermost call


def _controller_stale() -> bool:
    """Whether the BLAS libraries may have changed since the controller was made: it was not
    made yet, or a compiled module was imported since (only a compiled module can load
    another BLAS: scipy ships its own OpenBLAS; the package's own lazy imports are Python
    and do not force a new ~2 ms scan, issue 23)."""
    global _controller_modules
    if _controller is None:
        return True
    if len(sys.modules) == _controller_modules:
        return False
    new = sys.modules.keys() - _known_modules
    _known_modules.update(new)
    _controller_modules = len(sys.modules)
    return any(str(getattr(sys.modules.get(name), "__file__", None) or "").endswith((".so", ".pyd", ".dylib"))
               for name in new)


def blas_capped(fn: _F) -> _F:
    """Run ``fn`` with BLAS capped at :data:`BLAS_THREADS` threads (restored after).

    The outermost call sets the limit and restores it when it returns; nested calls pay almost
    nothing.  A nested call looks again only if compiled modules were imported since: an import
    inside the capped region (the CLI imports scipy lazily) may load another BLAS -- scipy ships
    its own OpenBLAS -- which it then caps as well, leaving its restoring to the outermost call.
    Making a controller costs ~2 ms (7 ms the first time in a process), setting and restoring
    the threads a few us.
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        global _capped_depth
        if BLAS_THREADS <= 0:
            return fn(*args, **kwargs)
        stale = _controller_stale()
        if stale:
            _scan()
        if _capped_depth:
            if stale:
                _cap()  # a library loaded inside the capped region: capped now, restored by the outermost call
            return fn(*args, **kwargs)
        _cap()
        _capped_depth += 1
        try:
            return fn(*args, **kwargs)
        finally:
            _capped_depth -= 1
            for lib, n in reversed(_restore):
                lib.set_num_threads(n)
            _restore.clear()

    return wrapper  # type: ignore[return-value]


def _scan() -> None:
    """A new controller over the BLAS libraries loaded now."""
    global _controller, _controller_modules
    _known_modules.update(sys.modules.keys())
    _controller, _controller_modules = ThreadpoolController(), len(sys.modules)
    _blas_libraries[:] = [lib for lib in _controller.lib_controllers if lib.user_api == "blas"]


def _cap() -> None:
    """Every BLAS library not at the cap set to it, the threads it had kept for the outermost call to
    restore (set library by library: ThreadpoolController.limit builds the full info() of every
    library on the way in, ~30 us a call, issue 23); nothing to set when BLAS runs at the cap already
    (OPENBLAS_NUM_THREADS=1, say), and a library that cannot tell (None) is left alone."""
    kept = {lib.filepath for lib, _ in _restore}
    for lib in _blas_libraries:
        n = lib.num_threads
        if isinstance(n, int) and n != BLAS_THREADS:
            if lib.filepath not in kept:
                _restore.append((lib, n))
            lib.set_num_threads(BLAS_THREADS)
