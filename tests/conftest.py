"""Shared fixtures: a free loopback port per test, and real processes that are always cleaned up."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import pytest

from basestation.outcomes import Outcome
from protocol import LOCUS

BIN = Path(sys.executable).parent
ROBOT_SPECS = Path(__file__).with_name("robot_specs.py")
T = TypeVar("T")
# `basestation evolve` options of a small run that waits for agents started by the test (4 + 2 candidates,
# ground-truth trials: the tests using it are about messages and flow, not vision)
SMALL_REMOTE_RUN = ("--generations", "2", "--population", "4", "--agents", "0", "--fitness", "true")


def outcome(
    speed: float = 0.3,
    fell: bool = False,
    cut: str | None = None,
    duration: float = 5.0,
    *,
    error: str | None = None,
    candidate_id: str = "g000-c00",
    agent_id: str = "a",
    attempt: int = 1,
) -> Outcome:
    """A recorded outcome of the default locus gait: a Result's (speed m/s, fell, cut reason, duration s),
    or with error= an ErrorReport's of that code."""
    common = {"candidate_id": candidate_id, "generation": 0, "attempt": attempt, "agent_id": agent_id}
    common.update(gait_kind="locus", params=LOCUS.defaults, seed=0, must_beat_m_s=None)
    if error is not None:
        return Outcome(**common, kind="error", error_code=error, error_message="")
    walk = {"speed_m_s": speed, "true_speed_m_s": speed, "fell": fell, "cut_reason": cut}
    return Outcome(**common, kind="result", **walk, duration_s=duration, wall_s=0.01)


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """The compiled kernels (sim_field.jit), compiled or loaded once before any test: on a fresh machine
    several agent processes compiling them at once (seconds each) would eat into their tests' timeouts;
    once cached, an agent only loads them. A short trial of each kind compiles what a walk runs: the
    engines stepped and rolled (robot_agent.closed_loop), the leg IK, vision, the pose filter and the
    head camera's culling."""
    from robot_agent.robots import robot
    from robot_agent.trial import Trial

    walks = (("ers7", "cpg", "true"), ("ers7", "locus", "vision"), ("biped", "biped", "true"))
    for name, kind, fitness in walks:
        chosen = robot(name)
        settings = chosen.settings(fitness, time_limit_s=0.6).replace(ramp_s=0.2)
        trial = Trial(chosen)
        for hook in (None, lambda world, t: None):  # rolled, then step by step
            trial.walk(kind, chosen.gait_space(kind).defaults, settings, on_control_step=hook)
        trial.close()


@pytest.fixture
def port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(predicate: Callable[[], T], timeout_s: float, what: str, every_s: float = 0.05) -> T:
    """The first truthy value of predicate(), polled until timeout_s; else fail saying what was awaited."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(every_s)


def read_records(run_dir: Path) -> list[dict[str, Any]]:
    """The finished lines of a run's results.jsonl (a torn last line is left out)."""
    path = run_dir / "results.jsonl"
    if not path.exists():
        return []
    *lines, _tail = path.read_bytes().split(b"\n")
    return [json.loads(line) for line in lines]


class Processes:
    """Starts the project's console scripts in their own process groups, logging to files in tmp_path."""

    def __init__(self, tmp_path: Path, port: int) -> None:
        self.tmp_path, self.port = tmp_path, port
        self.endpoint = f"tcp/127.0.0.1:{port}"
        self.started: list[subprocess.Popen[bytes]] = []

    def start(
        self, name: str, *argv: str, cwd: Path | None = None, env: dict[str, str] | None = None
    ) -> subprocess.Popen[bytes]:
        """Run argv (a console script of this venv, else a program on PATH) in cwd with env, logging to
        tmp_path/<name>.log."""
        program = str(BIN / argv[0]) if (BIN / argv[0]).exists() else argv[0]
        with open(self.tmp_path / f"{name}.log", "ab") as log:
            proc = subprocess.Popen(
                [program, *argv[1:]],
                cwd=cwd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self.started.append(proc)
        return proc

    def basestation(self, *args: str, name: str = "basestation") -> subprocess.Popen[bytes]:
        """A basestation process; an `evolve` without --replay-best walks no final replay of its best gaits
        (15 more trials each), which only the tests of the replay ask for (tests/test_replay.py)."""
        if args[:1] == ("evolve",) and "--replay-best" not in args:
            args = (*args, "--replay-best", "0")
        return self.start(name, "basestation", *args)

    def agent(self, agent_id: str, *args: str) -> subprocess.Popen[bytes]:
        return self.start(agent_id, "robot-agent", "run", "--connect", self.endpoint, "--id", agent_id, *args)

    def robot_specs(
        self, *robots: str, endpoint: str | None = None, config: Path | None = None, cwd: Path | None = None
    ) -> subprocess.Popen[bytes]:
        """A stand-in agent that only describes robots (tests/robot_specs.py: default ers7 and biped), so
        that a base station waiting for remote agents starts its run before any of them."""
        options = ["--zenoh-config", str(config)] if config else []
        where = endpoint or self.endpoint
        return self.start("specs", sys.executable, str(ROBOT_SPECS), where, *options, *robots, cwd=cwd)

    def log(self, name: str) -> str:
        path = self.tmp_path / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def wait(self, proc: subprocess.Popen[bytes], timeout_s: float, name: str = "basestation") -> int:
        try:
            return proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{name} did not finish within {timeout_s} s; its log:\n{self.log(name)[-3000:]}")

    def cleanup(self) -> None:
        """SIGKILL what is still running: our processes' groups, and agents that connect to our port."""
        for proc in self.started:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for pid in self.agents_on_port():
            os.kill(pid, signal.SIGKILL)

    def agents_on_port(self) -> list[int]:
        """Local agents a base station started for this test (they connect to our endpoint)."""
        pids = []
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                argv = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if any(a.endswith(b"robot-agent") for a in argv) and self.endpoint.encode() in argv:
                pids.append(int(entry.name))
        return pids


@pytest.fixture
def procs(tmp_path: Path, port: int) -> Iterator[Processes]:
    processes = Processes(tmp_path, port)
    try:
        yield processes
    finally:
        processes.cleanup()


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A test that starts real processes (the ``procs`` fixture) is ``slow``, whatever else it is marked:
    `pytest -m "not slow"` (make test-fast) leaves out every real-process run."""
    for item in items:
        if "procs" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)
