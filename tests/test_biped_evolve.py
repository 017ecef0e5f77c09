"""`--robot biped` end to end: the base station evolves biped gains with real agents over Zenoh, and bad
robot options are refused (once an agent described the robot) before any run directory exists. A robot no
agent walks: tests/test_cli_evolve.py."""

import json
import subprocess

import pytest
from conftest import BIN, read_records
from typer.testing import CliRunner

from basestation.cli import app
from protocol import BIPED

runner = CliRunner()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robot", "biped", "--gait", "cpg"], "robot 'biped' walks gait kinds biped, got 'cpg'"),
        (["--robot", "biped", "--fitness", "vision"], "robot 'biped' measures fitness true, got 'vision'"),
        (["--gait", "biped"], "robot 'ers7' walks gait kinds locus, cpg, got 'biped'"),
    ],
)
def test_bad_robot_options_exit_2_with_a_message(tmp_path, procs, args, message):
    procs.robot_specs()
    run_dir = tmp_path / "run"
    argv = ["evolve", *args, "--run-dir", str(run_dir), "--agents", "0", "--listen", procs.endpoint]
    result = runner.invoke(app, argv)
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split())
    assert not run_dir.exists()


def test_robot_agent_trial_refuses_a_camera_for_the_biped():
    proc = subprocess.run(
        [str(BIN / "robot-agent"), "trial", "--robot", "biped", "--measure", "vision"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "robot 'biped' measures fitness true, got 'vision'" in proc.stderr


def test_a_tiny_biped_evolution_runs_end_to_end(tmp_path, procs):
    run_dir = tmp_path / "run"
    args = ["--robot", "biped", "--agents", "2", "--generations", "2", "--population", "4", "--seed", "2"]
    args += ["--time-limit-s", "4", "--run-dir", str(run_dir), "--listen", procs.endpoint]
    proc = procs.basestation("evolve", *args)
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    replay = f"robot-agent trial --gait {run_dir / 'best_gait.json'}"  # the gait file names robot and trial
    assert replay in procs.log("basestation")
    config = json.loads((run_dir / "config.json").read_text())
    assert config["gait_kind"] == "biped" and config["trial"]["robot"] == "biped"
    assert config["trial"]["time_limit_s"] == 4.0 and config["trial"]["course_m"] == 10.0
    records = read_records(run_dir)
    assert len(records) == 4 + 2 and all(r["outcome"] == "result" for r in records)
    # the run's local agents walked them: one or both, as a 4 s biped walk costs tens of ms (rolled in
    # compiled code), and the first agent up may walk all six before the second asks
    assert {r["agent_id"].rsplit("-", 1)[0] for r in records} == {f"local-{proc.pid}"}
    best = json.loads((run_dir / "best_gait.json").read_text())
    assert best["gait_kind"] == "biped" and set(best["params"]) == set(BIPED.names)
    walked = subprocess.run(
        [str(BIN / "robot-agent"), *replay.split()[1:], "--json"], capture_output=True, text=True
    )
    assert walked.returncode == 0, walked.stderr
    assert json.loads(walked.stdout)["trial"]["time_limit_s"] == 4.0  # the run's 4 s walk, not the default 31
