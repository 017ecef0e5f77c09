"""The speed trial: from a standing start, walk a gait across the field and measure its speed.

Shape of a trial (seed 000's fitness, V = S / t):
1. the robot is placed standing at the start pose (with a small seeded placement error) and settles;
2. the gait ramps in from standing over ``ramp_s`` (stride and lift grow linearly from zero);
3. the robot marks where it is, then walks a course of length ``course_m`` along its starting heading; the
   speed is the course length over the time it took (crossing times interpolated between control steps);
4. a fall, a diverging simulation or the time limit ends the trial early, with that as the cut reason; the
   speed is then the progress along the course over the time walked.

Positions come from a ``PositionSource``; today that is the ground truth (``speed_m_s`` equals
``true_speed_m_s``), and the vision-based self-localisation replaces it without changing the trial's shape.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

import numpy as np

from robot_agent.locus_gait import LocusGait
from sim_field import World, build_world
from sim_field.ers7 import CONTROL_PERIOD_S, FOOT_RADIUS

FALL_UP_Z = 0.5  # torso tilted more than 60 degrees from upright counts as a fall
FALL_HEIGHT_M = 0.045  # torso centre this close to the carpet counts as a fall
HEAD_POSE_RAD = np.array([0.0, 0.0, 0.0])  # neck tilt, head pan, head tilt: looking straight ahead


@dataclass(frozen=True)
class TrialConfig:
    """How a trial is run. Distances in m, times in s, start pose in field coordinates (x m, y m, yaw rad)."""

    course_m: float = 1.0
    ramp_s: float = 1.0
    settle_s: float = 0.3
    time_limit_s: float = 12.0
    start: tuple[float, float, float] = (-1.5, 0.0, 0.0)
    placement_noise_m: float = 0.01
    placement_noise_rad: float = 0.02
    camera_hz: float = 0.0  # render the head camera at this rate (0: no camera)

    def __post_init__(self) -> None:
        for name, low, high in (
            ("course_m", 0.05, 10.0),
            ("ramp_s", 0.0, 60.0),
            ("settle_s", 0.0, 10.0),
            ("time_limit_s", 0.1, 600.0),
            ("camera_hz", 0.0, 60.0),
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value <= high):
                raise ValueError(f"{name} must be in [{low}, {high}], got {value!r}")


@dataclass(frozen=True)
class TrialResult:
    """What a trial found. Speeds in m/s along the course, durations in s."""

    speed_m_s: float  # the speed the robot measured itself: the fitness
    true_speed_m_s: float  # the ground truth, for validation
    fell: bool
    cut_reason: str | None  # None for a completed course; "fall", "time" or "diverged"
    duration_s: float  # simulated walking time, ramp-in included
    wall_s: float  # wall-clock time the trial took
    detail: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


PositionSource = Callable[[World], tuple[float, float]]


def true_position(world: World) -> tuple[float, float]:
    """The ground-truth torso position (x, y), m."""
    pose = world.true_pose()
    return pose.x_m, pose.y_m


class Trial:
    """Runs trials in one world, reused between trials (building a world costs more than resetting it)."""

    def __init__(
        self,
        config: TrialConfig | None = None,
        world: World | None = None,
        position_source: PositionSource = true_position,
    ) -> None:
        self.config = config or TrialConfig()
        self.world = world or build_world(robot_pose=self.config.start)
        self.position_source = position_source
        self.substeps = max(1, round(CONTROL_PERIOD_S / self.world.model.opt.timestep))
        self.control_period_s = self.substeps * self.world.model.opt.timestep

    def run(
        self,
        params: Mapping[str, object],
        seed: int = 0,
        on_control_step: Callable[[World, float], None] | None = None,
    ) -> TrialResult:
        """Walk one locus gait (ProtocolError if its parameters are bad) and measure it.

        ``on_control_step(world, walk_time_s)`` is called after every control step (for cameras, videos).
        """
        started = time.perf_counter()
        cfg = self.config
        gait = LocusGait(params)
        world = self.world
        rng = np.random.default_rng(seed)
        world.rng = np.random.default_rng(rng.integers(2**63))
        x0 = cfg.start[0] + rng.normal(0.0, cfg.placement_noise_m)
        y0 = cfg.start[1] + rng.normal(0.0, cfg.placement_noise_m)
        yaw0 = cfg.start[2] + rng.normal(0.0, cfg.placement_noise_rad)
        p = gait.params
        z0 = 0.5 * (p["front_height_m"] + p["rear_height_m"]) + FOOT_RADIUS + 0.003
        world.place(gait.standing_joints(), HEAD_POSE_RAD, x0, y0, z0, yaw0)

        settle_steps = round(cfg.settle_s / self.control_period_s)
        walk_steps = round(cfg.time_limit_s / self.control_period_s)
        t_walk = np.arange(1, walk_steps + 1) * self.control_period_s
        amplitude = np.clip(t_walk / cfg.ramp_s, 0.0, 1.0) if cfg.ramp_s > 0 else np.ones_like(t_walk)
        targets = gait.joint_targets(t_walk, amplitude)
        heading = np.array([math.cos(cfg.start[2]), math.sin(cfg.start[2])])

        for _ in range(settle_steps):
            world.step(self.substeps)
        camera_every = round(1.0 / (cfg.camera_hz * self.control_period_s)) if cfg.camera_hz > 0 else 0
        camera = None
        if camera_every:
            from sim_field.camera import HeadCamera

            camera = HeadCamera(world)

        def progress(pos: tuple[float, float], mark: np.ndarray) -> float:
            return float(np.dot(np.asarray(pos) - mark, heading))

        mark_measured = mark_true = None
        t_mark = 0.0
        prev = (0.0, 0.0, 0.0)  # walk time, measured progress, true progress at the previous step
        cut, fell, detail = "time", False, ""
        finish = None
        try:
            for k in range(walk_steps):
                world.set_joint_targets(targets[k])
                world.step(self.substeps)
                t = t_walk[k]
                if camera is not None and k % camera_every == 0:
                    camera.frame()
                if on_control_step is not None:
                    on_control_step(world, t)
                reason = world.diverged()
                if reason:
                    cut, detail = "diverged", reason
                    break
                pose = world.true_pose()
                if pose.up_z < FALL_UP_Z or pose.z_m < FALL_HEIGHT_M:
                    cut, fell = "fall", True
                    break
                if mark_measured is None:
                    if t >= cfg.ramp_s - 1e-9:
                        mark_measured = np.asarray(self.position_source(world))
                        mark_true = np.array([pose.x_m, pose.y_m])
                        t_mark = t
                        prev = (t, 0.0, 0.0)
                    continue
                s_meas = progress(self.position_source(world), mark_measured)
                s_true = progress((pose.x_m, pose.y_m), mark_true)
                if s_meas >= cfg.course_m:
                    finish = (prev, (t, s_meas, s_true))
                    cut = None
                    break
                prev = (t, s_meas, s_true)
        finally:
            if camera is not None:
                camera.close()

        duration = float(t_walk[min(k, walk_steps - 1)])
        if finish is not None:
            (t_a, s_a, st_a), (t_b, s_b, st_b) = finish
            frac = (cfg.course_m - s_a) / (s_b - s_a) if s_b > s_a else 1.0
            t_cross = t_a + frac * (t_b - t_a)
            elapsed = t_cross - t_mark
            speed = cfg.course_m / elapsed
            true_progress = st_a + frac * (st_b - st_a)
            true_speed = true_progress / elapsed
        elif mark_measured is not None and prev[0] > t_mark:
            elapsed = prev[0] - t_mark
            speed, true_speed = prev[1] / elapsed, prev[2] / elapsed
        else:
            speed = true_speed = 0.0  # cut before the course began: no progress to speak of
        if cut == "diverged":
            speed = true_speed = 0.0
        return TrialResult(
            speed_m_s=float(speed),
            true_speed_m_s=float(true_speed),
            fell=fell,
            cut_reason=cut,
            duration_s=duration,
            wall_s=time.perf_counter() - started,
            detail=detail,
        )


def run_trial(params: Mapping[str, object], seed: int = 0, config: TrialConfig | None = None) -> TrialResult:
    """One trial of a locus gait in a fresh world."""
    return Trial(config).run(params, seed=seed)
