"""Seed 001's biped as a Robot: one gait kind (its feedback gains, robot_agent.biped.gait), no camera, and a
fixed-time walk on a flat floor for its trial.

Its trial (robot_agent.trial with robot_agent.courses.FixedTimeWalk): the biped stands at x = -2 m, ramps
the gait in over 1 s and walks for the rest of the 31 s time limit; its speed is the ground-truth progress
along its heading over that fixed 30 s walk, also when the walk is cut (a fall after 5 s counts what it
walked in those 5 s over 30 s, so among falls the one that walked further ranks higher). Its lane is 2 m
either side; course_m is not used.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping

import numpy as np

from protocol import BIPED
from robot_agent.biped.gait import BipedGait
from robot_agent.robots.base import Layout, Robot, TrialDefaults
from sim_field import World, biped, build_world

DEFAULTS = TrialDefaults(course="fixed_time", course_m=10.0, vision_course_m=10.0, time_limit_s=31.0)
LAYOUT = Layout(start=(-2.0, 0.0, 0.0), place_gap_m=0.002, half_width_m=2.0)


class Biped(Robot):
    """Seed 001's child-sized biped (sim_field.biped)."""

    def _engine(self, kind: str, params: Mapping[str, object]) -> BipedGait:
        return BipedGait(params)

    def build_world(self, seed: int = 0) -> World:
        """A flat floor (no field) with the biped at its start."""
        return build_world(robot=self.name, field=False, robot_pose=self.layout.start, seed=seed)


@functools.cache
def make_biped() -> Biped:
    """The biped (made once per process)."""
    limits = biped.joint_limits_rad()
    names = tuple(tuple(f"{leg}_{j}" for j in biped.LEG_JOINTS) for leg in biped.LEGS)
    low, high = (np.array([[limits[n][k] for n in leg] for leg in names]) for k in (0, 1))
    return Biped(
        name="biped",
        spaces={BIPED.kind: BIPED},
        joint_names=names,
        low=low,
        high=high,
        head_joints=len(biped.HEAD_JOINTS),
        feet=len(biped.FEET),
        control_period_s=biped.CONTROL_PERIOD_S,
        camera=False,
        layout=LAYOUT,
        defaults=DEFAULTS,
        doc="seed 001's child-sized biped on a flat floor: ground-truth speed over a fixed walk "
        "(time_limit_s less the ramp; course_m unused), no camera",
        completed="walked the whole time",
    )
