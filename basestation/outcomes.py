"""What the evolution makes of recorded outcomes: fitness, per-generation rows and the run's summary.

Fitness mapping (the one place it is defined). Legal speeds lie in [-10, 10] m/s, so the three bands below
never overlap and each ranks strictly below the one before it:

- a walk that neither fell nor diverged: fitness = speed_m_s, in [-10, 10];
- a failed walk (the robot fell, or the simulation diverged): fitness = speed_m_s - FAILED_OFFSET, in
  [-35, -15]: below every walk that did not fail, and among failures the one that got further ranks higher;
- an error report (the candidate was refused or could not be run): fitness = ERROR_FITNESS, below every fall.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

FAILED_OFFSET = 25.0
ERROR_FITNESS = -50.0


def is_walk(record: Mapping[str, Any]) -> bool:
    """The record is a Result of a walk that did not fail (no fall, no diverged simulation)."""
    return record.get("outcome") == "result" and not record["fell"] and record["cut_reason"] != "diverged"


def fitness(record: Mapping[str, Any]) -> float:
    """The strategy's fitness of one recorded outcome (see the module docstring)."""
    if record.get("outcome") != "result":
        return ERROR_FITNESS
    speed = float(record["speed_m_s"])
    return speed if is_walk(record) else speed - FAILED_OFFSET


def trial_seed(run_seed: int, generation: int, index: int) -> int:
    """The trial seed of candidate ``index`` of ``generation``: fixed per run, the same on re-dispatch."""
    state = np.random.SeedSequence([run_seed, generation, index]).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))  # TrialSettings.seed is in [0, 2**63 - 1]


def candidate_id(generation: int, index: int) -> str:
    return f"g{generation:03d}-c{index:02d}"


def generation_row(generation: int, population: Iterable[Mapping[str, Any]], evaluations: int) -> dict:
    """One generations.csv row over the population's records at the end of a generation.

    best_speed_m_s is the best speed of a walk that did not fail (of any Result if all failed, 0 if there
    is none); mean and worst are over every Result in the population (error reports have no speed).
    """
    records = list(population)
    speeds = [float(r["speed_m_s"]) for r in records if r.get("outcome") == "result"]
    walks = [float(r["speed_m_s"]) for r in records if is_walk(r)]
    return {
        "generation": generation,
        "best_speed_m_s": max(walks or speeds or [0.0]),
        "mean_speed_m_s": float(np.mean(speeds)) if speeds else 0.0,
        "worst_speed_m_s": min(speeds or [0.0]),
        "evaluations": evaluations,
    }


def best_walk(records: Iterable[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The fastest walk that did not fail (the earliest one on ties), or None."""
    best = None
    for record in records:
        if is_walk(record) and (best is None or record["speed_m_s"] > best["speed_m_s"]):
            best = record
    return best


def initial_speed(records: Iterable[Mapping[str, Any]]) -> float | None:
    """The measured speed of the default gait: generation 0's first candidate."""
    first = candidate_id(0, 0)
    for record in records:
        if record["candidate_id"] == first and record.get("outcome") == "result":
            return float(record["speed_m_s"])
    return None


def rate(count: int, seconds: float) -> float:
    """count / seconds, 0 for no time."""
    return count / seconds if seconds > 0 and math.isfinite(seconds) else 0.0
