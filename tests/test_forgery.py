"""Forged results, tried as issue 21's attacker did, against real base-station and agent processes.

With the default configuration an outsider joins the network, listens on the run's event keys and the
agents' liveliness tokens, and submits 9.9 m/s for every candidate it sees (and every id it can guess)
under every live agent's id: no record may be forged, because a Result must carry its lease's secret,
which only the leased agent receives. (The same under access control: tests/test_security.py.)
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import zenoh
from conftest import read_records

from protocol import (
    ANY_AGENT_TOKEN,
    Candidate,
    Idle,
    Result,
    agent_id_from_token_key,
    decode,
    encode,
    event_key,
    result_key,
)
from protocol.transport import agent_settings
from robot_agent.agent import zenoh_config

FORGED_SPEED = 9.9
GUESSES = [f"g{g:03d}-c{c:02d}" for g in range(2) for c in range(10)]
PACE = ("--pace", "10")  # honest agents take long enough over a walk for the forger to come first


def forged(run_id: str, cid: str, attempt: int, agent_id: str, lease: str = "") -> bytes:
    return encode(
        Result(run_id, cid, attempt, agent_id, FORGED_SPEED, FORGED_SPEED, False, None, 1.0, 0.1, lease=lease)
    )


def forged_records(run_dir: Path) -> list[dict]:
    return [r for r in read_records(run_dir) if r.get("speed_m_s") == FORGED_SPEED]


def submit(session: zenoh.Session, key: str, payload: bytes, tally: dict, timeout_s: float = 2.0) -> None:
    """One forged submission; tally counts how it was answered ("no reply" also for Zenoh's own timeout
    error reply: nobody answered)."""
    status = "no reply"
    for reply in session.get(key, payload=payload, timeout=timeout_s):
        if reply.ok is not None:
            status = decode(reply.ok.payload.to_bytes()).status
        elif reply.err.payload.to_bytes() != b"Timeout":
            status = "error reply"
        break
    tally[status] = tally.get(status, 0) + 1


def test_an_outsider_who_listens_on_the_event_keys_forges_no_record(procs, tmp_path):
    run_id, run_dir = "open", tmp_path / "open"
    argv = ["evolve", "--generations", "2", "--population", "10", "--agents", "0", "--fitness", "true"]
    proc = procs.basestation(*argv, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    settings = agent_settings([procs.endpoint])
    settings.inserts["connect/timeout_ms"] = 10_000
    seen, live, lock, tally = [], set(), threading.Lock(), {}

    def on_candidate(sample: zenoh.Sample) -> None:
        candidate = decode(sample.payload.to_bytes(), Candidate)
        with lock:
            seen.append(candidate)

    def on_token(sample: zenoh.Sample) -> None:
        with lock:
            live.add(agent_id_from_token_key(str(sample.key_expr)))

    with zenoh.open(zenoh_config(settings)) as outsider:
        events = outsider.declare_subscriber(event_key(run_id, "candidate"), on_candidate)
        tokens = outsider.liveliness().declare_subscriber(ANY_AGENT_TOKEN, on_token, history=True)
        for name in ("honest-1", "honest-2"):
            procs.agent(name, *PACE)
        done = 0
        while proc.poll() is None:
            with lock:
                targets, ids = list(seen[done:]), sorted(live)
            done += len(targets)
            for candidate in targets:  # the published Candidate, secret and all that it carries
                for agent_id in ids:
                    payload = forged(
                        run_id, candidate.candidate_id, candidate.attempt, agent_id, candidate.lease
                    )
                    submit(outsider, result_key(run_id, agent_id), payload, tally)
            for cid in GUESSES:  # blind, under each live agent's id
                for agent_id in ids:
                    submit(outsider, result_key(run_id, agent_id), forged(run_id, cid, 1, agent_id), tally)
            time.sleep(0.02)
        events.undeclare()
        tokens.undeclare()
    assert proc.wait() == 0, procs.log("basestation")
    assert {c.lease for c in seen} == {""} and len(seen) >= 15  # every dispatch seen, no secret among them
    # no reply: before the run's keys are declared and after they are gone
    assert set(tally) <= {"rejected", "duplicate", "late", "no reply"} and tally.get("rejected", 0) > 0, tally
    records = read_records(run_dir)
    print(f"default configuration: {len(forged_records(run_dir))} forged of {len(records)} records; {tally}")
    assert forged_records(run_dir) == []
    assert len(records) == 15 and {r["agent_id"] for r in records} <= {"honest-1", "honest-2"}
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["best_speed_m_s"] < 1.0 and summary["rejected_messages"] == tally["rejected"]


def test_a_fake_work_queryable_answering_idle_does_not_stall_the_agents(procs, tmp_path):
    """Before, each fake Idle(retry_after_s=60) put an agent to sleep for a minute (2 results in 85 s
    instead of 15 in 3 s); now agents sleep at most 2 s on an Idle and take the run's Candidate when both
    answer, so the run finishes in about the time it takes without the fake."""
    run_dir = tmp_path / "stall"
    argv = ["evolve", "--generations", "2", "--population", "10", "--agents", "0", "--fitness", "true"]
    proc = procs.basestation(*argv, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    settings = agent_settings([procs.endpoint])
    settings.inserts["connect/timeout_ms"] = 10_000
    fake_idle, answered = encode(Idle(retry_after_s=60.0, done=False)), []

    def fake(query: zenoh.Query) -> None:
        with query:
            query.reply(str(query.key_expr).replace("*", "stall"), fake_idle)
            answered.append(1)

    with zenoh.open(zenoh_config(settings)) as outsider:
        queryable = outsider.declare_queryable("gaitevo/runs/stall/work/*", fake)
        for name in ("honest-1", "honest-2"):
            procs.agent(name)
        assert procs.wait(proc, 60) == 0, procs.log("basestation")
        queryable.undeclare()
    assert len(answered) > 10 and len(read_records(run_dir)) == 15
