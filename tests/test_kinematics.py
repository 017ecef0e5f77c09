"""Leg kinematics from the model: FK is MuJoCo's, IK inverts it over random reachable targets, a target out of
reach ends at the nearest point within the limits, and the IK of a whole trial is cheap."""

import time
from pathlib import Path

import numpy as np
import pytest

from protocol import LOCUS
from robot_agent.locus_gait import LocusGait
from robot_agent.robots import robot as resolve
from sim_field import LEGS, build_world

BIGDOG = str(Path(__file__).parents[1] / "examples" / "robots" / "bigdog" / "bigdog.toml")
ROBOTS = ["ers7", BIGDOG]  # pitch-abduction-knee with mirrored axes; abduction-thigh-knee


@pytest.mark.parametrize("robot", ROBOTS)
def test_forward_kinematics_matches_the_mujoco_model(robot):
    world = build_world(robot, field=False)
    legs = resolve(robot).legs
    rng = np.random.default_rng(1)
    for _ in range(5):
        joints = rng.uniform(world.leg_low, world.leg_high)
        world.place(joints, np.zeros(world.head_low.size), 0.0, 0.0, 0.5, 0.0)
        torso = world.data.xpos[world.root_body]
        for i, name in enumerate(LEGS):
            spec = world.profile.legs[name]
            foot = (
                world.data.geom(spec.foot_geom).xpos
                if spec.foot_geom
                else world.data.site(spec.foot_site).xpos
            )
            np.testing.assert_allclose(legs[i].forward(joints[i]), foot - torso - legs[i].root, atol=1e-12)


@pytest.mark.parametrize("robot", ROBOTS)
def test_ik_round_trip_over_random_reachable_targets(robot):
    """FK(IK(p)) == p within 1e-4 m (in practice 1e-6) for feet put anywhere by joint angles within limits."""
    rng = np.random.default_rng(2)
    for leg in resolve(robot).legs:
        targets = leg.forward(rng.uniform(leg.low, leg.high, (500, 3)))
        joints, miss = leg.inverse(targets)
        assert np.all(joints >= leg.low) and np.all(joints <= leg.high)
        reached = leg.forward(joints)
        assert np.abs(reached - targets).max() < 1e-6 and miss.max() < 1e-6, leg.name


def test_the_default_gait_needs_no_clamping_and_its_ik_is_cheap():
    """The hand-tuned gait's feet are all reached exactly, and a 15 s trial's plan costs milliseconds."""
    robot = resolve("ers7")
    gait = LocusGait(LOCUS.defaults, robot)
    t = np.arange(1, 1876) * 0.008
    feet = gait.feet(t, np.clip(t, 0.0, 1.0))
    for i, leg in enumerate(robot.legs):
        _, miss = leg.inverse(feet[:, i], robot.standing_rad[i])
        assert miss.max() < 1e-9, leg.name
    started = time.perf_counter()
    gait.start(t, np.clip(t, 0.0, 1.0))
    assert time.perf_counter() - started < 0.2


def test_a_target_out_of_reach_ends_at_the_nearest_point_within_the_limits():
    robot = resolve("ers7")
    leg = robot.legs[LEGS.index("lf")]
    far = np.array([0.0, 0.0, -0.5])
    joints, miss = leg.inverse(far, robot.standing_rad[0])
    foot = leg.forward(joints)
    assert np.linalg.norm(foot) == pytest.approx(leg.length_m, abs=1e-4)  # the leg stretched towards it
    assert miss == pytest.approx(0.5 - leg.length_m, abs=1e-4)
    assert np.all(joints >= leg.low) and np.all(joints <= leg.high)
