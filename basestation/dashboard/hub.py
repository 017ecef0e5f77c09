"""The dashboard's live model: every run it knows (run directories under RUNS_DIR, runs seen on the network),
the agents alive on the network, and the pages watching, each fed a stream of messages.

The network side (basestation.dashboard.monitor) calls ``candidate``, ``result``, ``error``,
``agent_up``, ``agent_down`` and ``announce`` from Zenoh's threads; the web side calls ``runs``,
``watch``/``unwatch`` and ``compare``; a ticker calls ``tick`` about twice a second. All under one lock,
each call short. A page that watches a run first gets a "snapshot" message, then an "outcome" message
per new evaluation (within milliseconds of the event) and a "state" message (agents, recent events,
summary) when those changed, at most once a tick.

What comes over the network is the live part: results (the curve), dispatches (who holds what,
re-dispatches) and the agents' liveliness. What only the run directory says (error reports until the base
station publishes them, rejections and lost leases in events.log, the final summary) is read by ``tick``
for watched runs: only what was appended, and the results file only when the log or the summary changed
or a result arrived for a candidate the dashboard did not see dispatched.
"""

from __future__ import annotations

import json
import queue
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from basestation import replay
from basestation.dashboard.state import RunState, run_dirs
from basestation.outcomes import Outcome
from protocol import Announce, Candidate, ErrorReport, Result

RATE_WINDOW_S = 30.0  # an agent's evaluations per second are counted over this window
NOTES = 50  # live notes (re-dispatches, error reports, agents) kept per run
QUEUE_MESSAGES = 10_000  # a page that falls this far behind is dropped (it reconnects and gets a snapshot)


@dataclass
class Agent:
    """An agent alive on the network: since when, what it said of itself, what it holds (candidate id ->
    (run id, since)), and per run the times of its recent results."""

    agent_id: str
    since: float
    host: str = ""
    pid: int = 0
    last_seen: float = 0.0
    holds: dict[str, tuple[str, float]] = field(default_factory=dict)
    results: dict[str, deque[float]] = field(default_factory=dict)
    evaluations: dict[str, int] = field(default_factory=dict)

    def row(self, run_id: str, now: float) -> dict[str, Any]:
        times = self.results.get(run_id, deque())
        window = min(RATE_WINDOW_S, now - self.since)
        recent = sum(1 for t in times if now - t <= RATE_WINDOW_S)
        return {
            "agent_id": self.agent_id,
            "host": self.host,
            "pid": self.pid,
            "alive_s": round(now - self.since, 1),
            "holds": [
                {"candidate_id": cid, "for_s": round(now - since, 1)}
                for cid, (run, since) in self.holds.items()
                if run == run_id
            ],
            "evaluations": self.evaluations.get(run_id, 0),
            "evaluations_per_s": round(recent / window, 2) if window > 0 else 0.0,
            "last_seen_s": round(now - max(self.last_seen, self.since), 1),
        }


class Page:
    """One watching page: its messages (JSON text of {"type": ..., ...}), None to end its stream."""

    def __init__(self, run_id: str) -> None:
        self.run_id = run_id
        self.messages: queue.Queue[str | None] = queue.Queue()

    def send(self, kind: str, body: dict[str, Any], encoded: dict[str, str] | None = None) -> bool:
        """Queue a message of body's fields and those of encoded (already JSON text); False, and nothing
        queued, if QUEUE_MESSAGES wait already."""
        if self.messages.qsize() >= QUEUE_MESSAGES:
            return False
        text = json.dumps({"type": kind, **body}, allow_nan=False)
        for name, value in (encoded or {}).items():
            text = f"{text[:-1]}, {json.dumps(name)}: {value}}}"
        self.messages.put(text)
        return True


class Hub:
    """Runs, agents and watching pages (thread-safe)."""

    def __init__(self, runs_dir: Path | None) -> None:
        self.runs_dir = runs_dir
        self._lock = threading.Lock()
        self._runs: dict[str, RunState] = {}
        self._pending: dict[tuple[str, str], Candidate] = {}  # dispatched, no outcome seen yet
        self._agents: dict[str, Agent] = {}
        self._announced: dict[str, Announce] = {}
        self._notes: dict[str, deque[dict[str, Any]]] = {}
        self._pages: list[Page] = []
        self._dirty: set[str] = set()  # runs whose "state" changed since the last tick
        self._unsynced: set[str] = set()  # runs whose results file has outcomes the network did not bring

    # ----- runs

    def _scan(self) -> None:
        """Know every run directory under runs_dir (lock held)."""
        if self.runs_dir is None:
            return
        known = {state.path for state in self._runs.values()}
        for path in run_dirs(self.runs_dir):
            if path not in known:
                try:
                    run_id = json.loads((path / "config.json").read_text())["run_id"]
                except (ValueError, KeyError, OSError):
                    continue
                if run_id not in self._runs or self._runs[run_id].path is None:
                    state = self._runs.pop(run_id, None) or RunState(run_id)
                    state.path = path
                    self._runs[run_id] = state

    def _state(self, run_id: str) -> RunState:
        """The state of a run, made for a run only seen on the network (lock held)."""
        state = self._runs.get(run_id)
        if state is None:
            self._scan()
            state = self._runs.setdefault(run_id, RunState(run_id))
        return state

    def runs(self) -> list[dict[str, Any]]:
        """The runs table: every run directory and network-only run, newest first."""
        with self._lock:
            self._scan()
            rows = []
            for run_id, state in self._runs.items():
                try:
                    state.sync(results=False)
                except (ValueError, OSError):  # a run directory being created, or corrupt: not listed
                    continue
                rows.append(state.row(run_id))
        return sorted(rows, key=lambda r: r["created_at"] or "~", reverse=True)

    def preload(self) -> None:
        """Read every run directory now, newest first, one at a time (the lock is let go between runs),
        so that a big run's page opens without waiting for its directory to be read."""
        if self.runs_dir is None:
            return
        with self._lock:
            self._scan()
            by_path = {state.path: state for state in self._runs.values()}
        for state in [by_path[path] for path in run_dirs(self.runs_dir) if path in by_path]:
            with self._lock:
                try:
                    state.sync()
                except (ValueError, OSError):
                    continue

    def compare(self, run_ids: list[str]) -> list[dict[str, Any]]:
        """Per run, the best walk's speed after each evaluation (m/s; None before the first walk)."""
        curves = []
        with self._lock:
            self._scan()
            for run_id in run_ids:
                state = self._runs.get(run_id)
                if state is None:
                    continue
                try:
                    state.sync()
                except (ValueError, OSError):  # unreadable: left out, as from the runs table
                    continue
                curves.append({"run": state.row(run_id), "best_m_s": state.best_so_far})
        return curves

    def run_file(self, run_id: str, name: str) -> Path | None:
        """The path of one of the run's files the page links to (None: no such run or file)."""
        with self._lock:
            self._scan()
            state = self._runs.get(run_id)
            if state is None or state.path is None or name not in state.files():
                return None
            return state.path / name

    # ----- pages

    def watch(self, run_id: str) -> Page | None:
        """A page watching the run (None: no such run, or its directory cannot be read), its first message
        the snapshot."""
        with self._lock:
            self._scan()
            state = self._runs.get(run_id)
            if state is None:
                return None
            try:
                state.sync()
            except (ValueError, OSError):
                return None
            page = Page(run_id)
            page.send(
                "snapshot", {**state.snapshot(run_id), **self._live(run_id)}, {"points": state.points_json()}
            )
            self._pages.append(page)
            return page

    def unwatch(self, page: Page) -> None:
        with self._lock:
            if page in self._pages:
                self._pages.remove(page)

    def close(self) -> None:
        """End every page's stream."""
        with self._lock:
            for page in self._pages:
                page.messages.put(None)
            self._pages.clear()

    def _live(self, run_id: str) -> dict[str, Any]:
        now = time.monotonic()
        agents = [a.row(run_id, now) for a in sorted(self._agents.values(), key=lambda a: a.agent_id)]
        return {"agents": agents, "notes": list(self._notes.get(run_id, ()))}

    def _send(self, run_id: str, kind: str, body: dict[str, Any]) -> None:
        for page in [p for p in self._pages if p.run_id == run_id]:
            if not page.send(kind, body):  # too far behind: end its stream, it comes back for a snapshot
                self._pages.remove(page)
                page.messages.put(None)

    def tick(self) -> None:
        """Read what watched runs' directories gained; send "state" to pages whose run changed."""
        with self._lock:
            watched = {page.run_id for page in self._pages}
            for run_id in watched:
                state = self._runs[run_id]
                if run_id not in self._unsynced and not state.told():
                    continue
                try:
                    new, lines, summary_changed = state.sync()
                except (ValueError, OSError):
                    continue
                self._unsynced.discard(run_id)
                for outcome in new:
                    self._took(run_id, state, outcome)
                if lines or summary_changed:
                    self._dirty.add(run_id)
            for run_id in self._dirty & watched:
                state = self._runs[run_id]
                snapshot = state.snapshot(run_id)
                body = {key: snapshot[key] for key in ("run", "summary", "files", "log", "best", "replay")}
                self._send(run_id, "state", {**body, **self._live(run_id)})
            self._dirty.clear()

    def _release(self, run_id: str, candidate_id: str) -> Candidate | None:
        """A candidate has its outcome: no agent holds it any more; its dispatch, if seen (lock held)."""
        for agent in self._agents.values():
            agent.holds.pop(candidate_id, None)
        return self._pending.pop((run_id, candidate_id), None)

    def _took(self, run_id: str, state: RunState, outcome: Outcome) -> None:
        """Tell the pages of a new outcome (added to state) and end its hold (lock held); a replay walk is
        no point of the curve: it reaches the pages with the next "state" message's replay table."""
        self._release(run_id, outcome.candidate_id)
        if replay.is_replay(outcome):
            self._dirty.add(run_id)
            return
        body = {
            "point": state.point(outcome),
            "generation": state.generation(outcome.generation),
            "run": state.row(run_id),
        }
        if state.best_is(outcome):  # the best gait only when it changed
            body["best"] = state.best()
        self._send(run_id, "outcome", body)
        self._dirty.add(run_id)

    # ----- the network's side

    def candidate(self, candidate: Candidate, agent_id: str | None) -> None:
        """A candidate was dispatched (to agent_id, if the event said)."""
        now = time.monotonic()
        with self._lock:
            run_id = candidate.run_id
            state = self._state(run_id)
            state.last_seen = time.time()
            self._pending[(run_id, candidate.candidate_id)] = candidate
            for agent in self._agents.values():
                agent.holds.pop(candidate.candidate_id, None)
            agent = self._agents.get(agent_id) if agent_id else None
            if agent is not None:
                agent.holds[candidate.candidate_id] = (run_id, now)
                agent.last_seen = now
            if candidate.attempt > 1:
                to = f" to {agent_id}" if agent_id else ""
                attempt = candidate.attempt
                self._note(run_id, f"{candidate.candidate_id} re-dispatched{to} (attempt {attempt})")
            self._dirty.add(run_id)

    def result(self, result: Result) -> None:
        """An accepted Result: a point on the curve at once if its candidate was seen dispatched."""
        now = time.monotonic()
        with self._lock:
            run_id = result.run_id
            state = self._state(run_id)
            state.last_seen = time.time()
            agent = self._agents.get(result.agent_id)
            if agent is not None:
                agent.last_seen = now
                agent.results.setdefault(run_id, deque(maxlen=1000)).append(now)
                agent.evaluations[run_id] = agent.evaluations.get(run_id, 0) + 1
            candidate = self._release(run_id, result.candidate_id)
            if candidate is None:  # dispatched before the dashboard started: the run directory has it
                self._unsynced.add(run_id)
                self._dirty.add(run_id)
                return
            outcome = Outcome.of(candidate, result, attempt=result.attempt)
            if state.add(outcome):  # else read from the run directory already
                self._took(run_id, state, outcome)
            self._dirty.add(run_id)

    def error(self, report: ErrorReport) -> None:
        """An accepted ErrorReport, where the base station publishes them: a note (its outcome, if it is
        one, comes from the run directory)."""
        with self._lock:
            what = f"{report.code}: {report.message}"
            self._note(report.run_id, f"{report.agent_id} reported {report.candidate_id}: {what}")
            self._unsynced.add(report.run_id)
            self._dirty.add(report.run_id)

    def agent_up(self, agent_id: str) -> None:
        with self._lock:
            if agent_id not in self._agents:
                agent = self._agents[agent_id] = Agent(agent_id, time.monotonic())
                announce = self._announced.get(agent_id)
                if announce is not None:
                    agent.host, agent.pid = announce.host, announce.pid
            self._dirty.update(page.run_id for page in self._pages)

    def agent_down(self, agent_id: str) -> None:
        with self._lock:
            agent = self._agents.pop(agent_id, None)
            if agent is not None:
                for run_id in {run for run, _ in agent.holds.values()}:
                    self._note(run_id, f"agent {agent_id} is gone, holding {', '.join(agent.holds)}")
            self._dirty.update(page.run_id for page in self._pages)

    def announce(self, announce: Announce) -> None:
        with self._lock:
            self._announced[announce.agent_id] = announce
            agent = self._agents.get(announce.agent_id)
            if agent is not None:
                agent.host, agent.pid = announce.host, announce.pid
                self._dirty.update(page.run_id for page in self._pages)

    def _note(self, run_id: str, text: str) -> None:
        stamp = time.strftime("%H:%M:%S")
        self._notes.setdefault(run_id, deque(maxlen=NOTES)).append({"at": stamp, "text": text})
        self._dirty.add(run_id)
