"""Robot safety: a gait whose joint targets would leave the joint limits is refused before the robot walks;
the check plans the very engine the trial walks. No network: evaluation is a plain function."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import LOCUS, Candidate, ErrorReport, Result, TrialSettings
from robot_agent.evaluation import evaluate
from robot_agent.locus_gait import TABLE_STEPS, LocusGait
from robot_agent.robots import quadruped, robot
from robot_agent.safety import unsafe_targets
from robot_agent.simulation import SimEvaluator
from robot_agent.trial import Trial

ERS7 = robot("ers7")
TRIAL = ERS7.settings("true", seed=3)
LEG_JOINT_LOW, LEG_JOINT_HIGH = ERS7.low, ERS7.high
SCHEDULE = Trial(ERS7).schedule(TRIAL)


class Overreaching(LocusGait):
    """A test-only engine: the locus gait, except that one joint target leaves its limit at one step."""

    leg, joint, step, by_rad = 0, 2, 400, 0.05  # lf knee, past its upper limit, 3.2 s into the walk

    def targets(self, step, sensors):
        out = super().targets(step, sensors).copy()
        if step == self.step:
            out[self.leg, self.joint] = LEG_JOINT_HIGH[self.leg, self.joint] + self.by_rad
        return out


class StandsWrong(LocusGait):
    def standing_joints(self):
        return np.full((4, 3), LEG_JOINT_LOW.min() - 0.1)


class LosesTheNumbers(LocusGait):
    def targets(self, step, sensors):
        return np.full((4, 3), np.nan) if step == 10 else super().targets(step, sensors)


class WrongShape(LocusGait):
    def targets(self, step, sensors):
        return np.zeros(12)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=len(LOCUS), max_size=len(LOCUS)))
def test_every_gait_of_the_space_plans_within_the_joint_limits(fractions):
    vector = np.clip(LOCUS.lows + np.array(fractions) * (LOCUS.highs - LOCUS.lows), LOCUS.lows, LOCUS.highs)
    engine = ERS7.engine("locus", LOCUS.from_vector(vector))
    assert unsafe_targets(ERS7, engine, *SCHEDULE) is None


@pytest.mark.parametrize(
    ("engine", "expected"),
    [
        (Overreaching, r"joint target lf_j3 = .* rad at t = 3\.208 s is outside its limits \["),
        (StandsWrong, "joint target lf_j1 = .* rad standing is outside its limits"),
        (LosesTheNumbers, r"joint target lf_j1 = nan rad at t = 0\.088 s"),
        (WrongShape, r"planned joint targets of shape \(12,\), not \(4, 3\)"),
    ],
)
def test_targets_outside_the_limits_are_found(engine, expected):
    reason = unsafe_targets(ERS7, engine(LOCUS.defaults, ERS7), *SCHEDULE)
    assert reason is not None and re.search(expected, reason), reason


def candidate(cid: str, params: dict[str, float]) -> Candidate:
    return Candidate("standin", 0, cid, "locus", params, TRIAL, attempt=1, lease_s=30.0)


def test_an_unsafe_or_invalid_gait_is_refused_with_an_error_report_and_never_walked(monkeypatch):
    monkeypatch.setitem(quadruped.ENGINES, "locus", Overreaching)  # registered for this test only
    walked = []
    monkeypatch.setattr(Trial, "run", lambda *args, **kwargs: walked.append(args))
    evaluator = SimEvaluator()
    unsafe = evaluate(evaluator, candidate("overreach", LOCUS.defaults), "careful")
    outside = evaluate(evaluator, candidate("outside", {**LOCUS.defaults, "period_s": 9.0}), "careful")
    assert isinstance(unsafe, ErrorReport) and unsafe.code == "unsafe_gait"
    assert unsafe.candidate_id == "overreach" and unsafe.agent_id == "careful" and "lf_j3" in unsafe.message
    assert isinstance(outside, ErrorReport) and outside.code == "bad_gait"
    assert "period_s must be in" in outside.message
    assert walked == []


def test_the_trial_walks_the_engine_the_check_planned(monkeypatch):
    """One engine per candidate: the safety check plans it and the trial starts that same engine again, so
    the leg IK of the plan (standing pose, ramp-in, one period's table: one batch) is solved once."""
    made, solves = [], []

    class Counted(LocusGait):
        def __init__(self, params, robot):
            super().__init__(params, robot)
            made.append(self)

    inverse = type(ERS7).inverse
    monkeypatch.setattr(
        type(ERS7), "inverse", lambda self, feet: solves.append(len(feet)) or inverse(self, feet)
    )
    monkeypatch.setitem(quadruped.ENGINES, "locus", Counted)
    outcome = evaluate(SimEvaluator(), candidate("once", LOCUS.defaults), "careful")
    assert isinstance(outcome, Result) and not outcome.fell
    ramp_steps = round(TrialSettings().ramp_s / ERS7.control_period_s) - 1  # amplitude 1 at the ramp's end
    assert len(made) == 1 and solves == [1 + ramp_steps + TABLE_STEPS], solves
