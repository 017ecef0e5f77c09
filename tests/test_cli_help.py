"""Every command's --help reads at 80 columns: no Python type names, whole option names, one way of
showing defaults, no reST markup, no placeholders in usage lines."""

from __future__ import annotations

import re

import pytest
import typer
from typer.core import TyperOption
from typer.testing import CliRunner

from basestation.cli import app as basestation_app
from robot_agent.cli import app as robot_agent_app

WIDTH = 80
APPS = {"basestation": basestation_app, "robot-agent": robot_agent_app}


def commands() -> list[tuple[str, typer.Typer, list[str], object]]:
    """(program, app, argv before --help, click command) of every visible command and of each program."""
    found = []
    for program, app in APPS.items():
        group = typer.main.get_command(app)
        found.append((program, app, [], group))
        for name, command in group.commands.items():
            if not command.hidden:
                found.append((program, app, [name], command))
    return found


def render_help(app: typer.Typer, argv: list[str]) -> str:
    result = CliRunner().invoke(app, [*argv, "--help"], env={"COLUMNS": str(WIDTH)}, terminal_width=WIDTH)
    assert result.exit_code == 0, result.output
    return result.output


@pytest.mark.parametrize(
    ("app", "argv", "command"),
    [(app, argv, command) for _, app, argv, command in commands()],
    ids=[" ".join([program, *argv]) for program, _, argv, _ in commands()],
)
def test_help_reads_at_80_columns(app, argv, command):
    text = render_help(app, argv)
    for line in text.splitlines():
        assert len(line) <= WIDTH, f"line longer than {WIDTH} columns: {line!r}"
    for leak in ("<list[", "<bool>", "<str>", "<int", "<float", "<path>", "list[Path]"):
        assert leak not in text, f"a Python type in the help: {leak}"
    assert "``" not in text and ":class:" not in text, "reST markup in the help"
    usage = text.splitlines()[0]
    assert usage.startswith("Usage:") and "{" not in usage and "}" not in usage, usage
    for param in command.params:
        if isinstance(param, TyperOption) and not param.hidden:
            for name in (*param.opts, *param.secondary_opts):
                assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text), f"{name} cut or missing"
    # defaults one way: [default: ...], never in parentheses inside it nor in prose
    assert "[default: (" not in text
    assert not re.search(r"\(default[ :]", text, re.I), "a default given in prose"
    assert "Default:" not in text


def test_a_described_default_reads_as_written():
    text = render_help(basestation_app, ["resume"])
    assert "[default: as the run was started]" in text
    text = render_help(basestation_app, ["evolve"])
    assert "[default: 24, or no limit with --evaluations]" in re.sub(r"\s+", " ", text)
    assert "[default: tcp/127.0.0.1:7447]" in text
