"""The world: the RoboCup field, the robots, their sensors and cameras, MuJoCo stepping and rendering.

Knows nothing of networks or evolution; usable alone from a notebook: ``build_world(robot="ers7")``. A robot
is a built-in robot (the biped, sim_field.biped) or a profile (sim_field.profile, docs/robot_profiles.md):
an MJCF file and how to walk it. ``known_robots()`` lists both.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering on the CPU; must precede importing mujoco
# Mesa's llvmpipe rasterises in the rendering thread itself, with no worker threads to hand each frame to and
# wait for: a vision trial took 0.48 s instead of 0.64 s (2 render threads, Mesa's default on 2 cores) or
# 0.75 s (1 thread), with bit-identical frames. Must precede the first GL context.
os.environ.setdefault("LP_NUM_THREADS", "0")

from sim_field.errors import ProfileError, WorldError
from sim_field.profile import LEGS, RobotProfile, load_profile, robot_names
from sim_field.world import (
    BUILTIN,
    LegFrames,
    ProfileWorld,
    Sensors,
    TruePose,
    World,
    build_world,
    known_robots,
)

__all__ = [
    "BUILTIN",
    "LEGS",
    "LegFrames",
    "ProfileError",
    "ProfileWorld",
    "RobotProfile",
    "Sensors",
    "TruePose",
    "World",
    "WorldError",
    "build_world",
    "known_robots",
    "load_profile",
    "robot_names",
]
