"""The speed trial, one loop for every robot: stand, ramp the gait in, walk a course, measure the speed.

``Trial(robot)`` runs trials of one robot (robot_agent.robots) in one world, reused between trials; a
trial is handed the walk engine and the TrialSettings (protocol: seed, time limit, ramp, camera, fitness,
must_beat_m_s, course length). Shape of a trial:
1. the robot is placed standing at its layout's start (robots.base.Layout), with a seeded placement error,
   and settles;
2. the gait ramps in from standing over ``ramp_s`` (its amplitude grows linearly from zero);
3. the robot's course (robot_agent.courses: a distance course, or a walk of fixed time) marks where the
   robot believes it is and decides, step by step, whether the walk is finished or cut and what its speed
   is;
4. whatever the course, a fall (the accelerometer: robot_agent.perception's FallDetector), a diverging
   simulation (speeds 0) or, measuring by vision, a robot that is lost end the walk early, with that as the
   cut reason. A robot is lost once its position estimate's standard deviation exceeds the layout's
   ``lost_sd_m``: it has seen too little for too long (a gait that pitches the head up at the sky, say),
   and odometry alone would carry the estimate across the finish at the gait's nominal speed whatever the
   feet do. A lost robot cannot tell how far it walked, so its measured speed is 0.

"Believes" is the point: with fitness "vision" the positions come from the robot's own head camera and
self-localisation (robot_agent.perception), as in the paper; with "true" from the ground truth. The
ground-truth speed over the same interval is always recorded beside it, as ``true_speed_m_s``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

import numpy as np

from protocol import TrialSettings
from robot_agent.courses import COURSES
from robot_agent.engines import WalkEngine
from robot_agent.evaluation import TrialResult
from robot_agent.perception import FallDetector, Perception
from robot_agent.robots import Layout, Robot
from sim_field import Sensors, World
from sim_field.camera import HeadCamera

START_SD = (0.03, 0.03, 0.03)  # how well the robot knows where it was put: m, m, rad
DIVERGENCE_CHECK_EVERY = 5  # control steps between checks that the simulation is still sound


def placement(layout: Layout, rng: np.random.Generator) -> tuple[float, float, float]:
    """Where the robot is put: the start pose plus the seeded placement error (x m, y m, yaw rad)."""
    x = layout.start[0] + rng.normal(0.0, layout.placement_noise_m)
    y = layout.start[1] + rng.normal(0.0, layout.placement_noise_m)
    return x, y, layout.start[2] + rng.normal(0.0, layout.placement_noise_rad)


def walk_schedule(settings: TrialSettings, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Every control step's walk time (s, from dt to the time limit) and ramp-in amplitude (0..1)."""
    t_walk = np.arange(1, round(settings.time_limit_s / dt) + 1) * dt
    ramp_s = settings.ramp_s
    amplitude = np.clip(t_walk / ramp_s, 0.0, 1.0) if ramp_s > 0 else np.ones_like(t_walk)
    return t_walk, amplitude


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


class Trial:
    """Runs trials of one robot in one world (its own, or ``world``), reused between trials (building a
    world costs more than resetting it); ``layout`` replaces the robot's (a benchmark's wider lane)."""

    def __init__(self, robot: Robot, world: World | None = None, layout: Layout | None = None) -> None:
        self.robot = robot
        self.layout = layout or robot.layout
        self.world = world or robot.build_world()
        self.drive = robot.drive(self.world)
        self.control_period_s = self.drive.substeps * self.world.model.opt.timestep
        self.perception: Perception | None = None  # the last trial's, for videos and diagnostics
        self._camera: HeadCamera | None = None  # made on first use, kept for the world's lifetime

    def close(self) -> None:
        """Release the camera's renderer (the world itself needs no closing)."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    def schedule(self, settings: TrialSettings) -> tuple[np.ndarray, np.ndarray]:
        """The trial's control-step times (s) and ramp-in amplitudes: what the engine is started with."""
        return walk_schedule(settings, self.control_period_s)

    def walk(self, kind: str, params: Mapping[str, object], settings: TrialSettings, **hooks) -> TrialResult:
        """Walk a gait of a kind (ProtocolError if the robot does not walk it or the parameters are bad);
        ``hooks`` as run's."""
        return self.run(self.robot.engine(kind, params), settings, **hooks)

    def run(
        self,
        engine: WalkEngine,
        settings: TrialSettings,
        on_control_step: Callable[[World, float], None] | None = None,
        keep_frames: bool = False,
    ) -> TrialResult:
        """Walk an engine of this robot's and measure it (ValueError for a camera the robot lacks).

        ``on_control_step(world, walk_time_s)`` is called after every control step (for videos, pushes);
        ``keep_frames`` keeps the head camera's frames and sightings on ``self.perception``.
        """
        started = time.perf_counter()
        robot, world, layout = self.robot, self.world, self.layout
        if settings.camera_hz > 0 and not robot.camera:
            raise ValueError(
                f"robot {robot.name!r} has no camera on a pan-tilt head: walk it with fitness 'true' and "
                "the camera off (camera_hz 0)"
            )
        rng = np.random.default_rng(settings.seed)
        world.rng = np.random.default_rng(rng.integers(2**63))
        x0, y0, yaw0 = placement(layout, rng)
        standing, head = engine.standing_joints(), np.zeros(robot.head_joints)
        world.place(standing, head, x0, y0, engine.stance_height_m() + layout.place_gap_m, yaw0)

        dt = self.control_period_s
        t_walk, amplitude = self.schedule(settings)
        walk_steps = t_walk.size
        engine.start(t_walk, amplitude)
        for _ in range(round(layout.settle_s / dt)):
            self.drive.step(standing, head)

        perception = odometry_m = None
        if settings.camera_hz > 0:
            camera_every = max(1, round(1.0 / (settings.camera_hz * dt)))
            self._camera = self._camera or HeadCamera(world)
            perception = Perception(self._camera, layout.start, START_SD, camera_every, keep_frames)
            odometry_m = amplitude * engine.nominal_speed_m_s() * dt  # what the engine believes it walks
        self.perception = perception
        vision = perception is not None and settings.fitness == "vision"
        lost_sd_m = layout.lost_sd_m if vision else math.inf
        falls = FallDetector()
        heading = np.array([math.cos(layout.start[2]), math.sin(layout.start[2])])
        course = COURSES[robot.defaults.course](settings, heading, layout.half_width_m)

        cut, fell, detail = course.timeout_cut, False, ""
        sensors = world.sensors()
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
            true_xy = world.true_xy()
            believed = perception.position() if vision else true_xy
            if not course.started:
                if t >= settings.ramp_s - 1e-9:
                    course.start(t, believed, true_xy)
                continue
            verdict = course.update(t, believed, true_xy)
            if verdict is not None:
                cut = None if verdict == "finished" else verdict
                break

        speed, true_speed = course.speeds(cut)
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
