"""A real `robot-agent run` and a stand-in base station: it refuses what it cannot run, walks the rest."""

import threading

import zenoh
from conftest import wait_until

from protocol import (
    LOCUS,
    Ack,
    Candidate,
    ErrorReport,
    Idle,
    Result,
    TrialSettings,
    WorkRequest,
    decode,
    encode,
    result_key,
    work_key,
)
from protocol.transport import basestation_settings
from robot_agent.agent import zenoh_config

RUN_ID = "standin"


def candidate(cid: str, **changes) -> Candidate:
    fields = {
        "run_id": RUN_ID,
        "generation": 0,
        "candidate_id": cid,
        "gait_kind": "locus",
        "params": LOCUS.defaults,
        "trial": TrialSettings(camera_hz=0.0, fitness="true", seed=7),
        "attempt": 1,
        "lease_s": 30.0,
    }
    return Candidate(**{**fields, **changes})


WORK = [
    candidate("kind", gait_kind="trot"),
    candidate("robot", trial=TrialSettings(robot="hexapod", camera_hz=0.0, fitness="true")),
    candidate("biped", trial=TrialSettings(robot="biped", camera_hz=0.0, fitness="true")),
    candidate("params", params={**LOCUS.defaults, "period_s": 5.0}),
    candidate("missing", params={"period_s": 0.5}),
    candidate("good"),
]


def test_an_agent_refuses_bad_candidates_with_error_reports_and_walks_good_ones(procs):
    queue, outcomes, requests, lock = list(WORK), [], [], threading.Lock()

    def on_work(query):
        with query:
            requests.append(decode(query.payload.to_bytes(), WorkRequest))
            with lock:
                reply = queue.pop(0) if queue else Idle(retry_after_s=0.05, done=False)
            query.reply(work_key(RUN_ID, "picky"), encode(reply))

    def on_result(query):
        with query:
            outcome = decode(query.payload.to_bytes(), (Result, ErrorReport))
            outcomes.append(outcome)
            query.reply(
                result_key(RUN_ID, "picky"),
                encode(Ack(candidate_id=outcome.candidate_id, status="accepted", reason="")),
            )

    settings = basestation_settings([procs.endpoint])
    with zenoh.open(zenoh_config(settings)) as session:
        work = session.declare_queryable(work_key(RUN_ID), on_work)
        results = session.declare_queryable(result_key(RUN_ID), on_result)
        agent = procs.agent("picky")
        wait_until(lambda: len(outcomes) == len(WORK), 20, "an outcome for every candidate")
        agent.terminate()
        assert agent.wait(10) == 0
        assert procs.log("picky").rstrip().endswith("agent picky stopped")  # flushed before its fast exit
        work.undeclare()
        results.undeclare()

    by_id = {o.candidate_id: o for o in outcomes}
    assert [o.candidate_id for o in outcomes] == [c.candidate_id for c in WORK]  # one at a time, in order
    assert by_id["kind"].code == "unknown_gait_kind"
    assert by_id["robot"].code == "unknown_robot" and "biped, ers7" in by_id["robot"].message
    assert by_id["biped"].code == "unknown_gait_kind" and "biped on robot 'biped'" in by_id["biped"].message
    assert by_id["params"].code == "bad_gait" and "period_s must be in" in by_id["params"].message
    assert by_id["missing"].code == "bad_gait" and "missing" in by_id["missing"].message
    good = by_id["good"]
    assert isinstance(good, Result) and good.agent_id == "picky" and good.attempt == 1
    assert good.speed_m_s == good.true_speed_m_s and good.duration_s > 0
    assert requests[0].announce.gait_kinds == ("locus", "cpg", "biped")
    assert requests[0].announce.robots == ("biped", "ers7")  # built in, then the profiles
