"""The fitness bands, must_beat for agents, walking time: what the evolution makes of recorded outcomes."""

import pytest

from basestation import outcomes as oc


def walk(speed, fell=False, cut=None, duration=5.0):
    return {"outcome": "result", "speed_m_s": speed, "fell": fell, "cut_reason": cut, "duration_s": duration}


def test_completed_walks_rank_above_cut_walks_above_falls_above_errors():
    ordered = [
        walk(10.0),
        walk(0.3),
        walk(-10.0),
        walk(10.0, cut="course"),
        walk(0.3, cut="hopeless"),
        walk(-10.0, cut="time"),
        walk(10.0, True, "fall"),
        walk(1.0, cut="diverged"),
        walk(0.0, cut="lost"),
        walk(-10.0, True, "fall"),
        {"outcome": "error"},
    ]
    fits = [oc.fitness(r) for r in ordered]
    assert fits == sorted(fits, reverse=True) and len(set(fits)) == len(fits)
    assert oc.fitness(walk(0.31)) == 0.31
    assert oc.fitness(walk(0.31, cut="hopeless")) == pytest.approx(0.31 - oc.CUT_OFFSET)


def test_the_best_walk_is_a_completed_one_before_any_faster_cut_one():
    records = [walk(0.5, cut="course"), walk(0.3), walk(0.3), walk(0.9, True, "fall")]
    assert oc.best_walk(records) is records[1]  # the earliest of the tie
    assert oc.best_walk([records[0], records[3]]) is records[0]
    assert oc.best_walk([records[3], {"outcome": "error"}]) is None
    row = oc.generation_row(0, records, 4)
    assert row["best_speed_m_s"] == 0.3 and row["worst_speed_m_s"] == 0.3


def test_only_a_completed_walks_speed_is_passed_to_agents_as_must_beat():
    assert oc.must_beat_m_s(0.31) == 0.31 and oc.must_beat_m_s(0.0) == 0.0
    for threshold in (None, -0.1, oc.fitness(walk(0.4, cut="time")), oc.fitness(walk(0.4, True, "fall"))):
        assert oc.must_beat_m_s(threshold) is None


def test_walking_time_and_cut_reasons_count_results_only():
    records = [walk(0.3, duration=4.0), walk(0.1, cut="hopeless", duration=2.5), {"outcome": "error"}]
    assert oc.walking_time_s(records) == 6.5
    assert oc.cut_reasons(records) == {"completed": 1, "hopeless": 1}
