"""The base station as an unlucky operator meets it, with real processes: two writers on one run, agents
without a renderer, a full disk and a read-only run directory; each a one-line error and the right exit
code, and a run that resumes to completion once the cause is gone."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
from collections import Counter

import pytest
from conftest import BIN, read_records, wait_until

NO_RENDERER = {"MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}  # Mesa's OSMesa is not installed here
TRUE_RUN = ("--generations", "2", "--population", "4", "--fitness", "true")


def counted(run_dir) -> Counter:
    return Counter(r["candidate_id"] for r in read_records(run_dir))


def one_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "Traceback" not in text and ".rs:" not in text, text
    return lines[0]


def test_a_second_resume_of_a_running_run_refuses_at_once_naming_the_holder(procs, tmp_path):
    run_dir = tmp_path / "run"
    args = ["evolve", *TRUE_RUN, "--agents", "1", "--agent-pace", "3", "--run-dir", str(run_dir)]
    first = procs.basestation(*args, "--listen", procs.endpoint)
    wait_until(lambda: read_records(run_dir), 30, "the first run's first record")
    second = subprocess.run(
        [str(BIN / "basestation"), "resume", str(run_dir)], capture_output=True, text=True, timeout=30
    )
    assert second.returncode == 1
    line = one_line(second.stderr)
    assert f"in use by pid {first.pid} on host {socket.gethostname()}" in line
    assert procs.wait(first, 90) == 0, procs.log("basestation")
    ids = counted(run_dir)
    assert len(ids) == 6 and set(ids.values()) == {1}


def test_agents_without_a_renderer_stop_the_run_loudly_and_it_resumes_once_fixed(procs, tmp_path):
    run_dir = tmp_path / "run"
    argv = [
        str(BIN / "basestation"),
        "evolve",
        "--generations",
        "2",
        "--population",
        "4",
        "--replay-best",
        "0",
    ]
    argv += ["--run-dir", str(run_dir), "--listen", procs.endpoint]
    broken = subprocess.run(
        argv, capture_output=True, text=True, timeout=90, env={**os.environ, **NO_RENDERER}
    )
    if broken.returncode == 0:
        pytest.skip("OSMesa is installed here: the renderer works")
    assert broken.returncode == 1
    line = one_line(broken.stderr)
    assert "every trial of generation 0 failed on the agents with trial_failed: RenderError" in line
    assert "MUJOCO_GL=egl" in line and f"basestation resume {run_dir}" in line
    assert read_records(run_dir) == []
    assert "offscreen rendering failed" in json.loads((run_dir / "summary.json").read_text())["failure"]
    report = subprocess.run(
        [str(BIN / "basestation"), "report", str(run_dir)], capture_output=True, text=True
    )
    assert "stopped: every trial of generation 0 failed" in " ".join(report.stdout.split())
    resumed = procs.basestation("resume", str(run_dir), "--listen", procs.endpoint)  # MUJOCO_GL=egl
    assert procs.wait(resumed, 90) == 0, procs.log("basestation")
    assert len(counted(run_dir)) == 6
    assert "failure" not in json.loads((run_dir / "summary.json").read_text())


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MB tmpfs (needs root: skipped without)."""
    mount = tmp_path / "disk"
    mount.mkdir()
    if subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)], capture_output=True
    ).returncode:
        pytest.skip("cannot mount a tmpfs here")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_and_a_read_only_run_directory_are_one_line_and_the_run_resumes(procs, small_disk):
    run_dir = small_disk / "run"
    args = ["evolve", *TRUE_RUN, "--agents", "1", "--agent-pace", "3", "--run-dir", str(run_dir)]
    proc = procs.basestation(*args, "--listen", procs.endpoint)
    wait_until(lambda: read_records(run_dir), 60, "the run's first record")
    filler = small_disk / "filler"
    with open(filler, "wb") as f:  # take every free block
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass
    assert procs.wait(proc, 60) == 1, procs.log("basestation")
    log = procs.log("basestation")
    assert "No space left on device" in one_line(log.split("waiting for", 1)[1])
    done = counted(run_dir)
    assert set(done.values()) == {1} and 0 < len(done) < 6

    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    read_only = subprocess.run(
        [str(BIN / "basestation"), "resume", str(run_dir), "--listen", procs.endpoint],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert read_only.returncode == 1 and "Read-only file system" in one_line(read_only.stderr)

    subprocess.run(["mount", "-o", "remount,rw", str(small_disk)], check=True)
    filler.unlink()  # space returns
    resumed = procs.basestation("resume", str(run_dir), "--listen", procs.endpoint, name="resumed")
    assert procs.wait(resumed, 90, "resumed") == 0, procs.log("resumed")
    ids = counted(run_dir)
    assert len(ids) == 6 and set(ids.values()) == {1}
    shutil.rmtree(run_dir)
