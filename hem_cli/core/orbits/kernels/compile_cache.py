"""One stamp for the on-disk cache of every compiled kernel of the orbit solver.

numba (`cache=True`) keys a function's cached machine code on its own source file only, but a
kernel's code includes the kernels it calls, which live in other files (`rhs`, `elimination`,
`sdirk`, ...; `grids` and `forced` call them too) and constants they import (`lp_model`'s
STOP_SMOOTH): after a change to one of those, the callers' caches would still load the old code.
The locators below stamp each kernel's cache with the hash of all those files (SOURCES), so that
a change to any of them recompiles them all. They are numba's own locators (the user's
NUMBA_CACHE_DIR, the package's __pycache__, the user-wide cache, in numba's order) with that
stamp, put first in numba's list of locators for the files of SOURCES only; where numba's caching
internals are not as expected (another numba), numba's own stamps stay.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from numba.core import caching

_ORBITS = Path(__file__).resolve().parent.parent
SOURCES = tuple(sorted(_ORBITS.glob("kernels/*.py"))) + (_ORBITS / "grids.py", _ORBITS / "forced.py",
                                                         _ORBITS.parent / "lp_model.py")


def sources_stamp() -> bytes:
    """sha256 over the bytes of SOURCES, in order."""
    h = hashlib.sha256()
    for path in SOURCES:
        h.update(path.read_bytes())
    return h.digest()


_STAMP = sources_stamp()
_MINE = {str(p) for p in SOURCES}


class _SharedStamp:
    """A numba cache locator's mixin: the stamp of SOURCES, for their functions only."""

    def get_source_stamp(self):
        return _STAMP

    @classmethod
    def from_function(cls, py_func, py_file):
        if str(Path(py_file).resolve()) not in _MINE:
            return None
        return super().from_function(py_func, py_file)


def _install() -> None:
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)  # numba >= 0.59, older
    bases = [getattr(caching, n, None) for n in ("UserProvidedCacheLocator", "InTreeCacheLocator",
                                                  "UserWideCacheLocator")]
    if impl is None or not isinstance(getattr(impl, "_locator_classes", None), list) or None in bases:
        return
    if any(issubclass(c, _SharedStamp) for c in impl._locator_classes):
        return
    mine = [type(f"Shared{b.__name__}", (_SharedStamp, b), {}) for b in bases]
    impl._locator_classes[:0] = mine


_install()
