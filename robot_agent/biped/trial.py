"""The biped's speed trial: stand, ramp the gait in, walk for a fixed time, measure the forward speed.

Shape of a trial (robot_agent.trial's, for a robot without a camera):
1. the biped is placed standing on a flat floor at the start pose (with a small seeded placement error)
   and settles;
2. the gait ramps in over ``ramp_s`` (every trajectory's amplitude grows linearly from zero);
3. at the end of the ramp the start is marked; the biped then walks for the rest of ``time_limit_s``, a
   fixed walk of ``time_limit_s - ramp_s``. Its speed is the ground-truth progress along the starting
   heading over that fixed walk time, also when the trial is cut: a biped that falls after 5 s of a 29 s
   walk is credited with what it walked in those 5 s over 29 s, so among falls the one that walked further
   ranks higher. The biped has no camera, so positions are the ground truth (``measure`` must be "true");
   ``course_m`` is not used (the walk is fixed in time, not in length);
4. a fall (the torso's accelerometer tilted past 55 degrees for 0.15 s: robot_agent.perception's
   FallDetector), leaving the lane (beyond ``course_half_width_m`` of the course line) or a diverging
   simulation cut the trial, with that reason. basestation.outcomes ranks a fall below every walk that did
   not fall, and a walk out of its lane below every completed one.
``must_beat_m_s`` is accepted and ignored: a fixed-time walk's speed is known only at its end, so there is
no hopeless cut.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

import numpy as np

from robot_agent.biped.gait import BipedGait
from robot_agent.perception import FallDetector
from robot_agent.trial import (
    TrialConfig,
    TrialResult,
    along_across,
    placement,
    stop_reason,
    walk_schedule,
)
from sim_field import World, build_world
from sim_field.biped import CONTROL_PERIOD_S

SETTLE_HEIGHT_M = 0.002  # placed this far above the floor


def biped_config(**overrides: object) -> TrialConfig:
    """A TrialConfig for the biped: a 30 s walk (1 s ramp) from x = -2 m on a flat floor, no camera, ground
    truth, a lane 2 m each side; overrides as keywords."""
    values = {
        "time_limit_s": 31.0,
        "camera_hz": 0.0,
        "measure": "true",
        "start": (-2.0, 0.0, 0.0),
        "course_half_width_m": 2.0,
        **overrides,
    }
    return TrialConfig(**values)


class BipedTrial:
    """Runs biped trials in one world (a flat floor), reused between trials."""

    def __init__(self, config: TrialConfig | None = None, world: World | None = None) -> None:
        self.config = config or biped_config()
        self.world = world or build_world(robot="biped", field=False, robot_pose=self.config.start)
        self.substeps = max(1, round(CONTROL_PERIOD_S / self.world.model.opt.timestep))
        self.control_period_s = self.substeps * self.world.model.opt.timestep
        self.engine: BipedGait | None = None  # the last trial's, for figures and tests

    def run(
        self,
        params: Mapping[str, object],
        seed: int = 0,
        must_beat_m_s: float | None = None,
        on_control_step: Callable[[World, float], None] | None = None,
        keep_frames: bool = False,
        kind: str = BipedGait.kind,
    ) -> TrialResult:
        """Walk one biped gait (ProtocolError for bad parameters, ValueError for another kind or a vision
        measure) and measure it. ``on_control_step(world, walk_time_s)`` runs after every control step;
        ``must_beat_m_s`` and ``keep_frames`` (no camera) are accepted for robot_agent.trial.Trial's
        interface and unused."""
        started = time.perf_counter()
        cfg = self.config
        if kind != BipedGait.kind:
            raise ValueError(f"the biped walks gait kind {BipedGait.kind!r}, got {kind!r}")
        if cfg.measure != "true":
            raise ValueError("the biped has no camera: its trials measure the ground truth (measure='true')")
        self.engine = engine = BipedGait(params)
        world = self.world
        rng = np.random.default_rng(seed)
        world.rng = np.random.default_rng(rng.integers(2**63))
        x0, y0, yaw0 = placement(cfg, rng)
        z0 = engine.stance_height_m() + SETTLE_HEIGHT_M
        world.place(engine.standing_joints(), np.zeros(0), x0, y0, z0, yaw0)

        dt = self.control_period_s
        t_walk, amplitude = walk_schedule(cfg, dt)
        walk_steps = t_walk.size
        engine.start(t_walk, amplitude)
        for _ in range(round(cfg.settle_s / dt)):
            world.step(self.substeps)

        falls = FallDetector()
        heading = np.array([math.cos(cfg.start[2]), math.sin(cfg.start[2])])
        mark: np.ndarray | None = None
        along = 0.0  # progress along the heading since the mark, m
        cut, fell, detail = None, False, ""
        sensors = world.sensors()
        k = 0
        for k in range(walk_steps):
            world.set_joint_targets(engine.targets(k, sensors))
            world.step(self.substeps)
            t = float(t_walk[k])
            sensors = world.sensors()
            if on_control_step is not None:
                on_control_step(world, t)
            stop = stop_reason(world, falls, sensors, k, dt)
            if stop:
                (cut, detail), fell = stop, stop[0] == "fall"
                break
            pose = world.true_pose()
            position = np.array([pose.x_m, pose.y_m])
            if mark is None:
                if t >= cfg.ramp_s - 1e-9:
                    mark = position
                continue
            along, across = along_across(position, mark, heading)
            if abs(across) > cfg.course_half_width_m:
                cut = "course"
                break
        walk_s = cfg.time_limit_s - cfg.ramp_s
        speed = along / walk_s if walk_s > 0 and cut != "diverged" else 0.0
        return TrialResult(
            speed_m_s=float(speed),
            true_speed_m_s=float(speed),
            fell=fell,
            cut_reason=cut,
            duration_s=float(t_walk[min(k, walk_steps - 1)]),
            wall_s=time.perf_counter() - started,
            detail=detail,
        )
