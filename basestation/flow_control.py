"""Flow control: which agent walks which candidate, under which lease, and what becomes of what comes back.

``Dispatcher`` is the bookkeeping, a plain thread-safe class without Zenoh (unit-tested on its own);
basestation.link's ``StationLink`` serves it on the network (basestation.evaluators.ZenohEvaluator ties
them together). Policies:

- Agents pull. A WorkRequest gets the first queued candidate the agent can run (gait kind and robot from its
  Announce; not one it refused before) under a lease of ``lease_s`` seconds, else Idle. A request from a
  live agent (its liveliness token seen) may wait for work (``handle_work(payload, wait_s)``, a long poll):
  it is answered the moment a candidate it can run is queued (a new generation, a lease given back), the
  run finishes or the agent's token goes, else with Idle after wait_s. So agents start a new generation
  as soon as it is added, not a polling interval later. Idle agents are told to ask again after
  ``retry_after_s``, or IDLE_S_PER_AGENT per live agent if that is longer (at most IDLE_MAX_S), so fifty
  agents that do not wait cost the base station no more than about a thousand requests a second.
- A lease ends when its result arrives, when it expires (a hung agent keeps its liveliness token), when the
  agent's token disappears, or when the agent asks for work again while holding it without naming it in
  the request's ``holding`` (it gave up; named ones are outcomes still being submitted). The
  candidate then goes back to the front of the queue; its next dispatch is attempt + 1 and counts as a
  re-dispatch. Trial seeds belong to the candidate, so every attempt walks the same trial.
- The first valid outcome for a candidate wins, whichever attempt it comes from: a result whose lease
  expired is still accepted while the candidate has none. Afterwards the same outcome again is "duplicate"
  and any other attempt's outcome is "late"; both are ignored.
- Every dispatch carries a fresh secret (Candidate.lease) that only its agent receives: event keys get the
  Candidate without it. An outcome is valid when it is for this run, names a known candidate and an
  (attempt, agent) pair that was dispatched, and carries that dispatch's secret (outcomes recorded before a
  restart are matched against their record instead: a repeat is "duplicate", anything else changes
  nothing). A request whose key names another agent than its payload is refused (access control binds
  each agent's credentials to its keys).
- Leases outlive a base-station restart: each dispatch is handed to ``keep_leases`` as a ``Lease`` (the
  candidate, attempt, agent, deadline and the SHA-256 of its secret, never the secret) before the agent
  gets it, e.g. RunDir.append_leases (a write to the system, no fsync: no disk wait); a resumed run hands
  them back to ``add``, so an agent that walked on through the
  restart has its outcome accepted under the lease it holds instead of the candidate being walked again.
  A restored lease still running is held for its agent for RESTORED_GRACE_S, and until its old deadline
  if the agent is alive by then (its liveliness token seen: an agent that died with the base station
  does not hold its candidate up); one that ran out is queued at once (its outcome still wins if it
  comes first). Only the secret's digest is kept: reading
  the run directory gives no one a lease. Anything else, and anything that does not decode, is rejected
  with its reason, counted in full and logged at most REJECTIONS_LOGGED_PER_S a second, the rest summed up
  in one line; each logged reason is cut to REASON_CHARS characters (sender text included).
- An agent holds at most MAX_LEASES leases: a request beyond them gets Idle. A candidate the request names
  in ``holding`` is never leased to that agent again (it is still submitting its outcome).
- Error reports: ``unknown_gait_kind`` / ``unknown_robot`` depend on the agent, so the candidate is
  re-queued for other agents; any other code is recorded as the candidate's (worst-ranked) outcome.
- An accepted outcome (an Outcome, basestation.outcomes) is recorded durably (the ``record`` callable,
  e.g. RunDir.append_result) before it
  is acknowledged, by group commit on one committer thread: outcomes that arrive while a write is under
  way queue up, and the next write takes them all, in one ``record_many(list)`` call (e.g.
  RunDir.append_results: one fsync) if given, else one ``record`` call each; the committer then answers
  each (``submit``'s answer callable: the link replies and finalises the query), and a failed write fails
  every submission in it (error replies, so the agents submit again). No thread waits for a submission's
  write: the caller returns at once, so one link's callbacks are never held up by the disk.
  Two submissions of one candidate never race: the second is judged once the first's write has returned.
  Work requests never wait for a disk.
- A WorkRequest's bytes are decoded and validated once per distinct payload (an agent with no outcome in
  flight sends the same bytes every time), so idle agents polling cost little; one that names outcomes
  in flight (``holding``) changes with every outcome, so it is decoded each time and not remembered.

Callbacks must return quickly, so the dispatcher never touches the network or the log itself: events to
publish and lines to log are queued and drained by the main loop (``drain``).
"""

from __future__ import annotations

import hashlib
import hmac
import math
import secrets
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from basestation.outcomes import Outcome
from protocol import (
    LEASE_BYTES,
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
)

REQUEUE_CODES = ("unknown_gait_kind", "unknown_robot")
FINISHED_RETRY_S = 1.0  # agents of a finished run look for the next one at this pace
IDLE_S_PER_AGENT = 0.001  # s an idle agent waits per live agent
IDLE_MAX_S = 0.25
MAX_LEASES = 3  # leases one agent may hold: the reference agent walks one while it submits up to two
REJECTIONS_LOGGED_PER_S = 10  # rejections written to events.log per second; the rest are summed up
REASON_CHARS = 300  # a logged or acknowledged rejection's reason is cut to this many characters
RESTORED_GRACE_S = 5.0  # a lease of the session before is held this long for an agent not seen alive yet


_REQUEST_CACHE = 4096  # distinct work-request payloads remembered (one per agent in practice)


class Rejected(Exception):
    """A request the base station answers with a Zenoh error reply (its text is the reason)."""


@dataclass(frozen=True)
class Pending:
    """One candidate to evaluate: its id, generation, gait and trial settings (trial.seed is its own)."""

    candidate_id: str
    generation: int
    gait_kind: str
    params: dict[str, float]
    trial: TrialSettings

    def candidate(self, run_id: str, attempt: int, lease_s: float, lease: str = "") -> Candidate:
        """The Candidate message of one attempt of it, under a lease of lease_s seconds with its secret."""
        return Candidate(
            run_id=run_id,
            generation=self.generation,
            candidate_id=self.candidate_id,
            gait_kind=self.gait_kind,
            params=self.params,
            trial=self.trial,
            attempt=attempt,
            lease_s=lease_s,
            lease=lease,
        )


@dataclass(frozen=True)
class Lease:
    """One dispatch as a run keeps it: attempt ``attempt`` of a candidate to an agent, until deadline_unix
    (wall-clock s), with the SHA-256 (hex) of its secret."""

    candidate_id: str
    attempt: int
    agent_id: str
    deadline_unix: float
    secret_sha256: str


def lease_digest(secret: str) -> str:
    """The SHA-256 (hex) of a lease secret: what the dispatcher keeps and compares."""
    return hashlib.sha256(secret.encode()).hexdigest()


@dataclass
class _Entry:
    item: Pending
    dispatches: list[str] = field(default_factory=list)  # agent of attempt k at index k - 1
    leases: list[str] = field(default_factory=list)  # SHA-256 of attempt k's secret at index k - 1
    holder: str | None = None
    deadline: float | None = None
    lease_end: float | None = None  # a restored lease's own deadline, while it waits for its agent's token
    record: Outcome | None = None
    refused_by: set[str] = field(default_factory=set)


Answer = Callable[[Ack | Rejected], None]  # given a submission's Ack, or Rejected for an error reply


@dataclass
class _Commit:
    """One accepted outcome waiting for the committer's next group write, and who to tell."""

    entry: _Entry
    outcome: Result | ErrorReport
    record: Outcome
    answer: Answer


@dataclass(frozen=True)
class Stats:
    """A snapshot for displays: counts of this base-station session, agents alive per liveliness."""

    queued: int
    leased: int
    accepted: int
    redispatched: int
    rejected: int
    agents_alive: int
    open: int  # candidates added without an outcome yet


def _last_attempt(entry: _Entry, agent_id: str) -> int:
    """The latest attempt of the entry dispatched to the agent (1-based)."""
    return max(k for k, holder in enumerate(entry.dispatches, start=1) if holder == agent_id)


class Dispatcher:
    """Leases, queue and outcomes of one run. ``record(Outcome)`` must store an outcome durably or raise
    OSError or ValueError; ``record_many(list of Outcomes)``, if given, stores several at once (all or
    raise); ``keep_leases(list of Lease)``, if given, keeps leases for a resumed run (quickly: it is
    called with the dispatcher's lock held)."""

    def __init__(
        self,
        run_id: str,
        record: Callable[[Outcome], None],
        *,
        record_many: Callable[[list[Outcome]], None] | None = None,
        keep_leases: Callable[[list[Lease]], None] | None = None,
        lease_s: float = 30.0,
        retry_after_s: float = 0.05,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.run_id, self.lease_s, self.retry_after_s = run_id, float(lease_s), float(retry_after_s)
        self._record, self._record_many, self._clock = record, record_many, clock
        self._keep_leases, self._keep_failed = keep_leases, False
        self._entries: dict[str, _Entry] = {}
        self._queue: deque[str] = deque()
        self._leased: set[str] = set()
        self._alive: set[str] = set()
        self._events: deque[tuple[str, Any]] = deque()
        self._lock = threading.Lock()
        self._all_recorded = threading.Condition(self._lock)  # notified when no candidate is open
        self._to_write = threading.Condition(self._lock)  # notified when the committer has work or must stop
        self._wake = threading.Condition(self._lock)  # notified when waiting work requests should look again
        self._waiting_stopped = False
        self._open = 0
        self._batch: list[_Commit] = []  # accepted outcomes for the next group write
        self._committing: dict[str, list[tuple[Result | ErrorReport, Answer]]] = {}  # cid -> resubmissions
        self._committer: threading.Thread | None = None
        self._closed = False
        self._requests: dict[bytes, WorkRequest] = {}
        self._earliest_deadline = math.inf  # no lease ends before this (a lower bound)
        self._leases_of: dict[str, int] = {}  # agent -> leases it holds
        self._finished = False
        self.accepted = self.redispatched = self.rejected = 0
        self.write_error: Exception | None = None  # why the last group write failed (None: it did not)
        self._rejections_window = (-math.inf, 0, 0)  # (start s, logged in it, not logged in it)

    # ----- the main loop's side

    def add(
        self,
        items: Iterable[Pending],
        records: Mapping[str, Outcome] | None = None,
        leases: Iterable[Lease] = (),
    ) -> None:
        """Register candidates; those with an outcome (from results.jsonl) are done, the others queued, or
        held under the latest of their leases from before a restart (``leases``) while it runs."""
        records = records or {}
        restored: dict[str, list[Lease]] = {}
        for lease in leases:
            restored.setdefault(lease.candidate_id, []).append(lease)
        held: list[str] = []
        with self._lock:
            now, now_unix = self._clock(), time.time()
            for item in items:
                entry = _Entry(item, record=records.get(item.candidate_id))
                self._entries[item.candidate_id] = entry
                if entry.record is not None:
                    continue
                self._open += 1
                latest = self._restore(entry, restored.get(item.candidate_id, []))
                if latest is not None and latest.deadline_unix > now_unix:
                    lease_end = now + latest.deadline_unix - now_unix
                    self._hold(entry, latest.agent_id, min(lease_end, now + RESTORED_GRACE_S))
                    entry.lease_end = lease_end
                    held.append(f"{item.candidate_id} ({latest.agent_id}, attempt {latest.attempt})")
                else:
                    self._queue.append(item.candidate_id)
            if held:
                self._log(f"holding under the leases of the session before: {', '.join(held)}")
            if self._open == 0:
                self._all_recorded.notify_all()
            self._wake.notify_all()

    def outcomes(self, candidate_ids: Iterable[str]) -> dict[str, Outcome]:
        """The outcomes of those of the given candidates that have one."""
        with self._lock:
            entries = [(cid, self._entries[cid].record) for cid in candidate_ids]
        return {cid: record for cid, record in entries if record is not None}

    def wait_recorded(self, timeout_s: float) -> bool:
        """Sleep until every added candidate has an outcome (True) or timeout_s passes (False)."""
        with self._all_recorded:
            return self._all_recorded.wait_for(lambda: self._open == 0, timeout_s)

    def expire(self) -> int:
        """Re-queue every candidate whose lease deadline has passed; returns how many."""
        with self._lock:
            return self._expire(self._clock())

    def agent_up(self, agent_id: str) -> None:
        with self._lock:
            if agent_id not in self._alive:
                self._alive.add(agent_id)
                self._log(f"agent {agent_id} is alive")

    def agent_down(self, agent_id: str) -> None:
        """The agent's liveliness token disappeared: its leases go back to the queue at once (and a work
        request of its that waits is answered)."""
        with self._lock:
            self._alive.discard(agent_id)
            self._wake.notify_all()
            lost = self._release(lambda e: e.holder == agent_id)
            self._log(f"agent {agent_id} is gone" + (f"; re-queued {', '.join(lost)}" if lost else ""))

    def finish(self) -> None:
        """The run is over: every later (and every waiting) work request gets Idle(done=True)."""
        with self._lock:
            self._finished = True
            self._wake.notify_all()

    def stop_waiting(self) -> None:
        """Answer every waiting work request now, and let no later one wait (the link is closing)."""
        with self._lock:
            self._waiting_stopped = True
            self._wake.notify_all()

    def note(self, line: str) -> None:
        """Queue a line for the run's events.log (safe from any thread)."""
        with self._lock:
            self._log(line)

    def drain(self) -> list[tuple[str, Any]]:
        """Queued events, oldest first: ("candidate", (Candidate, the agent it is leased to)), ("result",
        Result), ("error", ErrorReport) or ("log", str)."""
        with self._lock:
            self._sum_up_rejections()
            events = list(self._events)
            self._events.clear()
        return events

    def alive(self) -> frozenset[str]:
        """The agents alive per liveliness now."""
        with self._lock:
            return frozenset(self._alive)

    def stats(self) -> Stats:
        with self._lock:
            return Stats(
                len(self._queue),
                len(self._leased),
                self.accepted,
                self.redispatched,
                self.rejected,
                len(self._alive),
                self._open,
            )

    # ----- the network's side: each returns the reply, never raises anything but Rejected

    def handle_work(self, payload: bytes, wait_s: float = 0.0, asker: str | None = None) -> Candidate | Idle:
        """The reply to a work get(): a Candidate under a new lease, or Idle; Rejected if undecodable or
        if asker (the agent id in the query's key) is not the request's agent.

        With nothing queued that the agent can run, a live agent's request waits up to wait_s seconds
        (real time) for such a candidate, the run's end or the agent's token to go, before Idle.
        """
        request = self._request(payload)
        agent, announce = request.agent_id, request.announce
        if asker is not None and asker != agent:
            reason = f"work request from {agent!r} on the work key of {asker!r}"
            with self._lock:
                self._reject(reason)
            raise Rejected(reason)
        give_up_by = time.monotonic() + wait_s
        with self._lock:
            held = request.holding  # leases whose outcomes the agent is still submitting
            given_up = (
                self._release(lambda e: e.holder == agent and e.item.candidate_id not in held)
                if self._leases_of.get(agent)
                else []
            )
            if given_up:
                self._log(f"agent {agent} asked for work while holding {', '.join(given_up)}; re-queued")
            while True:
                if self._finished:
                    return Idle(retry_after_s=max(self.retry_after_s, FINISHED_RETRY_S), done=True)
                now = self._clock()
                self._expire(now)
                cid = self._first_runnable(agent, announce, held)
                if cid is not None and self._leases_of.get(agent, 0) < MAX_LEASES:
                    return self._lease(cid, agent, now)
                left_s = give_up_by - time.monotonic()
                if left_s <= 0 or self._waiting_stopped or agent not in self._alive:
                    wait = max(self.retry_after_s, min(IDLE_MAX_S, IDLE_S_PER_AGENT * len(self._alive)))
                    return Idle(retry_after_s=wait, done=False)
                self._wake.wait(left_s)

    def _request(self, payload: bytes) -> WorkRequest:
        """The decoded WorkRequest of a payload (remembered), or Rejected."""
        request = self._requests.get(payload)
        if request is None:
            try:
                request = decode(payload, WorkRequest)
            except ProtocolError as exc:
                with self._lock:
                    self._reject(f"work request: {exc}")
                raise Rejected(str(exc)) from None
            assert isinstance(request, WorkRequest)
            if not request.holding:  # one naming outcomes in flight is sent once: not worth keeping
                if len(self._requests) >= _REQUEST_CACHE:
                    self._requests.clear()
                self._requests[payload] = request
        return request

    def _first_runnable(self, agent: str, announce: Announce, held: tuple[str, ...]) -> str | None:
        """The first queued candidate the agent can run and is not still submitting (lock held), or None."""
        for cid in self._queue:
            entry = self._entries[cid]
            item = entry.item
            if (
                item.gait_kind in announce.gait_kinds
                and item.trial.robot in announce.robots
                and agent not in entry.refused_by
                and cid not in held
            ):
                return cid
        return None

    def _lease(self, cid: str, agent: str, now: float) -> Candidate:
        """Take a queued candidate out of the queue and lease it to the agent (lock held)."""
        entry = self._entries[cid]
        item = entry.item
        self._queue.remove(cid)
        entry.dispatches.append(agent)
        lease = secrets.token_hex(LEASE_BYTES)
        entry.leases.append(lease_digest(lease))
        self._hold(entry, agent, now + self.lease_s)
        attempt = len(entry.dispatches)
        if attempt > 1:
            self.redispatched += 1
        if self._keep_leases is not None:
            self._keep(Lease(cid, attempt, agent, time.time() + self.lease_s, entry.leases[-1]))
        candidate = item.candidate(self.run_id, attempt, self.lease_s, lease)
        self._events.append(
            ("candidate", (candidate.replace(lease=""), agent))
        )  # events never carry the secret
        return candidate

    def submit(self, payload: bytes, answer: Answer, asker: str | None = None) -> None:
        """Judge a submitted Result or ErrorReport and answer it exactly once, with its Ack or Rejected
        (asker: the agent id in the query's key, which must be the outcome's agent).

        An outcome not to be recorded (rejected, duplicate, late, re-queued) is answered at once from the
        calling thread; an accepted one from the committer thread once its group write has returned, or
        with Rejected (a Zenoh error reply, so the agent retries) if the write failed or the dispatcher is
        closed. answer must not raise and should return quickly (it sends a reply).
        """
        try:
            outcome = decode(payload, (Result, ErrorReport))
        except ProtocolError as exc:
            with self._lock:
                self._reject(f"submission: {exc}")
            answer(Ack(candidate_id=None, status="rejected", reason=str(exc)[:REASON_CHARS]))
            return
        assert isinstance(outcome, Result | ErrorReport)
        with self._lock:
            if asker is not None and asker != outcome.agent_id:
                reason = f"outcome from {outcome.agent_id!r} on the result key of {asker!r}"
                verdict: Ack | Rejected | None = self._reject_ack(outcome.candidate_id, reason)
            else:
                verdict = self._take(outcome, answer)
        if verdict is not None:
            answer(verdict)

    def handle_submission(self, payload: bytes, asker: str | None = None) -> Ack:
        """submit(), waiting for the answer: the Ack, or raises Rejected."""
        answered: list[Ack | Rejected] = []
        done = threading.Event()
        self.submit(payload, lambda reply: (answered.append(reply), done.set()), asker)
        done.wait()
        if isinstance(answered[0], Rejected):
            raise answered[0]
        return answered[0]

    def close(self) -> None:
        """Write and answer the outcomes still waiting, then stop the committer; an outcome to record that
        arrives later gets Rejected (the agent submits it again, to the next base-station session)."""
        with self._lock:
            self._closed = True
            self._sum_up_rejections(now_or_never=True)  # the last second's count, before the final drain
            self._to_write.notify_all()
            committer = self._committer
        if committer is not None:
            committer.join()

    def _take(self, outcome: Result | ErrorReport, answer: Answer) -> Ack | Rejected | None:
        """Judge an outcome (lock held): the answer to give now, or None once it waits for a write."""
        cid = outcome.candidate_id
        if cid in self._committing:  # the same candidate's outcome is being written: judge after it
            self._committing[cid].append((outcome, answer))
            return None
        verdict = self._judge(outcome)
        if verdict is not None:
            return verdict
        entry = self._entries[cid]
        if isinstance(outcome, ErrorReport) and outcome.code in REQUEUE_CODES:
            entry.refused_by.add(outcome.agent_id)
            self._release(lambda e: e is entry and e.holder == outcome.agent_id)
            self._log(f"agent {outcome.agent_id} cannot run {cid} ({outcome.code}: {outcome.message})")
            return Ack(candidate_id=cid, status="accepted", reason="re-queued for another agent")
        if self._closed:
            return Rejected("the base station is shutting down")
        attempt = outcome.attempt if isinstance(outcome, Result) else _last_attempt(entry, outcome.agent_id)
        candidate = entry.item.candidate(self.run_id, attempt, self.lease_s)
        commit = _Commit(entry, outcome, Outcome.of(candidate, outcome), answer)
        if self._committer is None:  # started on first use (it waits for this lock before it looks)
            committer = threading.Thread(target=self._commit_forever, name="committer", daemon=True)
            try:
                committer.start()
            except RuntimeError as exc:  # no thread to be had: nothing is queued, the agent submits again
                return Rejected(f"the base station cannot start its committer thread: {exc}")
            self._committer = committer
        self._committing[cid] = []
        self._batch.append(commit)
        self._to_write.notify()
        return None

    def _commit_forever(self) -> None:
        """The committer thread: writes each batch as one group, then answers it, until close()."""
        with self._lock:
            while True:
                while not self._batch and not self._closed:
                    self._to_write.wait()
                if not self._batch:
                    return
                batch, self._batch = self._batch, []
                self._lock.release()
                try:
                    self._write([c.record for c in batch])
                    error = None
                except Exception as exc:  # OSError, ValueError, or a bug: the batch fails, the thread lives
                    error = exc
                finally:
                    self._lock.acquire()
                answers = [pair for c in batch for pair in self._finish_commit(c, error)]
                self._lock.release()
                failures = []
                for answer, reply in answers:
                    try:
                        answer(reply)
                    except Exception as exc:  # the committer must outlive a bad answer callable
                        failures.append(f"answering a submission failed: {type(exc).__name__}: {exc}")
                self._lock.acquire()
                for line in failures:
                    self._log(line)

    def _write(self, records: list[Outcome]) -> None:
        if self._record_many is not None:
            self._record_many(records)
        else:
            for record in records:
                self._record(record)

    def _finish_commit(self, commit: _Commit, error: Exception | None) -> list[tuple[Answer, Ack | Rejected]]:
        """After its write (lock held): the outcome is the candidate's, unless the write failed; the answers
        to give, the commit's own first, then those of resubmissions that waited for it (judged now)."""
        entry, outcome = commit.entry, commit.outcome
        cid = entry.item.candidate_id
        waiting = self._committing.pop(cid)
        self.write_error = error
        if error is not None:
            self._log(f"cannot record the outcome of {cid}: {error}")
            reply: Ack | Rejected = Rejected(f"the base station could not record the outcome: {error}")
        else:
            entry.record = commit.record
            if cid in self._leased:  # leased and queued exclude each other: no scan of the queue
                self._leased.discard(cid)
            elif cid in self._queue:  # its lease had ended and it was waiting for another agent
                self._queue.remove(cid)
            self._drop_holder(entry)
            self.accepted += 1
            self._open -= 1
            if self._open == 0:
                self._all_recorded.notify_all()
            if isinstance(outcome, Result):
                self._events.append(("result", outcome.replace(lease="")))
            else:
                self._log(f"{cid} failed on {outcome.agent_id}: {outcome.code}: {outcome.message}")
                self._events.append(("error", outcome.replace(lease="")))  # events never carry the secret
            reply = Ack(candidate_id=cid, status="accepted", reason="")
        answers = [(commit.answer, reply)]
        for again, answer in waiting:
            verdict = self._take(again, answer)
            if verdict is not None:
                answers.append((answer, verdict))
        return answers

    # ----- internals, called with self._lock held

    def _judge(self, outcome: Result | ErrorReport) -> Ack | None:
        """The Ack for an outcome that is not to be recorded (rejected, duplicate, late), else None."""
        cid, agent = outcome.candidate_id, outcome.agent_id
        if outcome.run_id != self.run_id:
            return self._reject_ack(
                cid, f"outcome is for run {outcome.run_id!r}; this is run {self.run_id!r}"
            )
        if cid is None or cid not in self._entries:
            what = "names no candidate" if cid is None else f"names unknown candidate {cid!r}"
            detail = f" ({outcome.code}: {outcome.message[:100]})" if isinstance(outcome, ErrorReport) else ""
            return self._reject_ack(cid, f"outcome from {agent} {what}{detail}")
        entry = self._entries[cid]
        rec = entry.record
        attempt = outcome.attempt if isinstance(outcome, Result) else None
        if rec is not None and rec.agent_id == agent and attempt in (None, rec.attempt):
            return Ack(candidate_id=cid, status="duplicate", reason="")
        mine = [k for k, holder in enumerate(entry.dispatches, start=1) if holder == agent]
        if attempt is not None:
            mine = [k for k in mine if k == attempt]
        if not mine:
            return self._reject_ack(cid, f"{cid} attempt {attempt or '?'} was not dispatched to {agent}")
        digest = lease_digest(outcome.lease)
        if not any(hmac.compare_digest(entry.leases[k - 1], digest) for k in mine):
            what = "carries no lease" if not outcome.lease else "does not carry the lease it was given"
            return self._reject_ack(cid, f"outcome of {cid} from {agent} {what}")
        if rec is not None:
            reason = f"{cid} already has the outcome of attempt {rec.attempt} by {rec.agent_id}"
            return Ack(candidate_id=cid, status="late", reason=reason)
        return None

    def _reject_ack(self, cid: str | None, reason: str) -> Ack:
        self._reject(reason)
        return Ack(candidate_id=cid, status="rejected", reason=reason[:REASON_CHARS])

    def _reject(self, reason: str) -> None:
        """Count a rejection; log it unless REJECTIONS_LOGGED_PER_S were logged this second (a flood),
        and sum up the ones not logged once their second is over."""
        self.rejected += 1
        self._sum_up_rejections()
        start, logged, quiet = self._rejections_window
        if logged < REJECTIONS_LOGGED_PER_S:
            self._log(f"rejected {reason[:REASON_CHARS]}")
            logged += 1
        else:
            quiet += 1
        self._rejections_window = (start, logged, quiet)

    def _sum_up_rejections(self, now_or_never: bool = False) -> None:
        """Once a second of rejections is over (or at close: now_or_never), log how many were not logged in
        it and start a new one."""
        now = time.monotonic()
        start, _, quiet = self._rejections_window
        if now - start >= 1.0 or now_or_never:
            if quiet:
                self._log(f"rejected {quiet} more messages in {now - start:.1f} s (not logged one by one)")
            self._rejections_window = (now, 0, 0)

    def _log(self, line: str) -> None:
        self._events.append(("log", line))

    def _release(self, which: Callable[[_Entry], bool]) -> list[str]:
        """End the matching leases and put their candidates at the front of the queue; their ids."""
        ids = [cid for cid in sorted(self._leased) if which(self._entries[cid])]
        for cid in reversed(ids):
            entry = self._entries[cid]
            self._drop_holder(entry)
            self._leased.discard(cid)
            self._queue.appendleft(cid)
        if ids:
            self._wake.notify_all()
        return ids

    def _hold(self, entry: _Entry, agent: str, deadline: float) -> None:
        """The entry is leased to the agent until deadline (clock s)."""
        entry.holder, entry.deadline = agent, deadline
        self._leases_of[agent] = self._leases_of.get(agent, 0) + 1
        self._earliest_deadline = min(self._earliest_deadline, deadline)
        self._leased.add(entry.item.candidate_id)

    @staticmethod
    def _restore(entry: _Entry, leases: list[Lease]) -> Lease | None:
        """Give a new entry the dispatches of its leases from before a restart (an attempt whose lease
        was lost stays one no outcome can match); the latest lease, or None."""
        if not leases:
            return None
        count = max(lease.attempt for lease in leases)
        entry.dispatches, entry.leases = [""] * count, [""] * count
        for lease in leases:
            entry.dispatches[lease.attempt - 1] = lease.agent_id
            entry.leases[lease.attempt - 1] = lease.secret_sha256
        return max(leases, key=lambda lease: lease.attempt)

    def _keep(self, lease: Lease) -> None:
        """Hand a new lease to keep_leases; a failure is logged (once until one succeeds again) and the
        lease given all the same: after a restart its outcome is only walked again."""
        try:
            self._keep_leases([lease])
            self._keep_failed = False
        except (OSError, ValueError) as exc:
            if not self._keep_failed:
                self._log(f"cannot keep the lease of {lease.candidate_id}: {exc}")
            self._keep_failed = True

    def _drop_holder(self, entry: _Entry) -> None:
        """The entry's lease ends (result, release): it has no holder and no deadline any more."""
        if entry.holder is not None:
            self._leases_of[entry.holder] -= 1
        entry.holder = entry.deadline = entry.lease_end = None

    def _expire(self, now: float) -> int:
        if now < self._earliest_deadline:
            return 0
        for cid in self._leased:  # restored leases whose agents are alive run on to their own deadline
            entry = self._entries[cid]
            if entry.lease_end is not None and entry.deadline <= now and entry.holder in self._alive:
                entry.deadline, entry.lease_end = entry.lease_end, None
        expired = self._release(lambda e: e.deadline is not None and e.deadline <= now)
        deadlines = [self._entries[cid].deadline for cid in self._leased]
        self._earliest_deadline = min((d for d in deadlines if d is not None), default=math.inf)
        if expired:
            self._log(f"lease expired for {', '.join(expired)}; re-queued")
        return len(expired)
