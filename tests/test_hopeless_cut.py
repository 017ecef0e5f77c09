"""Hopeless cuts save walking time without changing the paper GA's selection (real trials, in process, through
the evolution loop)."""

import numpy as np
import pytest

from basestation import outcomes as oc
from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution
from basestation.run_config import new_config
from basestation.run_dir import RunDir
from robot_agent.simulation import describe, evaluate


def evolve(tmp_path, cut: bool, generations: int = 4) -> Evolution:
    options = {"population": 6}
    config = new_config(
        "cut", 8, "ga", options, robot=describe("ers7"), generations=generations, fitness="true"
    )
    evolution = Evolution(RunDir.create(tmp_path / f"cut-{cut}", {**config, "hopeless_cut": cut}))
    evolution.run(PoolEvaluator(evaluate))
    return evolution


def members(evolution: Evolution) -> list[np.ndarray]:
    """The GA's population at the end: its survivors, then the children it asks for next."""
    return [vector for vector, _ in evolution.strategy.survivors()] + evolution.strategy.ask()


@pytest.mark.slow
def test_hopeless_cuts_keep_the_same_survivors_and_save_walking_time(tmp_path):
    plain, cut = evolve(tmp_path, cut=False), evolve(tmp_path, cut=True)
    assert all(np.array_equal(a, b) for a, b in zip(members(plain), members(cut), strict=True))
    hopeless = [r for r in cut.records if r.cut_reason == "hopeless"]
    assert hopeless and all(r.speed_m_s < r.must_beat_m_s for r in hopeless)
    assert all(r.must_beat_m_s is None for r in plain.records)
    assert oc.walking_time_s(cut.records) < oc.walking_time_s(plain.records)
