"""Seed 001's biped: the model stands, its leg IK inverts its FK, without feedback it falls, with roll
feedback it walks, and while walking the oscillators keep the seed's phase relations."""

import math

import numpy as np
import pytest

import sim_field
from protocol import BIPED, ProtocolError
from robot_agent.biped import kinematics
from robot_agent.biped.figures import WALKING, write_figures
from robot_agent.biped.gait import FREQUENCY_HZ, HIP_X_M, BipedGait
from robot_agent.cpg.coordination import phase_difference
from robot_agent.robots import known_robots, robot
from robot_agent.trial import Trial
from sim_field import WorldError, biped, build_world

BIPED_ROBOT = robot("biped")
WALK = BIPED_ROBOT.settings(time_limit_s=11.0)


@pytest.fixture(scope="module")
def trial():
    return Trial(BIPED_ROBOT)


def walk(trial, gains, seed=0, **hooks):
    return trial.walk("biped", gains, WALK.replace(seed=seed), **hooks)


def test_every_robot_resolves_through_one_registry_with_one_interface():
    assert sim_field.known_robots()[:2] == known_robots()[:2] == ("biped", "ers7")  # built in first
    ers7 = robot("ers7")
    assert BIPED_ROBOT.name == "biped" and ers7.default_kind == "locus"
    assert BIPED_ROBOT.spec.course == "fixed_time" and ers7.spec.course == "distance"
    assert BIPED_ROBOT.fitnesses == ("true",) and ers7.fitnesses == ("vision", "true")
    with pytest.raises(WorldError, match=r"unknown robot 'hexapod': .*\(known: biped, ers7"):
        build_world(robot="hexapod")
    with pytest.raises(WorldError, match=r"unknown robot 'hexapod': .*\(known: biped, ers7"):
        robot("hexapod")
    with pytest.raises(ProtocolError, match=r"roll_hip_y must be in \[-5.0, 5.0\] 1/rad, got 9.0"):
        BipedGait({**BIPED.defaults, "roll_hip_y": 9.0})
    with pytest.raises(ProtocolError, match="robot 'biped' walks gait kinds biped, got 'locus'"):
        BIPED_ROBOT.engine("locus", {})


def test_the_biped_stands_on_its_servos():
    world = build_world(robot="biped", field=False)
    m = world.model
    torso = m.body("torso").id
    mass = sum(m.body_mass[i] for i in range(m.nbody) if m.body_rootid[i] == torso)
    assert mass == pytest.approx(4.3, abs=0.01) and m.nu == 12
    for name, (low, high) in biped.joint_limits_rad().items():
        np.testing.assert_allclose(m.joint(name).range, (low, high), atol=1e-6)
    gait = BipedGait(BIPED.defaults)
    world.place(gait.standing_joints(), np.zeros(0), 0.0, 0.0, gait.stance_height_m() + 0.002, 0.0)
    world.step(750)  # 3 s
    pose, sensors = world.true_pose(), world.sensors()
    assert pose.up_z > 0.999 and pose.z_m == pytest.approx(gait.stance_height_m(), abs=0.01)
    assert sensors.foot_contact.tolist() == [True, True] and sensors.leg_joints_rad.shape == (2, 6)
    assert sensors.accelerometer_m_s2[2] == pytest.approx(9.81, abs=0.3)
    np.testing.assert_allclose(sensors.leg_joints_rad, gait.standing_joints(), atol=0.03)


def test_ik_round_trip_and_the_fk_is_the_mujoco_model():
    rng = np.random.default_rng(0)
    reach = biped.THIGH + biped.SHANK
    ankles = rng.uniform((-0.09, -0.06, -0.235), (0.09, 0.06, -0.12), (300, 3))
    length = np.linalg.norm(ankles, axis=1)
    inside = (length < kinematics.MAX_EXTENSION * reach) & (length > kinematics.MIN_EXTENSION * reach)
    assert inside.sum() > 200
    for ankle in ankles[inside]:
        yaw = rng.uniform(-0.4, 0.4)
        q = kinematics.inverse(ankle, yaw)
        reached, foot = kinematics.forward(q)
        np.testing.assert_allclose(reached, ankle, atol=1e-9)
        np.testing.assert_allclose(foot, kinematics.rot("z", yaw), atol=1e-9)  # the sole stays flat
    world = build_world(robot="biped", field=False)
    q = np.array([[0.2, 0.1, -0.5, 0.9, -0.3, 0.05], [-0.1, -0.15, 0.2, 0.4, -0.1, 0.1]])
    world.place(q, np.zeros(0), 0.0, 0.0, 1.0, 0.0)
    for i, leg in enumerate(biped.LEGS):
        hip = world.data.xpos[world.model.body(f"{leg}_hip_yaw_link").id]
        ankle = world.data.xpos[world.model.body(f"{leg}_ankle_link").id]
        np.testing.assert_allclose(ankle - hip, kinematics.forward(q[i])[0], atol=1e-9)


def test_without_feedback_the_biped_falls_within_10_s_and_with_roll_feedback_it_walks(trial):
    for seed in range(3):
        result = walk(trial, BIPED.defaults, seed)
        assert result.fell and result.cut_reason == "fall" and result.duration_s < 10.0, result
    walked = walk(trial, WALKING)
    assert not walked.fell and walked.cut_reason is None and walked.duration_s == pytest.approx(11.0)
    assert walked.speed_m_s > 0.25


def test_while_walking_the_oscillators_keep_the_seeds_phase_relations(trial):
    """O3 (foot x) in phase with O1 (hip x), O2 (hip y) a quarter cycle ahead, O4 (foot z) at twice the
    frequency, highest at mid-step; the foot is down at every support switch, and there the hip x
    trajectory (in the stance ankle's frame) is inverted: the hip always moves forward over the stance
    foot, from -HIP_X_M to +HIP_X_M, while O1 itself, the modified Hip x of Fig. 13, stays continuous."""
    t, y, hip_x, foot_z, step = [], [], [], [], []
    engine = BIPED_ROBOT.engine("biped", WALKING)

    def record(world, walk_time_s):
        t.append(walk_time_s)
        y.append(engine.cpg.bank.y.copy())
        hip_x.append(engine.pelvis_m[0])
        foot_z.append(engine.swing_m[2])
        step.append(engine.step)

    result = trial.run(engine, WALK.replace(seed=1), on_control_step=record)
    assert not result.fell
    t, y, hip_x, foot_z, step = map(np.asarray, (t, y, hip_x, foot_z, step))
    walking = t > 2.0
    period = 1.0 / FREQUENCY_HZ
    relations = ((2, 0.0, period), (1, math.pi / 2, period), (3, math.pi / 2, period / 2))
    for target, desired, target_period in relations:
        _, diff = phase_difference(t[walking], y[walking, 0], y[walking, target], target_period)
        error = np.angle(np.exp(1j * (diff - desired)))
        assert np.abs(error).max() < 0.35, (target, error)  # O4 is compared at O1's upward crossings
    switches = np.flatnonzero(np.diff(step) > 0) + 1
    switches = switches[t[switches] > 2.0]
    assert len(switches) >= 2 * 7 and np.all(np.diff(step[switches]) == 1)  # every step of 9 s, in turn
    assert np.all(foot_z[switches - 1] < 0.003)  # double support at the switch (eq. 12)
    assert np.all(hip_x[switches - 1] > 0.7 * HIP_X_M) and np.all(hip_x[switches] < -0.7 * HIP_X_M)
    slope = 2 * math.pi * FREQUENCY_HZ * trial.control_period_s  # a unit sine's largest change a step
    assert np.abs(np.diff(y[walking, 0])).max() < 1.3 * slope  # O1 has no jump at the switches
    mid = walking & (np.abs(hip_x) < 0.1 * HIP_X_M)
    assert foot_z[mid].min() > 0.5 * foot_z.max()  # the swing foot is high as the hip passes the ankle


def test_the_fig18_plot_is_written(tmp_path):
    (path,) = write_figures(tmp_path / "figs")
    assert path.name == "fig18_feedback.png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
