"""Every `hem` command line in the README's sh blocks runs, in README order, and exits 0.

They run in a scratch folder holding links to data/ and configs/, after the quick start's
`hem pipeline configs/example-mount.yaml --out out` (the first command, run by the fixture; it
makes out/mount.yaml), so that any one of them can be run alone (`-k`). A line with a
pipe, a redirection or a glob runs in bash; the others in-process (the same CLI, faster).
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

SHELL = re.compile(r"[|<>*]|&&")


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.strip()
            if line.startswith("pip install"):
                line = line.partition("&&")[2].strip()  # the quick start: the install is CI's own
            if line.startswith("hem "):
                out.append(line)
    return out


COMMANDS = readme_commands()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The scratch folder, after the quick start's main job (the first README command)."""
    from typer.testing import CliRunner

    from hem_cli.cli import app

    d = tmp_path_factory.mktemp("readme")
    for name in ("data", "configs"):
        (d / name).symlink_to(ROOT / name)
    cwd = os.getcwd()
    os.chdir(d)
    try:
        result = CliRunner().invoke(app, shlex.split(COMMANDS[0])[1:])
    finally:
        os.chdir(cwd)
    assert result.exit_code == 0, result.stderr
    return d


def test_the_readme_has_its_commands():
    assert COMMANDS[0] == "hem pipeline configs/example-mount.yaml --out out"
    assert len(COMMANDS) >= 20
    assert any("--protocol stepped" in c for c in COMMANDS)


@pytest.mark.slow
@pytest.mark.parametrize("line", COMMANDS[1:], ids=[c[:60] for c in COMMANDS[1:]])
def test_readme_command_runs(line, folder, run, monkeypatch):
    monkeypatch.chdir(folder)
    assert (folder / "out/mount.yaml").exists()  # the main job ran (the folder fixture)
    if SHELL.search(line):
        hem = str(Path(sys.executable).with_name("hem"))
        env = dict(os.environ, PATH=f"{Path(hem).parent}{os.pathsep}{os.environ.get('PATH', '')}")
        done = subprocess.run(["bash", "-o", "pipefail", "-c", line], cwd=folder, env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr
    else:
        result = run(shlex.split(line, comments=True)[1:])
        assert result.exit_code == 0, result.stderr
