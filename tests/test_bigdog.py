"""The second quadruped (examples/robots/bigdog): 13 kg, abduction-thigh-knee legs, torque motors under the
agent's PD loop. It stands, walks its derived default gait without falling, and a stance out of reach is
refused."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import BIN, read_records
from typer.testing import CliRunner

from basestation.cli import app
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import ProfileError, build_world

BIGDOG = Path(__file__).parents[1] / "examples" / "robots" / "bigdog" / "bigdog.toml"


@pytest.fixture(scope="module")
def trial():
    return Trial(robot(str(BIGDOG)))


def test_its_size_scales_the_gait_space(trial):
    robot = trial.robot
    assert trial.world.model.body_subtreemass[trial.world.root_body] == pytest.approx(13.2)
    assert robot.scale == pytest.approx(0.44 / 0.1495, rel=1e-3)
    space = robot.gait_space("locus")
    assert space.parameter("stride_m").high == pytest.approx(0.12 * robot.scale)
    assert space.parameter("period_s").default == pytest.approx(0.45 * robot.scale**0.5)
    assert space.defaults["front_y_m"] == 0.08 and space.defaults["front_lift_m"] == 0.04  # its profile's


@pytest.mark.parametrize("seed", [0, 1])
def test_the_derived_default_gait_walks_without_falling(trial, seed):
    """On its course of its size (2.94 m) the default gait veers (0.5 rad in 9 s) and leaves its lane
    (1.47 m each side) before the finish; it does not fall."""
    robot = trial.robot
    assert robot.spec.course_m == pytest.approx(robot.scale) and robot.spec.time_limit_s > 12.0
    result = trial.walk("locus", robot.gait_space("locus").defaults, robot.settings(seed=seed))
    assert not result.fell and result.cut_reason in (None, "course")
    assert 0.15 < result.true_speed_m_s < 0.5


def test_the_pd_loop_holds_the_standing_pose(trial):
    still = dict(trial.robot.gait_space("locus").defaults, stride_m=0.0, front_lift_m=0.0, rear_lift_m=0.0)
    result = Trial(trial.robot, world=trial.world).walk(
        "locus", still, trial.robot.settings(time_limit_s=2.0)
    )
    assert result.cut_reason == "time" and abs(result.true_speed_m_s) < 0.01
    q, qd = trial.world.leg_state()
    assert np.abs(q - trial.robot.standing_rad).max() < 0.1 and np.abs(qd).max() < 0.05


def test_a_stance_out_of_reach_is_refused(tmp_path):
    text = BIGDOG.read_text().replace("front_height_m = 0.30", "front_height_m = 0.50")
    path = tmp_path / "tall.toml"
    path.write_text(text.replace('mjcf = "bigdog.xml"', f'mjcf = "{BIGDOG.parent / "bigdog.xml"}"'))
    with pytest.raises(ProfileError, match=r"tall.toml'.*leg lf cannot reach its standing pose.*mm away"):
        robot(str(path))
    assert build_world(str(path), field=False)  # the model itself is fine


def test_basestation_evolves_it_through_local_agents_and_the_best_gait_replays(tmp_path, procs):
    """`basestation evolve --robot PATH`: the space comes from its profile, local agents find it by name;
    without a camera the fitness is the ground truth."""
    run_dir = tmp_path / "run"
    args = ["--robot", str(BIGDOG), "--generations", "2", "--population", "4"]
    proc = procs.basestation("evolve", *args, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    config = json.loads((run_dir / "config.json").read_text())
    assert config["trial"]["robot"] == "bigdog" and config["robots_dir"] == str(BIGDOG.parent)
    assert config["trial"]["fitness"] == "true" and config["trial"]["camera_hz"] == 0.0
    changes = config["robot"]["model_changes"]  # listed once as the run started, and kept
    assert any(line.startswith("timestep 0.004 s (the model's 0.002 s") for line in changes)
    assert procs.log("basestation").count(f"  {changes[0]}") == 1
    stride = next(p for p in config["gait_space"]["parameters"] if p["name"] == "stride_m")
    assert stride["high"] == pytest.approx(0.12 * 0.44 / 0.1495, rel=1e-3)
    records = read_records(run_dir)
    assert len(records) == 6 and all(r["outcome"] == "result" for r in records)
    default = next(r for r in records if r["candidate_id"] == "g000-c00")
    assert default["true_speed_m_s"] > 0.15 and not default["fell"]  # the derived default gait walks
    gait = ["--gait", str(run_dir / "best_gait.json")]
    replay = subprocess.run(
        [str(BIN / "robot-agent"), "trial", "--robot", str(BIGDOG), "--json", *gait],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert replay.returncode == 0, replay.stderr
    assert json.loads(replay.stdout)["true_speed_m_s"] > 0.1


def test_a_run_on_its_vision_is_refused_at_the_door(tmp_path, procs):
    procs.robot_specs(str(BIGDOG))  # an agent describes it
    run_dir = tmp_path / "run"
    argv = ["--robot", str(BIGDOG), "--fitness", "vision", "--agents", "0", "--run-dir", str(run_dir)]
    result = CliRunner().invoke(app, ["evolve", *argv, "--listen", procs.endpoint])
    assert result.exit_code == 2, result.output
    assert "robot 'bigdog' measures fitness true, got 'vision'" in " ".join(result.output.split())
    assert not run_dir.exists()


def test_a_motor_without_a_torque_limit_is_refused(tmp_path):
    (tmp_path / "bigdog.xml").write_text(
        (BIGDOG.parent / "bigdog.xml").read_text().replace(' class="bigdog"/>', "/>")
    )
    (tmp_path / "loose.toml").write_text(BIGDOG.read_text())
    with pytest.raises(ProfileError, match="the motor of joint 'lf_abduction' has no torque limit"):
        build_world(str(tmp_path / "loose.toml"), field=False)
