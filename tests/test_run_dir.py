"""The run directory: durable results, atomic checkpoint, refusal to overwrite a run, summary and plots."""

import csv
import io
import json
import os

import pytest
from conftest import outcome
from rich.console import Console

from basestation import run_dir as rd
from basestation.run_dir import RunDir, generations_table
from protocol import LOCUS, GaitFile, TrialSettings

CONFIG = {"strategy": "ga", "seed": 1, "options": {"population": 10}}
ROWS = [
    {
        "generation": 0,
        "best_speed_m_s": 0.27,
        "mean_speed_m_s": 0.2,
        "worst_speed_m_s": 0.1,
        "evaluations": 10,
    },
    {
        "generation": 1,
        "best_speed_m_s": 0.31,
        "mean_speed_m_s": 0.25,
        "worst_speed_m_s": 0.2,
        "evaluations": 5,
    },
    {
        "generation": 2,
        "best_speed_m_s": 0.31,
        "mean_speed_m_s": 0.28,
        "worst_speed_m_s": 0.24,
        "evaluations": 5,
    },
]


@pytest.fixture
def run(tmp_path):
    return RunDir.create(tmp_path / "run", CONFIG)


def test_create_writes_config_and_open_reads_it(tmp_path, run):
    assert json.loads((run.path / "config.json").read_text()) == CONFIG
    assert RunDir.open(run.path).config == CONFIG
    empty = tmp_path / "empty"
    empty.mkdir()
    assert RunDir.create(empty, CONFIG).config == CONFIG  # an empty directory is fine


def test_create_refuses_an_existing_run_and_open_refuses_a_non_run(tmp_path, run):
    with pytest.raises(ValueError, match="already exists and is not empty"):
        RunDir.create(run.path, {"other": True})
    assert RunDir.open(run.path).config == CONFIG
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="already exists"):
        RunDir.create(tmp_path / "file", CONFIG)
    with pytest.raises(ValueError, match="no run directory at"):
        RunDir.open(tmp_path / "missing")
    with pytest.raises(ValueError, match=r"is not a run directory: it has no config\.json"):
        RunDir.open(tmp_path)
    with pytest.raises(ValueError, match="run config is not JSON-serialisable"):
        RunDir.create(tmp_path / "bad", {"x": float("nan")})


def test_results_survive_reopening_and_are_fsynced(run, monkeypatch):
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(rd.os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    records = [outcome(0.1 * i, candidate_id=f"g000-c{i:02d}") for i in range(3)] + [
        outcome(error="x", candidate_id="g000-c03")
    ]
    for i, record in enumerate(records):
        run.append_result(record)
        assert len(synced) >= i + 1, "append_result must fsync before returning"
    reopened = RunDir.open(run.path).results()
    assert reopened.records == records and reopened.torn_line is None
    with pytest.raises(ValueError, match="a result must be an Outcome"):
        run.append_result([1, 2])
    lines = (run.path / "results.jsonl").read_text().splitlines()
    assert json.loads(lines[0]) == rd.outcome_line(records[0]) and json.loads(lines[0])["outcome"] == "result"
    assert set(json.loads(lines[0])) == {
        *rd.LINE_KEYS,
        *rd.RESULT_KEYS,
        *rd.OPTIONAL_RESULT_KEYS,
        "must_beat_m_s",
        "recorded_at",
        "outcome",
    }
    assert set(json.loads(lines[-1])) == {
        *rd.LINE_KEYS,
        *rd.ERROR_KEYS,
        "must_beat_m_s",
        "recorded_at",
        "outcome",
    }


def test_lines_of_older_runs_are_read_and_non_outcomes_refused(run):
    old = {
        k: v for k, v in rd.outcome_line(outcome(0.2)).items() if k not in ("must_beat_m_s", "recorded_at")
    }
    (run.path / "results.jsonl").write_text(json.dumps(old) + "\n")
    (read,) = run.results().records
    assert read.speed_m_s == 0.2 and read.must_beat_m_s is None and read.recorded_at is None
    (run.path / "results.jsonl").write_text(json.dumps({**old, "outcome": "maybe"}) + "\n")
    with pytest.raises(ValueError, match="line 1 is not an outcome: its 'outcome' is 'maybe'"):
        run.results()
    del old["seed"]
    (run.path / "results.jsonl").write_text(json.dumps(old) + "\n")
    with pytest.raises(ValueError, match="line 1 is not an outcome: it lacks seed"):
        run.results()


def test_torn_last_line_is_ignored_then_cut_by_the_next_writer(run):
    run.append_result(outcome(0.2, candidate_id="a"))
    with open(run.path / "results.jsonl", "ab") as f:
        f.write(b'{"candidate_id": "b", "spe')  # crash mid-write
    read = RunDir.open(run.path).results()
    assert read.records == [outcome(0.2, candidate_id="a")]
    assert read.torn_line == '{"candidate_id": "b", "spe'
    writer = RunDir.open(run.path)
    writer.append_result(outcome(0.3, candidate_id="b"))
    read = writer.results()
    assert [r.candidate_id for r in read.records] == ["a", "b"] and read.torn_line is None
    assert "cut the torn last line of" in (run.path / "events.log").read_text()


def test_a_corrupt_middle_line_is_an_error(run):
    line = json.dumps(rd.outcome_line(outcome()))
    (run.path / "results.jsonl").write_text(f"{line}\nnot json\n{line}\n")
    with pytest.raises(ValueError, match="line 2 is corrupt"):
        run.results()


def test_checkpoint_is_replaced_atomically(run, monkeypatch):
    assert run.load_checkpoint() is None
    first = {"strategy_state": {"generation": 3}, "candidates": ["g003-c00", "g003-c01"]}
    run.save_checkpoint(first)
    run.save_checkpoint({**first, "candidates": ["g003-c01"]})
    assert RunDir.open(run.path).load_checkpoint()["candidates"] == ["g003-c01"]

    def crash(src, dst):
        raise OSError("disk pulled")

    monkeypatch.setattr(rd.os, "replace", crash)
    with pytest.raises(OSError, match="disk pulled"):
        run.save_checkpoint({"candidates": []})
    monkeypatch.undo()
    with pytest.raises(ValueError, match="checkpoint is not JSON-serialisable"):
        run.save_checkpoint({"fitness": float("inf")})
    assert run.load_checkpoint()["candidates"] == ["g003-c01"]
    assert not [p for p in run.path.iterdir() if p.name.endswith(".tmp")], "no temporary file left behind"


def test_events_log_appends_timestamped_lines(run):
    run.log("rejected result from agent-2: speed_m_s must be finite")
    run.log("two\nlines")
    lines = (run.path / "events.log").read_text().splitlines()
    assert len(lines) == 2 and lines[0].endswith("rejected result from agent-2: speed_m_s must be finite")
    assert lines[0][:4].isdigit() and lines[1].endswith("two | lines")


def test_summary_and_best_gait(run):
    run.write_summary({"generations": 3, "best_speed_m_s": 0.31})
    assert json.loads((run.path / "summary.json").read_text())["best_speed_m_s"] == 0.31
    trial = TrialSettings(course_m=1.0, time_limit_s=12.0, camera_hz=0.0, fitness="true")
    path = run.write_best_gait(LOCUS, LOCUS.defaults, 0.31, trial)
    gait = json.loads(path.read_text())
    assert gait == {
        "gait_kind": "locus",
        "params": LOCUS.defaults,
        "trial": trial.to_map(),
        "speed_m_s": 0.31,
    }
    assert list(gait["params"]) == list(LOCUS.names)
    assert GaitFile.read(path, "cpg") == GaitFile("locus", LOCUS.defaults, trial, 0.31)  # what a replay reads
    with pytest.raises(ValueError, match="period_s must be in"):
        run.write_best_gait(LOCUS, dict(LOCUS.defaults, period_s=5.0), 0.3, trial)
    with pytest.raises(ValueError, match="speed_m_s must be a finite number"):
        run.write_best_gait(LOCUS, LOCUS.defaults, float("nan"), trial)


def test_generations_csv(run):
    path = run.write_generations_csv(ROWS)
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    assert list(rows[0]) == list(rd.GENERATION_COLUMNS)
    assert [float(r["best_speed_m_s"]) for r in rows] == [0.27, 0.31, 0.31]
    assert [int(r["evaluations"]) for r in rows] == [10, 5, 5]
    with pytest.raises(ValueError, match="generation row 0 lacks worst_speed_m_s"):
        run.write_generations_csv([{k: v for k, v in ROWS[0].items() if k != "worst_speed_m_s"}])


def test_fitness_plot_is_a_png(run):
    path = run.plot_fitness(ROWS)
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 5000
    with pytest.raises(ValueError, match="no completed generation to plot"):
        run.plot_fitness([])


def test_generations_table_shows_cm_per_s():
    table = generations_table(ROWS, title="run 7")
    assert table.row_count == 3
    console = Console(file=io.StringIO(), width=100)
    console.print(table)
    text = console.file.getvalue()
    assert "run 7" in text and "27.0 *" in text and "31.0 *" in text and "24.0" in text
    assert text.count("*") == 2  # generation 2 did not improve on 31.0
