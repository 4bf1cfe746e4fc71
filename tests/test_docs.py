"""The manual (docs/) builds with warnings as errors, its Python example executed.

The same command as the README's: `sphinx-build -W --keep-going -b html docs OUT`, once, into a
temporary folder. A broken page, a docstring or `--help` text Sphinx cannot read, a page left out of
every toctree, a dangling reference, or an example that raises fails it. The test extra installs
the docs extra's packages (sphinx, myst-parser, furo, sphinx-click), so CI builds the manual.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import ROOT


@pytest.mark.slow
def test_the_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           str(ROOT / "docs"), str(out), "-d", str(tmp_path / "doctrees")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-4000:]
    api = (out / "python-api.html").read_text(encoding="utf-8")
    assert "hem-output" in api and "Kd [N/mm]" in api  # the example ran and its output is on the page
    cli = (out / "reference" / "cli.html").read_text(encoding="utf-8")
    from typer.main import get_command

    from hem_cli.cli import app

    for name in get_command(app).commands:  # every command of the app is in the CLI reference
        assert f'id="hem-{name}"' in cli, name
    assert "--amplitude" in cli and "hem_cli.sweep" in (out / "reference" / "api.html").read_text(encoding="utf-8")
