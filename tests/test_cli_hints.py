"""The commands basestation prints for a person to run next work as printed, with the console scripts only
in the venv's bin directory (as after `make demo`: not on PATH); piped output keeps long lines whole; after
Ctrl-C in a terminal the resume hint is the last thing on screen, below the live view."""

from __future__ import annotations

import os
import pty
import re
import select
import shlex
import signal
import subprocess
import time

from conftest import BIN, read_records, wait_until

SMALL = ("--generations", "3", "--population", "4", "--fitness", "true", "--seed", "2")
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\r")


def without_venv_path() -> dict[str, str]:
    """The environment with the venv's bin directory left out of PATH."""
    path = [p for p in os.environ.get("PATH", "").split(os.pathsep) if p and os.path.abspath(p) != str(BIN)]
    return {**os.environ, "PATH": os.pathsep.join(path)}


def printed(output: str, prefix: str) -> str:
    """The command printed after prefix on a line of output."""
    found = re.findall(rf"{re.escape(prefix)}(.+)", output)
    assert found, f"no {prefix!r} in:\n{output[-2000:]}"
    return found[-1].strip()


def run_as_printed(command: str, cwd, env) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["sh", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=120, check=False
    )


def test_the_replay_and_report_hints_run_as_printed(procs, tmp_path):
    env = without_venv_path()
    proc = procs.start(
        "basestation",
        str(BIN / "basestation"),
        "evolve",
        *SMALL,
        "--run-dir",
        "runs/demo",
        "--listen",
        procs.endpoint,
        cwd=tmp_path,
        env=env,
    )
    assert procs.wait(proc, 90) == 0, procs.log("basestation")
    output = procs.log("basestation")
    started = [line for line in output.splitlines() if line.startswith("run demo in runs/demo: ")]
    assert (
        len(started) == 1 and len(started[0]) > 80 and "listening on tcp/" in started[0]
    )  # piped: unwrapped
    replay = printed(output, "replay the best gait: ")
    assert shlex.split(replay)[0] != "robot-agent"  # not on this PATH: the hint gives the script's path
    walked = run_as_printed(replay + " --json", tmp_path, env)
    assert walked.returncode == 0, walked.stderr
    again = run_as_printed(f"{BIN / 'basestation'} resume runs/demo", tmp_path, env)
    assert again.returncode == 0 and "already complete" in again.stdout
    report = run_as_printed(printed(again.stdout, "see "), tmp_path, env)
    assert report.returncode == 0 and "evaluations (and 15 replay trials) recorded; complete" in report.stdout


def _ctrl_c_on() -> None:
    """Ctrl-C as a terminal delivers it: a shell's background job (`make test &`) ignores SIGINT, and a
    program started with SIGINT ignored keeps ignoring it, as Unix has it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_after_ctrl_c_in_a_terminal_the_resume_hint_is_last_and_runs_as_printed(procs, tmp_path):
    env = {**without_venv_path(), "TERM": "xterm", "COLUMNS": "100", "LINES": "40"}
    leader, follower = pty.openpty()
    argv = ["evolve", *SMALL, "--agent-pace", "3", "--run-dir", "runs/demo", "--listen", procs.endpoint]
    proc = subprocess.Popen(
        [str(BIN / "basestation"), *argv],
        cwd=tmp_path,
        env=env,
        stdin=follower,
        stdout=follower,
        stderr=follower,
        start_new_session=True,
        preexec_fn=_ctrl_c_on,
    )
    procs.started.append(proc)
    os.close(follower)
    screen = bytearray()

    def read_some() -> None:
        while select.select([leader], [], [], 0.05)[0]:
            try:
                chunk = os.read(leader, 65536)
            except OSError:  # the terminal closed: the process has exited
                return
            if not chunk:
                return
            screen.extend(chunk)

    def walked_two() -> bool:
        read_some()
        return len(read_records(tmp_path / "runs" / "demo")) >= 2

    wait_until(walked_two, 60, "two recorded outcomes")
    os.killpg(proc.pid, signal.SIGINT)
    deadline = time.monotonic() + 30
    while proc.poll() is None and time.monotonic() < deadline:
        read_some()
    read_some()
    os.close(leader)
    assert proc.wait(5) == 130
    text = ANSI.sub("", screen.decode(errors="replace"))
    assert "ETA" in text  # the live view was on
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    assert lines[-1].startswith("stopped; the run is resumable: "), lines[-5:]
    resume = lines[-1].removeprefix("stopped; the run is resumable: ")
    finished = run_as_printed(resume, tmp_path, without_venv_path())
    assert finished.returncode == 0, finished.stdout[-2000:] + finished.stderr
    assert "done: 3 generations" in finished.stdout
