"""One numbering of generations, from 0, on the console, in the report's table and footer, in
generations.csv and in the candidate ids; a truncated last generation is shown once; a generation of only
error reports has no speed anywhere ("-", empty); the report counts how trials ended and lists the errors."""

from __future__ import annotations

import csv
import io
import re

import pytest
from rich.console import Console
from test_evaluators import Interrupting, analytic_walk, new_run
from typer.testing import CliRunner

from basestation.cli import app
from basestation.display import PlainDisplay
from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution
from basestation.hooks import DisplayHooks
from protocol import Candidate, ErrorReport, Result


def evolve(run, walk) -> str:
    """Run the evolution with walk in process and a plain display; what the display printed."""
    screen = io.StringIO()
    display = PlainDisplay(Console(file=screen, width=200, soft_wrap=True))
    Evolution(run).run(PoolEvaluator(walk), [DisplayHooks(display)])
    return screen.getvalue()


def report(run) -> str:
    result = CliRunner().invoke(app, ["report", str(run.path)], terminal_width=200)
    assert result.exit_code == 0, result.output
    return result.output


def table_generations(text: str) -> list[int]:
    return [int(m) for m in re.findall(r"^│\s+(\d+) │", text, re.M)]


def test_console_report_csv_and_ids_number_generations_alike_and_a_truncated_one_once(tmp_path):
    run = new_run(tmp_path / "run", evaluations=9, population=4)  # 4, then 2 a generation: 4 + 2 + 2 + 1
    console = evolve(run, analytic_walk)
    shown = [int(g) for g in re.findall(r"^generation (\d+) done", console, re.M)]
    assert shown == [0, 1, 2, 3], console
    text = report(run)
    assert table_generations(text) == [0, 1, 2, 3]
    with open(run.path / "generations.csv") as f:
        assert [int(row["generation"]) for row in csv.DictReader(f)] == [0, 1, 2, 3]
    ids = {r.candidate_id[:4] for r in run.results().records}
    assert ids == {"g000", "g001", "g002", "g003"}


def test_the_report_footer_numbers_the_generation_under_way_like_the_table(tmp_path):
    run = new_run(tmp_path / "run", evaluations=40, population=4)
    with pytest.raises(KeyboardInterrupt):  # Ctrl-C while generation 2's second candidate walks
        evolve(run, Interrupting("g002-c01"))
    text = report(run)
    assert table_generations(text) == [0, 1]
    assert "generation 2: 1/2 candidates evaluated" in text, text


def only_errors_first(candidate: Candidate) -> Result | ErrorReport:
    """Generation 0 is refused whole, each candidate for a reason of its own (the same reason for all would
    stop the run: a loud failure); later ones are walked."""
    if candidate.generation == 0:
        why = f"knee out of range at {candidate.candidate_id}"
        return ErrorReport(candidate.run_id, candidate.candidate_id, "local", "bad_gait", why)
    return analytic_walk(candidate)


def test_a_generation_of_only_errors_has_no_speed_and_the_report_lists_its_errors(tmp_path):
    run = new_run(tmp_path / "run", evaluations=6, population=4)
    console = evolve(run, only_errors_first)
    assert re.search(r"^generation 0 done: best -, mean -,", console, re.M), console
    text = report(run)
    row = next(line for line in text.splitlines() if re.match(r"│\s+0 │", line))
    assert re.findall(r"│\s+(\S+)\s*\*?\s*(?=│)", row)[1:4] == ["-", "-", "-"], row
    with open(run.path / "generations.csv") as f:
        first = next(csv.DictReader(f))
    assert first["best_speed_m_s"] == first["mean_speed_m_s"] == first["worst_speed_m_s"] == ""
    records = run.results().records
    walked = [r for r in records if r.is_result]
    assert "4 error reports: 4 bad_gait" in text
    assert "g000-c00 on local: bad_gait: knee out of range at g000-c00" in text
    ended = re.search(r"how trials ended: (\d+) completed(?:; cut: (.*))?", text)
    assert ended is not None, text
    cuts = dict((name, int(n)) for n, name in re.findall(r"(\d+) (\w+)", ended.group(2) or ""))
    assert int(ended.group(1)) + sum(cuts.values()) == len(walked) == 2
    assert int(ended.group(1)) == sum(1 for r in walked if r.cut_reason is None)
