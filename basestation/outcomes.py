"""What the evolution makes of recorded outcomes: fitness, per-generation rows and the run's summary.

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
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

CUT_OFFSET = 25.0
FAILED_OFFSET = 50.0
ERROR_FITNESS = -100.0
CUT_WALKS = ("hopeless", "time", "course")
FAILED_CUTS = ("lost", "diverged")  # failed walks without a fall


def is_walk(record: Mapping[str, Any]) -> bool:
    """The record is a Result of a walk that did not fail (no fall, not lost, no diverged simulation)."""
    failed = record.get("outcome") != "result" or record["fell"] or record["cut_reason"] in FAILED_CUTS
    return not failed


def fitness(record: Mapping[str, Any]) -> float:
    """The strategy's fitness of one recorded outcome (see the module docstring)."""
    if record.get("outcome") != "result":
        return ERROR_FITNESS
    speed = float(record["speed_m_s"])
    if not is_walk(record):
        return speed - FAILED_OFFSET
    return speed - CUT_OFFSET if record["cut_reason"] in CUT_WALKS else speed


def must_beat_m_s(threshold: float | None) -> float | None:
    """A strategy's must_beat() as TrialSettings.must_beat_m_s: only a completed walk's non-negative speed
    (a negative or cut or failed fitness is no speed an agent can time a course against), else None."""
    if threshold is None or not 0.0 <= threshold <= 10.0:
        return None
    return float(threshold)


def walking_time_s(records: Iterable[Mapping[str, Any]]) -> float:
    """Simulated (or real) walking time of every recorded Result, s: what hopeless cuts save."""
    return float(sum(float(r["duration_s"]) for r in records if r.get("outcome") == "result"))


def cut_reasons(records: Iterable[Mapping[str, Any]]) -> dict[str, int]:
    """How many Results ended each way: "completed" or their cut reason."""
    counts = Counter(r["cut_reason"] or "completed" for r in records if r.get("outcome") == "result")
    return dict(sorted(counts.items()))


def trial_seed(run_seed: int, generation: int, index: int) -> int:
    """The trial seed of candidate ``index`` of ``generation``: fixed per run, the same on re-dispatch."""
    state = np.random.SeedSequence([run_seed, generation, index]).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))  # TrialSettings.seed is in [0, 2**63 - 1]


def candidate_id(generation: int, index: int) -> str:
    return f"g{generation:03d}-c{index:02d}"


def generation_row(generation: int, population: Iterable[Mapping[str, Any]], evaluations: int) -> dict:
    """One generations.csv row over the population's records at the end of a generation.

    best_speed_m_s is the speed of the best walk that did not fail (best_walk; of the fastest Result if all
    failed, 0 if there is none); mean and worst are over every Result in the population (error reports have
    no speed).
    """
    records = list(population)
    speeds = [float(r["speed_m_s"]) for r in records if r.get("outcome") == "result"]
    best = best_walk(records)
    return {
        "generation": generation,
        "best_speed_m_s": float(best["speed_m_s"]) if best else max(speeds or [0.0]),
        "mean_speed_m_s": float(np.mean(speeds)) if speeds else 0.0,
        "worst_speed_m_s": min(speeds or [0.0]),
        "evaluations": evaluations,
    }


def best_walk(records: Iterable[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The walk that did not fail with the highest fitness (a completed walk before any cut one; the
    earliest on ties), or None."""
    best = None
    for record in records:
        if is_walk(record) and (best is None or fitness(record) > fitness(best)):
            best = record
    return best


def initial_speed(records: Iterable[Mapping[str, Any]]) -> float | None:
    """The measured speed of the initial gait: generation 0's first candidate (every strategy's first)."""
    first = candidate_id(0, 0)
    for record in records:
        if record["candidate_id"] == first and record.get("outcome") == "result":
            return float(record["speed_m_s"])
    return None


def rate(count: int, seconds: float) -> float:
    """count / seconds, 0 for no time."""
    return count / seconds if seconds > 0 and math.isfinite(seconds) else 0.0
