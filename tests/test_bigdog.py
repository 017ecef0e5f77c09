"""The second quadruped (examples/robots/bigdog): 13 kg, abduction-thigh-knee legs, torque motors under the
agent's PD loop. It stands, walks its derived default gait without falling, and a stance out of reach is
refused."""

from pathlib import Path

import numpy as np
import pytest

from robot_agent.robot import load_robot
from robot_agent.trial import Trial, TrialConfig
from sim_field import ProfileError, build_world

BIGDOG = Path(__file__).parents[1] / "examples" / "robots" / "bigdog" / "bigdog.toml"


@pytest.fixture(scope="module")
def trial():
    config = TrialConfig(course_m=1.0, time_limit_s=12.0, camera_hz=0.0, measure="true")
    return Trial(config, robot=str(BIGDOG))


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
    result = trial.run(trial.robot.gait_space("locus").defaults, seed=seed)
    assert not result.fell and result.cut_reason is None
    assert 0.15 < result.true_speed_m_s < 0.5


def test_the_pd_loop_holds_the_standing_pose(trial):
    still = dict(trial.robot.gait_space("locus").defaults, stride_m=0.0, front_lift_m=0.0, rear_lift_m=0.0)
    result = Trial(TrialConfig(time_limit_s=2.0, camera_hz=0.0, measure="true"), world=trial.world).run(still)
    assert result.cut_reason == "time" and abs(result.true_speed_m_s) < 0.01
    q, qd = trial.world.leg_state()
    assert np.abs(q - trial.robot.standing_rad).max() < 0.1 and np.abs(qd).max() < 0.05


def test_a_stance_out_of_reach_is_refused(tmp_path):
    text = BIGDOG.read_text().replace("front_height_m = 0.30", "front_height_m = 0.50")
    path = tmp_path / "tall.toml"
    path.write_text(text.replace('mjcf = "bigdog.xml"', f'mjcf = "{BIGDOG.parent / "bigdog.xml"}"'))
    with pytest.raises(ProfileError, match=r"tall.toml'.*leg lf cannot reach its standing pose.*mm away"):
        load_robot(str(path))
    assert build_world(str(path), field=False)  # the model itself is fine
