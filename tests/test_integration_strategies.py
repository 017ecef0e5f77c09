"""Every strategy end to end over real Zenoh: an evaluation budget, a SIGKILLed base station, a resume.

Two agents started by the test serve all three sessions of a case (the killed one, its resume and a
straight run): they outlive the kill, as robots on the field do, and no session waits for agents to start."""

import json
import os
import signal
import subprocess

import pytest
from conftest import BIN, read_records, wait_until

EVALUATIONS = 11  # each case's last generation is truncated by the budget
CASES = {
    "cmaes": [  # searching the sensitive parameters, as `basestation strategies` advises: 4 + 4 + 3
        "--strategy",
        "cmaes",
        "--population",
        "4",
        "--strategy-option",
        'search=["period_s", "stride_m", "front_x_m", "front_y_m", "front_height_m", "rear_height_m"]',
    ],
    "uh_cmaes": [
        "--strategy",
        "uh_cmaes",
        "--population",
        "4",
        "--strategy-option",
        "reevaluations=1",
    ],  # 5+5+1
    "lra_cmaes": ["--strategy", "lra_cmaes", "--population", "4"],  # 4 + 4 + 3
    "bayes": ["--strategy", "bayes", "--population", "4"],  # 4 + 4 + 3
    "kohl_stone": ["--strategy", "kohl_stone", "--population", "4"],  # 5 (with the initial gait) + 4 + 2
    "random": ["--strategy", "random", "--population", "4", "--strategy-option", "sampling=uniform"],
    "ga-reevaluate": ["--population", "4", "--reevaluate", "1"],  # 4 + (2 children + 1 again) * 2 + 1
}


def evolve_args(case, run_dir, endpoint):
    budget = ["--evaluations", str(EVALUATIONS), "--seed", "4", "--fitness", "true", "--agents", "0"]
    return ["evolve", *CASES[case], *budget, "--run-dir", str(run_dir), "--listen", endpoint]


def key(record):
    return record["candidate_id"], record["params"], record["seed"], record["speed_m_s"]


@pytest.mark.parametrize("case", CASES)
def test_a_killed_run_of_every_strategy_resumes_as_if_never_stopped(tmp_path, procs, case):
    run_dir = tmp_path / "run"
    for k in range(2):
        procs.agent(f"a{k}", "--pace", "8")  # walks of about half a second: the kill lands mid-run
    station = procs.basestation(*evolve_args(case, run_dir, procs.endpoint))
    wait_until(lambda: len(read_records(run_dir)) >= 5, 25, "5 recorded results")
    os.kill(station.pid, signal.SIGKILL)
    station.wait()
    before = read_records(run_dir)
    assert len(before) < EVALUATIONS

    resumed = subprocess.run(
        [str(BIN / "basestation"), "resume", str(run_dir)], capture_output=True, text=True, timeout=40
    )
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    records = read_records(run_dir)
    assert records[: len(before)] == before
    assert len(records) == EVALUATIONS == len({r["candidate_id"] for r in records})
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["evaluations"] == summary["evaluations_planned"] == EVALUATIONS
    assert summary["walking_time_s"] == pytest.approx(sum(r["duration_s"] for r in records), abs=1e-3)
    first = next(r for r in records if r["candidate_id"] == "g000-c00")
    assert summary["initial_speed_m_s"] == first["speed_m_s"]

    straight = tmp_path / "straight"
    proc = procs.basestation(*evolve_args(case, straight, procs.endpoint), name="straight")
    assert procs.wait(proc, 40, "straight") == 0, procs.log("straight")
    assert sorted(map(key, read_records(straight))) == sorted(map(key, records))
