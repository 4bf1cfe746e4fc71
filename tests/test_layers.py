"""The import graph of hem_cli, read from the source with `ast` (no module is imported): imports
point down. The command line (hem_cli.cli) sits on top; nothing below it imports it; the core
imports only itself, `errors`, `suggest`, the standard library and numpy/scipy/numba; and no
module takes a private name (`_name`) from another."""

from __future__ import annotations

import ast
import sys
from functools import lru_cache
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hem_cli"
BELOW_CLI = ("core", "study", "synthetic", "units", "io", "steps", "fe", "export", "plots")
CORE_MAY_IMPORT = ("hem_cli.core", "hem_cli.errors", "hem_cli.suggest")
CORE_THIRD_PARTY = ("numpy", "scipy", "numba")
# a result's table view for a notebook (`.to_frame()`) may import pandas, inside that method only
TABLE_VIEW = ("to_frame", "pandas")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


@lru_cache(maxsize=None)
def _imports(name: str) -> tuple[tuple[int, str, tuple[str, ...], str], ...]:
    """(line, imported module, names taken from it: () for `import X`, the function it is in: ""
    at module level) of every import in module `name`, at any depth (imports inside functions
    count), relative imports resolved."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []

    def visit(node, function: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                out.extend((child.lineno, alias.name, (), function) for alias in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")[: len(package.split(".")) - child.level + 1]
                    module = ".".join(base + ([child.module] if child.module else []))
                else:
                    module = child.module or ""
                out.append((child.lineno, module, tuple(a.name for a in child.names), function))
            visit(child, child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else function)

    visit(tree, "")
    return tuple(out)


def _targets(module: str, names) -> list[str]:
    """The modules an import reaches: `from hem_cli import cli` reaches hem_cli.cli."""
    out = [module]
    for n in names:
        if f"{module}.{n}" in MODULES:
            out.append(f"{module}.{n}")
    return out


def _layer(name: str) -> str:
    return name.split(".")[1] if name.count(".") else ""


def _within(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def test_the_graph_is_read():
    """The scan sees the package (a test that finds no module would pass on anything)."""
    assert {"hem_cli.cli", "hem_cli.core.lp_model", "hem_cli.study.file", "hem_cli.units"} <= set(MODULES)
    assert any(m == "hem_cli.errors" for _, m, _, _ in _imports("hem_cli.core.lp_model"))


@pytest.mark.parametrize("layer", BELOW_CLI)
def test_nothing_below_the_cli_imports_it(layer):
    bad = [f"{name}:{line} imports {target}"
           for name in MODULES if _layer(name) == layer
           for line, module, names, _ in _imports(name)
           for target in _targets(module, names) if _within(target, "hem_cli.cli")]
    assert not bad, "\n".join(bad)


def test_the_core_imports_nothing_above_it():
    allowed_third = set(CORE_THIRD_PARTY)
    bad = []
    for name in MODULES:
        if _layer(name) != "core":
            continue
        for line, module, names, function in _imports(name):
            top = module.split(".")[0]
            if top == "hem_cli":
                if module == "hem_cli":  # `from hem_cli import errors`
                    reached = [f"hem_cli.{n}" for n in names]
                else:
                    reached = [module]
                bad += [f"{name}:{line} imports {r}" for r in reached
                        if not any(_within(r, p) for p in CORE_MAY_IMPORT)]
            elif (top not in sys.stdlib_module_names and top not in allowed_third and top != "__future__"
                  and (function, top) != TABLE_VIEW):
                bad.append(f"{name}:{line} imports {module}")
    assert not bad, "\n".join(bad)


def test_no_private_name_crosses_modules():
    bad = []
    for name in MODULES:
        for line, module, names, _ in _imports(name):
            if not _within(module, "hem_cli") or module == name:
                continue
            for n in names:
                if n.startswith("_") and not n.startswith("__") and f"{module}.{n}" not in MODULES:
                    bad.append(f"{name}:{line} takes {n} from {module}")
    assert not bad, "\n".join(bad)


def test_no_test_module_imports_another():
    """Shared test helpers live in conftest.py and tests/helpers.py (and export_mounts.py); a test
    module imports none of the others (each runs alone, `pytest tests/test_x.py`)."""
    folder = PACKAGE.parent / "tests"
    found = []
    for path in sorted(folder.glob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            found += [f"{path.name}:{node.lineno} {n}" for n in names if n.split(".")[0].startswith("test_")]
    assert len(list(folder.glob("test_*.py"))) > 50 and found == []
