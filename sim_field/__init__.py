"""The world: the RoboCup field, the robots, their sensors and cameras, MuJoCo stepping and rendering.

Knows nothing of networks or evolution; usable alone from a notebook: ``build_world(robot="ers7")``. A robot
is a profile (sim_field.profile, docs/robot_profiles.md): an MJCF file and how to walk it.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering on the CPU; must precede importing mujoco

from sim_field.errors import ProfileError, WorldError
from sim_field.profile import LEGS, RobotProfile, load_profile, robot_names
from sim_field.world import LegFrames, Sensors, TruePose, World, build_world

__all__ = [
    "LEGS",
    "LegFrames",
    "ProfileError",
    "RobotProfile",
    "Sensors",
    "TruePose",
    "World",
    "WorldError",
    "build_world",
    "load_profile",
    "robot_names",
]
