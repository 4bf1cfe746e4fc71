"""The examples in the package's docstrings (`>>>` lines) run and print what they show.

Every module of hem_cli whose source holds a `>>>` example is collected, so a new example is
tested without being listed here.
"""

from __future__ import annotations

import doctest
import importlib

import pytest

from conftest import ROOT

MODULES = sorted(
    ".".join(path.relative_to(ROOT).with_suffix("").parts)
    for path in (ROOT / "hem_cli").rglob("*.py")
    if ">>>" in path.read_text(encoding="utf-8") and path.name != "__main__.py"
)


def test_the_ogden_example_is_collected():
    assert "hem_cli.core.ogden" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0
    assert result.failed == 0
