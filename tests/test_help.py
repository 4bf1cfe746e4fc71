"""Every command's --help reads cleanly at 80 and 200 columns: paragraphs reflowed to the width
(no line broken where the docstring's source was), examples kept, exit 0."""

import pytest
import typer
from typer.testing import CliRunner

from hem_cli.cli import app, reflow


def _commands(group, prefix=()):
    for name, cmd in group.commands.items():
        if hasattr(cmd, "commands"):
            yield from _commands(cmd, (*prefix, name))
        else:
            yield (*prefix, name)


COMMANDS = sorted(_commands(typer.main.get_command(app)))


def test_reflow_joins_paragraphs_and_keeps_examples():
    doc = """First line
    goes on here.

    Second paragraph,
    two lines.

      hem sweep x.yaml
      hem check y.csv
    """
    assert reflow(doc) == ("First line goes on here.\n\nSecond paragraph, two lines.\n\n"
                           "  hem sweep x.yaml\n  hem check y.csv")


@pytest.mark.parametrize("width", [80, 200])
@pytest.mark.parametrize("words", COMMANDS, ids=" ".join)
def test_help_at_width(words, width):
    done = CliRunner().invoke(app, [*words, "--help"], env={"COLUMNS": str(width), "TERM": "dumb"})
    assert done.exit_code == 0, done.output
    lines = done.stdout.splitlines()
    assert max(len(line) for line in lines) <= width
    # a paragraph line stops short only at its paragraph's end: the next line is blank, or starts a box
    body = lines[:next(i for i, line in enumerate(lines) if line.lstrip().startswith(("╭", "+-")))]
    for this, nxt in zip(body, body[1:]):
        if this.strip() and nxt.strip() and not this.startswith("   ") and not nxt.startswith("   "):
            assert len(this.rstrip()) > width - 25, f"ragged line in {' '.join(words)} --help:\n{this}\n{nxt}"
