"""Hopeless cuts save walking time without changing the paper GA's selection (real trials, in-process)."""

import numpy as np

from basestation import outcomes as oc
from basestation.strategies import make_strategy
from protocol import LOCUS
from robot_agent.robots import robot
from robot_agent.trial import Trial


def evolve(trial: Trial, cut: bool, generations: int = 4) -> tuple[list, list[dict]]:
    ga = make_strategy("ga", LOCUS, 8, population=6)
    records = []
    for g in range(generations):
        vectors = ga.ask()
        must_beat = oc.must_beat_m_s(ga.must_beat()) if cut else None
        batch = []
        for k, v in enumerate(vectors):
            settings = trial.robot.settings("true", seed=oc.trial_seed(8, g, k), must_beat_m_s=must_beat)
            result = trial.walk("locus", LOCUS.from_vector(v), settings)
            batch.append({"outcome": "result", **result.to_dict(), "must_beat": must_beat})
        ga.tell(vectors, [oc.fitness(r) for r in batch])
        records += batch
    return [m.vector for m in ga.population], records


def test_hopeless_cuts_keep_the_same_survivors_and_save_walking_time():
    trial = Trial(robot("ers7"))
    plain, plain_records = evolve(trial, cut=False)
    cut, cut_records = evolve(trial, cut=True)
    assert all(np.array_equal(a, b) for a, b in zip(plain, cut, strict=True))
    hopeless = [r for r in cut_records if r["cut_reason"] == "hopeless"]
    assert hopeless and all(r["speed_m_s"] < r["must_beat"] for r in hopeless)
    assert oc.walking_time_s(cut_records) < oc.walking_time_s(plain_records)
