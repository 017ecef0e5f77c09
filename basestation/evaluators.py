"""Evaluators: who walks the evolution's candidates and records their outcomes, behind one interface.

The evolution loop (basestation.evolution) hands an evaluator a generation's candidates (``add``), waits
until each has an outcome (``wait``, ``poll`` between waits) and reads them back (``outcomes``). Every
outcome is recorded durably (``record``, e.g. RunDir.append_results) before it counts. What happens on the
way is told to ``emit(kind, payload)``: ("candidate", (Candidate, agent id or None)) when one is handed out
(to that agent; None: to no agent, e.g. a pool worker), ("result", Result) or ("error", ErrorReport) once
one is recorded, ("log", str) for the run's log; the loop passes them on to its hooks. An evaluator with
leases hands each to ``keep_leases`` (e.g. RunDir.append_leases) before its agent gets it; a resumed run
gives them back to ``add``.

- ``ZenohEvaluator``: robot agents over Zenoh: flow control's Dispatcher (leases, re-dispatch, rejections,
  group commit) served on the session's run keys (a StationLink), with the local robot-agent processes of
  this session (started by whoever opened the session, or by start()).
- ``PoolEvaluator``: an ``evaluate(Candidate) -> Result | ErrorReport`` callable in this process
  (``workers=1``) or in a process pool of ``workers``; for benchmarks and tests. No leases: a candidate is
  walked once.
"""

from __future__ import annotations

import multiprocessing
import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from typing import Any

from basestation.flow_control import Dispatcher, Lease, Pending, Stats
from basestation.hooks import Hooks
from basestation.link import StationLink, StationSession
from basestation.local_agents import LocalAgents
from basestation.outcomes import Outcome
from protocol import Candidate, ErrorReport, Result

Record = Callable[[list[Outcome]], None]  # stores outcomes durably (all or raise)
# ("candidate", (Candidate, agent id or None)) | ("result", Result) | ("error", ErrorReport) | ("log", str)
Emit = Callable[[str, Any], None]
KeepLeases = Callable[[list[Lease]], None]  # keeps leases for a resumed run (quickly)
Evaluate = Callable[[Candidate], Result | ErrorReport]
DEFAULT_LEASE_S = 30.0


class AgentsLost(RuntimeError):
    """Every local agent exited and no other agent is alive: the run cannot go on."""


class Evaluator(ABC):
    """Walks candidates and records their outcomes; start() before use, close() after (also on errors)."""

    @abstractmethod
    def start(self, run_id: str, record: Record, emit: Emit, keep_leases: KeepLeases | None = None) -> str:
        """Get ready to evaluate the run's candidates; a line for the run's log saying with what."""

    @abstractmethod
    def add(
        self, items: Sequence[Pending], known: Mapping[str, Outcome], leases: Iterable[Lease] = ()
    ) -> None:
        """Evaluate these candidates; those in known (recorded before, by candidate id) are done; leases:
        those a session before this one handed out (an evaluator without leases ignores them)."""

    @abstractmethod
    def wait(self, timeout_s: float) -> bool:
        """Until every added candidate has an outcome (True) or about timeout_s has passed (False)."""

    @abstractmethod
    def poll(self) -> None:
        """Keep things going between waits (emit events, end leases, watch agents); AgentsLost if none is
        left to walk, OSError if outcomes cannot be recorded."""

    @abstractmethod
    def outcomes(self, candidate_ids: Iterable[str]) -> dict[str, Outcome]:
        """The outcomes of those of the candidates that have one."""

    @abstractmethod
    def stats(self) -> Stats:
        """This session's counts (accepted, re-dispatched, rejected, agents or workers alive, ...)."""

    def cores(self) -> int:
        """How many trials the evaluator's agents can walk at once now, each on a core of its own: what a
        run's trial_cpu_s is measured against (an agent walks one trial at a time)."""
        return self.stats().agents_alive

    @abstractmethod
    def finish(self) -> None:
        """The run is over: nothing more will be added."""

    @abstractmethod
    def close(self) -> None:
        """Stop (after a failed or partial start() too); what is still said is emitted first."""


class ZenohEvaluator(Evaluator):
    """Robot agents over Zenoh: the Dispatcher served on an open session, with local agents (may be none;
    stopped by close()). The session stays open for its owner to close."""

    def __init__(
        self,
        station: StationSession,
        agents: LocalAgents | None = None,
        *,
        lease_s: float = DEFAULT_LEASE_S,
        retry_after_s: float = 0.005,
    ) -> None:
        self.station, self.agents = station, agents
        self.lease_s, self.retry_after_s = float(lease_s), float(retry_after_s)
        self.dispatcher: Dispatcher | None = None
        self.link: StationLink | None = None
        self._emit: Emit = lambda kind, payload: None

    def start(self, run_id: str, record: Record, emit: Emit, keep_leases: KeepLeases | None = None) -> str:
        self._emit = emit
        self.dispatcher = Dispatcher(
            run_id,
            lambda one: record([one]),
            record_many=record,
            keep_leases=keep_leases,
            lease_s=self.lease_s,
            retry_after_s=self.retry_after_s,
        )
        self.link = self.station.serve(self.dispatcher)
        if self.agents is not None:
            self.agents.start()
        count = len(self.agents.ids) if self.agents is not None else 0
        return f"session started: {count} local agents, lease {self.lease_s} s"

    def _running(self) -> Dispatcher:
        if self.dispatcher is None:
            raise RuntimeError("the evaluator is not started")
        return self.dispatcher

    def add(
        self, items: Sequence[Pending], known: Mapping[str, Outcome], leases: Iterable[Lease] = ()
    ) -> None:
        self._running().add(items, known, leases)

    def wait(self, timeout_s: float) -> bool:
        return self._running().wait_recorded(timeout_s)

    def poll(self) -> None:
        self._pump(watch_agents=True)

    def _pump(self, watch_agents: bool) -> None:
        """End expired leases, emit queued events, and (watch_agents) look at the local agents; raises why
        the last write of outcomes failed (OSError: a full or read-only disk), which ends the run."""
        dispatcher = self._running()
        dispatcher.expire()
        for kind, payload in dispatcher.drain():
            self._emit(kind, payload)
        if dispatcher.write_error is not None:
            raise dispatcher.write_error
        if not watch_agents or self.agents is None:
            return
        for agent_id, code in self.agents.newly_exited():
            self._emit("log", f"local agent {agent_id} exited with code {code}")
        if self.agents.all_exited() and dispatcher.stats().agents_alive == 0:
            where = f"; see their logs in {self.agents.log_dir}"
            raise AgentsLost(f"every local agent exited{where}")

    def outcomes(self, candidate_ids: Iterable[str]) -> dict[str, Outcome]:
        return self._running().outcomes(candidate_ids)

    def stats(self) -> Stats:
        if self.dispatcher is None:
            return Stats(0, 0, 0, 0, 0, 0, 0)
        return self.dispatcher.stats()

    def cores(self) -> int:
        """This session's local agents that have not exited (from their start: starting up is their cost),
        sharing this machine's cores, plus every other agent alive (each on a core of its own)."""
        local = set(self.agents.running()) if self.agents is not None else set()
        others = self._running().alive() - set(self.agents.ids if self.agents is not None else ())
        return min(len(local), os.cpu_count() or 1) + len(others)

    def finish(self) -> None:
        self._running().finish()
        self._pump(watch_agents=True)

    def close(self) -> None:
        """Stop the local agents (they may still submit: the link stays open until they are gone), emit
        what they caused, close the link, then emit its last log lines (events: too late to publish)."""
        try:
            if self.agents is not None:
                self.agents.stop()
            if self.dispatcher is not None and self.link is not None:
                self._pump(watch_agents=False)
        finally:
            if self.link is not None:
                link, self.link = self.link, None
                link.close()
            if self.dispatcher is not None:
                for kind, line in self.dispatcher.drain():
                    if kind == "log":
                        self._emit("log", line)

    def publish(self, kind: str, message: object, agent_id: str | None = None) -> None:
        """Put a Candidate ("candidate", with the id of the agent it is leased to), Result ("result") or
        ErrorReport ("error") on the run's event key (while the link is open)."""
        if self.link is not None:
            self.link.publish(kind, message, agent_id)


class EventPublisher(Hooks):
    """Publishes every dispatched Candidate and recorded Result and ErrorReport on the run's Zenoh event
    keys (monitors)."""

    def __init__(self, evaluator: ZenohEvaluator) -> None:
        self.evaluator = evaluator

    def after_dispatch(self, candidate: Candidate, agent_id: str | None) -> None:
        self.evaluator.publish("candidate", candidate, agent_id)

    def after_result(self, result: Result) -> None:
        self.evaluator.publish("result", result)

    def after_error(self, report: ErrorReport) -> None:
        self.evaluator.publish("error", report)


class PoolEvaluator(Evaluator):
    """``evaluate`` (a top-level, picklable function for workers > 1) walks each candidate once: inline with
    workers=1, else in a pool of worker processes (spawned; each first walks ``warm_up`` if given, so that
    its world is built before the run's clock starts). Outcomes are recorded as they come in."""

    def __init__(
        self,
        evaluate: Evaluate,
        workers: int = 1,
        *,
        warm_up: Candidate | None = None,
        lease_s: float = DEFAULT_LEASE_S,
    ) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
        self.evaluate, self.workers, self.warm_up, self.lease_s = evaluate, workers, warm_up, float(lease_s)
        self._run_id = ""
        self._record: Record = lambda records: None
        self._emit: Emit = lambda kind, payload: None
        self._pool: ProcessPoolExecutor | None = None
        self._queued: list[Candidate] = []  # inline: not walked yet, in order
        self._running: dict[Future, Candidate] = {}
        self._records: dict[str, Outcome] = {}
        self._open = 0
        self.accepted = 0

    def start(self, run_id: str, record: Record, emit: Emit, keep_leases: KeepLeases | None = None) -> str:
        self._run_id, self._record, self._emit = run_id, record, emit
        if self.workers > 1:
            context = multiprocessing.get_context("spawn")
            warm = {} if self.warm_up is None else {"initializer": self.evaluate, "initargs": (self.warm_up,)}
            self._pool = ProcessPoolExecutor(self.workers, mp_context=context, **warm)
        return f"session started: {self.workers} in-process evaluators"

    def add(
        self, items: Sequence[Pending], known: Mapping[str, Outcome], leases: Iterable[Lease] = ()
    ) -> None:
        for item in items:
            if item.candidate_id in known:
                self._records[item.candidate_id] = known[item.candidate_id]
                continue
            candidate = item.candidate(self._run_id, 1, self.lease_s)
            self._open += 1
            self._emit("candidate", (candidate, None))
            if self._pool is None:
                self._queued.append(candidate)
            else:
                self._running[self._pool.submit(self.evaluate, candidate)] = candidate

    def wait(self, timeout_s: float) -> bool:
        if self._queued:  # inline: one walk per call, so that the loop's hooks see progress
            candidate = self._queued.pop(0)
            self._take([(candidate, self.evaluate(candidate))])
        elif self._running:
            done, _ = wait_futures(list(self._running), timeout_s, return_when=FIRST_COMPLETED)
            finished = [(self._running.pop(f), f) for f in list(self._running) if f in done]
            walked = [(candidate, future) for candidate, future in finished if future.exception() is None]
            self._take([(candidate, future.result()) for candidate, future in walked])  # recorded first
            failed = next((future for _, future in finished if future.exception() is not None), None)
            if failed is not None:  # a worker died or evaluate raised: the others' outcomes are kept
                raise failed.exception()
        return self._open == 0

    def _take(self, outcomes: list[tuple[Candidate, Result | ErrorReport]]) -> None:
        """Record outcomes (one write), then count and emit them; ValueError for one of another candidate."""
        records = []
        for candidate, outcome in outcomes:
            if (outcome.run_id, outcome.candidate_id) != (candidate.run_id, candidate.candidate_id):
                raise ValueError(
                    f"evaluate({candidate.candidate_id}) returned the outcome of "
                    f"{outcome.run_id}/{outcome.candidate_id}"
                )
            records.append(Outcome.of(candidate, outcome))
        if not records:
            return
        self._record(records)
        for (candidate, outcome), record in zip(outcomes, records, strict=True):
            self._records[candidate.candidate_id] = record
            self._open -= 1
            self.accepted += 1
            if isinstance(outcome, Result):
                self._emit("result", outcome)
            else:
                cid, agent = candidate.candidate_id, outcome.agent_id
                self._emit("log", f"{cid} failed on {agent}: {outcome.code}: {outcome.message}")
                self._emit("error", outcome)

    def poll(self) -> None:
        """Nothing to keep going: outcomes are taken in wait()."""

    def finish(self) -> None:
        """Nothing to tell: no agent is waiting for work."""

    def outcomes(self, candidate_ids: Iterable[str]) -> dict[str, Outcome]:
        return {cid: self._records[cid] for cid in candidate_ids if cid in self._records}

    def stats(self) -> Stats:
        queued, running = len(self._queued), len(self._running)
        return Stats(queued, running, self.accepted, 0, 0, self.workers, self._open)

    def cores(self) -> int:
        """The workers, sharing this machine's cores."""
        return min(self.workers, os.cpu_count() or 1)

    def close(self) -> None:
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.shutdown(wait=True, cancel_futures=True)
