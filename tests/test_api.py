"""The public Python API: every name resolves to the library function the commands use, and
`import hem_cli` stays light (numpy and the solvers load on first use)."""

import subprocess
import sys

import numpy as np
import pytest

import hem_cli as hem
from conftest import ROOT


@pytest.mark.parametrize("name", [n for n in hem.__all__ if n != "__version__"])
def test_every_public_name_resolves(name):
    value = getattr(hem, name)
    assert value is not None and name in dir(hem)


def test_import_is_light():
    code = "import sys, hem_cli; print('numpy' in sys.modules, 'scipy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]


def test_the_docstring_example_equals_the_cli(run, tmp_path):
    """The module docstring's calls, on the paper's set, equal `hem sweep` (both protocols)."""
    from hem_cli.tables import read_table

    path = ROOT / "configs/shangguan2006.yaml"
    params = hem.lp_params(hem.load_params(path))
    result = hem.sweep(params, [5, 10, 20], [1e-3])
    rig = hem.stepped_sweep(params, [5, 10, 20], [1e-3], hem.Protocol(dwell=20, measure=5))
    for r, extra in ((result, []), (rig, ["--protocol", "stepped", "--dwell", "20", "--measure", "5"])):
        out = tmp_path / "s.csv"
        res = run(["sweep", path, "--freq", "5,10,20", "--amplitude", "1mm", *extra, "-o", out])
        assert res.exit_code == 0, res.stderr
        np.testing.assert_allclose(read_table(out).get("K_dyn"), r.K_dyn, rtol=1e-9)


def test_unknown_name():
    with pytest.raises(AttributeError):
        hem.no_such_thing
