"""Bad messages sent to a live base station are rejected, counted and logged, and the run goes on."""

import json

import msgpack
import zenoh
from conftest import SMALL_REMOTE_RUN, wait_until

from protocol import (
    ANY_RUN_EVENTS,
    PROTOCOL_VERSION,
    Ack,
    Announce,
    Candidate,
    ErrorReport,
    Idle,
    Result,
    WorkRequest,
    decode,
    encode,
    event_key,
    result_key,
    work_key,
)
from protocol.transport import agent_settings
from robot_agent.agent import zenoh_config

RUN_ID = "run"
# A valid work request from an agent that can run nothing: always answered Idle, never counted as rejected.
PROBE = encode(
    WorkRequest(
        agent_id="probe",
        announce=Announce(
            agent_id="probe", gait_kinds=["none"], robots=["none"], host="", pid=0, software_version=""
        ),
    )
)


def good_result() -> dict:
    """A well-formed Result map for a candidate of generation 0, built by hand (no constructor checks)."""
    return {
        "v": PROTOCOL_VERSION,
        "type": "result",
        "run_id": RUN_ID,
        "candidate_id": "g000-c00",
        "attempt": 1,
        "agent_id": "intruder",
        "speed_m_s": 0.5,
        "true_speed_m_s": 0.5,
        "fell": False,
        "cut_reason": None,
        "duration_s": 3.0,
        "wall_s": 0.1,
        "cpu_s": 0.1,
        "lease": "",
    }


BAD = {
    "garbage": b"\xc1\xff not msgpack at all",
    "wrong version": msgpack.packb({**good_result(), "v": 99}),
    "nan speed": msgpack.packb({**good_result(), "speed_m_s": float("nan")}),
    "unknown candidate": msgpack.packb({**good_result(), "candidate_id": "g077-c01"}),
    "oversize": msgpack.packb({**good_result(), "agent_id": "x" * 70_000}),
}
REASONS = {
    "garbage": "not valid msgpack",
    "wrong version": "protocol version 99",
    "nan speed": "must be finite",
    "unknown candidate": "unknown candidate 'g077-c01'",
    "oversize": "the limit is 65536 bytes",
}


def open_session(endpoint: str) -> zenoh.Session:
    """A client session like an agent's, but one that gives up after 10 s instead of retrying for ever."""
    settings = agent_settings([endpoint])
    settings.inserts["connect/timeout_ms"] = 10_000
    return zenoh.open(zenoh_config(settings))


def ask(session, key: str, payload: bytes):
    replies = list(session.get(key, payload=payload, timeout=5.0))
    assert len(replies) == 1, f"expected one reply on {key}, got {len(replies)}"
    return replies[0]


def test_bad_messages_are_rejected_counted_and_the_run_goes_on(tmp_path, procs):
    run_dir = tmp_path / RUN_ID
    args = [*SMALL_REMOTE_RUN, "--run-dir", str(run_dir)]
    station = procs.basestation("evolve", *args, "--listen", procs.endpoint)
    procs.robot_specs()  # describes the robot, so that the run starts before the honest agent comes
    with open_session(procs.endpoint) as session:
        check_rejections_and_events(session, procs, station, run_dir)


def check_rejections_and_events(session, procs, station, run_dir):
    events = []
    subscriber = session.declare_subscriber(ANY_RUN_EVENTS, lambda s: events.append(s.payload.to_bytes()))
    wait_until(
        lambda: list(session.get(work_key(RUN_ID, "probe"), payload=PROBE, timeout=1.0)), 15, "the queryable"
    )

    for name, payload in BAD.items():
        reply = ask(session, result_key(RUN_ID, "intruder"), payload)
        assert reply.ok is not None, name
        ack = decode(reply.ok.payload.to_bytes(), Ack)
        assert ack.status == "rejected" and REASONS[name] in ack.reason, (name, ack.reason)
    error = ask(
        session, work_key(RUN_ID, "intruder"), b"\x00garbage"
    ).err  # a bad work request: an error reply
    assert error is not None and "msgpack" in error.payload.to_bytes().decode()

    agent = procs.agent("honest")
    assert procs.wait(station, 25) == 0, procs.log("basestation")
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["evaluations"] == 4 + 2
    assert summary["rejected_messages"] == len(BAD) + 1
    log = (run_dir / "events.log").read_text()
    assert sum(line.split(" ", 1)[1].startswith("rejected") for line in log.splitlines()) == len(BAD) + 1

    wait_until(lambda: len(events) >= 12, 5, "every candidate and result event")
    kinds = [type(decode(e)) for e in events]
    assert kinds.count(Candidate) == 6 and kinds.count(Result) == 6
    subscriber.undeclare()
    agent.terminate()
    assert agent.wait(10) == 0  # SIGTERM: a clean exit
    assert "agent honest stopped" in procs.log("honest")


def test_a_recorded_error_report_is_published_on_the_runs_error_event_key(tmp_path, procs):
    """A monitor subscribed to events/error sees the ErrorReport the base station recorded for a candidate
    (here one refused as bad_gait by an agent written by hand), byte for byte as submitted."""
    run_dir = tmp_path / RUN_ID
    station = procs.basestation(
        "evolve", *SMALL_REMOTE_RUN, "--run-dir", str(run_dir), "--listen", procs.endpoint
    )
    procs.robot_specs()
    announce = Announce(
        agent_id="refuser", gait_kinds=["locus"], robots=["ers7"], host="", pid=0, software_version=""
    )
    request = encode(WorkRequest(agent_id="refuser", announce=announce))
    with open_session(procs.endpoint) as session:
        seen = []
        session.declare_subscriber(event_key(RUN_ID, "error"), lambda s: seen.append(s.payload.to_bytes()))
        wait_until(
            lambda: list(session.get(work_key(RUN_ID, "refuser"), payload=PROBE, timeout=1.0)),
            15,
            "the queryable",
        )

        def handed_out():  # Idle until the run has queued its first generation
            answer = ask(session, work_key(RUN_ID, "refuser"), request).ok.payload.to_bytes()
            reply = decode(answer, (Candidate, Idle))
            return reply if isinstance(reply, Candidate) else None

        candidate = wait_until(handed_out, 15, "a candidate for the hand-written agent")
        refusal = ErrorReport(
            RUN_ID, candidate.candidate_id, "refuser", "bad_gait", "stride_m out of range", candidate.lease
        )
        ack = decode(ask(session, result_key(RUN_ID, "refuser"), encode(refusal)).ok.payload.to_bytes(), Ack)
        assert (ack.status, ack.candidate_id) == ("accepted", candidate.candidate_id)
        wait_until(lambda: seen, 5, "the error event")
        assert seen == [encode(refusal.replace(lease=""))]  # published without the lease's secret
        procs.agent("honest")
        assert procs.wait(station, 25) == 0, procs.log("basestation")
    records = [json.loads(line) for line in (run_dir / "results.jsonl").read_text().splitlines()]
    refused = next(r for r in records if r["candidate_id"] == candidate.candidate_id)
    assert refused["outcome"] == "error" and refused["error_code"] == "bad_gait"
