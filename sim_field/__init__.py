"""The world: the RoboCup field, the robots, their sensors and cameras, MuJoCo stepping and rendering.

Knows nothing of networks or evolution; usable alone from a notebook: ``build_world(robot="ers7")``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering on the CPU; must precede importing mujoco

from sim_field.world import ROBOTS, Sensors, TruePose, World, WorldError, build_world

__all__ = ["ROBOTS", "Sensors", "TruePose", "World", "WorldError", "build_world"]
