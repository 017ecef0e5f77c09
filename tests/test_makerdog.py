"""A maker's model as shipped (examples/robots/makerdog: 14.5 kg, torque motors, its own IMU site and
sensors, unnamed sphere feet, its own <option> and friction, legs FL/FR/RL/RR): it loads from its profile
with its XML untouched, keeps its physics, stands and walks; and what a user gets wrong about such a
model is refused with a message that says how to fix it."""

import hashlib
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from robot_agent.cli import app as agent_app
from robot_agent.drive import SpeedTorque
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import ProfileError, build_world

MAKERDOG = Path(__file__).parents[1] / "examples" / "robots" / "makerdog" / "makerdog.toml"
XML = MAKERDOG.with_suffix(".xml")
TOML = MAKERDOG.read_text()


@pytest.fixture(scope="module")
def trial():
    return Trial(robot(str(MAKERDOG)))


def _variant(tmp_path: Path, old: str, new: str, xml: str | None = None) -> str:
    """The profile with ``old`` replaced, beside the maker's XML (or a changed copy of it)."""
    assert old in TOML
    mjcf = XML
    if xml is not None:
        mjcf = tmp_path / "changed.xml"
        mjcf.write_text(xml)
    path = tmp_path / "robot.toml"
    path.write_text(TOML.replace(old, new).replace('mjcf = "makerdog.xml"', f'mjcf = "{mjcf}"'))
    return str(path)


def test_the_makers_model_loads_as_shipped_with_its_own_imu_and_sensors(trial):
    before = hashlib.sha256(XML.read_bytes()).hexdigest()
    m = build_world(str(MAKERDOG)).model
    assert hashlib.sha256(XML.read_bytes()).hexdigest() == before  # read, never written
    assert m.body_subtreemass[m.body("trunk").id] == pytest.approx(14.5)
    assert m.site("imu").bodyid[0] == m.body("trunk").id  # the maker's site, and gaitevo's beside it
    assert m.site("gaitevo_imu").bodyid[0] == m.body("trunk").id
    for name in ("accelerometer", "gyro", "orientation", "gaitevo_accelerometer", "gaitevo_gyro"):
        assert m.sensor(name) is not None
    assert m.sensor("gaitevo_lf_touch").objid[0] == m.site("gaitevo_lf_touch").id
    assert m.site("gaitevo_lf_touch").bodyid[0] == m.body("FL_calf").id  # the unnamed sphere's body
    assert m.camera("tracking").bodyid[0] == m.body("trunk").id  # the robot's own parts come along
    assert trial.world.model.sensor("accelerometer").objid[0] == trial.world.model.site("imu").id


def test_its_physics_is_kept_and_what_is_not_its_own_is_listed(trial):
    m, d = trial.world.model, trial.world.data
    assert m.opt.timestep == 0.002 and m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.impratio == 100
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    r = trial.robot
    trial.world.place(r.standing_rad, np.zeros(0), *r.layout.start[:2], r.stance_height_m(0.265, 0.265), 0.0)
    calves = {m.body(f"{leg}_calf").id for leg in ("FL", "FR", "RL", "RR")}
    contacts = [d.contact[i] for i in range(d.ncon) if m.geom_bodyid[d.contact[i].geom].max() in calves]
    assert len(contacts) == 4  # the four feet stand on the carpet
    assert all(c.friction[0] == pytest.approx(0.4) and c.dim == 6 for c in contacts)  # its own, not 1.0
    changes = r.spec.model_changes
    assert any("control period 8 ms" in line for line in changes)
    assert any(line.startswith("PD gains kp") and "derived" in line for line in changes)
    assert not any("timestep" in line or "cone" in line or "impratio" in line for line in changes)


def test_it_stands_and_walks_its_derived_default_gait_on_a_field_of_its_size(trial):
    r = trial.robot
    assert r.scale == pytest.approx(2.85, abs=0.01) and r.field_scale == pytest.approx(r.scale)
    assert r.spec.course_m == pytest.approx(r.scale) and r.layout.half_width_m == pytest.approx(0.5 * r.scale)
    carpet = trial.world.model.geom("carpet")
    assert carpet.size[:2] * 2 == pytest.approx([6.0 * r.scale, 4.0 * r.scale])
    result = trial.walk("locus", r.gait_space("locus").defaults, r.settings(seed=1))
    assert not result.fell and result.cut_reason is None
    assert 0.2 < result.true_speed_m_s < 1.0
    assert 0.5 < result.peak_joint_speed_rad_s < 30.1  # within the motors' no-load speed
    assert 0.0 <= result.torque_limit_fraction < 0.05


def test_the_speed_torque_limit_falls_to_nothing_at_the_no_load_speed():
    limit = SpeedTorque(np.array([30.0]), np.array([20.0]))
    assert [b.tolist() for b in limit.bounds(np.array([0.0]))] == [[-20.0], [20.0]]
    assert [b.tolist() for b in limit.bounds(np.array([15.0]))] == [[-20.0], [10.0]]  # brakes at full torque
    assert [b.tolist() for b in limit.bounds(np.array([-30.0]))] == [[0.0], [20.0]]


def test_a_foot_as_a_body_and_an_offset_is_the_same_foot(tmp_path, trial):
    path = _variant(
        tmp_path, 'foot_body = "FL_calf"', 'foot_body = "FL_calf"\nfoot_offset_m = [0, 0, -0.213]'
    )
    frames = build_world(path, field=False).leg_frames()[0]
    ours = trial.world.leg_frames()[0]
    assert frames.foot == pytest.approx(ours.foot) and frames.foot_radius_m == pytest.approx(0.022)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (  # the maker's RL read as right hind
            '["RL_hip_joint", "RL_thigh_joint", "RL_calf_joint"]\nfoot_body = "RL_calf"\n\n[legs.rh]\n'
            'joints = ["RR_hip_joint", "RR_thigh_joint", "RR_calf_joint"]\nfoot_body = "RR_calf"',
            '["RR_hip_joint", "RR_thigh_joint", "RR_calf_joint"]\nfoot_body = "RR_calf"\n\n[legs.rh]\n'
            'joints = ["RL_hip_joint", "RL_thigh_joint", "RL_calf_joint"]\nfoot_body = "RL_calf"',
            r"legs.lh is a left leg, but its hip \(joint 'RR_hip_joint'\) lies on the right.*RL is rear left",
        ),
        ("front_y_m = 0.08", "front_y_m = -0.08", r"standing.front_y_m is -0.08.*outward from each hip"),
        ("[motor]", "[motor]\nki = 1.0", r"unknown key 'ki' in \[motor\]; known: kp, kd, no_load_speed"),
        ("[motor]", "[motor]\nkd = 0.5", r"\[motor\] needs both kp and kd.*or neither"),
        ("[motor]", "[motor]\nkp = 20\nkd = 14", r"unstable.*give kd in \[\d\.\d+, \d+(\.\d+)?\]"),
        (
            'foot_body = "FL_calf"',
            'foot_body = "FL_thigh"',
            "body 'FL_thigh' has 0 sphere geoms.*foot_offset_m",
        ),
        ('foot_body = "FL_calf"', 'foot_body = "FL_calf"\nfoot = 1', r"unknown key 'foot' in \[legs.lf\]"),
    ],
)
def test_what_a_user_gets_wrong_is_refused_with_the_fix(tmp_path, old, new, message):
    path = _variant(tmp_path, old, new)
    with pytest.raises(ProfileError, match=f"robot profile '{path}'.*{message}"):
        robot(path)


def test_a_name_the_field_uses_is_refused_naming_element_file_and_fix(tmp_path):
    xml = XML.read_text().replace(
        '<geom type="box" size="0.19 0.07 0.057" group="3"/>',
        '<geom name="carpet" type="box" size="0.19 0.07 0.057" group="3"/>',
    )
    path = _variant(tmp_path, "[motor]", "[motor]", xml=xml)
    with pytest.raises(
        ProfileError, match=r"changed.xml' names one of its geoms 'carpet', which the field uses.*rename"
    ):
        build_world(path)


def test_errors_print_their_brackets_verbatim(tmp_path):
    path = _variant(tmp_path, "[motor]", "[motor]\nki = 1.0")
    result = CliRunner().invoke(agent_app, ["describe", "--robot", path])
    assert result.exit_code == 2
    assert "unknown key 'ki' in [motor]; known: kp, kd, no_load_speed_rad_s, peak_torque_nm" in " ".join(
        result.output.split()
    )


def test_describe_tells_the_base_station_what_is_not_the_models_own():
    result = CliRunner().invoke(agent_app, ["describe", "--robot", str(MAKERDOG)])
    assert result.exit_code == 0, result.output
    spec = json.loads(result.output)
    assert spec["course_m"] == pytest.approx(2.85, abs=0.01)
    assert any("derived" in line for line in spec["model_changes"])


def test_the_base_stations_errors_print_their_brackets_verbatim():
    from basestation.cli import app as station_app

    result = CliRunner().invoke(station_app, ["evolve", "--strategy-option", "[motor]=1", "--agents", "0"])
    assert result.exit_code == 2
    assert "error: unknown option '[motor]' for strategy 'ga'" in result.output
