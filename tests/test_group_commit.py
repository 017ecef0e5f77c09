"""Group commit: outcomes that arrive during a write share the next one; none is acknowledged before it."""

import os
import threading

import pytest
from conftest import outcome
from test_flow_control import RUN, pending, request, result

from basestation import flow_control as fc
from basestation import run_dir as rd
from basestation.flow_control import Dispatcher, Rejected
from basestation.run_dir import RunDir


class SlowDisk:
    """A record callable whose first write waits for release(); remembers each write's candidates."""

    def __init__(self, fail: bool = False) -> None:
        self.writes: list[list[str]] = []
        self.started, self.gate = threading.Event(), threading.Event()
        self.fail = fail

    def __call__(self, records):
        if not self.writes:
            self.started.set()
            self.gate.wait(10)
        self.writes.append([r.candidate_id for r in records])
        if self.fail:
            raise OSError("disk full")

    def durable(self) -> set[str]:
        return {cid for write in self.writes for cid in write} if not self.fail else set()


def submit_all(dispatcher, payloads):
    """Submit each payload from its own thread; the Acks (or Rejected) by index, and what was durable then."""
    outcomes: dict[int, object] = {}

    def one(k, payload):
        try:
            outcomes[k] = dispatcher.handle_submission(payload)
        except Rejected as exc:
            outcomes[k] = exc

    threads = [threading.Thread(target=one, args=(k, p)) for k, p in enumerate(payloads)]
    return threads, outcomes


def lease_all(n):
    disk = SlowDisk()
    dispatcher = Dispatcher(RUN, print, record_many=disk)
    dispatcher.add([pending(k) for k in range(n)])
    candidates = [dispatcher.handle_work(request(f"a{k}")) for k in range(n)]
    return dispatcher, disk, candidates


def test_outcomes_arriving_during_a_write_share_the_next_one():
    dispatcher, disk, candidates = lease_all(6)
    payloads = [result(c, f"a{k}") for k, c in enumerate(candidates)]
    threads, outcomes = submit_all(dispatcher, payloads)
    threads[0].start()
    assert disk.started.wait(5)  # the first write is under way, and blocked
    for t in threads[1:]:
        t.start()
    assert not any(t.join(0.3) or not t.is_alive() for t in threads)  # nobody acknowledged yet
    assert len(outcomes) == 0 and dispatcher.stats().accepted == 0
    disk.gate.set()
    for t in threads:
        t.join(5)
    assert [len(w) for w in disk.writes] == [1, 5]  # one write for the first, one for the five waiting
    assert all(outcomes[k].status == "accepted" for k in range(6))
    assert dispatcher.stats().accepted == 6 and dispatcher.stats().open == 0
    assert dispatcher.wait_recorded(0.0)


def test_a_failed_group_write_fails_all_of_it_and_a_resubmission_is_recorded():
    dispatcher, _, candidates = lease_all(3)
    disk = SlowDisk(fail=True)
    dispatcher._record_many = disk
    payloads = [result(c, f"a{k}") for k, c in enumerate(candidates)]
    threads, outcomes = submit_all(dispatcher, payloads)
    threads[0].start()
    assert disk.started.wait(5)
    for t in threads[1:]:
        t.start()
    disk.gate.set()
    for t in threads:
        t.join(5)
    assert all(isinstance(outcomes[k], Rejected) and "disk full" in str(outcomes[k]) for k in range(3))
    assert (
        dispatcher.stats().accepted == 0 and dispatcher.outcomes([c.candidate_id for c in candidates]) == {}
    )
    written = []
    dispatcher._record_many = written.extend
    assert dispatcher.handle_submission(payloads[1]).status == "accepted" and len(written) == 1


def test_a_second_submission_of_a_candidate_being_written_waits_then_is_a_duplicate():
    dispatcher, disk, candidates = lease_all(1)
    payload = result(candidates[0], "a0")
    threads, outcomes = submit_all(dispatcher, [payload, payload])
    threads[0].start()
    assert disk.started.wait(5)
    threads[1].start()
    threads[1].join(0.3)
    assert threads[1].is_alive()  # waiting for the first write, not judged against a half-made record
    disk.gate.set()
    for t in threads:
        t.join(5)
    assert sorted(outcomes[k].status for k in range(2)) == ["accepted", "duplicate"]
    assert disk.writes == [["g000-c00"]]


def test_append_results_is_one_write_one_fsync_and_cut_back_on_failure(tmp_path, monkeypatch):
    run = RunDir.create(tmp_path / "run", {"run_id": "r"})
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(rd.os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    run.append_results([outcome(candidate_id=f"c{k}") for k in range(4)])
    assert len(synced) == 1 and len(run.results().records) == 4
    size = (run.path / "results.jsonl").stat().st_size

    def failing(fd):
        raise OSError("I/O error")

    monkeypatch.setattr(rd.os, "fsync", failing)
    with pytest.raises(OSError, match="I/O error"):
        run.append_results([outcome(candidate_id="c9")])
    assert (run.path / "results.jsonl").stat().st_size == size
    with pytest.raises(ValueError, match="must be an Outcome"):
        run.append_results([outcome(candidate_id="ok"), {"candidate_id": "ok"}])
    assert len(run.results().records) == 4


def test_submit_returns_at_once_and_the_committer_answers_after_the_write():
    dispatcher, disk, candidates = lease_all(2)
    answers: list[object] = []
    answered = threading.Event()

    def answer(reply):
        answers.append((reply, disk.durable() if disk.writes else set()))
        answered.set()

    dispatcher.submit(result(candidates[0], "a0"), answer)  # returns while the write is blocked
    assert disk.started.wait(5) and not answers
    disk.gate.set()
    assert answered.wait(5)
    reply, durable = answers[0]
    assert reply.status == "accepted" and candidates[0].candidate_id in durable
    dispatcher.close()
    closed: list[object] = []
    dispatcher.submit(result(candidates[1], "a1"), closed.append)  # after close: not recorded
    assert isinstance(closed[0], Rejected) and "shutting down" in str(closed[0])
    assert dispatcher.outcomes([candidates[1].candidate_id]) == {}


def test_the_committer_outlives_a_failing_answer_and_an_unexpected_write_error():
    dispatcher, _, candidates = lease_all(3)
    written = []

    def disk(records):
        if not written:
            written.append(None)
            raise TypeError("a bug in the writer")
        written.extend(r.candidate_id for r in records)

    dispatcher._record_many = disk
    with pytest.raises(Rejected, match="a bug in the writer"):
        dispatcher.handle_submission(result(candidates[0], "a0"))

    def broken(reply):
        raise RuntimeError("the reply could not be sent")

    dispatcher.submit(result(candidates[1], "a1"), broken)
    assert dispatcher.handle_submission(result(candidates[2], "a2")).status == "accepted"
    assert candidates[1].candidate_id in written and candidates[2].candidate_id in written
    dispatcher.close()  # the committer has logged what it saw once it has stopped
    logged = [line for kind, line in dispatcher.drain() if kind == "log"]
    assert any("the reply could not be sent" in line for line in logged)


class FailsOnce(SlowDisk):
    """A SlowDisk whose first write (the blocked one) fails and whose later writes succeed."""

    def __call__(self, records):
        self.fail = not self.writes
        super().__call__(records)


def test_a_resubmission_waiting_behind_a_failed_write_is_written_next():
    disk = FailsOnce()
    dispatcher = Dispatcher(RUN, print, record_many=disk)
    dispatcher.add([pending(0)])
    payload = result(dispatcher.handle_work(request("a0")), "a0")
    threads, outcomes = submit_all(dispatcher, [payload, payload])
    threads[0].start()
    assert disk.started.wait(5)
    threads[1].start()
    threads[1].join(0.3)
    assert threads[1].is_alive()  # waits for the first write
    disk.gate.set()
    for t in threads:
        t.join(5)
    # the first write failed; the resubmission that waited for it was judged again and written
    assert isinstance(outcomes[0], Rejected) and outcomes[1].status == "accepted"
    assert disk.writes == [["g000-c00"], ["g000-c00"]] and dispatcher.stats().accepted == 1


def test_close_writes_and_answers_what_is_queued_before_it_returns():
    dispatcher, disk, candidates = lease_all(3)
    answers: list[object] = []
    dispatcher.submit(result(candidates[0], "a0"), answers.append)
    assert disk.started.wait(5)  # the first is being written; the next two wait for the next write
    for k, c in enumerate(candidates[1:], start=1):
        dispatcher.submit(result(c, f"a{k}"), answers.append)
    closing = threading.Thread(target=dispatcher.close)
    closing.start()
    closing.join(0.3)
    assert closing.is_alive() and not answers
    disk.gate.set()
    closing.join(5)
    assert not closing.is_alive() and [a.status for a in answers] == ["accepted"] * 3
    assert [len(w) for w in disk.writes] == [1, 2]


def test_no_thread_for_the_committer_rejects_the_submission_and_queues_nothing(monkeypatch):
    dispatcher, _, candidates = lease_all(1)
    written: list = []
    dispatcher._record_many = written.extend

    class NoThreads(threading.Thread):
        def start(self):
            raise RuntimeError("can't start new thread")

    monkeypatch.setattr(fc.threading, "Thread", NoThreads)
    with pytest.raises(Rejected, match="cannot start its committer thread"):
        dispatcher.handle_submission(result(candidates[0], "a0"))
    monkeypatch.undo()
    assert dispatcher.handle_submission(result(candidates[0], "a0")).status == "accepted"  # not deferred
    assert [r.candidate_id for r in written] == [candidates[0].candidate_id]
