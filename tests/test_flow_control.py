"""Flow control without a network: leases, re-dispatch, duplicate and late outcomes, rejections, fitness."""

import math
import threading
import time

import msgpack
import pytest
from conftest import outcome

from basestation import outcomes as oc
from basestation.flow_control import Dispatcher, Pending, Rejected
from protocol import (
    LOCUS,
    PROTOCOL_VERSION,
    Ack,
    Announce,
    Candidate,
    ErrorReport,
    Idle,
    ProtocolError,
    Result,
    TrialSettings,
    WorkRequest,
    decode,
    encode,
)
from protocol.transport import agent_settings, basestation_settings, local_connect_endpoint

RUN = "run-1"


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def pending(k: int, generation: int = 0) -> Pending:
    return Pending(oc.candidate_id(generation, k), generation, "locus", LOCUS.defaults, TrialSettings(seed=k))


def request(agent: str, kinds=("locus",), robots=("ers7",), holding=()) -> bytes:
    announce = Announce(
        agent_id=agent, gait_kinds=kinds, robots=robots, host="h", pid=1, software_version="t"
    )
    return encode(WorkRequest(agent_id=agent, announce=announce, holding=holding))


def result(candidate: Candidate, agent: str, speed: float = 0.3, fell: bool = False) -> bytes:
    return encode(
        Result(
            run_id=RUN,
            candidate_id=candidate.candidate_id,
            attempt=candidate.attempt,
            agent_id=agent,
            speed_m_s=speed,
            true_speed_m_s=speed,
            fell=fell,
            cut_reason="fall" if fell else None,
            duration_s=5.0,
            wall_s=0.05,
            lease=candidate.lease,
        )
    )


@pytest.fixture
def setup():
    clock, recorded = Clock(), []
    dispatcher = Dispatcher(RUN, recorded.append, lease_s=30.0, retry_after_s=0.02, clock=clock)
    return dispatcher, clock, recorded


def test_each_candidate_goes_to_one_agent_then_idle(setup):
    dispatcher, _, recorded = setup
    dispatcher.add([pending(0), pending(1)])
    a = dispatcher.handle_work(request("a"))
    b = dispatcher.handle_work(request("b"))
    assert isinstance(a, Candidate) and isinstance(b, Candidate)
    assert {a.candidate_id, b.candidate_id} == {"g000-c00", "g000-c01"}
    assert (a.attempt, a.lease_s, a.run_id, a.trial.seed) == (1, 30.0, RUN, 0)
    assert dispatcher.handle_work(request("c")) == Idle(retry_after_s=0.02, done=False)
    assert dispatcher.handle_submission(result(a, "a")).status == "accepted"
    assert [r.candidate_id for r in recorded] == ["g000-c00"]
    assert recorded[0].speed_m_s == 0.3 and recorded[0].params == LOCUS.defaults
    assert set(dispatcher.outcomes(["g000-c00", "g000-c01"])) == {"g000-c00"}
    events = dispatcher.drain()
    assert [kind for kind, _ in events] == ["candidate", "candidate", "result"]
    dispatcher.finish()
    assert dispatcher.handle_work(request("c")).done


def test_agents_get_only_what_they_can_run(setup):
    dispatcher, _, _ = setup
    dispatcher.add([pending(0)])
    assert isinstance(dispatcher.handle_work(request("x", kinds=("cpg",))), Idle)
    assert isinstance(dispatcher.handle_work(request("y", robots=("biped",))), Idle)
    assert isinstance(dispatcher.handle_work(request("z")), Candidate)


def test_an_expired_lease_is_redispatched_and_the_first_outcome_wins(setup):
    dispatcher, clock, recorded = setup
    dispatcher.add([pending(0)])
    first = dispatcher.handle_work(request("slow"))
    clock.now += 29.0
    assert isinstance(dispatcher.handle_work(request("b")), Idle)  # lease still running
    clock.now += 2.0
    second = dispatcher.handle_work(request("b"))
    assert (second.candidate_id, second.attempt) == (first.candidate_id, 2)
    assert dispatcher.redispatched == 1
    # the expired attempt's result arrives first: accepted (the candidate had none), the other is late
    assert dispatcher.handle_submission(result(first, "slow")).status == "accepted"
    late = decode(result(second, "b"))
    ack = dispatcher.handle_submission(encode(late))
    assert ack.status == "late" and "attempt 1 by slow" in ack.reason
    assert dispatcher.handle_submission(result(first, "slow")).status == "duplicate"
    assert len(recorded) == 1 and recorded[0].attempt == 1 and dispatcher.rejected == 0


def test_a_given_up_attempt_wins_if_first_then_late_and_duplicate_as_protocol_md_defines(setup):
    """PROTOCOL.md's Ack statuses: the first valid outcome wins whichever attempt it is of (here one the agent
    gave up by asking for work without naming it in holding); another attempt's outcome afterwards is
    "late", the same outcome again "duplicate"; neither is recorded."""
    dispatcher, _, recorded = setup
    dispatcher.add([pending(0)])
    first = dispatcher.handle_work(request("a"))
    assert isinstance(dispatcher.handle_work(request("a", kinds=("cpg",))), Idle)  # gave first up: re-queued
    again = dispatcher.handle_work(request("b"))
    assert (again.candidate_id, again.attempt) == (first.candidate_id, 2)
    assert dispatcher.handle_submission(result(first, "a")).status == "accepted"
    ack = dispatcher.handle_submission(result(again, "b"))
    assert (ack.status, ack.candidate_id) == ("late", first.candidate_id)
    assert "already has the outcome of attempt 1 by a" in ack.reason
    assert dispatcher.handle_submission(result(first, "a")).status == "duplicate"
    assert dispatcher.handle_submission(result(again, "b")).status == "late"  # still another attempt's
    assert [(r.candidate_id, r.attempt, r.agent_id) for r in recorded] == [(first.candidate_id, 1, "a")]


def test_a_lost_agent_gives_its_lease_back_at_once(setup):
    dispatcher, _, _ = setup
    dispatcher.add([pending(0), pending(1)])
    dispatcher.agent_up("a")
    held = dispatcher.handle_work(request("a"))
    dispatcher.handle_work(request("b"))
    assert dispatcher.stats().agents_alive == 1 and dispatcher.stats().leased == 2
    dispatcher.agent_down("a")
    assert dispatcher.stats().queued == 1 and dispatcher.stats().agents_alive == 0
    again = dispatcher.handle_work(request("c"))
    assert (again.candidate_id, again.attempt) == (held.candidate_id, 2)
    assert any(
        "agent a is gone; re-queued g000-c00" in line for kind, line in dispatcher.drain() if kind == "log"
    )


def test_asking_again_while_holding_a_lease_gives_it_up(setup):
    dispatcher, _, _ = setup
    dispatcher.add([pending(0)])
    first = dispatcher.handle_work(request("a"))
    again = dispatcher.handle_work(request("a"))
    assert (again.candidate_id, again.attempt) == (first.candidate_id, 2)


def test_a_lease_named_as_holding_stands_while_its_outcome_is_submitted(setup):
    dispatcher, _, recorded = setup
    dispatcher.add([pending(0), pending(1)])
    first = dispatcher.handle_work(request("a"))
    second = dispatcher.handle_work(request("a", holding=(first.candidate_id,)))
    assert (second.candidate_id, second.attempt) == ("g000-c01", 1)  # the next one, not the held one again
    assert dispatcher.stats().leased == 2 and dispatcher.redispatched == 0
    assert dispatcher.handle_submission(result(first, "a")).status == "accepted"
    assert dispatcher.handle_submission(result(second, "a")).status == "accepted"
    assert [r.candidate_id for r in recorded] == ["g000-c00", "g000-c01"]


def test_invalid_submissions_are_rejected_and_counted(setup):
    dispatcher, _, recorded = setup
    dispatcher.add([pending(0)])
    cand = dispatcher.handle_work(request("a"))
    good = msgpack.unpackb(result(cand, "a"))
    cases = {
        "garbage": b"\xc1\x00garbage",
        "version": msgpack.packb({**good, "v": PROTOCOL_VERSION + 1}),
        "nan": msgpack.packb({**good, "speed_m_s": math.nan}),
        "oversize": b"\x00" * 70_000,
        "unknown id": msgpack.packb({**good, "candidate_id": "g009-c09"}),
        "other run": msgpack.packb({**good, "run_id": "run-2"}),
        "wrong agent": msgpack.packb({**good, "agent_id": "b"}),
        "wrong attempt": msgpack.packb({**good, "attempt": 2}),
        "wrong type": request("a"),
    }
    for name, payload in cases.items():
        ack = dispatcher.handle_submission(payload)
        assert ack.status == "rejected" and ack.reason, name
    assert dispatcher.rejected == len(cases) and not recorded
    with pytest.raises(Rejected, match=f"protocol version {PROTOCOL_VERSION + 1}"):
        dispatcher.handle_work(msgpack.packb({**msgpack.unpackb(request("a")), "v": PROTOCOL_VERSION + 1}))
    assert dispatcher.rejected == len(cases) + 1
    assert dispatcher.handle_submission(result(cand, "a")).status == "accepted"  # the run goes on
    logs = [line for kind, line in dispatcher.drain() if kind == "log"]
    assert sum(line.startswith("rejected") for line in logs) == len(cases) + 1


def test_an_outcome_needs_the_secret_of_its_lease_which_no_event_carries(setup):
    dispatcher, _, recorded = setup
    dispatcher.add([pending(0)])
    cand = dispatcher.handle_work(request("a"))
    events = dispatcher.drain()
    published = [payload[0] for kind, payload in events if kind == "candidate"]  # (candidate, agent)
    assert len(cand.lease) == 32 and [c.lease for c in published] == [""]
    good = msgpack.unpackb(result(cand, "a"))
    for lease in ("", "0" * 32, cand.lease[:-1] + "x"):
        ack = dispatcher.handle_submission(msgpack.packb({**good, "lease": lease}))
        assert ack.status == "rejected" and "lease" in ack.reason, lease
    refusal = ErrorReport(RUN, cand.candidate_id, "a", "bad_gait", "forged", lease="")
    assert dispatcher.handle_submission(encode(refusal)).status == "rejected"
    assert not recorded and dispatcher.rejected == 4
    assert dispatcher.handle_submission(result(cand, "a")).status == "accepted"
    assert [r.lease for kind, r in dispatcher.drain() if kind == "result"] == [""]


def test_a_request_on_another_agents_key_is_refused(setup):
    dispatcher, _, recorded = setup
    dispatcher.add([pending(0)])
    with pytest.raises(Rejected, match="work request from 'a' on the work key of 'b'"):
        dispatcher.handle_work(request("a"), asker="b")
    cand = dispatcher.handle_work(request("a"), asker="a")
    ack = dispatcher.handle_submission(result(cand, "a"), asker="b")
    assert ack.status == "rejected" and "on the result key of 'b'" in ack.reason and not recorded
    assert dispatcher.handle_submission(result(cand, "a"), asker="a").status == "accepted"


def test_a_candidate_named_in_holding_is_not_leased_again_to_that_agent(setup):
    dispatcher, clock, recorded = setup
    dispatcher.add([pending(0)])
    first = dispatcher.handle_work(request("a"))
    clock.now += 31.0  # the lease expires while a still submits the outcome
    assert isinstance(dispatcher.handle_work(request("a", holding=(first.candidate_id,))), Idle)
    again = dispatcher.handle_work(request("b"))
    assert (again.candidate_id, again.attempt) == (first.candidate_id, 2)
    assert dispatcher.handle_submission(result(first, "a")).status == "accepted"  # its walk counts
    assert dispatcher.handle_submission(result(again, "b")).status == "late" and len(recorded) == 1


def test_an_agent_holds_at_most_max_leases(setup):
    from basestation.flow_control import MAX_LEASES

    dispatcher, _, _ = setup
    dispatcher.add([pending(k) for k in range(MAX_LEASES + 2)])
    held: tuple[str, ...] = ()
    for _ in range(MAX_LEASES):
        held += (dispatcher.handle_work(request("a", holding=held)).candidate_id,)
    assert isinstance(dispatcher.handle_work(request("a", holding=held)), Idle)
    assert dispatcher.stats().leased == MAX_LEASES
    assert isinstance(dispatcher.handle_work(request("b")), Candidate)  # others are served


def test_a_flood_of_rejections_is_counted_in_full_and_logged_at_a_bounded_rate(setup):
    from basestation.flow_control import REASON_CHARS, REJECTIONS_LOGGED_PER_S

    dispatcher, _, _ = setup
    dispatcher.add([pending(0)])
    flood = ErrorReport(RUN, "g999-c99", "x", "trial_failed", "y" * 1000)
    for _ in range(1000):
        assert dispatcher.handle_submission(encode(flood)).status == "rejected"
    time.sleep(1.05)
    logs = [line for kind, line in dispatcher.drain() if kind == "log"]
    assert dispatcher.rejected == 1000
    assert len(logs) == REJECTIONS_LOGGED_PER_S + 1
    assert all(len(line) <= REASON_CHARS + 10 for line in logs)
    assert logs[-1].startswith(f"rejected {1000 - REJECTIONS_LOGGED_PER_S} more messages in")
    for _ in range(REJECTIONS_LOGGED_PER_S + 5):  # a last burst, then the session ends within the second
        dispatcher.handle_submission(encode(flood))
    dispatcher.close()
    last = [line for kind, line in dispatcher.drain() if kind == "log"][-1]
    assert (
        last.startswith("rejected 5 more messages in")
        and dispatcher.rejected == 1000 + REJECTIONS_LOGGED_PER_S + 5
    )


def test_error_reports_are_recorded_or_requeued_by_code(setup):
    dispatcher, _, recorded = setup
    dispatcher.add([pending(0), pending(1)])
    a = dispatcher.handle_work(request("a"))
    refusal = ErrorReport(
        run_id=RUN, candidate_id=a.candidate_id, agent_id="a", code="unknown_robot", message="", lease=a.lease
    )
    assert dispatcher.handle_submission(encode(refusal)).status == "accepted" and not recorded
    b = dispatcher.handle_work(request("a"))
    assert b.candidate_id != a.candidate_id  # a refused the first, gets the other
    c = dispatcher.handle_work(request("c"))
    assert (c.candidate_id, c.attempt) == (a.candidate_id, 2)
    bad = ErrorReport(RUN, b.candidate_id, "a", "bad_gait", "x", lease=b.lease)
    assert dispatcher.handle_submission(encode(bad)).status == "accepted"
    assert recorded[-1].kind == "error" and recorded[-1].error_code == "bad_gait"
    assert recorded[-1].attempt == 1 and recorded[-1].agent_id == "a"
    assert dispatcher.handle_submission(encode(bad)).status == "duplicate"


def test_recorded_outcomes_are_not_dispatched_again(setup):
    dispatcher, _, _ = setup
    old = outcome(agent_id="gone")
    dispatcher.add([pending(0), pending(1)], {"g000-c00": old})
    assert dispatcher.handle_work(request("a")).candidate_id == "g000-c01"
    assert set(dispatcher.outcomes(["g000-c00"])) == {"g000-c00"}
    repeat = Candidate(
        run_id=RUN,
        generation=0,
        candidate_id="g000-c00",
        gait_kind="locus",
        params=LOCUS.defaults,
        trial=TrialSettings(),
        attempt=1,
        lease_s=30.0,
    )
    assert dispatcher.handle_submission(result(repeat, "gone")).status == "duplicate"


def test_a_failing_disk_is_an_error_reply_not_an_ack(setup):
    def broken(record):
        raise OSError("disk full")

    dispatcher = Dispatcher(RUN, broken)
    dispatcher.add([pending(0)])
    cand = dispatcher.handle_work(request("a"))
    with pytest.raises(Rejected, match="disk full"):
        dispatcher.handle_submission(result(cand, "a"))
    assert dispatcher.outcomes([cand.candidate_id]) == {}


def test_fitness_ranks_walks_then_falls_then_errors():
    walk = outcome
    assert walk(0.31).fitness == 0.31
    ordered = [
        walk(10.0),
        walk(0.0),
        walk(-10.0),
        walk(10.0, True),
        walk(1.0, cut="diverged"),
        walk(-10.0, True),
    ]
    ordered.append(walk(error="trial_failed"))
    fits = [r.fitness for r in ordered]
    assert fits == sorted(fits, reverse=True) and len(set(fits)) == len(fits)
    row = oc.generation_row(3, [walk(0.2), walk(0.4, True), walk(error="bad_gait")], 2)
    assert row["best_speed_m_s"] == 0.2 and row["worst_speed_m_s"] == 0.2 and row["evaluations"] == 2
    assert row["mean_speed_m_s"] == pytest.approx(0.3)


def test_trial_seeds_are_fixed_per_candidate_and_in_range():
    seeds = {oc.trial_seed(1, g, k) for g in range(5) for k in range(10)}
    assert len(seeds) == 50 and all(0 <= s < 2**63 for s in seeds)
    assert oc.trial_seed(1, 2, 3) == oc.trial_seed(1, 2, 3) != oc.trial_seed(2, 2, 3)


def test_transport_settings():
    station = basestation_settings(["tcp/0.0.0.0:7000"])
    assert station.inserts["mode"] == "peer" and station.inserts["listen/endpoints"] == ["tcp/0.0.0.0:7000"]
    assert station.inserts["scouting/multicast/enabled"] is False
    agent = agent_settings().inserts
    assert agent["mode"] == "client" and agent["connect/timeout_ms"] == -1
    assert agent["connect/endpoints"] == ["tcp/127.0.0.1:7447"]
    assert local_connect_endpoint("tcp/0.0.0.0:7000") == "tcp/127.0.0.1:7000"
    with pytest.raises(ProtocolError, match="--listen must be"):
        basestation_settings(["localhost 7447"])
    with pytest.raises(ProtocolError, match="fixed port"):
        local_connect_endpoint("tcp/127.0.0.1:0")
    with pytest.raises(ProtocolError, match="cannot read Zenoh configuration"):
        agent_settings(config_file="/nonexistent.json5")


def test_acks_are_valid_messages(setup):
    dispatcher, _, _ = setup
    assert isinstance(decode(encode(dispatcher.handle_submission(b"")), Ack), Ack)


def test_idle_agents_wait_longer_the_more_agents_there_are():
    dispatcher = Dispatcher(RUN, print, retry_after_s=0.002)
    assert dispatcher.handle_work(request("a")).retry_after_s == 0.002
    for k in range(10):
        dispatcher.agent_up(f"a{k}")
    assert dispatcher.handle_work(request("a")).retry_after_s == pytest.approx(0.01)
    for k in range(1000):
        dispatcher.agent_up(f"b{k}")
    assert dispatcher.handle_work(request("a")).retry_after_s == 0.25


def wait_for_work(dispatcher: Dispatcher, agent: str, wait_s: float):
    """Start a work request that may wait; returns (thread, replies, seconds it took)."""
    replies: list = []
    took: list[float] = []

    def ask() -> None:
        start = time.monotonic()
        replies.append(dispatcher.handle_work(request(agent), wait_s))
        took.append(time.monotonic() - start)

    thread = threading.Thread(target=ask)
    thread.start()
    return thread, replies, took


def test_a_waiting_work_request_gets_a_candidate_the_moment_one_is_queued(setup):
    dispatcher, _, _ = setup
    dispatcher.agent_up("a")
    thread, replies, took = wait_for_work(dispatcher, "a", 10.0)
    time.sleep(0.2)
    assert thread.is_alive() and not replies  # nothing queued: it waits
    dispatcher.add([pending(0)])
    thread.join(5.0)
    assert isinstance(replies[0], Candidate) and replies[0].candidate_id == "g000-c00"
    assert 0.2 <= took[0] < 2.0
    assert dispatcher.stats().leased == 1


def test_a_lease_given_back_wakes_a_waiting_agent(setup):
    dispatcher, _, _ = setup
    dispatcher.add([pending(0)])
    for agent in ("a", "b"):
        dispatcher.agent_up(agent)
    held = dispatcher.handle_work(request("a"))
    thread, replies, _ = wait_for_work(dispatcher, "b", 10.0)
    time.sleep(0.1)
    dispatcher.agent_down("a")  # its lease goes back to the queue: b takes it
    thread.join(5.0)
    assert (replies[0].candidate_id, replies[0].attempt) == (held.candidate_id, 2)


def test_a_waiting_work_request_ends_with_idle_done_or_its_agent(setup):
    dispatcher, _, _ = setup
    dispatcher.agent_up("a")
    thread, replies, took = wait_for_work(dispatcher, "a", 0.3)  # times out
    thread.join(5.0)
    assert isinstance(replies[0], Idle) and not replies[0].done and 0.3 <= took[0] < 2.0

    thread, replies, took = wait_for_work(dispatcher, "a", 10.0)
    time.sleep(0.1)
    dispatcher.agent_down("a")  # its token went: nobody is waiting for the answer
    thread.join(5.0)
    assert isinstance(replies[0], Idle) and took[0] < 2.0

    thread, replies, took = wait_for_work(dispatcher, "b", 10.0)  # no token seen: answered at once
    thread.join(5.0)
    assert isinstance(replies[0], Idle) and took[0] < 0.1

    dispatcher.agent_up("a")
    thread, replies, took = wait_for_work(dispatcher, "a", 10.0)
    time.sleep(0.1)
    dispatcher.finish()
    thread.join(5.0)
    assert replies[0].done and took[0] < 2.0


def test_stop_waiting_answers_waiting_requests_and_lets_none_wait(setup):
    dispatcher, _, _ = setup
    dispatcher.agent_up("a")
    thread, replies, took = wait_for_work(dispatcher, "a", 10.0)
    time.sleep(0.1)
    dispatcher.stop_waiting()
    thread.join(5.0)
    assert isinstance(replies[0], Idle) and not replies[0].done and took[0] < 2.0
    start = time.monotonic()
    assert isinstance(dispatcher.handle_work(request("a"), 10.0), Idle)
    assert time.monotonic() - start < 0.1


def test_work_requests_are_decoded_once_unless_they_name_outcomes_in_flight():
    dispatcher = Dispatcher(RUN, print)
    dispatcher.add([pending(k) for k in range(3)])
    plain = request("a")
    first = dispatcher.handle_work(plain)
    assert dispatcher._requests == {plain: decode(plain, WorkRequest)}  # the same bytes come again and again
    holding = request("a", holding=(first.candidate_id,))
    assert isinstance(dispatcher.handle_work(holding), Candidate)  # its lease on the first one stands
    assert list(dispatcher._requests) == [plain] and dispatcher.stats().leased == 2
