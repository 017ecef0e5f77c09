"""Robot safety: an agent refuses a gait whose joint targets would leave the joint limits, before it walks."""

from __future__ import annotations

import re
import threading
from types import SimpleNamespace

import numpy as np
import pytest
import zenoh
from conftest import wait_until
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import (
    LOCUS,
    Ack,
    Candidate,
    ErrorReport,
    Idle,
    Result,
    TrialSettings,
    decode,
    encode,
    result_key,
    work_key,
)
from protocol.transport import agent_settings, basestation_settings
from robot_agent import engines
from robot_agent.agent import Agent, unsafe_targets, zenoh_config
from robot_agent.locus_gait import LocusGait
from robot_agent.robot import load_robot

TRIAL = TrialSettings(camera_hz=0.0, fitness="true", seed=3)
LEG_JOINT_LOW, LEG_JOINT_HIGH = load_robot().low, load_robot().high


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
    assert unsafe_targets("locus", LOCUS.from_vector(vector), TRIAL) is None


@pytest.mark.parametrize(
    ("engine", "expected"),
    [
        (Overreaching, r"joint target lf_j3 = .* rad at t = 3\.208 s is outside its limits \["),
        (StandsWrong, "joint target lf_j1 = .* rad standing is outside its limits"),
        (LosesTheNumbers, r"joint target lf_j1 = nan rad at t = 0\.088 s"),
        (WrongShape, r"planned joint targets of shape \(12,\), not \(4, 3\)"),
    ],
)
def test_targets_outside_the_limits_are_found(monkeypatch, engine, expected):
    monkeypatch.setitem(engines.ENGINES, "locus", engine)  # registered for this test only
    reason = unsafe_targets("locus", LOCUS.defaults, TRIAL)
    assert reason is not None and re.search(expected, reason), reason


class NoWalking:
    """Stands in for the trial: a refused candidate must never reach it."""

    config = None
    world = SimpleNamespace(name="ers7")  # the agent keeps its runners by their world's robot

    def __init__(self):
        self.runs = 0

    def run(self, *args, **kwargs):
        self.runs += 1
        raise AssertionError("the agent walked a candidate it should have refused")


def candidate(cid: str, params: dict[str, float]) -> Candidate:
    return Candidate("standin", 0, cid, "locus", params, TRIAL, attempt=1, lease_s=30.0)


def test_an_agent_refuses_an_unsafe_gait_with_an_error_report_before_walking(monkeypatch, port):
    monkeypatch.setitem(engines.ENGINES, "locus", Overreaching)
    endpoint = f"tcp/127.0.0.1:{port}"
    work = [candidate("overreach", LOCUS.defaults), candidate("outside", {**LOCUS.defaults, "period_s": 9.0})]
    outcomes, lock = [], threading.Lock()

    def on_work(query):
        with query, lock:
            reply = work.pop(0) if work else Idle(retry_after_s=0.05, done=False)
            query.reply(work_key("standin"), encode(reply))

    def on_result(query):
        with query:
            outcome = decode(query.payload.to_bytes(), (Result, ErrorReport))
            outcomes.append(outcome)
            ack = Ack(candidate_id=outcome.candidate_id, status="accepted", reason="")
            query.reply(result_key("standin"), encode(ack))

    trial, stop = NoWalking(), threading.Event()
    with zenoh.open(zenoh_config(basestation_settings([endpoint]))) as station:
        queryables = [
            station.declare_queryable(work_key("standin"), on_work),
            station.declare_queryable(result_key("standin"), on_result),
        ]
        with zenoh.open(zenoh_config(agent_settings([endpoint]))) as session:
            agent = Agent(session, "careful", stop, trial=trial)
            thread = threading.Thread(target=agent.serve, daemon=True)
            thread.start()
            wait_until(lambda: len(outcomes) == 2, 15, "both outcomes")
            stop.set()
            thread.join(10)
        for queryable in queryables:
            queryable.undeclare()

    unsafe, outside = outcomes
    assert isinstance(unsafe, ErrorReport) and unsafe.code == "unsafe_gait"
    assert unsafe.candidate_id == "overreach" and "lf_j3" in unsafe.message
    assert isinstance(outside, ErrorReport) and outside.code == "bad_gait"
    assert "period_s must be in" in outside.message
    assert trial.runs == 0
