"""A candidate's outcome (``Outcome``: the one shape of it on the base station) and what the evolution makes
of outcomes: fitness, per-generation rows and the run's summary.

An Outcome is built from the message an agent (or an in-process evaluator) returned, a Result or an
ErrorReport, and the Candidate it answers (``Outcome.of``); it is what flow control records and what the
evolution, the strategies' fitnesses and the report read. Its line in results.jsonl is the run
directory's (basestation.run_dir documents and reads it).

Fitness mapping (the one place it is defined). Legal speeds lie in [-10, 10] m/s, so the four bands below
never overlap and each ranks strictly below the one before it:

- a completed walk (the whole course, no fall): fitness = speed_m_s, in [-10, 10];
- a cut walk (cut short as "hopeless", "time" or "course", no fall): fitness = speed_m_s - CUT_OFFSET, in
  [-35, -15]. Its speed is the progress over the time walked until the cut, not a course walked, so it
  ranks below every completed walk: a hopeless cut (it could no longer beat ``must_beat_m_s``) below every
  survivor, a walk out of time or off the course (a gait that drifts sideways) below any gait that walked
  the course straight. Among cut walks the faster one ranks higher;
- a failed walk (the robot fell, got lost, or the simulation diverged): fitness = speed_m_s -
  FAILED_OFFSET, in [-60, -40]: below every cut walk, and among failures the one that got further ranks
  higher. A lost robot (cut "lost": its own vision could no longer place it) measured nothing, so its speed
  is 0: a gait that blinds the camera cannot pass for a fast one;
- an error report (the candidate was refused or could not be run): fitness = ERROR_FITNESS, below every fall.

Only a completed walk's fitness is a speed a candidate can be asked to beat (``must_beat``).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Literal

import numpy as np

from protocol import Candidate, ErrorReport, Result

CUT_OFFSET = 25.0
FAILED_OFFSET = 50.0
ERROR_FITNESS = -100.0
CUT_WALKS = ("hopeless", "time", "course")
FAILED_CUTS = ("lost", "diverged")  # failed walks without a fall


@dataclass(frozen=True)
class Outcome:
    """One candidate's recorded outcome: the candidate (id, generation, gait, trial seed and must_beat),
    which attempt and agent it came from, when it was recorded (UTC ISO time), and what came back: a
    Result's fields (kind "result"; speeds in m/s, times in s) or an ErrorReport's code and message (kind
    "error", the result fields None)."""

    candidate_id: str
    generation: int
    attempt: int
    agent_id: str
    gait_kind: str
    params: dict[str, float]
    seed: int
    must_beat_m_s: float | None
    kind: Literal["result", "error"]
    recorded_at: str | None = None
    speed_m_s: float | None = None
    true_speed_m_s: float | None = None
    fell: bool | None = None
    cut_reason: str | None = None
    duration_s: float | None = None
    wall_s: float | None = None
    cpu_s: float | None = None
    error_code: str | None = None
    error_message: str | None = None

    @classmethod
    def of(cls, candidate: Candidate, message: Result | ErrorReport, attempt: int | None = None) -> Outcome:
        """The outcome a message reports for a candidate, recorded now (attempt: the candidate's, unless
        given: an ErrorReport names none)."""
        common = {
            "candidate_id": candidate.candidate_id,
            "generation": candidate.generation,
            "attempt": candidate.attempt if attempt is None else attempt,
            "agent_id": message.agent_id,
            "gait_kind": candidate.gait_kind,
            "params": dict(candidate.params),
            "seed": candidate.trial.seed,
            "must_beat_m_s": candidate.trial.must_beat_m_s,
            "recorded_at": datetime.now(UTC).isoformat(timespec="milliseconds"),
        }
        if isinstance(message, ErrorReport):
            return cls(**common, kind="error", error_code=message.code, error_message=message.message)
        return cls(
            **common,
            kind="result",
            speed_m_s=message.speed_m_s,
            true_speed_m_s=message.true_speed_m_s,
            fell=message.fell,
            cut_reason=message.cut_reason,
            duration_s=message.duration_s,
            wall_s=message.wall_s,
            cpu_s=message.cpu_s,
        )

    @property
    def is_result(self) -> bool:
        """A Result (a walk, failed or not), not an error report."""
        return self.kind == "result"

    @property
    def is_walk(self) -> bool:
        """A Result of a walk that did not fail (no fall, not lost, no diverged simulation)."""
        return self.is_result and not self.fell and self.cut_reason not in FAILED_CUTS

    @property
    def completed(self) -> bool:
        """A walk of the whole course (or the whole fixed-time walk): not failed, not cut."""
        return self.is_walk and self.cut_reason is None

    @property
    def fitness(self) -> float:
        """The strategy's fitness of this outcome (see the module docstring)."""
        if not self.is_result:
            return ERROR_FITNESS
        speed = float(self.speed_m_s)  # type: ignore[arg-type]  # a Result has one
        if not self.is_walk:
            return speed - FAILED_OFFSET
        return speed - CUT_OFFSET if self.cut_reason in CUT_WALKS else speed


def must_beat_m_s(threshold: float | None) -> float | None:
    """A strategy's must_beat() as TrialSettings.must_beat_m_s: only a completed walk's non-negative speed
    (a negative or cut or failed fitness is no speed an agent can time a course against), else None."""
    if threshold is None or not 0.0 <= threshold <= 10.0:
        return None
    return float(threshold)


def walking_time_s(outcomes: Iterable[Outcome]) -> float:
    """Simulated (or real) walking time of every recorded Result, s: what hopeless cuts save."""
    return float(sum(float(o.duration_s or 0.0) for o in outcomes if o.is_result))


def trial_share(outcomes: Iterable[Outcome], agent_core_s: float, wall_s: float) -> dict[str, float | None]:
    """How much of the agents' time went into trials, as summary.json gives it: the Results' CPU time
    (trial_cpu_s, s) over the core-seconds the agents had (agent_core_s: the cores they walked on,
    integrated over the wall time wall_s), and those cores on average (agent_cores); trial_share None
    while the agents have had no time."""
    cpu_s = float(sum(float(o.cpu_s or 0.0) for o in outcomes if o.is_result))
    return {
        "trial_cpu_s": round(cpu_s, 3),
        "agent_core_s": round(agent_core_s, 3),
        "agent_cores": round(agent_core_s / wall_s, 2) if wall_s > 0 else None,
        "trial_share": round(cpu_s / agent_core_s, 4) if agent_core_s > 0 else None,
    }


def cut_reasons(outcomes: Iterable[Outcome]) -> dict[str, int]:
    """How many Results ended each way: "completed" or their cut reason."""
    counts = Counter(o.cut_reason or "completed" for o in outcomes if o.is_result)
    return dict(sorted(counts.items()))


def trial_seed(run_seed: int, generation: int, index: int) -> int:
    """The trial seed of candidate ``index`` of ``generation``: fixed per run, the same on re-dispatch."""
    state = np.random.SeedSequence([run_seed, generation, index]).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))  # TrialSettings.seed is in [0, 2**63 - 1]


def candidate_id(generation: int, index: int) -> str:
    return f"g{generation:03d}-c{index:02d}"


def generation_row(generation: int, population: Iterable[Outcome], evaluations: int) -> dict:
    """One generations.csv row over the population's outcomes at the end of a generation.

    best_speed_m_s is the speed of the best walk that did not fail (best_walk; of the fastest Result if all
    failed); mean and worst are over every Result in the population (error reports have no speed). A
    population without any Result (only error reports) has no speeds: all three are None.
    """
    outcomes = list(population)
    speeds = [float(o.speed_m_s) for o in outcomes if o.is_result]  # type: ignore[arg-type]
    best = best_walk(outcomes)
    return {
        "generation": generation,
        "best_speed_m_s": float(best.speed_m_s) if best else max(speeds, default=None),  # type: ignore[arg-type]
        "mean_speed_m_s": float(np.mean(speeds)) if speeds else None,
        "worst_speed_m_s": min(speeds, default=None),
        "evaluations": evaluations,
    }


def best_walk(outcomes: Iterable[Outcome]) -> Outcome | None:
    """The walk that did not fail with the highest fitness (a completed walk before any cut one; the
    earliest on ties), or None."""
    best = None
    for outcome in outcomes:
        if outcome.is_walk and (best is None or outcome.fitness > best.fitness):
            best = outcome
    return best


def initial_speed(outcomes: Iterable[Outcome]) -> float | None:
    """The measured speed of the initial gait: generation 0's first candidate (every strategy's first)."""
    first = candidate_id(0, 0)
    for outcome in outcomes:
        if outcome.candidate_id == first and outcome.is_result:
            return float(outcome.speed_m_s)  # type: ignore[arg-type]
    return None


def rate(count: int, seconds: float) -> float:
    """count / seconds, 0 for no time."""
    return count / seconds if seconds > 0 and math.isfinite(seconds) else 0.0
