"""The head camera sees the field's colours, noisy as a real camera: facing a beacon or a goal, its colours
fill the view."""

import math

import numpy as np
import pytest

from protocol import LOCUS
from robot_agent import vision
from robot_agent.locus_gait import LocusGait
from sim_field import build_world, field
from sim_field.camera import HeadCamera

_CLASS = {
    "carpet": vision.CARPET,
    "yellow": vision.YELLOW,
    "skyblue": vision.SKYBLUE,
    "pink": vision.PINK,
}


def _fraction(frame, colour_name):
    """Fraction of pixels that the robot's colour table names as this field colour."""
    return float(np.mean(vision.segment(frame) == _CLASS[colour_name]))


@pytest.fixture(scope="module")
def world():
    return build_world()


def _look_at(world, x, y, target_x, target_y):
    gait = LocusGait(LOCUS.defaults)
    yaw = math.atan2(target_y - y, target_x - x)
    world.place(gait.standing_joints(), np.zeros(3), x, y, 0.115, yaw)
    world.step(25)
    with HeadCamera(world) as camera:
        return camera.frame()


@pytest.mark.parametrize("beacon", field.BEACONS, ids=lambda b: b.name)
def test_facing_a_beacon_shows_its_two_band_colours(world, beacon):
    frame = _look_at(world, beacon.x * 0.4, beacon.y * 0.4, beacon.x, beacon.y)
    assert frame.shape == (160, 208, 3) and frame.dtype == np.uint8
    for colour in {beacon.top, beacon.bottom}:
        assert _fraction(frame, colour) > 0.002, colour
    other_goal = {"yellow", "skyblue"} - {beacon.top, beacon.bottom}
    assert _fraction(frame, other_goal.pop()) < 0.001


@pytest.mark.parametrize("goal", ["yellow", "skyblue"])
def test_facing_a_goal_shows_its_colour_on_green_carpet(world, goal):
    gx, gy = field.GOALS[goal]
    frame = _look_at(world, gx * 0.5, 0.0, gx, gy)
    assert _fraction(frame, goal) > 0.02
    assert _fraction(frame, "carpet") > 0.2
    other = "skyblue" if goal == "yellow" else "yellow"
    assert _fraction(frame, other) < 0.001
