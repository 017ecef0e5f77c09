"""Self-localisation from the head camera: the filter finds the robot from a wrong guess; the time cuts."""

import math

import numpy as np
import pytest

from protocol import LOCUS
from robot_agent.localisation import PoseFilter
from robot_agent.locus_gait import LocusGait
from robot_agent.perception import FallDetector, Perception
from robot_agent.robots import robot
from robot_agent.trial import Trial
from robot_agent.vision import Observation, landmark_positions
from sim_field import build_world
from sim_field.camera import HeadCamera


def test_filter_converges_on_a_standing_robot_from_a_wrong_guess():
    """The robot stands at (-0.8, 0.4) facing 20 degrees left; it believes it is 0.6 m and 30 degrees off.
    Looking around with its head for 4 s must bring the estimate to within 10 cm and 5 degrees."""
    world = build_world(seed=3)
    true_pose = (-0.8, 0.4, math.radians(20))
    world.place(
        LocusGait(LOCUS.defaults, robot("ers7")).standing_joints(),
        np.zeros(3),
        true_pose[0],
        true_pose[1],
        0.115,
        true_pose[2],
    )
    with HeadCamera(world) as camera:
        guess = (-1.3, 0.1, math.radians(-10))
        perception = Perception(camera, guess, (0.8, 0.8, 0.8), camera_every=4)
        head = np.zeros(3)
        for step in range(500):
            world.set_joint_targets(world.data.ctrl[:12].reshape(4, 3), head)
            world.step(2)
            head = perception.step(0.0, 0.008, step * 0.008, world.sensors())
    x, y, heading = perception.filter.pose
    pose = world.true_pose()
    assert math.hypot(x - pose.x_m, y - pose.y_m) < 0.10
    assert abs(math.degrees(heading - pose.yaw_rad)) < 5.0
    assert perception.filter.position_sd_m < 0.1 and perception.observations > 20


def test_filter_rejects_an_impossible_observation():
    f = PoseFilter(landmark_positions(), (0.0, 0.0, 0.0), sd=(0.02, 0.02, 0.02), scale_sd=0.01)
    wild = Observation(
        "beacon_yellow_left",
        bearing_rad=-2.5,
        distance_m=0.3,
        bearing_sd_rad=0.03,
        distance_sd_m=0.02,
        blob=None,
    )
    assert not f.update(wild) and f.rejected == 1
    assert f.pose == (0.0, 0.0, 0.0)


def test_fall_detector_needs_a_sustained_tilt():
    detector = FallDetector()
    upright, on_side = np.array([0.0, 0.0, 9.81]), np.array([0.0, 9.81, 0.5])
    assert not any(detector.update(upright, 0.008) for _ in range(100))
    assert not any(detector.update(on_side, 0.008) for _ in range(12))  # a jolt, not a fall
    assert not any(detector.update(upright, 0.008) for _ in range(50))
    assert any(detector.update(on_side, 0.008) for _ in range(60))  # lying on its side


@pytest.fixture(scope="module")
def trial():
    return Trial(robot("ers7"))


def walk(trial, seed, must_beat_m_s=None):
    """The default gait over 2 m, measured by ground truth."""
    settings = trial.robot.settings("true", course_m=2.0, seed=seed, must_beat_m_s=must_beat_m_s)
    return trial.walk("locus", LOCUS.defaults, settings)


def test_hopeless_cut_stops_a_walk_that_cannot_beat_the_survivors(trial):
    plain = walk(trial, seed=2)
    cut = walk(trial, seed=2, must_beat_m_s=0.5)
    assert plain.cut_reason is None and cut.cut_reason == "hopeless"
    course_time = 2.0 / 0.5  # after this long on the 2 m course it cannot beat 0.5 m/s any more
    assert cut.duration_s == pytest.approx(1.0 + course_time, abs=0.02)
    assert cut.duration_s < plain.duration_s and cut.speed_m_s < 0.5


def test_hopeless_cut_leaves_a_walk_that_can_survive_alone(trial):
    plain = walk(trial, seed=2)
    easy = walk(trial, seed=2, must_beat_m_s=0.2)
    assert easy.cut_reason is None
    assert easy.speed_m_s == plain.speed_m_s and easy.duration_s == plain.duration_s
