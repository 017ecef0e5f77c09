"""The push test: the CPG-driven quadruped pushed sideways while walking gets its trot phase relation back,
measured from its foot contacts, within 2 s (benchmarks/cpg_push.py reports it for more pushes and gaits)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from protocol import CPG
from robot_agent.cpg.contact_phase import recovery_time, relation_errors, relation_events, touchdowns

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
from cpg_push import Push, push_trial, pushed_trial


@pytest.fixture(scope="module")
def trial():
    return pushed_trial()


@pytest.mark.parametrize("force_n", [5.0, -5.0])
def test_the_cpg_trot_recovers_its_phase_relation_within_2_s_of_a_sideways_push(trial, force_n):
    result = push_trial(trial, "cpg", CPG.defaults, Push(force_n, at_s=4.0, duration_s=0.2), walk_s=7.0)
    assert not result.fell
    assert result.worst_error_rad > 1.0  # the push did disturb the trot
    assert result.recovery_s <= 2.0


def test_touchdowns_and_relations_from_contacts():
    t = np.arange(0, 4, 0.01)
    period = 0.5

    def foot(lag):
        return np.mod(t / period - lag, 1.0) < 0.5  # on the ground half of each cycle

    contacts = np.stack([foot(0.0), foot(0.5), foot(0.5), foot(0.0)], axis=1)  # lf, rf, lh, rh: a trot
    np.testing.assert_allclose(np.diff(touchdowns(t, contacts[:, 0])), period, atol=0.011)
    events = relation_events(t, contacts)
    lags = [lag for _, lag in events]
    assert np.allclose(np.mod(lags[0] + 0.05, 1.0), 0.05, atol=0.03)  # rh with lf
    assert np.allclose(lags[2], 0.5, atol=0.03)  # rf half a cycle behind lf
    times, errors = relation_errors(events, (0.0, 2.0))
    assert errors.max() < 0.15 and recovery_time(times, errors, 2.0, 0.5) < 0.3
    assert recovery_time(times, np.where(times > 3.5, 1.0, 0.0), 2.0, 0.5) == math.inf
