"""The speed trial: from a standing start, walk a gait across the field and measure its speed, V = S / t.

Shape of a trial (seed 000's fitness):
1. the robot is placed standing at the start pose (with a small seeded placement error) and settles;
2. the gait ramps in from standing over ``ramp_s`` (stride and lift grow linearly from zero);
3. the robot marks where it believes it is, then walks a course of length ``course_m`` along its starting
   heading; it stops when it believes it has crossed the finish line, and the speed is the course length
   over the time it took (crossing times interpolated between control steps);
4. time-cutting: a fall (from the accelerometer), leaving the course (beyond ``course_half_width_m`` of the
   course line), the time limit, a diverging simulation, (given ``must_beat_m_s``) a hopeless walk, or (with
   vision) a robot that is lost end the trial early, with that as the cut reason; the speed is then the
   progress along the course over the time walked. A walk is hopeless once its time on the course exceeds
   ``course_m / must_beat_m_s``: from then on it cannot beat that speed, so it cannot survive selection. A
   robot is lost once its position estimate's standard deviation exceeds ``lost_sd_m``: it has seen too
   little for too long (a gait that pitches the head up at the sky, say), and odometry alone would carry
   the estimate across the finish at the gait's nominal speed whatever the feet do. A lost robot cannot
   tell how far it walked, so its measured speed is 0 (the true one is recorded as always).

"Believes" is the point: with ``measure="vision"`` the positions come from the robot's own vision and
self-localisation (robot_agent.perception), as in the paper; with ``measure="true"`` from the ground truth.
The ground-truth speed over the same interval is always recorded beside it, as ``true_speed_m_s``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

import numpy as np

from robot_agent.drive import Drive
from robot_agent.engines import make_engine
from robot_agent.perception import FallDetector, Perception
from robot_agent.robot import Robot
from sim_field import RobotProfile, Sensors, World, build_world
from sim_field.camera import HeadCamera
from sim_field.ers7 import CONTROL_PERIOD_S

MEASURES = ("vision", "true")
START_SD = (0.03, 0.03, 0.03)  # how well the robot knows where it was put: m, m, rad
DIVERGENCE_CHECK_EVERY = 5  # control steps between checks that the simulation is still sound (40 ms)
PLACE_GAP_M = 0.003  # the feet are put this far above the carpet (the ERS-7's; scaled by robot size)


@dataclass(frozen=True)
class TrialConfig:
    """How a trial is run. Distances in m, times in s, start pose in field coordinates (x m, y m, yaw rad).

    The course is as long as asked whatever the robot; the distances of placement (noise) and of leaving
    the course (``course_half_width_m``) are the ERS-7's, and scale with the robot's size (Robot.scale)."""

    course_m: float = 2.0
    ramp_s: float = 1.0
    settle_s: float = 0.3
    time_limit_s: float = 15.0
    start: tuple[float, float, float] = (-1.5, 0.0, 0.0)
    placement_noise_m: float = 0.01
    placement_noise_rad: float = 0.02
    camera_hz: float = 30.0  # head camera frame rate (0: no camera, only with measure="true")
    measure: str = "vision"  # where positions come from: the robot's vision or the ground truth
    course_half_width_m: float = 0.5
    lost_sd_m: float = 0.25  # position standard deviation beyond which the robot is lost (vision only)

    def __post_init__(self) -> None:
        for name, low, high in (
            ("course_m", 0.05, 10.0),
            ("ramp_s", 0.0, 60.0),
            ("settle_s", 0.0, 10.0),
            ("time_limit_s", 0.1, 600.0),
            ("camera_hz", 0.0, 60.0),
            ("course_half_width_m", 0.05, 5.0),
            ("lost_sd_m", 0.01, 10.0),
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value <= high):
                raise ValueError(f"{name} must be in [{low}, {high}], got {value!r}")
        if self.measure not in MEASURES:
            raise ValueError(f"measure must be one of {', '.join(MEASURES)}, got {self.measure!r}")
        if self.measure == "vision" and self.camera_hz <= 0:
            raise ValueError("measure='vision' needs the camera: camera_hz must be > 0")


def placement(cfg: TrialConfig, rng: np.random.Generator, scale: float = 1.0) -> tuple[float, float, float]:
    """Where the robot is put: the start pose plus the seeded placement error (x m, y m, yaw rad), the
    position error scaled with the robot's size."""
    x = cfg.start[0] + rng.normal(0.0, cfg.placement_noise_m * scale)
    y = cfg.start[1] + rng.normal(0.0, cfg.placement_noise_m * scale)
    return x, y, cfg.start[2] + rng.normal(0.0, cfg.placement_noise_rad)


def walk_schedule(cfg: TrialConfig, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Every control step's walk time (s, from dt to the time limit) and ramp-in amplitude (0..1)."""
    t_walk = np.arange(1, round(cfg.time_limit_s / dt) + 1) * dt
    amplitude = np.clip(t_walk / cfg.ramp_s, 0.0, 1.0) if cfg.ramp_s > 0 else np.ones_like(t_walk)
    return t_walk, amplitude


def along_across(position, mark, heading: np.ndarray) -> tuple[float, float]:
    """(along, across) from ``mark`` to ``position`` (x, y), m, for a course along the unit ``heading``
    (across: positive to the left)."""
    d = np.asarray(position) - mark
    return float(d @ heading), float(d[1] * heading[0] - d[0] * heading[1])


def stop_reason(
    world: World, falls: FallDetector, sensors: Sensors, step: int, dt: float
) -> tuple[str, str] | None:
    """Why a walk must end after control step ``step`` whatever it measures: ("diverged", why) if the
    simulation is no longer sound (checked every DIVERGENCE_CHECK_EVERY steps), ("fall", "") if the robot's
    accelerometer says it fell; else None."""
    reason = world.diverged() if step % DIVERGENCE_CHECK_EVERY == 0 else None
    if reason:
        return "diverged", reason
    if falls.update(sensors.accelerometer_m_s2, dt):
        return "fall", ""
    return None


@dataclass(frozen=True)
class TrialResult:
    """What a trial found. Speeds in m/s along the course, durations in s."""

    speed_m_s: float  # the speed the robot measured itself: the fitness
    true_speed_m_s: float  # the ground truth over the same interval, for validation
    fell: bool
    cut_reason: str | None  # None: walked the course; or messages.CUT_REASONS' "fall", "lost", ...
    duration_s: float  # simulated walking time, ramp-in included
    wall_s: float  # wall-clock time the trial took
    detail: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class _Course:
    """Progress along the course line from the mark, in the robot's belief and in truth, over time."""

    mark: np.ndarray
    true_mark: np.ndarray
    heading: np.ndarray
    t_mark: float
    previous: tuple[float, float, float]  # (time s, believed progress m, true progress m)

    def progress(self, position, mark) -> tuple[float, float]:
        """(along, across) the course from ``mark``, m."""
        return along_across(position, mark, self.heading)


class Trial:
    """Runs trials in one world, reused between trials (building a world costs more than resetting it)."""

    def __init__(
        self,
        config: TrialConfig | None = None,
        world: World | None = None,
        robot: str | RobotProfile = "ers7",
    ) -> None:
        """A trial runner for ``world``, else a new field with ``robot`` (a profile name or path)."""
        self.config = config or TrialConfig()
        self.world = world or build_world(robot, robot_pose=self.config.start)
        self.robot = Robot.from_world(self.world)
        self.substeps = max(1, round(CONTROL_PERIOD_S / self.world.model.opt.timestep))
        self.control_period_s = self.substeps * self.world.model.opt.timestep
        self.drive = Drive(self.world, self.substeps)
        self.perception: Perception | None = None  # the last trial's, for videos and diagnostics
        self._camera: HeadCamera | None = None  # made on first use, kept for the world's lifetime

    def close(self) -> None:
        """Release the camera's renderer (the world itself needs no closing)."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    def run(
        self,
        params: Mapping[str, object],
        seed: int = 0,
        must_beat_m_s: float | None = None,
        on_control_step: Callable[[World, float], None] | None = None,
        keep_frames: bool = False,
        kind: str = "locus",
    ) -> TrialResult:
        """Walk one gait of a kind (ProtocolError if the kind or its parameters are bad) and measure it.

        ``on_control_step(world, walk_time_s)`` is called after every control step (for videos, pushes);
        ``keep_frames`` keeps the head camera's frames and sightings on ``self.perception``.
        """
        started = time.perf_counter()
        cfg = self.config
        if cfg.camera_hz > 0 and (self.world.camera is None or self.robot.head_low.size != 3):
            raise ValueError(
                f"robot {self.robot.name!r} has no camera on a pan-tilt head (its profile's camera and "
                "head_joints): walk it with measure 'true' and the camera off"
            )
        engine = make_engine(kind, params, self.robot)
        world, scale = self.world, self.robot.scale
        rng = np.random.default_rng(seed)
        world.rng = np.random.default_rng(rng.integers(2**63))
        x0, y0, yaw0 = placement(cfg, rng, scale)
        standing, head = engine.standing_joints(), np.zeros(self.robot.head_low.size)
        world.place(standing, head, x0, y0, engine.stance_height_m() + PLACE_GAP_M * scale, yaw0)

        dt = self.control_period_s
        t_walk, amplitude = walk_schedule(cfg, dt)
        walk_steps = t_walk.size
        engine.start(t_walk, amplitude)
        odometry_m = amplitude * engine.nominal_speed_m_s() * dt  # what the walk engine believes it walks
        for _ in range(round(cfg.settle_s / dt)):
            self.drive.step(standing, head)

        camera_every = max(1, round(1.0 / (cfg.camera_hz * dt))) if cfg.camera_hz > 0 else 0
        perception = None
        if camera_every:
            self._camera = self._camera or HeadCamera(world)
            perception = Perception(self._camera, cfg.start, START_SD, camera_every, keep_frames)
        self.perception = perception
        believed = (lambda _: perception.position()) if cfg.measure == "vision" else _true_position
        falls = FallDetector()
        heading = np.array([math.cos(cfg.start[2]), math.sin(cfg.start[2])])
        deadline_s = cfg.course_m / must_beat_m_s if must_beat_m_s and must_beat_m_s > 0 else math.inf

        course: _Course | None = None
        cut, fell, detail, finish = "time", False, "", None
        sensors = world.sensors()
        half_width_m = cfg.course_half_width_m * scale
        lost_sd_m = cfg.lost_sd_m * scale if perception is not None and cfg.measure == "vision" else math.inf
        k = 0
        for k in range(walk_steps):
            self.drive.step(engine.targets(k, sensors), head)
            t = t_walk[k]
            sensors = world.sensors()
            if perception is not None:
                head = perception.step(odometry_m[k], dt, t, sensors)
            if on_control_step is not None:
                on_control_step(world, t)
            stop = stop_reason(world, falls, sensors, k, dt)
            if stop:
                (cut, detail), fell = stop, stop[0] == "fall"
                break
            if lost_sd_m < math.inf and (sd_m := perception.filter.position_sd_m) > lost_sd_m:
                cut, detail = "lost", f"position estimate's sd {sd_m:.2f} m"
                break
            if course is None:
                if t >= cfg.ramp_s - 1e-9:
                    course = _Course(
                        np.asarray(believed(world)),
                        np.asarray(_true_position(world)),
                        heading,
                        t,
                        (t, 0.0, 0.0),
                    )
                continue
            along, across = course.progress(believed(world), course.mark)
            true_along, _ = course.progress(_true_position(world), course.true_mark)
            if along >= cfg.course_m:
                finish = (course.previous, (t, along, true_along))
                cut = None
                break
            course.previous = (t, along, true_along)
            if abs(across) > half_width_m:
                cut = "course"
                break
            if t - course.t_mark > deadline_s:
                cut = "hopeless"
                break

        speed, true_speed = _speeds(course, finish, cfg.course_m)
        if cut == "diverged":
            speed = true_speed = 0.0
        elif cut == "lost":
            speed = 0.0
        return TrialResult(
            speed_m_s=float(speed),
            true_speed_m_s=float(true_speed),
            fell=fell,
            cut_reason=cut,
            duration_s=float(t_walk[min(k, walk_steps - 1)]),
            wall_s=time.perf_counter() - started,
            detail=detail,
        )


def _true_position(world: World) -> tuple[float, float]:
    pose = world.true_pose()
    return pose.x_m, pose.y_m


def _speeds(course: _Course | None, finish, course_m: float) -> tuple[float, float]:
    """(believed, true) speed along the course, m/s: over the interpolated finish crossing if there was one,
    else over the progress made until the trial was cut."""
    if course is None:
        return 0.0, 0.0  # cut before the course began: no progress to speak of
    if finish is not None:
        (t_a, s_a, st_a), (t_b, s_b, st_b) = finish
        frac = (course_m - s_a) / (s_b - s_a) if s_b > s_a else 1.0
        elapsed = t_a + frac * (t_b - t_a) - course.t_mark
        return course_m / elapsed, (st_a + frac * (st_b - st_a)) / elapsed
    t, along, true_along = course.previous
    elapsed = t - course.t_mark
    return (along / elapsed, true_along / elapsed) if elapsed > 0 else (0.0, 0.0)


def run_trial(
    params: Mapping[str, object],
    seed: int = 0,
    config: TrialConfig | None = None,
    kind: str = "locus",
    robot: str = "ers7",
) -> TrialResult:
    """One trial of a gait in a fresh world with the robot (a profile name or path)."""
    return Trial(config, robot=robot).run(params, seed=seed, kind=kind)
