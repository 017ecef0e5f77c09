"""Gaits that hold: a run ends by walking its best gaits again on fresh trial seeds (basestation.replay), as
ordinary candidates recorded in results.jsonl; summary.json, the report and best_gait.json follow the replay;
the replay is the same for a seed, and a run killed during it resumes to the same records."""

from __future__ import annotations

import json

import pytest
from test_evaluators import Interrupting, analytic_walk, new_run, walked
from typer.testing import CliRunner

from basestation import replay as rp
from basestation.cli import app
from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution
from basestation.run_config import new_config
from basestation.run_dir import RunDir
from protocol import GaitFile


def test_a_run_ends_by_walking_its_best_gaits_on_fresh_seeds_and_keeps_the_best_by_their_mean(tmp_path):
    run = new_run(tmp_path / "run", evaluations=24, replay_best=3, replay_trials=4)
    summary = Evolution(run).run(PoolEvaluator(analytic_walk))
    records = run.results().records
    search = [r for r in records if not rp.is_replay(r)]
    replayed = [r for r in records if rp.is_replay(r)]
    assert len(search) == summary["evaluations"] == 24 and len(replayed) == 3 * 4 and summary["finished"]
    chosen = rp.chosen_gaits(search, run_space_of(run), 3)
    assert [g["params"] for g in summary["replay"]["gaits"]] == [g["params"] for g in chosen]
    walks = [r for r in search if r.is_walk]
    assert chosen[0]["search_mean_fitness"] == max(r.fitness for r in walks)  # each walked once here
    seeds = {(r.candidate_id[-3:], r.seed) for r in replayed}
    assert len(seeds) == 4 and not {s for _, s in seeds} & {r.seed for r in search}  # same 4, fresh
    rows = summary["replay"]["gaits"]
    for row in rows:
        mine = [r for r in replayed if r.candidate_id.startswith(rp.candidate_id(row["rank"], 0)[:-3])]
        speeds = [r.speed_m_s for r in mine]
        assert row["trials"] == 4 and row["speed_mean_m_s"] == pytest.approx(sum(speeds) / 4)
        assert row["speed_sd_m_s"] > 0 and row["true_speed_sd_m_s"] == pytest.approx(row["speed_sd_m_s"])
    best = max(rows, key=lambda row: row["mean_fitness"])
    assert summary["replay"]["best_rank"] == best["rank"]
    gait = GaitFile.read(run.path / "best_gait.json")
    assert gait.params == best["params"] and gait.speed_m_s == pytest.approx(best["speed_mean_m_s"])
    assert gait.trial.seed == rp.replay_seed(3, 0)
    saved = json.loads((run.path / "summary.json").read_text())
    assert saved["replay"]["best_rank"] == best["rank"]


def run_space_of(run: RunDir):
    from basestation.run_config import run_space

    return run_space(run.config)


def test_the_replay_is_the_same_for_a_seed_and_resumes_after_a_kill_in_the_middle(tmp_path):
    whole = new_run(tmp_path / "whole", evaluations=18, replay_best=2, replay_trials=3)
    Evolution(whole).run(PoolEvaluator(analytic_walk))
    again = new_run(tmp_path / "again", evaluations=18, replay_best=2, replay_trials=3)
    Evolution(again).run(PoolEvaluator(analytic_walk))
    assert walked(whole) == walked(again)

    killed = new_run(tmp_path / "killed", evaluations=18, replay_best=2, replay_trials=3)
    with pytest.raises(KeyboardInterrupt):
        Evolution(killed).run(PoolEvaluator(Interrupting(rp.candidate_id(1, 1))))
    before = killed.results().records
    assert sum(rp.is_replay(r) for r in before) == 4  # the first gait's 3 and the second's first
    resumed = Evolution(killed)
    assert resumed.finished and not resumed.complete
    summary = resumed.run(PoolEvaluator(analytic_walk))
    assert walked(killed) == walked(whole) and summary["finished"]
    assert {r.attempt for r in killed.results().records} == {1}  # nothing walked twice
    assert Evolution(killed).complete


def test_the_report_shows_the_replay_and_resume_says_a_replayed_run_is_complete(tmp_path):
    run = new_run(tmp_path / "run", evaluations=12, replay_best=2, replay_trials=3)
    Evolution(run).run(PoolEvaluator(analytic_walk))
    result = CliRunner().invoke(app, ["report", str(run.path)], terminal_width=200)
    assert result.exit_code == 0, result.output
    assert "12 evaluations (and 6 replay trials) recorded; complete" in result.output
    assert "The best 2 gaits again, on 3 fresh trial seeds" in result.output
    assert "3/3" in result.output and "±" in result.output
    run.unlock()
    result = CliRunner().invoke(app, ["resume", str(run.path)])
    assert result.exit_code == 0 and "already complete" in result.output, result.output


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"replay_best": -1}, "replay_best must be an integer in [0, 100], got -1"),
        ({"replay_best": True}, "replay_best must be an integer in [0, 100], got True"),
        ({"replay_trials": 0}, "replay_trials must be an integer in [1, 100], got 0"),
        ({"replay_trials": 2.5}, "replay_trials must be an integer in [1, 100], got 2.5"),
    ],
)
def test_replay_options_are_checked(options, message):
    from test_evaluators import ANALYTIC

    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        new_config("r", 1, "ga", {}, robot=ANALYTIC, **options)


def test_replay_off_walks_nothing_more_and_older_runs_have_none(tmp_path):
    run = new_run(tmp_path / "run", evaluations=12)  # replay_best 0
    summary = Evolution(run).run(PoolEvaluator(analytic_walk))
    assert len(run.results().records) == 12 and summary["replay"]["gaits"] == []
    assert rp.Plan.of({}) == rp.Plan(0, rp.DEFAULT_TRIALS)


@pytest.mark.slow  # real agents over Zenoh
def test_basestation_evolve_replays_its_best_gaits_as_leased_candidates(tmp_path, procs):
    run_dir = tmp_path / "run"
    args = ["--generations", "2", "--population", "4", "--fitness", "true", "--seed", "5"]
    args += ["--replay-best", "2", "--replay-trials", "2", "--run-dir", str(run_dir)]
    proc = procs.basestation("evolve", *args, "--listen", procs.endpoint)
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    records = RunDir.open(run_dir).results().records
    replayed = sorted(r.candidate_id for r in records if rp.is_replay(r))
    assert replayed == [rp.candidate_id(g, t) for g in range(2) for t in range(2)]
    assert all(r.is_result and r.attempt == 1 for r in records if rp.is_replay(r))
    assert "replay: the best 2 gaits again" in (run_dir / "events.log").read_text()
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["evaluations"] == 4 + 2 and summary["replay"]["finished"]
    report = CliRunner().invoke(app, ["report", str(run_dir)], terminal_width=200)
    assert "6 evaluations (and 4 replay trials) recorded; complete" in report.output, report.output
