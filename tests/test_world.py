"""The world: field geometry by the 2005-2007 rules, the ERS-7-like robot, its sensors, and standing still."""

import math

import numpy as np
import pytest

from protocol import LOCUS
from robot_agent.locus_gait import LocusGait
from robot_agent.robots import robot
from sim_field import WorldError, build_world, ers7, field


@pytest.fixture(scope="module")
def world():
    return build_world()


def _geom_centre(world, name):
    return world.model.geom(name).pos


def test_robot_mass_and_joint_limits_are_the_ers7s(world):
    robot_mass = sum(world.model.body_mass[world.model.body(n).id] for n in _robot_bodies(world))
    assert robot_mass == pytest.approx(1.6, abs=0.05)
    expected = ers7.joint_limits_rad()
    for name, (low, high) in expected.items():
        np.testing.assert_allclose(world.model.joint(name).range, (low, high), atol=1e-6)
    assert (
        math.degrees(expected["lf_j2"][0]) == pytest.approx(-10) and math.degrees(expected["lf_j3"][1]) == 122
    )


def _robot_bodies(world):
    m = world.model
    torso = m.body("torso").id
    return [m.body(i).name for i in range(m.nbody) if m.body_rootid[i] == torso]


def test_leg_lengths_and_body_dimensions(world):
    m = world.model
    assert m.body("lf_lower").pos[2] == pytest.approx(-0.0695)
    assert m.geom("lf_foot").pos[2] == pytest.approx(-0.077)
    assert m.geom("lh_foot").pos[2] == pytest.approx(-0.083)
    lf, lh, rf = (m.body(n).pos for n in ("lf_upper", "lh_upper", "rf_upper"))
    assert lf[0] - lh[0] == pytest.approx(0.130)
    assert lf[1] - rf[1] == pytest.approx(0.134)


def test_head_camera_matches_the_ers7(world):
    cam = world.model.camera("head_camera")
    assert cam.fovy[0] == pytest.approx(45.2)
    horizontal = 2 * math.degrees(math.atan(math.tan(math.radians(45.2 / 2)) * 208 / 160))
    assert horizontal == pytest.approx(56.9, abs=0.2)


def test_goals_beacons_and_lines_are_where_the_rules_put_them(world):
    d = world.data
    back = d.geom("goal_yellow_back").xpos
    assert back[0] == pytest.approx(2.70 + 0.30 + 0.01) and back[1] == 0
    left, right = d.geom("goal_skyblue_left").xpos, d.geom("goal_skyblue_right").xpos
    assert left[1] - right[1] - 2 * 0.01 == pytest.approx(0.80)  # 80 cm between the inner faces
    assert world.model.geom("goal_yellow_back").size[2] * 2 == pytest.approx(0.30)
    for b in field.BEACONS:
        top = d.geom(f"{b.name}_top").xpos
        assert (abs(top[0]), abs(top[1])) == (pytest.approx(1.35), pytest.approx(1.80 + 0.15))
        assert top[2] + world.model.geom(f"{b.name}_top").size[1] == pytest.approx(0.40)
    assert len({(b.top, b.bottom) for b in field.BEACONS}) == 4  # every beacon is unique
    assert d.geom("line_halfway").xpos[0] == pytest.approx(0.0)
    assert abs(d.geom("line_side_left").xpos[1]) == pytest.approx(1.80)
    assert abs(d.geom("line_goal_yellow").xpos[0]) == pytest.approx(2.70)
    assert world.model.geom("line_halfway").size[1] * 2 == pytest.approx(0.025)
    assert d.geom("line_box_yellow_front").xpos[0] == pytest.approx(2.70 - 0.65)
    ring, inside = world.model.geom("line_circle").size[0], world.model.geom("circle_inside").size[0]
    assert ((ring + inside) / 2, ring - inside) == (pytest.approx(0.18), pytest.approx(0.025))  # 36 cm circle
    assert d.geom("circle_inside").xpos[2] + world.model.geom("circle_inside").size[2] < 0.001  # under lines
    assert world.model.geom("carpet").size[:2] * 2 == pytest.approx([6.0, 4.0])


def test_robot_stands_for_ten_seconds_and_its_sensors_say_so():
    world = build_world(seed=4)
    gait = LocusGait(LOCUS.defaults, robot("ers7"))
    p = gait.params
    world.place(gait.standing_joints(), np.zeros(3), 0.0, 0.0, p["rear_height_m"] + ers7.FOOT_RADIUS, 0.0)
    start = world.true_pose()
    lowest = np.inf
    for _ in range(int(10.0 / 0.008)):
        world.step(2)
        pose = world.true_pose()
        lowest = min(lowest, pose.z_m, pose.up_z)
    end = world.true_pose()
    assert end.up_z > 0.99 and lowest > 0.08
    assert math.hypot(end.x_m - start.x_m, end.y_m - start.y_m) < 0.01
    s = world.sensors()
    assert s.foot_contact.all()
    assert s.accelerometer_m_s2[2] == pytest.approx(9.81, abs=0.3)
    assert np.abs(s.gyro_rad_s).max() < 0.05
    np.testing.assert_allclose(s.leg_joints_rad, gait.standing_joints(), atol=0.1)


def test_bad_world_arguments_are_refused():
    with pytest.raises(WorldError, match="unknown robot 'aibo'"):
        build_world(robot="aibo")
    with pytest.raises(WorldError, match=r"timestep must be in \[0.0005, 0.005\] s, got 0.02"):
        build_world(timestep=0.02)
