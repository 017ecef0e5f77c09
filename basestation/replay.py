"""Gaits that hold: a run ends by walking its best gaits again on fresh trial seeds, keeping the best.

One trial is noisy (vision's error, the trial's own randomness), so the gait that measured fastest once is
often a lucky one. After the search's budget is spent, the run re-walks its ``best`` best distinct gaits on
``trials`` fresh trial seeds each, as ordinary candidates of the run (leased to agents, recorded in
results.jsonl, walked again if a lease ends), outside the evaluation budget. best_gait.json is then the gait
with the highest mean fitness over those trials (basestation.outcomes' bands: a fall pulls the mean far
down), and summary.json's ``replay`` gives, per gait, the mean and sd of the measured and the true speed.

- Which gaits: the distinct parameter sets the search walked that did not fail at least once, ranked by
  the mean fitness of all their records (a re-evaluated gait by its mean), ties by the earliest candidate
  id: a pure function of the search's records, so a resumed run re-walks exactly the same gaits.
- Seeds: trial ``j`` of every gait walks the same seed (``replay_seed(run seed, j)``: common random numbers,
  the fairest comparison), drawn from a stream no search candidate uses.
- Candidates: ``replay-r{rank}-t{trial}``, of the run's last generation number; their records are told
  apart by that prefix (``is_replay``) and never count towards the search's budget or its generations.
- Resume: the candidates of the replay are those without a record; nothing else needs checkpointing.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from basestation.outcomes import Outcome
from protocol import GaitSpace

PREFIX = "replay-"
DEFAULT_BEST = 3
DEFAULT_TRIALS = 5
MAX_BEST = 100
MAX_TRIALS = 100
_STREAM = 2**31 - 1  # the SeedSequence word that sets replay seeds apart from every generation's


@dataclass(frozen=True)
class Plan:
    """How a run ends: its ``best`` best gaits each walked on ``trials`` fresh seeds (best 0: no replay)."""

    best: int = 0
    trials: int = DEFAULT_TRIALS

    def __post_init__(self) -> None:
        check_plan(self.best, self.trials)

    @classmethod
    def of(cls, config: Mapping[str, Any]) -> Plan:
        """A run's plan from its config.json (runs made before replay had none: best 0)."""
        return cls(config.get("replay_best", 0), config.get("replay_trials", DEFAULT_TRIALS))


def check_plan(best: object, trials: object) -> None:
    """ValueError naming the option unless best is an integer in [0, MAX_BEST], trials in [1, MAX_TRIALS]."""
    bounds = (("replay_best", best, 0, MAX_BEST), ("replay_trials", trials, 1, MAX_TRIALS))
    for name, value, low, high in bounds:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ValueError(f"{name} must be an integer in [{low}, {high}], got {value!r}")


def is_replay(outcome: Outcome) -> bool:
    """A record of the replay, not of the search."""
    return outcome.candidate_id.startswith(PREFIX)


def candidate_id(rank: int, trial: int) -> str:
    return f"{PREFIX}r{rank:02d}-t{trial:02d}"


def replay_seed(run_seed: int, trial: int) -> int:
    """The trial seed of replay trial ``trial`` (every gait's), in TrialSettings.seed's [0, 2**63 - 1]."""
    state = np.random.SeedSequence([run_seed, _STREAM, trial]).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


def chosen_gaits(records: Iterable[Outcome], space: GaitSpace, best: int) -> list[dict[str, Any]]:
    """The ``best`` best distinct gaits of the search's records, best first: ``params``, ``candidate_id``
    (its first), ``search_trials`` and ``search_mean_fitness``. Only gaits with a walk that did not fail."""
    by_params: dict[tuple, list[Outcome]] = {}
    for record in records:
        by_params.setdefault(tuple(record.params.get(n) for n in space.names), []).append(record)
    ranked = []
    for group in by_params.values():
        if any(r.is_walk for r in group):
            first = min(r.candidate_id for r in group)
            mean = statistics.fmean(r.fitness for r in group)
            ranked.append((-mean, first, group))
    ranked.sort(key=lambda entry: entry[:2])
    return [
        {
            "params": dict(group[0].params),
            "candidate_id": first,
            "search_trials": len(group),
            "search_mean_fitness": -negative_mean,
        }
        for negative_mean, first, group in ranked[:best]
    ]


def _mean_sd(values: Sequence[float]) -> tuple[float | None, float | None]:
    """Mean and sample standard deviation (None: no value; sd None for one value)."""
    if not values:
        return None, None
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else None


def summarise(gaits: Sequence[Mapping[str, Any]], records: Iterable[Outcome], plan: Plan) -> dict[str, Any]:
    """summary.json's ``replay``: the plan, and per chosen gait (in rank order) its replay trials' mean and
    sd of the measured and the true speed (m/s, over every Result), completed walks, falls and mean
    fitness; ``best_rank`` the gait of the highest mean fitness once every trial has a record (None
    before, or if none has a Result), and ``finished``."""
    by_id = {r.candidate_id: r for r in records}
    rows = []
    for rank, gait in enumerate(gaits):
        mine = [by_id[i] for i in (candidate_id(rank, j) for j in range(plan.trials)) if i in by_id]
        results = [r for r in mine if r.is_result]
        speed, speed_sd = _mean_sd([float(r.speed_m_s) for r in results])  # type: ignore[arg-type]
        true, true_sd = _mean_sd([float(r.true_speed_m_s) for r in results])  # type: ignore[arg-type]
        rows.append(
            {
                "rank": rank,
                **gait,
                "trials": len(mine),
                "completed": sum(r.completed for r in mine),
                "fell": sum(bool(r.fell) for r in results),
                "mean_fitness": statistics.fmean(r.fitness for r in mine) if mine else None,
                "speed_mean_m_s": speed,
                "speed_sd_m_s": speed_sd,
                "true_speed_mean_m_s": true,
                "true_speed_sd_m_s": true_sd,
            }
        )
    finished = all(row["trials"] == plan.trials for row in rows)
    walked = [row for row in rows if row["speed_mean_m_s"] is not None] if finished else []
    best = max(walked, key=lambda row: row["mean_fitness"], default=None)
    return {
        "best": plan.best,
        "trials": plan.trials,
        "finished": finished,
        "best_rank": None if best is None else best["rank"],
        "gaits": rows,
    }
