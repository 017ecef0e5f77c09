"""The fitness bands, must_beat for agents, walking time: what the evolution makes of recorded outcomes."""

import pytest
from conftest import outcome as walk

from basestation import outcomes as oc
from protocol import LOCUS, Candidate, ErrorReport, Result, TrialSettings

ERROR = walk(error="bad_gait")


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
        ERROR,
    ]
    fits = [r.fitness for r in ordered]
    assert fits == sorted(fits, reverse=True) and len(set(fits)) == len(fits)
    assert walk(0.31).fitness == 0.31
    assert walk(0.31, cut="hopeless").fitness == pytest.approx(0.31 - oc.CUT_OFFSET)
    assert ERROR.fitness == oc.ERROR_FITNESS and not ERROR.is_walk and walk(0.3).completed


def test_the_best_walk_is_a_completed_one_before_any_faster_cut_one():
    records = [walk(0.5, cut="course"), walk(0.3), walk(0.3), walk(0.9, True, "fall")]
    assert oc.best_walk(records) is records[1]  # the earliest of the tie
    assert oc.best_walk([records[0], records[3]]) is records[0]
    assert oc.best_walk([records[3], ERROR]) is None
    row = oc.generation_row(0, records, 4)
    assert row["best_speed_m_s"] == 0.3 and row["worst_speed_m_s"] == 0.3


def test_only_a_completed_walks_speed_is_passed_to_agents_as_must_beat():
    assert oc.must_beat_m_s(0.31) == 0.31 and oc.must_beat_m_s(0.0) == 0.0
    for threshold in (None, -0.1, walk(0.4, cut="time").fitness, walk(0.4, True, "fall").fitness):
        assert oc.must_beat_m_s(threshold) is None


def test_walking_time_and_cut_reasons_count_results_only():
    records = [walk(0.3, duration=4.0), walk(0.1, cut="hopeless", duration=2.5), ERROR]
    assert oc.walking_time_s(records) == 6.5
    assert oc.cut_reasons(records) == {"completed": 1, "hopeless": 1}


def test_an_outcome_is_built_from_the_message_and_the_candidate():
    trial = TrialSettings(seed=7, must_beat_m_s=0.25, fitness="true", camera_hz=0.0)
    candidate = Candidate("r", 2, "g002-c01", "locus", LOCUS.defaults, trial, attempt=3, lease_s=30.0)
    result = Result("r", "g002-c01", 3, "a", 0.2, 0.21, False, "hopeless", 2.0, 0.1)
    walked = oc.Outcome.of(candidate, result)
    assert (walked.candidate_id, walked.generation, walked.attempt, walked.agent_id) == (
        "g002-c01",
        2,
        3,
        "a",
    )
    assert (walked.seed, walked.must_beat_m_s, walked.params) == (7, 0.25, LOCUS.defaults)
    assert (walked.speed_m_s, walked.true_speed_m_s, walked.cut_reason) == (0.2, 0.21, "hopeless")
    assert walked.fitness == pytest.approx(0.2 - oc.CUT_OFFSET) and walked.recorded_at
    refused = oc.Outcome.of(candidate, ErrorReport("r", "g002-c01", "b", "unsafe_gait", "knee"), attempt=2)
    assert (refused.kind, refused.error_code, refused.error_message, refused.attempt) == (
        "error",
        "unsafe_gait",
        "knee",
        2,
    )
    assert refused.speed_m_s is None and refused.fitness == oc.ERROR_FITNESS
