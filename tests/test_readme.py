"""Every `hem` command line in the sh blocks of the README and of the manual's pages (docs/) runs
and exits 0: the README's first, in its order, then each page's, the pages in the order of the
manual's toctrees (`docs_pages`), a line already run earlier not again.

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


TOCTREE = re.compile(r"```\{toctree\}\n(.*?)```", re.S)


def docs_pages(page: Path | None = None) -> list[Path]:
    """The manual's pages in reading order: index.md, then depth first through its toctrees."""
    page = page or ROOT / "docs" / "index.md"
    pages = [page]
    for block in TOCTREE.findall(page.read_text(encoding="utf-8")):
        for entry in block.splitlines():
            entry = entry.strip()
            if entry and not entry.startswith(":"):
                pages += docs_pages(page.parent / f"{entry}.md")
    return pages


def sh_commands(path: Path) -> list[str]:
    """The `hem` command lines of a Markdown file's sh blocks, in order."""
    text = path.read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.strip()
            if line.startswith("pip install"):
                line = line.partition("&&")[2].strip()  # the quick start: the install is CI's own
            if line.startswith("hem "):
                out.append(line)
    return out


def all_commands() -> list[str]:
    """The README's command lines, then the pages', each line once (where it first comes)."""
    out = []
    for path in [ROOT / "README.md", *docs_pages()]:
        out += [line for line in sh_commands(path) if line not in out]
    return out


COMMANDS = all_commands()


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """The scratch folder, after the quick start's main job (the README's first command)."""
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


def test_the_readme_and_the_manual_have_their_commands():
    assert sh_commands(ROOT / "README.md")[0] == COMMANDS[0] == "hem pipeline configs/example-mount.yaml --out out"
    assert len(COMMANDS) >= 20
    assert any("--protocol stepped" in c for c in COMMANDS)
    pages = docs_pages()
    assert len(pages) == len(set(pages)) and all(p.exists() for p in pages)
    # every page is read (a page outside the toctrees would be skipped here; Sphinx -W refuses it too)
    assert set(pages) == {p for p in (ROOT / "docs").rglob("*.md") if "_build" not in p.parts}
    assert any(sh_commands(p) for p in pages)


def test_the_readme_stays_a_newcomers_page():
    """The README: what hem is, the quick start, the chain, and where the manual is (the build
    command and its pages), in at most 200 lines; the manual is docs/."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    assert "pip install '.[docs]' && sphinx-build -W --keep-going -b html docs docs/_build/html" in text
    named = set(re.findall(r"`((?:guide|reference)/[\w-]+\.md|[\w-]+\.md)`", text)) - {"README.md"}
    assert named and all((ROOT / "docs" / name).exists() for name in named)
    commands = re.search(r"\| `commands/` \|(.*)", text).group(1)  # the row naming the command pages
    pages = {p.stem for p in (ROOT / "docs" / "commands").glob("*.md")} - {"index"}
    assert pages and all(f"`{page}`" in commands for page in pages)  # each command page is named


@pytest.mark.slow
@pytest.mark.parametrize("line", COMMANDS[1:], ids=[c[:60] for c in COMMANDS[1:]])
def test_command_runs(line, folder, run, monkeypatch):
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
