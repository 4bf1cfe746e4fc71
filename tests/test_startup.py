"""A command imports what its own path needs (benchmarks/bench_startup.py times it): the steps of
the chain run without pandas, dask, scipy.stats or matplotlib, and what replaced them gives the
same numbers."""

import json
from enum import Enum
import subprocess
import sys

import numpy as np
import pytest

from conftest import DATA, ROOT

PROBE = """
import json, sys
from hem_cli.cli import app
seen = []
for args in json.loads(sys.argv[1]):
    try:
        app(args, standalone_mode=False)
    except SystemExit:
        pass
    seen.append(sorted(m for m in ("pandas", "dask", "scipy.stats", "scipy.signal", "scipy.optimize",
                                   "matplotlib", "numba", "pydantic") if m in sys.modules))
import pint
print(json.dumps([seen, pint.compat.HAS_DASK, sorted(m for m in sys.modules if m.startswith("hem_cli.cli."))]))
"""


def test_the_steps_of_the_chain_import_no_heavy_module_they_do_not_use(tmp_path):
    """One process runs chamber, identify, stiffness and fit-ogden in turn (each step's modules
    stay loaded for the next): none imports pandas, dask, scipy.stats, scipy.signal, matplotlib,
    numba or pydantic (typer's coercion of options), nor the modules of the other commands;
    scipy.optimize only where a fit needs it (stiffness: the rubber chain's NNLS, which fit-ogden
    then finds loaded); pint, which they import where the cache of its answers has none (test
    below), has no dask support."""
    steps = [
        ["chamber", "--pv", DATA / "chamber_pv.csv", "--piston", DATA / "chamber_piston.csv", "-o", "c.yaml"],
        ["identify", "inertia-track", *(DATA / f"track_level{k}.csv" for k in (1, 2, 3)), "-o", "i.yaml"],
        ["stiffness", DATA / "spring_fd.csv", "--factor", "1.4", "--loss-angle", "4deg", "--at-frequency", "10Hz",
         "-o", "s.yaml"],
        ["fit-ogden", "--uniaxial", DATA / "treloar1944_uniaxial.csv", "--terms", "2", "-o", "o.yaml"],
    ]
    done = subprocess.run([sys.executable, "-c", PROBE, json.dumps([[str(a) for a in s] for s in steps])],
                          cwd=tmp_path, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                          env={"PYTHONPATH": str(ROOT), "PATH": "", "XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert done.returncode == 0, done.stderr  # an empty cache of pint's answers: the steps import pint
    seen, has_dask, commands = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen == [[], [], ["scipy.optimize"], ["scipy.optimize"]]
    assert has_dask is False
    assert commands == [f"hem_cli.cli.{m}"
                        for m in ("chamber", "common", "fit_ogden", "identify", "plain_values", "stiffness")]
    assert all((tmp_path / f).exists() for f in ("s.yaml", "c.yaml", "i.yaml", "o.yaml"))  # each step ran


def test_the_table_of_commands_is_what_their_modules_register():
    """`hem` builds a command when it is looked up, from the module `COMMANDS` names: every command
    of every module there is in the table, in the order the modules registered into one app give."""
    import typer

    from hem_cli.cli import COMMANDS, app

    whole = typer.Typer()
    for module in dict.fromkeys(COMMANDS.values()):
        __import__(f"hem_cli.cli.{module}", fromlist=["register"]).register(whole)
    names = list(typer.main.get_command(whole).commands)
    assert names == list(COMMANDS)
    assert list(typer.main.get_command(app).commands) == names
    lazy = typer.main.get_command(app).commands
    assert "sweep" in lazy and "nope" not in lazy and len(lazy) == len(names)
    assert lazy["simulate"].name == "simulate" and lazy["identify"].commands["decoupler"].name == "decoupler"


def test_pint_keeps_its_dask_support_where_dask_is_imported_already():
    code = ("import sys, dask; from hem_cli.units import parse_quantity; v = parse_quantity('2 mm', 'm'); "
            "import pint; print(v, 'dask' in sys.modules, pint.compat.HAS_DASK)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": ""}, check=True).stdout.split()
    assert out == ["0.002", "True", "True"]


def test_the_arrow_view_reads_what_to_numpy_reads():
    pa = pytest.importorskip("pyarrow")
    from hem_cli.tables import _float64_view

    values = np.random.default_rng(0).normal(size=1000)
    whole = pa.array(values, type=pa.float64())
    for chunk in (whole, whole.slice(3, 500), whole.slice(997)):  # slices start at an offset
        assert np.array_equal(_float64_view(chunk), chunk.to_numpy(zero_copy_only=False))


def test_scipy_special_gives_the_quantiles_scipy_stats_gave():
    from scipy import special, stats

    dof = np.arange(1, 400)
    assert np.array_equal(special.stdtrit(dof, 0.975), stats.t.ppf(0.975, dof))
    F = np.r_[np.linspace(0.0, 40.0, 81), np.inf]
    for d2 in (1, 2, 7, 50, 97):
        assert np.array_equal(special.fdtrc(2, d2, F), stats.f.sf(F, 2, d2))


UNITS = """
import json, sys
from hem_cli.errors import InputError
from hem_cli.units import conversion_factor, from_si
out = [conversion_factor("MPa", "Pa"), conversion_factor("mm^5/N", "m^5/N"), from_si(2.903e5, "N/mm")]
try:
    conversion_factor("wibble", "m")
except InputError as exc:
    out.append(str(exc))
print(json.dumps([out, "pint" in sys.modules]))
"""


def test_a_later_process_has_pints_answers_without_pint(tmp_path):
    """pint's conversion factors and SI units are kept in the user's cache folder: a second
    process gives the same numbers, bit for bit, without importing pint (the chain's steps start
    0.5 s of CPU sooner); a bad unit still goes to pint (its error is never kept); a damaged
    cache file is ignored and rewritten; HEM_UNITS_CACHE=0 turns it off."""
    env = {"PYTHONPATH": str(ROOT), "PATH": "", "XDG_CACHE_HOME": str(tmp_path)}

    def run(**extra):
        done = subprocess.run([sys.executable, "-c", UNITS], capture_output=True, text=True, check=True,
                              env={**env, **extra})
        return json.loads(done.stdout)

    first, imported = run()
    assert imported and first[:3] == [1e6, 1e-15, 290.3] and "unknown unit 'wibble'" in first[3]
    (cache,) = (tmp_path / "hem").glob("units-*.json")
    assert "wibble" not in cache.read_text()
    good = {"mm^5/N", "MPa", "N/mm"}
    assert all(u in cache.read_text() for u in good)
    again, imported = run()
    assert again == first and imported  # the bad unit imports pint
    code = UNITS.replace('    conversion_factor("wibble", "m")', '    pass')
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    numbers, imported = json.loads(done.stdout)
    assert numbers == first[:3] and not imported
    cache.write_text("{not json", encoding="utf-8")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert json.loads(done.stdout) == [first[:3], True] and json.loads(cache.read_text())["factor MPa\nPa"] == 1e6
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                          env={**env, "HEM_UNITS_CACHE": "0"})
    assert json.loads(done.stdout) == [first[:3], True]


def _typer_params(command):
    """(command, parameter) of every typer parameter in a command tree, help options included."""
    import typer

    for param in command.params + [command.get_help_option(typer.Context(command))]:
        if getattr(param, "type_descriptor", None) is not None:
            yield command, param
    for sub in getattr(command, "commands", {}).values():
        yield from _typer_params(sub)


def _texts():
    """Words a command line may give a number option: plain, signed, exponents, and what typer
    refuses or reads its own way (blanks, underscores, hex, nan, overflow)."""
    rng = np.random.default_rng(3)
    words = ["0", "-0", "3", "-3", "007", "+3", " 3", "3 ", "3.0", "1.4", "-1.4", ".5", "5.", "1e-8", "1E5", "+1.5e+3",
             "1e999", "-1e999", "1e-999", "nan", "inf", "-inf", "0x10", "1_000", "abc", "", " ", "1,5", "１２",
             "99999999999999999999", "123456789012345678", "1e308", "2.2250738585072014e-308", "0.1e1", "e5", "1e",
             "true", "False", "yes", "1.", "-.5", "--1", "1e+", "1.2.3"]
    alphabet = list("0123456789.eE-+")
    for _ in range(400):
        words.append("".join(rng.choice(alphabet, size=rng.integers(1, 9))))
    digits = list("0123456789")
    for _ in range(200):
        words.append(f"{''.join(rng.choice(digits, size=rng.integers(1, 18)))}.{''.join(rng.choice(digits, size=rng.integers(1, 18)))}"
                     f"e{rng.integers(-320, 320)}")
    return words


def _outcome(coerce):
    try:
        value = coerce()
    except Exception as exc:  # the error a user sees: its type and message
        return ("error", type(exc).__name__, str(exc))
    items = value if isinstance(value, list) else [value]
    return (type(value).__name__, [(type(v).__name__, repr(v)) for v in items])


def test_plain_values_coerce_as_typer_does():
    """Every parameter of every command, on the words a command line may give it (and on its
    default, None, a list where it takes several): PlainValues (no pydantic) gives the value
    typer's own coercion gives, type and bits, or the same error."""
    import typer
    from typer._coercion import build_runtime_param

    from hem_cli.cli import app
    from hem_cli.cli.plain_values import PlainValues

    texts = _texts()
    served = {}  # one parameter of each kind: its type, how its choices match, how many values it takes
    for command, param in _typer_params(typer.main.get_command(app)):
        kind = (param.type_descriptor.annotation, param.type_descriptor.case_sensitive, param.multiple, param.nargs)
        if isinstance(param._runtime_param, PlainValues) and kind not in served:
            served[kind] = (command, param)
    for command, param in served.values():
        plain = param._runtime_param
        typer_own = build_runtime_param(param.type_descriptor)
        ctx = typer.Context(command)
        choices = [c for e in [param.type_descriptor.annotation] if isinstance(e, type) and issubclass(e, Enum) for c in e]
        words = [*texts, *(c.value for c in choices), *(c.value.upper() for c in choices), *(c.name for c in choices),
                 *choices, None, param.default, True, False, 3, 2**60, 1.5, float("nan")]
        many = param.multiple or param.nargs == -1
        values = [(w,) for w in words] + [(), tuple(texts[:5]), "abc"] if many else words
        for value in values:
            want = _outcome(lambda: typer_own.coerce(value, param=param, ctx=ctx))
            got = _outcome(lambda: plain.coerce(value, param=param, ctx=ctx))
            assert got == want, (command.name, param.name, value)
    types = {kind[0] for kind in served}
    assert {str, int, float, bool, list[str]} <= types and sum(isinstance(t, type) and issubclass(t, Enum) for t in types) > 10
