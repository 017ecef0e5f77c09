"""Leases that outlive a base-station restart: a resumed run accepts the outcome an agent walked under the
lease the session before gave it (same candidate, attempt and secret) instead of walking it again, and
nothing the run directory keeps lets anyone else submit under it."""

import json
import time
from dataclasses import replace

import pytest
from test_evaluators import new_run
from test_flow_control import RUN, Clock, pending, request, result

from basestation.flow_control import RESTORED_GRACE_S, Dispatcher, Lease, lease_digest
from protocol import Candidate, Idle


def session(clock: Clock, recorded: list, leases=(), kept: list | None = None) -> Dispatcher:
    """A base-station session's dispatcher with candidates 0 and 1 of generation 0, keeping the leases it
    hands out in kept."""
    keep = kept.extend if kept is not None else None
    dispatcher = Dispatcher(
        RUN, recorded.append, keep_leases=keep, lease_s=30.0, retry_after_s=0.02, clock=clock
    )
    dispatcher.add([pending(0), pending(1)], {}, leases)
    return dispatcher


def restarted(lease_s_left: float = 20.0, clock: Clock | None = None) -> tuple[Candidate, Dispatcher, list]:
    """Agent a holds g000-c00 under a lease of the first session; the second session (on clock) is started
    from the leases the first handed out, lease_s_left seconds before that lease ends."""
    kept: list[Lease] = []
    first = session(Clock(), [], kept=kept)
    held = first.handle_work(request("a"))
    (lease,) = kept
    records: list = []
    lease = replace(lease, deadline_unix=time.time() + lease_s_left)
    return held, session(clock or Clock(), records, [lease]), records


def test_a_lease_is_kept_as_the_digest_of_its_secret_never_the_secret():
    kept = []
    dispatcher = session(Clock(), [], kept=kept)
    held = dispatcher.handle_work(request("a"))
    (lease,) = kept  # kept before the agent got it
    assert (lease.candidate_id, lease.attempt, lease.agent_id) == (held.candidate_id, 1, "a")
    assert lease.secret_sha256 == lease_digest(held.lease) and held.lease not in repr(lease)


def test_the_resumed_session_accepts_the_outcome_walked_under_the_old_lease_without_walking_it_again():
    held, second, records = restarted()
    other = second.handle_work(request("b"))
    assert other.candidate_id == "g000-c01"  # g000-c00 stays a's while its lease runs
    assert isinstance(second.handle_work(request("c")), Idle)
    ack = second.handle_submission(result(held, "a"))
    assert ack.status == "accepted" and [r.candidate_id for r in records] == ["g000-c00"]
    assert records[0].attempt == 1 and records[0].agent_id == "a"
    assert second.handle_submission(result(held, "a")).status == "duplicate"
    assert len(records) == 1 and second.stats().redispatched == 0
    said = [line for kind, line in second.drain() if kind == "log"]
    assert "holding under the leases of the session before: g000-c00 (a, attempt 1)" in said


def test_a_restored_lease_that_ran_out_is_walked_again_and_the_first_outcome_wins():
    held, second, records = restarted(lease_s_left=-1.0)
    again = second.handle_work(request("b"))
    assert (again.candidate_id, again.attempt) == ("g000-c00", 2)  # attempt numbers go on, none reused
    assert second.handle_submission(result(held, "a")).status == "accepted"
    assert second.handle_submission(result(again, "b")).status == "late"
    assert [(r.candidate_id, r.agent_id) for r in records] == [("g000-c00", "a")]


def test_a_restored_lease_is_held_to_its_deadline_for_an_agent_seen_alive_and_briefly_for_one_not():
    clock = Clock()
    _, second, _ = restarted(lease_s_left=20.0, clock=clock)
    second.agent_up("a")
    clock.now += RESTORED_GRACE_S + 1
    assert second.expire() == 0 and isinstance(second.handle_work(request("b")), Candidate)  # g000-c01
    clock.now += 20.0
    assert second.expire() == 1  # its own deadline

    clock = Clock()
    _, second, _ = restarted(lease_s_left=20.0, clock=clock)  # a died with the first base station
    clock.now += RESTORED_GRACE_S + 0.1
    assert second.expire() == 1
    again = second.handle_work(request("b"))
    assert (again.candidate_id, again.attempt) == ("g000-c00", 2)


def test_an_agent_that_gave_its_restored_lease_up_has_it_walked_by_another():
    _, second, _ = restarted()
    second.handle_work(request("b"))  # b takes g000-c01
    nothing = request("a")  # a asks for work naming nothing it holds: it gave g000-c00 up
    back = second.handle_work(nothing)
    assert (back.candidate_id, back.attempt) == ("g000-c00", 2)


@pytest.mark.parametrize(
    "liar",
    ["another agent with the holder's candidate", "the holder without the secret", "the secret's digest"],
)
def test_no_one_but_the_holder_with_its_secret_submits_under_a_restored_lease(liar):
    held, second, records = restarted()
    if liar == "another agent with the holder's candidate":
        forged = result(held, "b")
    elif liar == "the holder without the secret":
        forged = result(held.replace(lease="0" * 32), "a")
    else:  # what the run directory shows: the digest cut to a secret's length, or whole
        forged = result(held.replace(lease=lease_digest(held.lease)[:32]), "a")
    ack = second.handle_submission(forged)
    assert ack.status == "rejected" and records == []
    assert second.handle_submission(result(held, "a")).status == "accepted"


def test_a_lease_that_cannot_be_kept_is_given_all_the_same_and_said_once():
    def full(leases):
        raise OSError("No space left on device")

    dispatcher = Dispatcher(RUN, [].append, keep_leases=full, lease_s=30.0)
    dispatcher.add([pending(0), pending(1)])
    assert dispatcher.handle_work(request("a")).candidate_id == "g000-c00"
    assert dispatcher.handle_work(request("b")).candidate_id == "g000-c01"
    lines = [line for kind, line in dispatcher.drain() if kind == "log" and "cannot keep" in line]
    assert lines == ["cannot keep the lease of g000-c00: No space left on device"]


def test_the_run_directory_keeps_leases_one_a_line_and_reads_them_back(tmp_path):
    run = new_run(tmp_path / "run")
    leases = [
        Lease("g000-c00", 1, "agent-1", 1.7e9, "ab" * 32),
        Lease("g000-c00", 2, "agent-2", 1.8e9, "cd" * 32),
    ]
    run.append_leases(leases[:1])
    run.append_leases(leases[1:])
    assert run.leases() == leases
    with open(run.path / "leases.jsonl", "ab") as f:
        f.write(b'{"candidate_id": "g000-c01", "att')  # a kill mid-write: the torn line is left out
    assert run.leases() == leases


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("attempt", 0, "'attempt' must be an integer >= 1"),
        ("agent_id", "", "'agent_id' must be an agent id"),
        ("secret_sha256", "f" * 32, "'secret_sha256' must be 64 hex digits"),
        ("deadline_unix", "soon", "'deadline_unix' must be a finite number"),
    ],
)
def test_a_damaged_lease_line_is_refused_naming_the_file_line_and_field(tmp_path, field, value, message):
    run = new_run(tmp_path / "run")
    run.append_leases([Lease("g000-c00", 1, "agent-1", 1.7e9, "ab" * 32)])
    line = {"candidate_id": "g000-c01", "attempt": 1, "agent_id": "a", "deadline_unix": 1.0}
    line = {**line, "secret_sha256": "ab" * 32, field: value}
    with open(run.path / "leases.jsonl", "a") as f:
        f.write(json.dumps(line) + "\n")
    with pytest.raises(ValueError, match=rf"leases.jsonl line 2: {message}"):
        run.leases()
