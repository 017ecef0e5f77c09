"""The base station needs no simulator: a virtual environment with gaitevo installed without the ``sim``
extra (no mujoco) evolves a profile robot, which robot agents from the full environment describe and walk.

Slow: it builds the environment (pip, from PyPI or pip's cache).
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import read_records

ROOT = Path(__file__).resolve().parents[1]
BIGDOG = ROOT / "examples" / "robots" / "bigdog" / "bigdog.toml"
SOURCES = ("pyproject.toml", "README.md", "protocol", "basestation", "robot_agent", "sim_field")


def station_venv(tmp_path: Path) -> Path:
    """A venv with gaitevo from a copy of this tree (pip builds in the source directory), no extras."""
    source = tmp_path / "source"
    source.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(ROOT / name, source / name)
    venv = tmp_path / "station"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", str(source)]
    done = subprocess.run(pip, capture_output=True, text=True, timeout=900, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    return venv


@pytest.mark.slow
def test_a_station_without_mujoco_evolves_a_profile_robot_with_agents_from_another_venv(tmp_path, procs):
    venv = station_venv(tmp_path)
    python = str(venv / "bin" / "python")
    no_mujoco = subprocess.run([python, "-c", "import mujoco"], capture_output=True, text=True, check=False)
    assert no_mujoco.returncode != 0 and "No module named 'mujoco'" in no_mujoco.stderr

    run_dir = tmp_path / "run"
    args = ["--robot", str(BIGDOG), "--agents", "0", "--generations", "2", "--population", "4"]
    args += ["--fitness", "true", "--run-dir", str(run_dir), "--listen", procs.endpoint]
    station = procs.start("basestation", str(venv / "bin" / "basestation"), "evolve", *args)
    for agent_id in ("far-1", "far-2"):  # the full environment's agents; they need the profile's files
        procs.agent(agent_id, "--robots-dir", str(BIGDOG.parent))
    assert procs.wait(station, 120) == 0, procs.log("basestation")
    assert "waiting for an agent that walks bigdog" in procs.log("basestation")

    config = json.loads((run_dir / "config.json").read_text())
    assert config["robot"]["name"] == "bigdog" and config["trial"]["robot"] == "bigdog"
    assert config["robots_dir"] == str(BIGDOG.parent) and config["trial"]["fitness"] == "true"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["evaluations"] == 4 + 2
    records = read_records(run_dir)
    assert {r["agent_id"] for r in records} <= {"far-1", "far-2"}
    assert all(r["outcome"] == "result" for r in records)
    # and its robot-agent says what is missing instead of a traceback
    trial = subprocess.run([str(venv / "bin" / "robot-agent"), "trial"], capture_output=True, text=True)
    assert trial.returncode == 2 and "pip install 'gaitevo[sim]'" in " ".join(trial.stderr.split())
