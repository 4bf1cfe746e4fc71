"""Shared test helpers: run the CLI in-process and check that files were left alone; the `cli`
marker on every test that runs the command line."""

from __future__ import annotations

import contextlib
import hashlib
import signal
from pathlib import Path

import pytest
from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"


@pytest.fixture
def run():
    """run(args, input=None) -> click Result with .exit_code, .stdout, .stderr."""
    from hem_cli.cli import app
    from hem_cli.cli.common import State

    def _run(args, input=None):
        State.debug = False
        return CliRunner().invoke(app, [str(a) for a in args], input=input)

    return _run


@contextlib.contextmanager
def deadline(seconds: int):
    """Fail, rather than hang the suite, when the block runs longer than `seconds` (an open of a
    FIFO waits for its other end)."""
    def expired(signum, frame):
        raise AssertionError(f"blocked for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.fixture
def existing_out(tmp_path):
    """An existing parameter file that a failing command must leave byte-identical."""
    path = tmp_path / "mount.yaml"
    path.write_text("schema: hem.params/1\nmount: {name: keep-me}\nchamber:\n  C1: {value: 1.6e-10, unit: m^5/N}\n")
    return path


# fixtures and modules that run the command line: their tests are marked `cli`
CLI_FIXTURES = {"run", "good_run", "runner", "linear_pipeline", "closed_form_sweep", "folder"}
CLI_MODULES = {"test_help", "test_main_job", "test_hostile_outputs", "test_readme"}


# modules whose tests pytest-xdist may hand to different workers: long tests that share no costly
# module-scoped fixture. Every other module runs on one worker (`--dist loadgroup`), so that its
# module fixtures (a pipeline run, an FE solve) are paid once and its ordered tests (the README's
# lines) keep their order.
SPREAD_MODULES = {"test_calibrate_honest", "test_calibrate", "test_contact", "test_stepped", "test_export_fmu",
                  "test_orbit_extremes", "test_engine"}


def _module(item) -> str:
    return item.module.__name__.rsplit(".", 1)[-1] if getattr(item, "module", None) else ""


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = _module(item)
        if CLI_FIXTURES & set(item.fixturenames) or module in CLI_MODULES or module.startswith("test_cli_"):
            item.add_marker(pytest.mark.cli)
        if module not in SPREAD_MODULES:
            item.add_marker(pytest.mark.xdist_group(module))
    # xdist (--dist loadgroup) hands out the module groups first (most tests first), then the spread
    # tests one by one in collection order: the slow spread tests (up to ~1-2 min each) go first, so
    # that the short ones, not a long one started late on one worker, fill the end of the run
    items.sort(key=lambda item: not (_module(item) in SPREAD_MODULES and item.get_closest_marker("slow")))

