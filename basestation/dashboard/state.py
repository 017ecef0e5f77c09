"""What the dashboard knows of one run: its directory as it stands and the outcomes that arrived since, as
plain JSON-ready data for the page. No network, no threads (the hub, basestation.dashboard.hub, locks).

A ``RunState`` reads a run directory incrementally (``sync``: only the bytes of results.jsonl and
events.log appended since the last read, summary.json when its modification time changed) and takes
outcomes from the network (``add``); the first outcome of a candidate wins, as in flow control, so an
outcome read from the file after it came over the network is not counted twice.

The final replay's walks (``basestation.replay``: ids ``replay-…``, of the last generation's number) are not
the search's: they are kept apart (``replay``), out of the points, the generations' rows, the best walk, the
best-so-far curve and the evaluations count, and the page shows them in a table of their own.
"""

from __future__ import annotations

import json
import os
import time
from collections import deque
from datetime import datetime
from pathlib import Path
from typing import Any

from basestation import replay
from basestation.outcomes import Outcome, generation_row
from basestation.run_config import run_space
from basestation.run_dir import (
    BEST_GAIT,
    CONFIG,
    EVENTS,
    FITNESS_PNG,
    GENERATIONS_CSV,
    RESULTS,
    SUMMARY,
    outcome_from_line,
)
from protocol import GaitSpace

LOG_LINES = 100  # recent events.log lines kept per run
LIVE_S = 60.0  # a run with no sign of life for this long and no final summary is "stopped"
FILES = (RESULTS, GENERATIONS_CSV, BEST_GAIT, SUMMARY, CONFIG, EVENTS, FITNESS_PNG)  # linked when present
VIDEO_SUFFIXES = (".mp4", ".webm")
COLUMNS = (  # what the page knows of each evaluation (a snapshot sends them as columns)
    "generation",
    "k",  # its place in its generation, in arrival order
    "kind",
    "speed_m_s",
    "true_speed_m_s",
    "cut_reason",
    "fell",
    "error_code",
    "candidate_id",
    "attempt",
    "agent_id",
    "params",  # in the gait space's order
)


def kind_of(outcome: Outcome) -> str:
    """How the page draws an outcome: "completed", "cut" (hopeless, time, course), "failed" (fell, lost,
    diverged) or "error" (an error report, no speed)."""
    if not outcome.is_result:
        return "error"
    if not outcome.is_walk:
        return "failed"
    return "completed" if outcome.completed else "cut"


class RunState:
    """One run: its directory (path None for a run seen only on the network) and what came over the
    network; ``sync`` before reading a directory's state."""

    def __init__(self, run_id: str, path: Path | None = None) -> None:
        self.run_id, self.path = run_id, path
        self.config: dict[str, Any] = {}
        self.space: GaitSpace | None = None
        self.outcomes: list[Outcome] = []  # the search's
        self.replay: list[dict[str, Any]] = []  # the final replay's walks, as the page's table rows
        self._replayed: set[str] = set()  # their candidate ids
        self._index: dict[str, tuple[int, int]] = {}  # candidate id -> (position, position in generation)
        self._per_generation: dict[int, list[Outcome]] = {}
        self._rows: dict[int, dict[str, Any]] = {}  # generation -> its curve row, until it gains an outcome
        self._columns: dict[str, list[Any]] = {name: [] for name in COLUMNS}
        self._column_lists = [self._columns[name] for name in COLUMNS]
        self._best: Outcome | None = None
        self.best_so_far: list[float | None] = []  # the best walk's speed after each outcome, m/s
        self._points_json = (-1, "")
        self.summary: dict[str, Any] | None = None
        self.log: deque[str] = deque(maxlen=LOG_LINES)
        self.last_seen = 0.0  # time.time() of the last sign of life (an event, a file that grew)
        self._offsets = {RESULTS: 0, EVENTS: 0}
        self._summary_mtime = 0.0
        self._told = (0, 0.0)  # events.log's size and summary.json's time at the last sync
        self.results_read = False  # results.jsonl read (else a finished run's row is its summary's)

    # ----- taking in

    def add(self, outcome: Outcome) -> bool:
        """Take an outcome (False if its candidate has one already); a replay walk goes to ``replay``."""
        if outcome.candidate_id in self._index or outcome.candidate_id in self._replayed:
            return False
        if replay.is_replay(outcome):
            self._replayed.add(outcome.candidate_id)
            self.replay.append(replay_row(outcome))
            return True
        generation = self._per_generation.setdefault(outcome.generation, [])
        self._index[outcome.candidate_id] = (len(self.outcomes), len(generation))
        self._rows.pop(outcome.generation, None)
        names = self.space.names if self.space is not None else tuple(outcome.params)
        params = outcome.params
        values = (
            outcome.generation,
            len(generation),
            kind_of(outcome),
            outcome.speed_m_s,
            outcome.true_speed_m_s,
            outcome.cut_reason,
            outcome.fell,
            outcome.error_code,
            outcome.candidate_id,
            outcome.attempt,
            outcome.agent_id,
            [params.get(name) for name in names],
        )
        for column, value in zip(self._column_lists, values, strict=True):
            column.append(value)
        self.outcomes.append(outcome)
        generation.append(outcome)
        if outcome.is_walk and (self._best is None or outcome.fitness > self._best.fitness):
            self._best = outcome  # as outcomes.best_walk: the first of the fittest
        self.best_so_far.append(None if self._best is None else self._best.speed_m_s)
        return True

    def sync(self, results: bool = True) -> tuple[list[Outcome], list[str], bool]:
        """Read what the directory gained since the last sync: (new outcomes, new log lines, whether the
        summary changed). With results False, a finished run whose results were never read is left
        unread (its row comes from its summary: a big run is listed without reading it). ValueError for a
        corrupt results file."""
        if self.path is None:
            return [], [], False
        if not self.config:
            self.config = json.loads((self.path / CONFIG).read_text())
            self.space = run_space(self.config) if self.config.get("gait_kind") else None
            if self.outcomes and self.space is not None:  # from the network before the directory: reorder
                names = self.space.names
                self._columns["params"][:] = [[o.params.get(n) for n in names] for o in self.outcomes]
        summary_changed = False
        mtime = self._mtime_of(SUMMARY)
        if mtime != self._summary_mtime:
            self._summary_mtime, summary_changed = mtime, True
            self.summary = json.loads((self.path / SUMMARY).read_text()) if mtime else None
        new: list[Outcome] = []
        if results or self.results_read or self.status != "finished":
            lines, end = self._appended(RESULTS)
            parsed = [self._outcome_line(line) for line in lines]  # ValueError before anything is taken
            self._offsets[RESULTS] += end
            self.results_read = True
            new = [o for o in parsed if self.add(o)]
        lines, end = self._appended(EVENTS)
        self._offsets[EVENTS] += end
        lines = [line.decode(errors="replace") for line in lines]
        self.log.extend(lines)
        if new or lines or summary_changed:
            self.last_seen = max(self.last_seen, self._mtime_of(RESULTS))
        self._told = self._signs()
        return new, lines, summary_changed

    def told(self) -> bool:
        """Whether the directory said something since the last sync: events.log grew (an error report, a
        rejection, an expired lease, an agent lost) or summary.json was rewritten (a generation ended)."""
        return self.path is not None and self._signs() != self._told

    def _signs(self) -> tuple[int, float]:
        try:
            size = (self.path / EVENTS).stat().st_size  # type: ignore[operator]
        except FileNotFoundError:
            size = 0
        return size, self._mtime_of(SUMMARY)

    def _appended(self, name: str) -> tuple[list[bytes], int]:
        """The whole lines appended to a file since the offset taken (a line still being written waits),
        and their length in bytes, to add to the offset once they are taken."""
        try:
            with open(self.path / name, "rb") as f:  # type: ignore[operator]  # path is set
                f.seek(self._offsets[name])
                data = f.read()
        except FileNotFoundError:
            return [], 0
        end = data.rfind(b"\n") + 1
        return data[:end].splitlines(), end

    def _outcome_line(self, line: bytes) -> Outcome:
        return outcome_from_line(json.loads(line), f"{self.path}/{RESULTS}")

    def _mtime_of(self, name: str) -> float:
        """A file's modification time, s (0 for none)."""
        try:
            return (self.path / name).stat().st_mtime_ns / 1e9  # type: ignore[operator]
        except FileNotFoundError:
            return 0.0

    # ----- giving out

    @property
    def status(self) -> str:
        """ "finished" (its summary says so), "running" (a sign of life within LIVE_S) or "stopped"."""
        if self.summary is not None and self.summary.get("finished"):
            return "finished"
        return "running" if time.time() - self.last_seen < LIVE_S else "stopped"

    def row(self, name: str) -> dict[str, Any]:
        """The runs table's row of this run (name: its directory's name, or its run id)."""
        best = None if self._best is None else self._best.speed_m_s
        summary = self.summary or {}  # written at generations' ends too: its wall time only once finished
        evaluations = len(self.outcomes)
        if not self.results_read and self.path is not None:  # a finished run not read yet
            evaluations, best = summary.get("evaluations", 0), summary.get("best_speed_m_s")
        trial = self.config.get("trial", {})
        return {
            "name": name,
            "run_id": self.run_id,
            "status": self.status,
            "robot": trial.get("robot"),
            "strategy": self.config.get("strategy"),
            "seed": self.config.get("seed"),
            "gait_kind": self.config.get("gait_kind"),
            "evaluations": evaluations,
            "best_speed_m_s": best,
            "wall_time_s": summary["wall_time_s"] if self.status == "finished" else self._recorded_span_s(),
            "created_at": self.config.get("created_at"),
        }

    def _recorded_span_s(self) -> float | None:
        """Seconds from the first to the last recorded outcome (a run without a summary yet)."""
        stamps = [o.recorded_at for o in (self.outcomes[:1] + self.outcomes[-1:]) if o.recorded_at]
        if len(stamps) < 2:
            return None
        first, last = (datetime.fromisoformat(s) for s in stamps)
        return round((last - first).total_seconds(), 3)

    def point(self, outcome: Outcome) -> dict[str, Any]:
        """One evaluation for the page (COLUMNS and "i", its place in the run): where it goes on the curve
        and what hovering it tells."""
        i = self._index[outcome.candidate_id][0]
        return {"i": i, **{name: values[i] for name, values in self._columns.items()}}

    def generation(self, generation: int) -> dict[str, Any]:
        """The curve's row of a generation: best walk and mean speed over its own evaluations (m/s)."""
        row = self._rows.get(generation)
        if row is None:
            outcomes = self._per_generation[generation]
            row = self._rows[generation] = generation_row(generation, outcomes, len(outcomes))
        return row

    def best_is(self, outcome: Outcome) -> bool:
        """Whether the outcome is the best walk so far."""
        return self._best is outcome

    def best(self) -> dict[str, Any] | None:
        """The best walk so far with its parameters, units and bounds (None before any walk)."""
        best = self._best
        if best is None:
            return None
        if self.space is not None:
            parameters = [
                {"name": p.name, "unit": p.unit, "low": p.low, "high": p.high, "default": p.default}
                for p in self.space.parameters
            ]
        else:
            parameters = [{"name": name} for name in best.params]
        for parameter in parameters:
            parameter["value"] = best.params.get(parameter["name"])
        return {
            "candidate_id": best.candidate_id,
            "speed_m_s": best.speed_m_s,
            "true_speed_m_s": best.true_speed_m_s,
            "parameters": parameters,
        }

    def files(self) -> list[str]:
        """The run's files the page links to, those present (videos included)."""
        if self.path is None:
            return []
        present = [name for name in FILES if (self.path / name).is_file()]
        videos = sorted(p.name for p in self.path.iterdir() if p.suffix in VIDEO_SUFFIXES and p.is_file())
        return present + videos

    def points_json(self) -> str:
        """The snapshot's evaluations, as columns (COLUMNS and their "count"), in JSON: kept until the run
        gains one (a big finished run is encoded once, however many pages open it)."""
        if self._points_json[0] != len(self.outcomes):
            text = json.dumps({"count": len(self.outcomes), **self._columns}, allow_nan=False)
            self._points_json = (len(self.outcomes), text)
        return self._points_json[1]

    def snapshot(self, name: str) -> dict[str, Any]:
        """Everything the run's page shows, but its evaluations (points_json) and the live agents (the
        hub adds them)."""
        if self.space is not None:
            names = list(self.space.names)
        else:  # a run seen only on the network: its candidates' own order
            names = list(self.outcomes[0].params) if self.outcomes else []
        options = self.config.get("strategy_options", {})
        return {
            "run": self.row(name),
            "config": {
                "fitness": self.config.get("trial", {}).get("fitness"),
                "generations": self.config.get("generations"),
                "evaluations": self.config.get("evaluations"),
                "population": options.get("population") or options.get("t"),
            },
            "param_names": names,
            "generations": [self.generation(g) for g in sorted(self._per_generation)],
            "best": self.best(),
            "replay": self.replay,
            "summary": self.summary if self.status == "finished" else None,
            "files": self.files(),
            "log": list(self.log),
        }


def replay_row(outcome: Outcome) -> dict[str, Any]:
    """A replay walk as the page's replay table shows it (speeds in m/s)."""
    return {
        "candidate_id": outcome.candidate_id,
        "agent_id": outcome.agent_id,
        "kind": kind_of(outcome),
        "cut_reason": outcome.cut_reason,
        "speed_m_s": outcome.speed_m_s,
        "true_speed_m_s": outcome.true_speed_m_s,
    }


def is_run_dir(path: Path) -> bool:
    return path.is_dir() and (path / CONFIG).is_file()


def run_dirs(runs_dir: Path) -> list[Path]:
    """The run directories directly under runs_dir, newest first (by config.json's modification time)."""
    try:
        entries = [p for p in runs_dir.iterdir() if is_run_dir(p)]
    except FileNotFoundError:
        return []
    return sorted(entries, key=lambda p: os.stat(p / CONFIG).st_mtime, reverse=True)
