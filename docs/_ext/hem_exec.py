"""``hem-python``: a Python example executed when the docs are built, shown with what it prints.

The code runs in a scratch folder where the quick start's main job has run (`hem pipeline
configs/example-mount.yaml --out out --no-plots`: once per build, only if a page has such a block;
the folder is removed when the build ends), so the examples read `out/mount.yaml` as a user's would. The blocks of one page share a namespace,
in page order. An exception in an example is a build error. If the last statement is an
expression, its value is shown too (as a notebook does).
"""

from __future__ import annotations

import ast
import contextlib
import io
import os
import shlex
import shutil
import tempfile
from pathlib import Path

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

ROOT = Path(__file__).resolve().parents[2]
MAIN_JOB = "pipeline configs/example-mount.yaml --out out --no-plots"
_folder: Path | None = None


def scratch_folder() -> Path:
    """The folder the examples run in, made once per process."""
    global _folder
    if _folder is None:
        from typer.testing import CliRunner

        from hem_cli.cli import app

        d = Path(tempfile.mkdtemp(prefix="hem-docs-"))
        for name in ("data", "configs"):
            (d / name).symlink_to(ROOT / name)
        with contextlib.chdir(d):
            result = CliRunner().invoke(app, shlex.split(MAIN_JOB))
        if result.exit_code != 0:
            raise RuntimeError(f"hem {MAIN_JOB} failed: {result.output}")
        _folder = d
    return _folder


def run(code: str, namespace: dict) -> str:
    """Execute code in namespace; return what it printed (and the last expression's repr)."""
    tree = ast.parse(code)
    last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    out = io.StringIO()
    with contextlib.chdir(scratch_folder()), contextlib.redirect_stdout(out):
        exec(compile(tree, "<docs example>", "exec"), namespace)
        if last is not None:
            value = eval(compile(ast.Expression(last.value), "<docs example>", "eval"), namespace)
            if value is not None:
                print(repr(value))
    return out.getvalue()


class HemPython(SphinxDirective):
    has_content = True

    def run(self):
        code = "\n".join(self.content)
        namespaces = self.env.temp_data.setdefault("hem_exec_namespaces", {})
        namespace = namespaces.setdefault(self.env.docname, {"__name__": "__docs__"})
        try:
            printed = run(code, namespace)
        except Exception as exc:  # the example is broken: a build error, with the cause
            raise self.error(f"the example raised {type(exc).__name__}: {exc}") from exc
        shown = [nodes.literal_block(code, code, language="python")]
        if printed:
            shown.append(nodes.literal_block(printed, printed, language="text", classes=["hem-output"]))
        return shown


def remove_scratch_folder(app, exception):
    """The scratch folder goes when the build ends."""
    global _folder
    if _folder is not None:
        shutil.rmtree(_folder, ignore_errors=True)
        _folder = None


def setup(app):
    app.add_directive("hem-python", HemPython)
    app.connect("build-finished", remove_scratch_folder)
    return {"parallel_read_safe": True}
