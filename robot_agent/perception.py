"""The robot's own sense of where it is and whether it stands: vision, localisation, head control, IMU.

``Perception`` is what a real Aibo runs beside its walk: every control step it integrates the walk's
odometry into the pose filter and points the head at the next landmark it expects to see; every camera
frame it recognises landmarks and corrects the filter. ``FallDetector`` reads only the accelerometer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robot_agent import vision
from robot_agent.localisation import PoseFilter, wrap
from sim_field import Sensors
from sim_field.camera import HeadCamera

CAMERA_HEIGHT_M = 0.22  # about where the camera sits above the carpet while walking
LANDMARK_CENTRE_HEIGHT_M = {"beacon": 0.30, "goal": 0.16}  # what the head aims at
GLANCE_S = 0.4  # how long the head stays on one landmark before it looks at the next
MAX_PAN_RAD = math.radians(80.0)  # landmarks further round than this are not looked for
UP_TIME_CONSTANT_S = 0.3  # low-pass of the accelerometer that finds the vertical under a trot's jolts


class HeadController:
    """Looks at the landmarks the robot expects around it, one after the other, GLANCE_S each.

    From the pose estimate it predicts each landmark's bearing; those within reach of the pan joint are
    visited in order of bearing, so the head sweeps between them like an Aibo's does while it walks.
    """

    def __init__(
        self, landmarks: dict[str, tuple[float, float]], head_low: np.ndarray, head_high: np.ndarray
    ) -> None:
        self.landmarks = landmarks
        self.head_low, self.head_high = head_low, head_high  # neck tilt, pan, head tilt limits, rad
        self._index = -1
        self._next_switch_s = 0.0
        self.target: str | None = None

    def head_targets(self, pose: tuple[float, float, float], time_s: float) -> np.ndarray:
        """Neck tilt, head pan, head tilt targets (rad) for the current pose estimate."""
        x, y, heading = pose
        visible = []
        for name, (lx, ly) in self.landmarks.items():
            bearing = wrap(math.atan2(ly - y, lx - x) - heading)
            if abs(bearing) < MAX_PAN_RAD:
                visible.append((bearing, name, math.hypot(lx - x, ly - y)))
        if not visible:
            self.target = None
            return np.zeros(3)
        visible.sort()
        if time_s >= self._next_switch_s:
            self._index += 1
            self._next_switch_s = time_s + GLANCE_S
        bearing, self.target, distance = visible[self._index % len(visible)]
        height = LANDMARK_CENTRE_HEIGHT_M["beacon" if self.target.startswith("beacon") else "goal"]
        tilt = math.atan2(height - CAMERA_HEIGHT_M, distance)
        return np.clip(np.array([0.0, bearing, tilt]), self.head_low, self.head_high)


class FallDetector:
    """A fall seen by the accelerometer alone: gravity's direction, low-passed, tilted too far from the
    body's z axis for long enough. Standing, the accelerometer reads +9.81 m/s^2 along body z."""

    def __init__(self, tilt_deg: float = 55.0, hold_s: float = 0.15, time_constant_s: float = 0.08) -> None:
        self.cos_tilt = math.cos(math.radians(tilt_deg))
        self.hold_s = hold_s
        self.time_constant_s = time_constant_s
        self._gravity: tuple[float, float, float] | None = None  # m/s^2, in the body frame
        self._tilted_s = 0.0

    def update(self, accelerometer_m_s2, dt_s: float) -> bool:
        """Feed one reading (three floats, or an array of them); True once the robot has been tilted over
        for hold_s. (Plain float arithmetic: it runs at every control step, and gives numpy's results
        element by element.)"""
        ax, ay, az = accelerometer_m_s2
        if self._gravity is None:
            gx, gy, gz = float(ax), float(ay), float(az)
        else:
            alpha = dt_s / (self.time_constant_s + dt_s)
            gx, gy, gz = self._gravity
            gx, gy, gz = gx + alpha * (ax - gx), gy + alpha * (ay - gy), gz + alpha * (az - gz)
        self._gravity = (gx, gy, gz)
        norm = math.sqrt(gx * gx + gy * gy + gz * gz)
        if norm > 1e-6 and gz / norm > self.cos_tilt:  # upright
            self._tilted_s = 0.0
            return False
        self._tilted_s += dt_s
        return self._tilted_s >= self.hold_s


@dataclass
class Sighting:
    """One camera frame, what was recognised in it and the pose believed after it, for videos."""

    time_s: float
    frame: np.ndarray
    observations: list[vision.Observation]
    estimate: tuple[float, float, float]  # x m, y m, heading rad


class Perception:
    """Vision-based self-localisation while walking: odometry predicts, landmarks correct, the head looks.

    ``start_pose`` is where the robot believes it was placed (x m, y m, heading rad) and ``start_sd`` how
    sure it is. ``camera_every`` is the number of control steps between camera frames; a frame is looked at
    ``latency_steps`` control steps after it was taken (robot_agent.latency): its landmarks, recognised as
    the frame and the head were then, correct the pose filter that many steps later, and the head is
    re-aimed then. The camera belongs to the caller (a renderer costs milliseconds to make, so a trial
    runner keeps one for its world).
    """

    def __init__(
        self,
        camera: HeadCamera,
        start_pose: tuple[float, float, float],
        start_sd: tuple[float, float, float],
        camera_every: int,
        keep_frames: bool = False,
        latency_steps: int = 0,
    ) -> None:
        self.landmarks = vision.landmark_positions()
        self.filter = PoseFilter(self.landmarks, start_pose, start_sd)
        self.head = HeadController(self.landmarks, camera.world.head_low, camera.world.head_high)
        self.camera = camera
        self.camera_model = vision.CameraModel(camera.world, (camera.width_px, camera.height_px))
        self.camera_every = camera_every
        self.latency_steps = latency_steps
        self.keep_frames = keep_frames
        self._taken: list[tuple[int, float, np.ndarray, list[vision.Observation]]] = []  # not yet looked at
        self.sightings: list[Sighting] = []
        self.observations = 0
        self._step = 0
        self.head_targets = np.zeros(3)  # neck tilt, head pan, head tilt (rad): re-aimed every frame
        self._gravity = np.array([0.0, 0.0, 9.81])  # low-passed accelerometer: the vertical, body frame

    def step(self, forward_m: float, dt_s: float, time_s: float, sensors: Sensors) -> np.ndarray:
        """One control step of dt_s: odometry ``forward_m`` (m along the body's x), the gyro's turn, on
        every camera_every-th step from the first a frame taken, and the frames due looked at (``look``);
        returns the head joint targets to command."""
        self.move(forward_m, dt_s, sensors.gyro_rad_s[2], sensors.accelerometer_m_s2)
        self.look(self._step, time_s, sensors.head_joints_rad)
        self._step += 1
        return self.head_targets

    def move(self, forward_m: float, dt_s: float, yaw_rate_rad_s: float, accelerometer_m_s2) -> None:
        """A control step's dead reckoning: odometry ``forward_m`` (m along the body's x) and the gyro's
        yaw rate (rad/s) over dt_s predict the pose; the accelerometer (m/s^2) updates the vertical."""
        self.filter.predict(forward_m, yaw_rate_rad_s * dt_s, dt_s)
        self._gravity += min(1.0, dt_s / UP_TIME_CONSTANT_S) * (accelerometer_m_s2 - self._gravity)

    def takes_frame(self, step: int) -> bool:
        """Whether control step ``step`` (from 0) takes a camera frame."""
        return step % self.camera_every == 0

    def looks(self, step: int) -> bool:
        """Whether a frame is looked at, and the head re-aimed, at control step ``step``."""
        return step >= self.latency_steps and self.takes_frame(step - self.latency_steps)

    def look(self, step: int, time_s: float, head_joints_rad: np.ndarray) -> None:
        """Control step ``step`` (at time_s, s) of the camera: on a step that takes a frame, a frame of the
        world as it is now, its landmarks recognised with the head at head_joints_rad (rad); on a step that
        looks, the frame taken latency_steps ago: its landmarks correct the pose, and the head is re-aimed
        (``head_targets``)."""
        if self.takes_frame(step):
            frame = self.camera.frame()
            up = self._gravity / np.linalg.norm(self._gravity)
            seen = vision.observe(frame, head_joints_rad, self.camera_model, up)
            self._taken.append((step, time_s, frame, seen))
        if not self.looks(step):
            return
        _, taken_s, frame, seen = self._taken.pop(0)
        for observation in seen:
            self.filter.update(observation)
        self.observations += len(seen)
        if self.keep_frames:
            self.sightings.append(Sighting(taken_s, frame, seen, self.filter.pose))
        self.head_targets = self.head.head_targets(self.filter.pose, time_s)

    def position(self) -> tuple[float, float]:
        """The estimated position (x, y), m."""
        x, y, _ = self.filter.pose
        return x, y
