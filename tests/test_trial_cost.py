"""What a run's trials cost: each Result's cpu_s (the walking thread's CPU time) and the run's trial share
(summary.json's trial_cpu_s over the agents' core-seconds)."""

from __future__ import annotations

import time
from dataclasses import replace

import pytest
from test_evaluators import analytic_walk, new_run

from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution
from basestation.outcomes import Outcome, trial_share
from basestation.run_dir import outcome_from_line, outcome_line
from protocol import LOCUS, Candidate, Result, TrialSettings
from robot_agent.evaluation import TrialResult, evaluate

BUSY_S = 0.1


def burn(cpu_s: float) -> None:
    """Spend cpu_s of this thread's CPU time."""
    end = time.thread_time() + cpu_s
    while time.thread_time() < end:
        pass


class Waiting:
    """An evaluator whose walk burns BUSY_S of CPU (``busy``) or waits as long, as a robot's driver does."""

    def __init__(self, busy: bool) -> None:
        self.busy = busy

    def robots(self):
        return ("analytic",)

    def gait_kinds(self):
        return ("locus",)

    def describe(self, robot):
        raise NotImplementedError

    def walk(self, candidate: Candidate) -> TrialResult:
        if self.busy:
            burn(BUSY_S)
        else:
            time.sleep(BUSY_S)
        return TrialResult(0.2, 0.2, False, None, 5.0)

    def close(self):
        pass


def candidate() -> Candidate:
    return Candidate(
        run_id="run",
        generation=0,
        candidate_id="g000-c00",
        gait_kind="locus",
        params=LOCUS.defaults,
        trial=TrialSettings(robot="analytic"),
        attempt=1,
        lease_s=60.0,
    )


def test_a_results_cpu_s_is_the_walking_threads_cpu_time_not_its_wall_time():
    busy, waiting = (evaluate(Waiting(b), candidate(), "a") for b in (True, False))
    assert isinstance(busy, Result) and isinstance(waiting, Result)
    assert busy.wall_s >= BUSY_S and waiting.wall_s >= BUSY_S
    assert BUSY_S <= busy.cpu_s <= busy.wall_s + 0.01  # two clocks: a tick apart at most
    assert waiting.cpu_s < 0.2 * BUSY_S  # sleeping costs no CPU


def test_cpu_s_is_kept_in_results_jsonl_and_older_lines_without_it_read_as_unknown():
    result = evaluate(Waiting(True), candidate(), "a")
    outcome = Outcome.of(candidate(), result)
    line = outcome_line(outcome)
    assert line["cpu_s"] == result.cpu_s > 0
    assert outcome_from_line(line, "here") == outcome
    del line["cpu_s"]
    assert outcome_from_line(line, "here").cpu_s is None


def test_the_trial_share_is_the_results_cpu_over_the_agents_core_seconds():
    result = Outcome.of(candidate(), evaluate(Waiting(True), candidate(), "a"))
    older = replace(result, cpu_s=None)  # a line of a run before cpu_s counts as none
    share = trial_share([result, result, older], agent_core_s=4 * result.cpu_s, wall_s=2 * result.cpu_s)
    assert share["trial_cpu_s"] == round(2 * result.cpu_s, 3)
    assert share["trial_share"] == pytest.approx(0.5, abs=1e-3) and share["agent_cores"] == 2.0
    assert trial_share([result], 0.0, 0.0)["trial_share"] is None


def test_a_runs_summary_counts_its_trials_cpu_against_its_evaluators_cores(tmp_path):
    run = new_run(tmp_path / "run", evaluations=12)

    def burning(c: Candidate):
        burn(0.01)
        outcome = analytic_walk(c)
        return replace(outcome, cpu_s=0.01) if isinstance(outcome, Result) else outcome

    started = time.monotonic()
    summary = Evolution(run).run(PoolEvaluator(burning))
    wall_s = time.monotonic() - started
    records = run.results().records
    assert summary["trial_cpu_s"] == round(0.01 * sum(r.is_result for r in records), 3) > 0
    assert 0 < summary["agent_core_s"] <= wall_s  # one inline evaluator: one core, while it runs
    assert summary["agent_cores"] == pytest.approx(1.0, abs=0.05)
    assert summary["trial_share"] == pytest.approx(summary["trial_cpu_s"] / summary["agent_core_s"], abs=0.01)
