"""Resuming a run directory that was damaged, stopped or written twice, in process (no Zenoh, no simulator):
no acknowledged record is dropped, a torn one is walked again whatever generation the checkpoint is at,
values that cannot be right are refused naming the file and the field, one writer at a time, and a
generation whose every trial failed the same way stops the run until that is fixed."""

from __future__ import annotations

import json
import os
import socket

import pytest
from test_evaluators import Interrupting, analytic_walk, new_run, walked

from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution, RunFailed
from basestation.run_dir import RunDir, RunLocked
from protocol import Candidate, ErrorReport

STOP_AT = "g001-c00"  # Ctrl-C once generation 0 is told: the checkpoint is at generation 1


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """What an uninterrupted run of the same settings walks."""
    run = new_run(tmp_path_factory.mktemp("ref") / "run", evaluations=12)
    Evolution(run).run(PoolEvaluator(analytic_walk))
    return walked(run), json.loads((run.path / "summary.json").read_text())


def stopped_after_generation_0(tmp_path) -> RunDir:
    run = new_run(tmp_path / "run", evaluations=12)
    with pytest.raises(KeyboardInterrupt):
        Evolution(run).run(PoolEvaluator(Interrupting(STOP_AT)))
    run.unlock()
    assert run.load_checkpoint()["generation"] == 1 and len(run.results().records) == 6
    return RunDir.open(run.path)


def resume(run: RunDir) -> Evolution:
    run.lock()
    evolution = Evolution(run)
    evolution.run(PoolEvaluator(analytic_walk))
    return evolution


def test_a_last_record_that_lost_its_newline_is_kept(tmp_path, reference):
    run = stopped_after_generation_0(tmp_path)
    results = run.path / "results.jsonl"
    results.write_bytes(results.read_bytes()[:-1])
    assert len(run.results().records) == 6 and run.results().unterminated
    evolution = resume(run)
    assert any("restored the lost newline" in line for line in evolution.repairs)
    assert walked(run) == reference[0]


def test_a_torn_record_of_a_told_generation_is_walked_again(tmp_path, reference):
    run = stopped_after_generation_0(tmp_path)
    results = run.path / "results.jsonl"
    results.write_bytes(results.read_bytes()[:-20])  # the last record of generation 0 loses its end
    evolution = resume(run)
    assert any("cut the torn last line" in line for line in evolution.repairs)
    assert any("resuming from generation 0 to walk the 1 missing again" in line for line in evolution.repairs)
    assert walked(run) == reference[0]
    summary = json.loads((run.path / "summary.json").read_text())
    assert summary["evaluations"] == 12 and summary["best_speed_m_s"] == reference[1]["best_speed_m_s"]
    assert "resuming from generation 0" in (run.path / "events.log").read_text()


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda cp, lines: {**cp, "generation": 99}, "checkpoint.json is at generation 99 but has 1"),
        (lambda cp, lines: [], "checkpoint.json must hold a JSON object, got list"),
        (lambda cp, lines: {**cp, "rows": "ten"}, "checkpoint.json 'rows' must be a list"),
        (
            lambda cp, lines: {k: v for k, v in cp.items() if k != "candidates"},
            "'candidates' must be present",
        ),
        (lambda cp, lines: {**cp, "counters": {}}, "'counters' must be an object of numbers"),
        (lambda cp, lines: {**cp, "strategy": {"name": "ga"}}, "'strategy' is not a valid strategy state"),
    ],
)
def test_a_damaged_checkpoint_is_refused_naming_the_field(tmp_path, damage, message):
    run = stopped_after_generation_0(tmp_path)
    checkpoint = json.loads((run.path / "checkpoint.json").read_text())
    (run.path / "checkpoint.json").write_text(json.dumps(damage(checkpoint, None)))
    with pytest.raises(ValueError, match=message):
        Evolution(run)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda line: {**line, "speed_m_s": float("nan")},
            r"line 6 is not a valid outcome: speed_m_s must be",
        ),
        (
            lambda line: {**line, "speed_m_s": "fast"},
            r"line 6 is not a valid outcome: speed_m_s must be a number",
        ),
        (
            lambda line: {**line, "generation": -1},
            r"line 6 is not a valid outcome: generation must be an integer",
        ),
        (lambda line: {**line, "params": {"x": None}}, r"params must be a map of names to finite numbers"),
        (lambda line: {**line, "candidate_id": "g000-c00"}, r"records g000-c00 twice \(lines 1 and 6\)"),
    ],
)
def test_records_that_cannot_be_right_are_refused_naming_the_line_and_field(tmp_path, edit, message):
    run = stopped_after_generation_0(tmp_path)
    results = run.path / "results.jsonl"
    lines = results.read_text().splitlines()
    lines[-1] = json.dumps(edit(json.loads(lines[-1])))  # Python's json writes NaN, as a hand edit might
    results.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=message):
        Evolution(run)


def test_a_checkpoint_ahead_of_its_records_is_refused(tmp_path):
    run = stopped_after_generation_0(tmp_path)
    results = run.path / "results.jsonl"
    results.write_text("".join(results.read_text().splitlines(keepends=True)[:4]))  # 2 records gone
    assert "walk the 2 missing again" in Evolution(run).repairs[0]  # the generation before: rolled back
    checkpoint = json.loads((run.path / "checkpoint.json").read_text())
    (run.path / "checkpoint.json").write_text(json.dumps({**checkpoint, "previous": None}))
    with pytest.raises(ValueError, match=r"counts 6 records of generation 0 but results\.jsonl has 4"):
        Evolution(run)


def test_a_damaged_config_is_refused_naming_the_field(tmp_path):
    run = stopped_after_generation_0(tmp_path)
    config = json.loads((run.path / "config.json").read_text())
    for damaged, message in (
        ([], "config.json must hold a JSON object, got list"),
        ({**config, "generations": "ten"}, "config.json 'generations' must be int or null, got 'ten'"),
        ({k: v for k, v in config.items() if k != "trial"}, "config.json lacks 'trial'"),
        ({**config, "trial": {**config["trial"], "course_m": -1}}, "config.json: TrialSettings.course_m"),
    ):
        (run.path / "config.json").write_text(json.dumps(damaged))
        with pytest.raises(ValueError, match=message):
            Evolution(run)


def test_results_that_are_a_directory_are_refused_with_the_reason(tmp_path):
    run = stopped_after_generation_0(tmp_path)
    (run.path / "results.jsonl").unlink()
    (run.path / "results.jsonl").mkdir()
    with pytest.raises(ValueError, match=r"cannot read .*results\.jsonl: Is a directory"):
        Evolution(run)


def test_one_writer_per_run_directory_and_the_refusal_names_the_holder(tmp_path):
    run = new_run(tmp_path / "run")  # creating it takes the lock
    with pytest.raises(RunLocked, match=f"in use by pid {os.getpid()} on host {socket.gethostname()}"):
        RunDir.open(run.path).lock()
    run.unlock()
    second = RunDir.open(run.path)
    second.lock()  # free again
    second.unlock()


def failing_walk(candidate: Candidate) -> ErrorReport:
    """Every trial fails the same way, as on agents without a renderer."""
    return ErrorReport(
        candidate.run_id,
        candidate.candidate_id,
        "local",
        "trial_failed",
        "RenderError: no EGL; set MUJOCO_GL=egl",
    )


def test_a_generation_whose_every_trial_failed_the_same_way_stops_the_run_and_resumes_after_the_fix(
    tmp_path, reference
):
    run = new_run(tmp_path / "run", evaluations=12)
    with pytest.raises(
        RunFailed,
        match="every trial of generation 0 failed on the agents with trial_failed: "
        "RenderError: no EGL; set MUJOCO_GL=egl",
    ):
        Evolution(run).run(PoolEvaluator(failing_walk))
    run.unlock()
    assert run.results().records == []  # the failures are no outcome of the candidates
    summary = json.loads((run.path / "summary.json").read_text())
    assert "RenderError: no EGL" in summary["failure"] and not summary["finished"]
    assert "stopped: every trial of generation 0 failed" in (run.path / "events.log").read_text()
    resumed = RunDir.open(run.path)
    resume(resumed)
    assert walked(resumed) == reference[0]
    assert "failure" not in json.loads((run.path / "summary.json").read_text())


def test_resume_prints_every_repair(tmp_path):
    from typer.testing import CliRunner

    from basestation.cli import app

    run = new_run(tmp_path / "run", evaluations=12)
    Evolution(run).run(PoolEvaluator(analytic_walk))
    run.unlock()
    results = run.path / "results.jsonl"
    results.write_bytes(results.read_bytes()[:-1])  # the last record loses its newline
    result = CliRunner().invoke(app, ["resume", str(run.path)])
    text = " ".join(result.output.split())
    assert result.exit_code == 0 and "repaired: restored the lost newline of the last record" in text
    assert "already complete" in text and results.read_bytes().endswith(b"}\n")
