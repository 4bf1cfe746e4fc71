"""The compiled kernels' on-disk cache is stamped with all the sources their code is built from
(`orbits.kernels.compile_cache`): numba's own stamp is the function's file alone, so a change to
a kernel that another file's kernel calls would leave the caller's cache on the old code."""

from numba.core.registry import CPUDispatcher

from hem_cli.core.orbits import forced, grids, kernels
from hem_cli.core.orbits.kernels import compile_cache, elimination, harmonics, layout, rhs, rows, sdirk


def _dispatchers():
    for mod in (layout, rhs, elimination, harmonics, sdirk, rows, grids, forced):
        for value in vars(mod).values():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == mod.__name__:
                yield value


def test_every_kernel_cache_carries_the_stamp_of_all_kernel_sources():
    found = list(_dispatchers())
    assert len(found) > 20  # the kernels of all six modules and of grids and forced
    stamp = compile_cache.sources_stamp()
    for fn in found:
        locator = fn._cache._impl.locator
        assert isinstance(locator, compile_cache._SharedStamp), fn
        assert locator.get_source_stamp() == stamp
    files = {str(p) for p in compile_cache.SOURCES}
    for mod in (layout, rhs, elimination, harmonics, sdirk, rows, grids, forced, kernels):
        assert mod.__file__ in files
    assert compile_cache.__file__.replace("compile_cache", "layout") in files


def test_the_stamp_changes_with_any_source(tmp_path, monkeypatch):
    copies = []
    for p in compile_cache.SOURCES:
        q = tmp_path / f"{len(copies)}.py"
        q.write_bytes(p.read_bytes())
        copies.append(q)
    monkeypatch.setattr(compile_cache, "SOURCES", tuple(copies))
    before = compile_cache.sources_stamp()
    assert before == compile_cache._STAMP
    copies[-1].write_bytes(copies[-1].read_bytes() + b"\n")  # lp_model.py: its constants are compiled in
    assert compile_cache.sources_stamp() != before
