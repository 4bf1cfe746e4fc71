"""Sphinx configuration of the hem manual: Markdown pages (myst-parser), the furo theme, the API
reference from the docstrings (autodoc) and the CLI reference from the Typer app
(sphinx-click). Build: `sphinx-build -W --keep-going -b html docs docs/_build/html`."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE / "_ext")]

import hem_cli  # noqa: E402

project = "hem"
author = "the hem authors"
copyright = "the hem authors, GPL-3.0-or-later"
release = version = hem_cli.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx_click",
    "hem_click",
    "hem_exec",
]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "_ext"]
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"show-inheritance": False}

html_theme = "furo"
html_title = f"hem {release}"


def docstring_as_written(app, what, name, obj, options, lines):
    """Show a docstring as the plain text it is (the code's docstrings are not reStructuredText:
    `|K*|`, `x*` and indented equations would be markup), in a literal block."""
    if any(line.strip() for line in lines):
        lines[:] = ["::", ""] + [f"    {line}" if line.strip() else "" for line in lines] + [""]


def setup(app):
    app.connect("autodoc-process-docstring", docstring_as_written)
