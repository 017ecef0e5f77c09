"""A robot that is not simulated plugs in at the agent's seam: `robot-agent run --evaluator FILE:CALLABLE`
serves a real base station's run with a user's evaluator (examples/evaluators/treadmill.py), under the
same network loop, leases and submission; the base station learns the robot from that agent alone."""

import importlib.util
import json
from pathlib import Path

import pytest
from conftest import read_records
from typer.testing import CliRunner

from robot_agent.cli import app

TREADMILL = Path(__file__).parents[1] / "examples" / "evaluators" / "treadmill.py"


def _treadmill():
    spec = importlib.util.spec_from_file_location("treadmill", TREADMILL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_users_evaluator_serves_a_base_stations_run_end_to_end(tmp_path, procs):
    run_dir = tmp_path / "run"
    args = ["--robot", "treadmill", "--agents", "0", "--evaluations", "30", "--seed", "1"]
    station = procs.basestation("evolve", *args, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    procs.agent("driver", "--evaluator", f"{TREADMILL}:make")
    assert procs.wait(station, 90) == 0, procs.log("basestation")
    config = json.loads((run_dir / "config.json").read_text())
    assert config["trial"]["robot"] == "treadmill" and config["trial"]["fitness"] == "true"
    records = read_records(run_dir)
    assert len(records) == 30 and {r["agent_id"] for r in records} == {"driver"}
    assert all(r["outcome"] == "result" for r in records)
    speed = _treadmill().speed_m_s
    for record in records:  # what the evaluator walked is what was recorded
        assert record["true_speed_m_s"] == pytest.approx(speed(record["params"]), rel=1e-12)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["best_speed_m_s"] > summary["initial_speed_m_s"]


@pytest.mark.parametrize(
    ("reference", "message"),
    [
        ("treadmill", "must be MODULE:CALLABLE"),
        ("no_such_module:make", "cannot import evaluator module 'no_such_module'"),
        (f"{TREADMILL}:nope", "has no callable 'nope'"),
        ("json:dumps", "json:dumps() failed: TypeError"),
        ("json:JSONDecoder", "returned a JSONDecoder, not an Evaluator"),
    ],
)
def test_a_bad_evaluator_reference_exits_2_saying_why(reference, message):
    result = CliRunner().invoke(app, ["run", "--evaluator", reference])
    assert result.exit_code == 2
    assert message in " ".join(result.output.split())


def test_an_evaluator_module_that_raises_on_import_is_a_clear_error(tmp_path):
    driver = tmp_path / "driver.py"
    driver.write_text("raise RuntimeError('no robot on /dev/ttyUSB0')\n")
    result = CliRunner().invoke(app, ["run", "--evaluator", f"{driver}:make"])
    assert result.exit_code == 2
    assert "RuntimeError: no robot on /dev/ttyUSB0" in " ".join(result.output.split())
