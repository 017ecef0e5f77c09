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

How the physics is stepped does not change the walk: with no hook, an engine that has a ``roll`` (every
engine here: the locus gait plays its plan, the CPG and biped engines run their kernels) runs with the
physics in compiled code (robot_agent.closed_loop) ROLL_STEPS control steps at a time, or with the head
camera on from one frame to the next, and is judged step by step afterwards, its perception moving with
each step and looking at each frame (``Trial._roll``): bit for bit the walk of the step-by-step loop at a
fraction of its cost (tests/test_trial.py checks that both ways agree).

With domain randomisation the robot senses late (robot_agent.latency): its engine and perception act on
IMU readings and camera frames some control steps old, in both ways of stepping alike; the judge reads the
accelerometer as it is.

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
from robot_agent import closed_loop
from robot_agent.closed_loop import SOUND, Record
from robot_agent.courses import COURSES, Course
from robot_agent.engines import WalkEngine
from robot_agent.evaluation import TrialResult
from robot_agent.latency import ImuDelay, latency_steps
from robot_agent.perception import FallDetector, Perception
from robot_agent.robots import Layout, Robot
from sim_field import World, native
from sim_field.camera import HeadCamera
from sim_field.world import IMU_NOISE_SD, NON_FINITE, UNSTABLE

START_SD = (0.03, 0.03, 0.03)  # how well the robot knows where it was put: m, m, rad
DIVERGENCE_CHECK_EVERY = 5  # control steps between checks that the simulation is still sound
ROLL_STEPS = 32  # control steps rolled in compiled code at once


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


def _sound() -> None:
    """A rolled step's simulation was sound."""


def _non_finite() -> str:
    return NON_FINITE


def _unstable() -> str:
    return UNSTABLE


HEALTH = {SOUND: _sound, closed_loop.NON_FINITE: _non_finite, closed_loop.UNSTABLE: _unstable}


class _Judge:
    """What ends a walk, step by step, whichever way the physics was stepped: a diverging simulation
    (checked every DIVERGENCE_CHECK_EVERY steps), a fall (the accelerometer), a lost robot (measuring by
    vision: ``perception``'s position sd over lost_sd_m), then the course (started at the end of the
    ramp). ``step`` gives None to walk on, else (cut reason or None for a finished walk, fell, detail)."""

    def __init__(
        self,
        settings: TrialSettings,
        dt: float,
        course: Course,
        perception: Perception | None,
        lost_sd_m: float,
    ) -> None:
        self.settings, self.dt, self.course, self.perception = settings, dt, course, perception
        self.lost_sd_m = lost_sd_m if perception is not None else math.inf
        self.falls = FallDetector()

    def step(
        self, k: int, t: float, accelerometer_m_s2, diverged: Callable[[], str | None], believed, true_xy
    ) -> tuple[str | None, bool, str] | None:
        """After control step k at walk time t (s): the walk's end, or None."""
        if k % DIVERGENCE_CHECK_EVERY == 0 and (reason := diverged()):
            return "diverged", False, reason
        if self.falls.update(accelerometer_m_s2, self.dt):
            return "fall", True, ""
        if self.lost_sd_m < math.inf and (sd_m := self.perception.filter.position_sd_m) > self.lost_sd_m:
            return "lost", False, f"position estimate's sd {sd_m:.2f} m"
        course = self.course
        if not course.started:
            if t >= self.settings.ramp_s - 1e-9:
                course.start(t, believed, true_xy)
            return None
        verdict = course.update(t, believed, true_xy)
        if verdict is None:
            return None
        return (None if verdict == "finished" else verdict), False, ""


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
        self.latency_steps = 0  # the last trial's sensor latency, control steps
        self._camera: HeadCamera | None = None  # made on first use, kept for the world's lifetime

    def close(self) -> None:
        """Release the camera's renderer (the world itself needs no closing)."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None

    def schedule(self, settings: TrialSettings) -> tuple[np.ndarray, np.ndarray]:
        """The trial's control-step times (s) and ramp-in amplitudes: what the engine is started with."""
        return walk_schedule(settings, self.control_period_s)

    def _roll(
        self,
        engine: WalkEngine,
        t_walk: np.ndarray,
        sensors,
        judge: _Judge,
        delay: ImuDelay,
        perception: Perception | None = None,
        odometry: list[float] | None = None,
    ) -> tuple[tuple[str | None, bool, str] | None, int]:
        """Walk an engine that rolls (its ``roll``: engine and physics in compiled code,
        robot_agent.closed_loop) a chunk of control steps at a time from what the robot senses now
        (``sensors``), its IMU as late as ``delay``, judging each step as the step-by-step loop does, with
        the same noise draws: the same walk, bit for bit. Without a camera a chunk is ROLL_STEPS long;
        with one (``perception``, ``odometry`` m a step) every chunk ends at a step that takes a frame, so
        the frame sees the world as it is at the chunk's end, or looks at one, so that the head targets it
        gives hold through the next chunk. (end, k of the end), or (None, the plan's length)."""
        world, n = self.world, t_walk.size
        physics = world.physics()
        last = (sensors.accelerometer_m_s2, sensors.gyro_rad_s, sensors.foot_contact)
        # with a camera, frames at steps 0, every, 2 every, ...: chunks [0, 1), [1, every + 1), ..., each
        # also ending where a frame is looked at (latency steps after it was taken) and the head re-aimed
        if perception is None:
            starts = range(0, n, ROLL_STEPS)
        else:
            every, late = perception.camera_every, perception.latency_steps
            ends = sorted({*range(0, n, every), *range(late, n, every)})  # takes_frame or looks
            starts = [0, *(k + 1 for k in ends if k + 1 < n)]
        for k0, k1 in zip(starts, [*starts[1:], n], strict=True):
            if perception is not None:
                world.set_joint_targets(None, perception.head_targets)
            record = Record.empty(k1 - k0, physics)
            record.accelerometer[0], record.gyro[0], record.contact[0] = last
            noise = world.rng.standard_normal((k1 - k0, 6)) * IMU_NOISE_SD  # World.sensors' draws
            engine.roll(k0, physics, self.drive.substeps, noise, record, delay.history)
            end = self._judge_chunk(judge, k0, t_walk, record, delay, perception, odometry)
            if end is not None:
                return end
            last = (record.accelerometer[-1], record.gyro[-1], record.contact[-1])
        return None, n

    def _judge_chunk(
        self,
        judge: _Judge,
        k0: int,
        t_walk: np.ndarray,
        record: Record,
        delay: ImuDelay,
        perception: Perception | None,
        odometry: list[float] | None,
    ) -> tuple[tuple[str | None, bool, str], int] | None:
        """Judge a rolled chunk's steps k0... in order (the Record's rows after its first: accelerometer
        readings m/s^2, health, true (x, y) m, physics state and sensor readings a step), the robot's
        perception moving with them (its IMU as late as ``delay``) and its camera taking or looking at a
        frame at the chunk's last step, and log what
        the joints did up to its end; at the step that ends the walk, the world is put back in its state
        then and (end, k) given; None to walk on."""
        # the chunk's readings as plain floats at once: the judge runs at every step
        accelerometer_rows, states, sensordata = (
            record.accelerometer[1:],
            record.states[1:],
            record.sensordata[1:],
        )
        accelerometers, health = accelerometer_rows.tolist(), record.health[1:].tolist()
        true_xy = record.true_xy[1:].tolist()
        times = t_walk[k0 : k0 + len(health)].tolist()
        vision = judge.perception is not None  # measuring by vision: the judge holds the perception
        if perception is not None:
            felt, gyro = delay.perceived(accelerometer_rows, record.gyro[1:])
            yaw_rates, dt = gyro[:, 2].tolist(), self.control_period_s
        for i, xy in enumerate(true_xy):
            believed = xy
            if perception is not None:
                perception.move(odometry[k0 + i], dt, yaw_rates[i], felt[i])
                if perception.takes_frame(k0 + i) or perception.looks(k0 + i):  # the chunk's last step
                    perception.look(k0 + i, times[i], self.world.head_joints_rad())  # the world is there
                if vision:
                    believed = perception.position()
            end = judge.step(k0 + i, times[i], accelerometers[i], HEALTH[health[i]], believed, xy)
            if end is not None:
                self.world.restore(states[i])
                self._log_joints(states[: i + 1], sensordata[: i + 1])
                return end, k0 + i
        self._log_joints(states, sensordata)
        return None

    def _log_joints(self, states: np.ndarray, sensordata: np.ndarray) -> None:
        """Log rolled steps' joint speeds (from their physics states) and torques in the drive's JointLog."""
        world = self.world
        self.drive.log_sensors(states[:, 1 + world.model.nq + world.leg_dof], sensordata)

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
        sensor_latency_steps: int | None = None,
    ) -> TrialResult:
        """Walk an engine of this robot's and measure it (ValueError for a camera the robot lacks, or a
        latency that is not a whole number of steps >= 0).

        ``on_control_step(world, walk_time_s)`` is called after every control step (for videos, pushes);
        ``keep_frames`` keeps the head camera's frames and sightings on ``self.perception``;
        ``sensor_latency_steps`` sets the IMU's latency in control steps (robot_agent.latency), else it is
        the trial's draw (0 unless the settings randomise); ``self.latency_steps`` keeps the last trial's.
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
        world.conditions.apply(
            **settings.conditions.to_map(), heading_rad=layout.start[2], seed=settings.seed
        )
        dt = self.control_period_s
        if sensor_latency_steps is None:
            sensor_latency_steps = latency_steps(settings.seed, settings.conditions.randomise, dt)
        delay = ImuDelay(sensor_latency_steps)
        self.latency_steps = delay.steps
        t_walk, amplitude = self.schedule(settings)
        walk_steps = t_walk.size
        engine.start(t_walk, amplitude)  # first: an engine may solve its standing pose with the plan
        standing, head = engine.standing_joints(), np.zeros(robot.head_joints)
        world.place(standing, head, x0, y0, engine.stance_height_m() + layout.place_gap_m, yaw0)
        for _ in range(round(layout.settle_s / dt)):
            self.drive.step(standing, head)
        self.drive.log.reset()  # what the joints do on the walk itself

        perception = odometry_m = None
        if settings.camera_hz > 0:
            camera_every = max(1, round(1.0 / (settings.camera_hz * dt)))
            self._camera = self._camera or HeadCamera(world)
            perception = Perception(
                self._camera, layout.start, START_SD, camera_every, keep_frames, delay.steps
            )
            odometry_m = amplitude * engine.nominal_speed_m_s() * dt  # what the engine believes it walks
        self.perception = perception
        vision = perception is not None and settings.fitness == "vision"
        heading = np.array([math.cos(layout.start[2]), math.sin(layout.start[2])])
        course = COURSES[robot.defaults.course](settings, heading, layout.half_width_m)
        judge = _Judge(settings, dt, course, perception if vision else None, layout.lost_sd_m)

        sensors = world.sensors()
        delay.start(sensors)
        end, k = None, 0
        rolls = hasattr(engine, "roll") and native.AVAILABLE and not self.drive.motor
        odometry = odometry_m.tolist() if perception is not None else None
        if rolls and on_control_step is None:
            end, k = self._roll(engine, t_walk, sensors, judge, delay, perception, odometry)
        else:
            times = t_walk.tolist()  # floats: the judge and the course do arithmetic on them every step
            for k in range(walk_steps):
                self.drive.step(engine.targets(k, sensors), head)
                t = times[k]
                felt = world.sensors()
                sensors = delay.sensors(felt)  # what the engine and the perception act on
                if perception is not None:
                    head = perception.step(odometry[k], dt, t, sensors)
                if on_control_step is not None:
                    on_control_step(world, t)
                true_xy = world.true_xy()
                believed = perception.position() if vision else true_xy
                accelerometer = felt.accelerometer_m_s2.tolist()  # floats: cheaper for the judge
                end = judge.step(k, t, accelerometer, world.diverged, believed, true_xy)
                if end is not None:
                    break
        cut, fell, detail = end if end is not None else (course.timeout_cut, False, "")
        k = min(k, walk_steps - 1)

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
            duration_s=float(t_walk[k]),
            wall_s=time.perf_counter() - started,
            detail=detail,
            **self.drive.log.summary(),
        )
