"""Local robot agents: ``robot-agent run`` processes started next to the base station, and stopped with it.

Each agent is its own process of the ``robot-agent`` console script (fork + exec, in a new session so that a
terminal's Ctrl-C reaches only the base station, which stops them in order). The agents get the base
station's pid and exit by themselves if it dies, so a killed base station leaves no orphans behind.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

SEARCH_ENV = "GAITEVO_ROBOTS"  # where agents look robot profile names up (docs/robot_profiles.md)


def robot_agent_command() -> str:
    """The robot-agent executable: next to this Python, else on PATH; FileNotFoundError if neither."""
    beside = Path(sys.executable).parent / "robot-agent"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which("robot-agent")
    if found is None:
        raise FileNotFoundError(
            "cannot find the robot-agent command next to the Python interpreter or on PATH; install gaitevo "
            "(pip install -e .) or start agents yourself and pass --agents 0"
        )
    return found


def typed_command(name: str) -> str:
    """How a person at this shell runs this installation's console script ``name`` (for printed hints):
    its bare name if PATH finds this one, else its path, relative to the working directory when inside it
    (``.venv/bin/robot-agent`` after ``make demo``)."""
    beside = Path(sys.executable).parent / name
    if not beside.is_file():
        return name
    found = shutil.which(name)
    if found is not None and Path(found).resolve() == beside.resolve():
        return name
    try:
        return str(beside.relative_to(Path.cwd()))
    except ValueError:
        return str(beside)


class LocalAgents:
    """``count`` agents connecting to ``connect``, each logging to ``log_dir/<agent_id>.log``; with
    ``robots_dir`` (a profile's directory) they look robot names up there first."""

    def __init__(
        self,
        count: int,
        connect: str,
        log_dir: Path,
        *,
        pace: float = 0.0,
        prefix: str = "",
        robots_dir: str | None = None,
    ) -> None:
        self.connect, self.log_dir, self.pace = connect, Path(log_dir), float(pace)
        self.robots_dir = robots_dir
        tag = prefix or f"local-{os.getpid()}"
        self.ids = [f"{tag}-{k}" for k in range(count)]
        self._procs: dict[str, subprocess.Popen[bytes]] = {}
        self._reported: set[str] = set()

    def start(self) -> None:
        """Start every agent, once (FileNotFoundError if robot-agent is missing)."""
        if not self.ids or self._procs:
            return
        command = robot_agent_command()
        env = dict(os.environ)
        if self.robots_dir:
            search = [self.robots_dir, *filter(None, env.get(SEARCH_ENV, "").split(os.pathsep))]
            env[SEARCH_ENV] = os.pathsep.join(search)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for agent_id in self.ids:
            argv = [
                command,
                "run",
                "--connect",
                self.connect,
                "--id",
                agent_id,
                "--parent-pid",
                str(os.getpid()),
            ]
            if self.pace > 0:
                argv += ["--pace", repr(self.pace)]
            with open(self.log_dir / f"{agent_id}.log", "ab") as log:
                self._procs[agent_id] = subprocess.Popen(
                    argv,
                    stdin=subprocess.DEVNULL,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    env=env,
                    start_new_session=True,
                )

    def move_logs(self, log_dir: Path) -> None:
        """Move the agents' logs to log_dir (a new directory; they keep writing to them)."""
        log_dir = Path(log_dir)
        if self.log_dir.is_dir():
            self.log_dir.rename(log_dir)
        self.log_dir = log_dir

    @property
    def pids(self) -> dict[str, int]:
        return {agent_id: proc.pid for agent_id, proc in self._procs.items()}

    def newly_exited(self) -> list[tuple[str, int]]:
        """(agent id, exit code) of the agents that exited since the last call."""
        out = []
        for agent_id, proc in self._procs.items():
            code = proc.poll()
            if code is not None and agent_id not in self._reported:
                self._reported.add(agent_id)
                out.append((agent_id, code))
        return out

    def running(self) -> list[str]:
        """The ids of the agents started and not exited."""
        return [agent_id for agent_id, proc in self._procs.items() if proc.poll() is None]

    def all_exited(self) -> bool:
        return bool(self._procs) and all(proc.poll() is not None for proc in self._procs.values())

    def stop(self, timeout_s: float = 5.0) -> None:
        """SIGTERM every agent, wait up to timeout_s for them all, then SIGKILL the stragglers."""
        for proc in self._procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        for proc in self._procs.values():
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
