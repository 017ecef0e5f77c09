"""One evolution run on disk: its configuration, durable results, checkpoint, log, summary and plots.

Layout of a run directory:

- config.json: the run's configuration, written once at creation;
- results.jsonl: one line per evaluated candidate, its Outcome (basestation.outcomes), appended and
  fsynced before the base station acknowledges the agent, so an acknowledged result survives a crash
  (several results that arrive together share one write and one fsync: group commit); a torn last line
  (crash mid-write, never acknowledged) is ignored by readers and cut off by the next writer. Each line is
  a JSON object (this module writes and reads it: ``outcome_line``, ``outcome_from_line``):
  ``candidate_id``, ``generation``, ``attempt``, ``agent_id`` (who walked it), ``gait_kind``, ``params``
  (SI units), ``seed`` (the trial's), ``must_beat_m_s`` (null: no hopeless cut), ``recorded_at`` (UTC ISO
  time), ``outcome`` ("result" or "error"), then for a result ``speed_m_s``, ``true_speed_m_s`` (m/s),
  ``fell``, ``cut_reason`` (null: it walked the whole course), ``duration_s``, ``wall_s`` and ``cpu_s``
  (s), for an error ``error_code`` and ``error_message``. Lines of older runs that lack ``must_beat_m_s``,
  ``recorded_at`` or ``cpu_s`` read as null. Every line is checked on reading (ValueError naming the file,
  the line, the field and the problem: a NaN speed, a candidate recorded twice); a last line that is a
  whole record without its newline is a record (repair_results() restores the newline);
- checkpoint.json: replaced atomically; the flow control stores the strategy state taken right after ask()
  and the ids of that generation's candidates, so a resume re-dispatches only those without a result;
- events.log: plain text, one timestamped line per event (rejected messages, lost agents, repairs);
- leases.jsonl: one line per dispatch, a flow_control.Lease (``candidate_id``, ``attempt``, ``agent_id``,
  ``deadline_unix``, ``secret_sha256``: the digest of the lease's secret, never the secret), written
  before the agent gets the lease but not fsynced (a killed base station loses none; one lost by a
  system crash only means its candidate is walked again), so that a resumed run accepts outcomes walked
  under the leases of the session before;
- run.lock: the advisory lock (flock) of the one base station writing the run, with its pid and host.
- summary.json, generations.csv, fitness.png: written at the end, or by a report;
- best_gait.json: the best walk's gait and the trial it was measured on, a protocol.GaitFile, so that
  ``robot-agent trial --gait best_gait.json`` walks exactly what the run measured.

Whole-file writes go to a temporary file that is fsynced and renamed over the target, then the directory is
fsynced, so a reader sees the old file or the new one, never half of one.
"""

from __future__ import annotations

import csv
import fcntl
import importlib
import io
import json
import math
import os
import re
import socket
import tempfile
import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from rich.table import Table

from basestation.flow_control import Lease
from basestation.outcomes import Outcome
from protocol import ErrorReport, GaitFile, GaitSpace, ProtocolError, Result, TrialSettings, check_id

CONFIG, RESULTS, CHECKPOINT, EVENTS = "config.json", "results.jsonl", "checkpoint.json", "events.log"
LEASES = "leases.jsonl"
_SHA256_HEX = re.compile(r"[0-9a-f]{64}")
LOCK = "run.lock"
SUMMARY, BEST_GAIT, GENERATIONS_CSV, FITNESS_PNG = (
    "summary.json",
    "best_gait.json",
    "generations.csv",
    "fitness.png",
)
GENERATION_COLUMNS = ("generation", "best_speed_m_s", "mean_speed_m_s", "worst_speed_m_s", "evaluations")


LINE_KEYS = ("candidate_id", "generation", "attempt", "agent_id", "gait_kind", "params", "seed")
RESULT_KEYS = ("speed_m_s", "true_speed_m_s", "fell", "cut_reason", "duration_s", "wall_s")
OPTIONAL_RESULT_KEYS = ("cpu_s",)  # written for every result; older runs' lines lack them
ERROR_KEYS = ("error_code", "error_message")


class RunLocked(ValueError):
    """Another process writes this run directory (it holds run.lock)."""


class RunExists(ValueError):
    """A new run directory's path is taken (by an earlier run, or one created at the same moment)."""


@dataclass(frozen=True)
class Results:
    """The outcomes of results.jsonl in file order, the torn last line that was ignored (None if the file
    was whole), and whether the last record lacks its newline."""

    records: list[Outcome]
    torn_line: str | None
    unterminated: bool = False


def outcome_line(outcome: Outcome) -> dict[str, Any]:
    """An outcome's results.jsonl line, as a JSON object (see the module docstring)."""
    line = {name: getattr(outcome, name) for name in LINE_KEYS}
    line["params"] = dict(outcome.params)
    line.update(must_beat_m_s=outcome.must_beat_m_s, recorded_at=outcome.recorded_at, outcome=outcome.kind)
    for name in (*RESULT_KEYS, *OPTIONAL_RESULT_KEYS) if outcome.is_result else ERROR_KEYS:
        line[name] = getattr(outcome, name)
    return line


def outcome_from_line(line: Mapping[str, Any], where: str) -> Outcome:
    """The Outcome of a results.jsonl line (older runs' too); ValueError naming where if it is none."""
    kind = line.get("outcome")
    if kind not in ("result", "error"):
        raise ValueError(f"{where} is not an outcome: its 'outcome' is {kind!r}, not 'result' or 'error'")
    needed = (*LINE_KEYS, *(RESULT_KEYS if kind == "result" else ERROR_KEYS))
    missing = [name for name in needed if name not in line]
    if missing:
        raise ValueError(f"{where} is not an outcome: it lacks {', '.join(missing)}")
    values = {name: line[name] for name in needed}
    if kind == "result":
        values.update((name, line.get(name)) for name in OPTIONAL_RESULT_KEYS)
    _check_line(values, line, where)
    return Outcome(
        **values,
        must_beat_m_s=line.get("must_beat_m_s"),
        recorded_at=line.get("recorded_at"),
        kind=kind,
    )


def _check_line(values: Mapping[str, Any], line: Mapping[str, Any], where: str) -> None:
    """ValueError naming where and the field unless the line's values are those of a valid outcome: the
    protocol's own checks of a Result or ErrorReport (finite speeds in bounds, ...) and the candidate's."""
    try:
        common = {k: values[k] for k in ("candidate_id", "agent_id")}
        if "error_code" in values:
            ErrorReport("r", code=values["error_code"], message=values["error_message"], **common)
        else:
            measured = {k: values[k] for k in RESULT_KEYS}
            measured.update((k, values[k]) for k in OPTIONAL_RESULT_KEYS if values.get(k) is not None)
            Result("r", attempt=values["attempt"], **common, **measured)
        for name, low in (("generation", 0), ("attempt", 1), ("seed", 0)):
            value = values[name]
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ProtocolError(f"{name} must be an integer >= {low}, got {value!r}")
        check_id("gait_kind", values["gait_kind"])
        params = values["params"]
        if not isinstance(params, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in params.values()
        ):
            raise ProtocolError(f"params must be a map of names to finite numbers, got {params!r:.80}")
        beat = line.get("must_beat_m_s")
        if beat is not None and (
            isinstance(beat, bool) or not (isinstance(beat, int | float) and -10 <= beat <= 10)
        ):
            raise ProtocolError(f"must_beat_m_s must be null or a speed in [-10, 10] m/s, got {beat!r}")
    except ProtocolError as exc:
        problem = re.sub(r"^(Result|ErrorReport)\.", "", str(exc))
        raise ValueError(f"{where} is not a valid outcome: {problem}") from None


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomic(path: Path, data: bytes) -> None:
    """Replace path by data: temp file in the same directory, fsync, rename, fsync the directory."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def _json_bytes(obj: object, what: str, indent: int | None = 2) -> bytes:
    """Strict JSON (no NaN or infinity), or ValueError naming what was being written."""
    try:
        text = json.dumps(obj, indent=indent, allow_nan=False, separators=None if indent else (",", ":"))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} is not JSON-serialisable: {exc}") from None
    return text.encode()


def _read_bytes(path: Path) -> bytes:
    """A file's bytes, or ValueError naming it (a directory, no permission, a disk error)."""
    try:
        return path.read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read {path}: {exc.strerror or exc}") from None


def _read_json(path: Path, what: type = dict) -> Any:
    """A JSON file's value, which must be a what (a JSON object by default); ValueError naming the file."""
    try:
        value = json.loads(_read_bytes(path))
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and bad UTF-8 are ValueErrors
        raise ValueError(f"{path} is not valid JSON: {exc}") from None
    if not isinstance(value, what):
        raise ValueError(f"{path} must hold a JSON object, got {type(value).__name__} {str(value)[:60]}")
    return value


def _line_object(line: bytes, where: str) -> dict:
    """The JSON object of one line of a .jsonl file, or ValueError naming where (file and line)."""
    try:
        value = json.loads(line)
    except (ValueError, RecursionError) as exc:
        raise ValueError(f"{where} is corrupt: {exc}") from None
    if not isinstance(value, dict):
        raise ValueError(f"{where} is not a JSON object: {line[:80]!r}")
    return value


def _record(line: bytes, path: Path, number: int) -> Outcome:
    """The outcome of one line of results.jsonl, or ValueError naming the file, the line and the field."""
    where = f"{path} line {number}"
    return outcome_from_line(_line_object(line, where), where)


def _lease(line: bytes, where: str) -> Lease:
    """The Lease of one line of leases.jsonl, or ValueError naming where and the field."""
    values = _line_object(line, where)

    def field(name: str, ok: bool, what: str) -> None:
        if not ok:
            raise ValueError(f"{where}: {name!r} must be {what}, got {values.get(name)!r:.80}")

    cid, attempt, agent = values.get("candidate_id"), values.get("attempt"), values.get("agent_id")
    deadline, digest = values.get("deadline_unix"), values.get("secret_sha256")
    field("candidate_id", isinstance(cid, str) and bool(cid), "a candidate id")
    field(
        "attempt",
        isinstance(attempt, int) and not isinstance(attempt, bool) and attempt >= 1,
        "an integer >= 1",
    )
    try:
        check_id("agent id", agent)
    except (ProtocolError, TypeError):
        field("agent_id", False, "an agent id")
    number = isinstance(deadline, int | float) and not isinstance(deadline, bool)
    field("deadline_unix", number and math.isfinite(deadline), "a finite number of seconds")
    field(
        "secret_sha256",
        isinstance(digest, str) and _SHA256_HEX.fullmatch(digest) is not None,
        "64 hex digits",
    )
    return Lease(cid, attempt, agent, float(deadline), digest)


def _parse_results(raw: bytes, path: Path) -> tuple[Results, int]:
    """The records, and the byte length before a torn tail (the text after the last newline).

    Every line the writer finished ends with a newline; a tail without one is a write cut short by a crash
    and not a record, unless it is a whole valid record (only its newline was lost: it may have been
    acknowledged, so it is kept). A finished line that is not an outcome, or a candidate recorded twice
    (two writers), is corruption.
    """
    *lines, tail = raw.split(b"\n")
    records, lines_of = [], {}
    for number, line in enumerate(lines, start=1):
        record = _record(line, path, number)
        if record.candidate_id in lines_of:
            raise ValueError(
                f"{path} records {record.candidate_id} twice (lines {lines_of[record.candidate_id]} and "
                f"{number}): two base stations wrote this run; keep one of the lines, then resume"
            )
        lines_of[record.candidate_id] = number
        records.append(record)
    if tail:
        try:
            last = _record(tail, path, len(lines) + 1)
        except ValueError:
            return Results(records, tail.decode(errors="replace")), len(raw) - len(tail)
        if last.candidate_id not in lines_of:
            return Results([*records, last], None, unterminated=True), len(raw)
    return Results(records, None), len(raw) - len(tail)


class RunDir:
    """A run directory; make one with RunDir.create(path, config) or RunDir.open(path)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._tail_checked = False
        self._lock_fd: int | None = None
        self._leases_file: io.FileIO | None = None  # append_leases's, open from its first call

    @classmethod
    def create(cls, path: str | os.PathLike[str], config: Mapping[str, Any]) -> RunDir:
        """A new run directory with its config.json, locked (lock()); refuses any existing path but an
        empty directory, also when another process creates the same one at the same time."""
        path = Path(path)
        cls.check_new(path)
        data = _json_bytes(dict(config), "run config")
        path.mkdir(parents=True, exist_ok=True)
        run = cls(path)
        try:
            run.lock()
        except RunLocked:
            raise RunExists(f"run directory {path} is being created by another process") from None
        fd, tmp = tempfile.mkstemp(dir=path, prefix=f".{CONFIG}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.link(tmp, path / CONFIG)  # fails if another process created it first: never overwritten
        except FileExistsError:
            run.unlock()
            raise RunExists(f"run directory {path} was just created by another process") from None
        finally:
            Path(tmp).unlink(missing_ok=True)
        _fsync_dir(path)
        run._append_line(RESULTS, b"")
        return run

    def lock(self) -> None:
        """Take the run's advisory lock (run.lock) for this process's life, or until unlock(): one writer per
        run directory. RunLocked naming the holder's pid and host if another process holds it."""
        fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 200).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise RunLocked(f"run directory {self.path} is in use by {holder}; stop it first") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on host {socket.gethostname()}\n".encode())
        self._lock_fd = fd

    def unlock(self) -> None:
        """Release the lock (if held), and close the file of append_leases (if open)."""
        if self._leases_file is not None:
            self._leases_file, leases_file = None, self._leases_file
            leases_file.close()
        if self._lock_fd is not None:
            fd, self._lock_fd = self._lock_fd, None
            os.close(fd)

    @staticmethod
    def check_new(path: str | os.PathLike[str]) -> None:
        """ValueError unless a new run directory can be made at path (nothing there, or an empty
        directory)."""
        path = Path(path)
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            raise RunExists(
                f"run directory {path} already exists and is not empty; choose a new path or resume that run"
            )

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> RunDir:
        """An existing run directory (to resume or report on), or ValueError saying why it is not one."""
        path = Path(path)
        if not path.is_dir():
            raise ValueError(f"no run directory at {path}")
        if not (path / CONFIG).is_file():
            raise ValueError(f"{path} is not a run directory: it has no {CONFIG}")
        return cls(path)

    @property
    def config(self) -> dict[str, Any]:
        """config.json's object (ValueError naming the file if it is none; run_config checks the fields)."""
        return _read_json(self.path / CONFIG)

    def _append_line(self, name: str, data: bytes) -> None:
        """Append bytes to a file in the run directory and fsync it (and the directory if it was created)."""
        target = self.path / name
        created = not target.exists()
        with open(target, "ab") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        if created:
            _fsync_dir(self.path)

    def append_result(self, outcome: Outcome) -> None:
        """Append one outcome as a line; returns only once it is on disk (fsync)."""
        self.append_results([outcome])

    def append_results(self, outcomes: Iterable[Outcome]) -> None:
        """Append outcomes as lines in one write and one fsync; returns only once all are on disk.

        ValueError (nothing written) if one is not a JSON-serialisable Outcome; OSError if the disk fails,
        after cutting the file back to where it was, so that no failed (never acknowledged) result is left
        to be recorded twice when it is submitted again.
        """
        lines = []
        for outcome in outcomes:
            if not isinstance(outcome, Outcome):
                raise ValueError(f"a result must be an Outcome, got {type(outcome).__name__}")
            lines.append(_json_bytes(outcome_line(outcome), "outcome", indent=None) + b"\n")
        if not self._tail_checked:
            self.repair_results()
        with open(self.path / RESULTS, "ab", buffering=0) as f:
            start = f.tell()
            try:
                data = memoryview(b"".join(lines))
                while data:
                    data = data[f.write(data) :]
                os.fsync(f.fileno())
            except OSError:
                f.truncate(start)
                raise

    def repair_results(self) -> list[str]:
        """Before appending: restore a whole last record's lost newline, or cut a torn last line (a crash
        mid-write); each repair is logged and returned as a line for the operator."""
        target, repairs = self.path / RESULTS, []
        if target.exists():
            raw = _read_bytes(target)
            read, whole = _parse_results(raw, target)
            if read.unterminated:
                self._append_line(RESULTS, b"\n")
                repairs.append(f"restored the lost newline of the last record in {target} (kept)")
            elif read.torn_line is not None:
                with open(target, "r+b") as f:
                    f.truncate(whole)
                    os.fsync(f.fileno())
                torn = read.torn_line[:200]
                repairs.append(f"cut the torn last line of {target} ({len(raw) - whole} bytes): {torn!r}")
        for line in repairs:
            self.log(line)
        self._tail_checked = True
        return repairs

    def drop_last_results(self, count: int) -> None:
        """Cut the last count records from results.jsonl (a generation's error reports when the run stops
        because every trial failed: no outcome of the candidates, to be walked again on resume)."""
        target = self.path / RESULTS
        raw = _read_bytes(target)
        lines = raw.split(b"\n")[:-1]
        if count > len(lines):
            raise ValueError(f"{target} has {len(lines)} records, cannot drop {count}")
        keep = sum(len(line) + 1 for line in lines[: len(lines) - count])
        with open(target, "r+b") as f:
            f.truncate(keep)
            os.fsync(f.fileno())

    def results(self) -> Results:
        """All recorded results in order; a torn last line is ignored and returned as Results.torn_line.
        ValueError naming the file, the line and the problem for a damaged one."""
        target = self.path / RESULTS
        if not target.exists():
            return Results([], None)
        return _parse_results(_read_bytes(target), target)[0]

    def append_leases(self, leases: Iterable[Lease]) -> None:
        """Append leases as lines in one write to the system (no fsync: see the module's doc), through a
        file kept open for the next."""
        data = b"".join(
            _json_bytes(
                {
                    "candidate_id": lease.candidate_id,
                    "attempt": lease.attempt,
                    "agent_id": lease.agent_id,
                    "deadline_unix": round(lease.deadline_unix, 3),
                    "secret_sha256": lease.secret_sha256,
                },
                "lease",
                indent=None,
            )
            + b"\n"
            for lease in leases
        )
        if self._leases_file is None:
            self._leases_file = open(self.path / LEASES, "ab", buffering=0)  # noqa: SIM115 (kept open)
        while data:
            data = data[self._leases_file.write(data) :]

    def leases(self) -> list[Lease]:
        """The leases handed out in this run so far; a torn last line (a kill mid-write) is left out.
        ValueError naming the file, the line and the field for a damaged one."""
        target = self.path / LEASES
        if not target.exists():
            return []
        *lines, _torn = _read_bytes(target).split(b"\n")
        return [_lease(line, f"{target} line {number}") for number, line in enumerate(lines, start=1)]

    def save_checkpoint(self, checkpoint: Mapping[str, Any]) -> None:
        """Replace checkpoint.json atomically and durably (compact JSON: it is rewritten every generation)."""
        _write_atomic(self.path / CHECKPOINT, _json_bytes(dict(checkpoint), "checkpoint", indent=None))

    def load_checkpoint(self) -> dict[str, Any] | None:
        """The last saved checkpoint, or None if the run has none yet."""
        target = self.path / CHECKPOINT
        return _read_json(target) if target.exists() else None

    def load_summary(self) -> dict[str, Any] | None:
        """summary.json's object, or None if the run has none yet (ValueError naming the file if damaged)."""
        target = self.path / SUMMARY
        return _read_json(target) if target.exists() else None

    def log(self, message: str) -> None:
        """Append one line "<UTC ISO time> <message>" to events.log (not fsynced: a log, not a record)."""
        stamp = datetime.now(UTC).isoformat(timespec="milliseconds")
        with open(self.path / EVENTS, "a", encoding="utf-8") as f:
            f.write(f"{stamp} {' | '.join(str(message).splitlines())}\n")

    def write_summary(self, summary: Mapping[str, Any]) -> Path:
        """summary.json: the run's outcome (whatever the caller puts in it), written atomically."""
        target = self.path / SUMMARY
        _write_atomic(target, _json_bytes(dict(summary), "summary"))
        return target

    def write_best_gait(
        self, space: GaitSpace, params: Mapping[str, float], speed_m_s: float, trial: TrialSettings
    ) -> Path:
        """best_gait.json, a protocol.GaitFile: the gait (params validated in the run's gait space), the
        trial it was measured on and the speed measured (m/s)."""
        if (
            isinstance(speed_m_s, bool)
            or not isinstance(speed_m_s, int | float)
            or not math.isfinite(speed_m_s)
        ):
            raise ValueError(f"speed_m_s must be a finite number, got {speed_m_s!r}")
        gait = GaitFile(space.kind, space.validate(params), trial, float(speed_m_s))
        target = self.path / BEST_GAIT
        _write_atomic(target, gait.to_json())
        return target

    def write_generations_csv(self, rows: Iterable[Mapping[str, Any]]) -> Path:
        """generations.csv with GENERATION_COLUMNS (speeds in m/s, empty for a generation of only error
        reports); each row must have them all. Generations are numbered from 0, as everywhere."""
        rows = _check_rows(rows)
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, GENERATION_COLUMNS, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        target = self.path / GENERATIONS_CSV
        _write_atomic(target, buffer.getvalue().encode())
        return target

    @staticmethod
    def load_plotting() -> None:
        """Import what plot_fitness draws with in a thread of its own: matplotlib's import is about 0.9 s of
        CPU, which a run's end would otherwise add after letting its agents go (plot_fitness's own import
        waits for the thread's, if it is still going). Not earlier: on a machine that the base station
        shares with its agents, it would take that CPU from their trials. Not a daemon: a process that ends
        sooner waits for it rather than end mid-import."""
        threading.Thread(target=importlib.import_module, args=("matplotlib.figure",), name="plotting").start()

    def plot_fitness(self, rows: Iterable[Mapping[str, Any]]) -> Path:
        """fitness.png: best and mean speed per generation (from 0), in cm/s for the reader; a generation
        of only error reports has no point."""
        from matplotlib.figure import Figure  # Figure without pyplot: Agg canvas, no global state
        from matplotlib.ticker import MaxNLocator

        rows = _check_rows(rows)
        if not rows:
            raise ValueError("no completed generation to plot")
        generations = [r["generation"] for r in rows]
        fig = Figure(figsize=(7, 4), layout="constrained")
        ax = fig.add_subplot()
        ax.plot(generations, [_cm(r["best_speed_m_s"]) for r in rows], "o-", label="best")
        ax.plot(generations, [_cm(r["mean_speed_m_s"]) for r in rows], "s--", label="population mean")
        ax.set_xlabel("generation")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel("walking speed (cm/s)")
        ax.set_title(f"Gait evolution: {self.path.name}")
        ax.grid(alpha=0.3)
        ax.legend()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=100)
        target = self.path / FITNESS_PNG
        _write_atomic(target, buffer.getvalue())
        return target


def _cm(speed_m_s: float | None) -> float:
    return math.nan if speed_m_s is None else 100 * speed_m_s


def _check_rows(rows: Iterable[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    rows = list(rows)
    for k, row in enumerate(rows):
        missing = [c for c in GENERATION_COLUMNS if c not in row]
        if missing:
            raise ValueError(
                f"generation row {k} lacks {', '.join(missing)}; needs {', '.join(GENERATION_COLUMNS)}"
            )
    return rows


def generations_table(rows: Iterable[Mapping[str, Any]], title: str = "Generations") -> Table:
    """A rich Table of the per-generation rows (generations from 0, speeds in cm/s, "-" for a generation of
    only error reports), new bests marked with *."""
    table = Table(title=title)
    table.add_column("generation", justify="right")
    for name in ("best cm/s", "mean cm/s", "worst cm/s", "evaluations"):
        table.add_column(name, justify="right")

    def cm(speed: float | None) -> str:
        return "-" if speed is None else f"{100 * speed:.1f}"

    record = -math.inf
    for row in _check_rows(rows):
        best = row["best_speed_m_s"]
        mark = " *" if best is not None and best > record else "  "
        record = max(record, best if best is not None else -math.inf)
        table.add_row(
            str(row["generation"]),
            f"{cm(best)}{mark}",
            f"{cm(row['mean_speed_m_s'])}  ",
            f"{cm(row['worst_speed_m_s'])}  ",
            str(row["evaluations"]),
        )
    return table
