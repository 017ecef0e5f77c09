"""The evolution loop behind its evaluator seam, without Zenoh or a simulator: an analytic "walk" evaluated
inline or in a process pool gives the same run; hooks see every moment; a run stopped mid-generation
resumes to exactly the run that was never stopped."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import wait_until

from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution
from basestation.hooks import Hooks, RunLog
from basestation.run_config import new_config
from basestation.run_dir import RunDir
from protocol import LOCUS, Candidate, ErrorReport, GaitFile, Result, RobotSpec

ANALYTIC = RobotSpec(
    name="analytic",
    gait_spaces=(LOCUS,),
    fitnesses=("true",),
    course="distance",
    course_m=1.0,
    vision_course_m=1.0,
    time_limit_s=12.0,
    ramp_s=1.0,
    doc="a made-up robot whose walks are a formula (analytic_walk)",
)
TARGET = LOCUS.lows + 0.7 * (LOCUS.highs - LOCUS.lows)


def analytic_walk(candidate: Candidate) -> Result | ErrorReport:
    """A made-up trial (top level, so that pool workers can pickle it): faster nearer TARGET, a little
    noise from the trial seed, a fall far from it, a hopeless cut below must_beat, refusals now and then."""
    x = (LOCUS.to_vector(candidate.params) - LOCUS.lows) / (LOCUS.highs - LOCUS.lows)
    distance = float(np.sqrt(np.mean((x - (TARGET - LOCUS.lows) / (LOCUS.highs - LOCUS.lows)) ** 2)))
    if distance > 0.35:
        return ErrorReport(candidate.run_id, candidate.candidate_id, "local", "unsafe_gait", "too far out")
    noise = np.random.default_rng(candidate.trial.seed).normal(0.0, 0.01)
    speed = round(0.6 - distance + noise, 6)
    must_beat = candidate.trial.must_beat_m_s
    cut = "hopeless" if must_beat is not None and speed < must_beat else None
    return Result(
        run_id=candidate.run_id,
        candidate_id=candidate.candidate_id,
        attempt=candidate.attempt,
        agent_id="local",
        speed_m_s=speed,
        true_speed_m_s=speed,
        fell=distance > 0.3,
        cut_reason=cut,
        duration_s=1.0 if cut else 2.0,
        wall_s=0.0,
    )


class Interrupting:
    """analytic_walk until the candidate ``stop_at``, where the operator presses Ctrl-C."""

    def __init__(self, stop_at: str) -> None:
        self.stop_at = stop_at

    def __call__(self, candidate: Candidate) -> Result | ErrorReport:
        if candidate.candidate_id == self.stop_at:
            raise KeyboardInterrupt
        return analytic_walk(candidate)


class Counting(Hooks):
    def __init__(self) -> None:
        self.dispatched, self.results, self.generations, self.ticks, self.lines = [], [], [], 0, []

    def after_dispatch(self, candidate, agent_id):
        self.dispatched.append(candidate.candidate_id)

    def after_result(self, result):
        self.results.append(result.candidate_id)

    def while_waiting(self, status):
        self.ticks += 1

    def after_generation(self, status):
        self.generations.append(status.generation)

    def on_log(self, line):
        self.lines.append(line)


def new_run(path, strategy="ga", evaluations=40, replay_best=0, replay_trials=5, **options) -> RunDir:
    """A run of the analytic robot; without the final replay of its best gaits unless asked."""
    options = {"population": 6, **options}
    config = new_config(
        path.name,
        3,
        strategy,
        options,
        robot=ANALYTIC,
        evaluations=evaluations,
        generations=None,
        replay_best=replay_best,
        replay_trials=replay_trials,
    )
    return RunDir.create(path, config)


def walked(run: RunDir) -> list[tuple]:
    """What was walked and measured, in candidate order (the moment it was recorded left out)."""
    records = sorted(run.results().records, key=lambda r: r.candidate_id)
    return [replace(r, recorded_at=None) for r in records]


@pytest.mark.slow  # pool worker processes
def test_the_loop_runs_inline_and_in_a_pool_to_the_same_run(tmp_path):
    inline, pooled = new_run(tmp_path / "inline"), new_run(tmp_path / "pooled")
    hooks = Counting()
    summary = Evolution(inline).run(PoolEvaluator(analytic_walk), [hooks, RunLog(inline)])
    Evolution(pooled).run(PoolEvaluator(analytic_walk, workers=2))
    assert summary["evaluations"] == 40 and summary["finished"]
    assert walked(inline) == walked(pooled)
    records = inline.results().records
    assert len({r.candidate_id for r in records}) == 40 and {r.attempt for r in records} == {1}
    assert {r.kind for r in records} == {"result", "error"}
    assert any(r.must_beat_m_s is not None for r in records)  # the GA's survivors set the bar
    assert hooks.dispatched == [r.candidate_id for r in records]
    assert hooks.results == [r.candidate_id for r in records if r.is_result]
    rows = inline.load_checkpoint()["rows"]
    assert len(hooks.generations) == len(rows) and hooks.ticks == 40 - len(rows)  # no tick after the last
    assert hooks.lines[0] == "session started: 1 in-process evaluators" and hooks.lines[-1] == "session ended"
    assert "session ended" in (inline.path / "events.log").read_text()
    best = GaitFile.read(inline.path / "best_gait.json", "locus")
    assert best.speed_m_s == summary["best_speed_m_s"] and best.trial.robot == "analytic"
    measured = next(r for r in records if r.candidate_id == summary["best_candidate_id"])
    assert (best.trial.seed, best.trial.must_beat_m_s, best.trial.fitness) == (measured.seed, None, "true")


@pytest.mark.parametrize("strategy", ["ga", "cmaes"])
def test_a_run_stopped_mid_generation_resumes_to_the_same_run(tmp_path, strategy):
    whole, stopped = new_run(tmp_path / "whole", strategy), new_run(tmp_path / "stopped", strategy)
    Evolution(whole).run(PoolEvaluator(analytic_walk))
    with pytest.raises(KeyboardInterrupt):
        Evolution(stopped).run(PoolEvaluator(Interrupting("g002-c02")))
    assert len(stopped.results().records) < 40
    Evolution(stopped).run(PoolEvaluator(analytic_walk))  # a resume: the same directory, a new session
    assert walked(stopped) == walked(whole)
    assert stopped.load_checkpoint()["rows"] == whole.load_checkpoint()["rows"]


def test_an_outcome_of_another_candidate_is_refused(tmp_path):
    def wrong(candidate: Candidate) -> Result | ErrorReport:
        return ErrorReport(candidate.run_id, "g999-c99", "local", "trial_failed", "")

    with pytest.raises(ValueError, match="returned the outcome of"):
        Evolution(new_run(tmp_path / "run")).run(PoolEvaluator(wrong))
    with pytest.raises(ValueError, match="workers must be"):
        PoolEvaluator(analytic_walk, workers=0)


def walk_or_die(candidate: Candidate) -> Result | ErrorReport:
    """analytic_walk, except that the fourth candidate's worker raises (a crashed driver, a dead process)."""
    if candidate.candidate_id == "g000-c03":
        raise RuntimeError("the worker died")
    return analytic_walk(candidate)


def test_a_pool_worker_that_raises_loses_none_of_the_other_outcomes():
    """Outcomes that finished together with a failed one are recorded before the failure is raised."""
    from basestation.flow_control import Pending

    recorded = []
    pool = PoolEvaluator(walk_or_die, workers=2)
    pool.start("run", recorded.extend, lambda kind, payload: None)
    try:
        trial = ANALYTIC.trial_settings()
        pool.add([Pending(f"g000-c0{k}", 0, "locus", LOCUS.defaults, trial) for k in (2, 3)], {})
        wait_until(lambda: all(f.done() for f in pool._running), 60, "both walks")
        with pytest.raises(RuntimeError, match="the worker died"):
            pool.wait(1.0)
        assert [r.candidate_id for r in recorded] == ["g000-c02"]  # walked beside the failure: kept
    finally:
        pool.close()
