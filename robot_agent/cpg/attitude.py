"""Body pitch and roll from the IMU: a complementary filter of the gyro's rates and the accelerometer's
gravity direction (Sensors: accelerometer in m/s^2, gyro in rad/s, body frame x forward, y left, z up).

Pitch is the rotation about the body's y axis, positive nose down; roll about its x axis, positive left
side up (yaw-pitch-roll order: at rest the accelerometer reads g (-sin p, sin r cos p, cos r cos p)).
The gyro is integrated for the short term; the tilt of the measured specific force, which also holds the
walk's own accelerations, corrects it with time constant ``time_constant_s``.
"""

from __future__ import annotations

import math

import numpy as np

from robot_agent.cpg.matsuoka import CpgError


class Attitude:
    """Pitch and roll, rad, updated once per control step."""

    def __init__(self, time_constant_s: float = 0.5) -> None:
        if not (math.isfinite(time_constant_s) and time_constant_s > 0):
            raise CpgError(f"time_constant_s must be a positive number, got {time_constant_s!r}")
        self.time_constant_s = time_constant_s
        self.pitch_rad = 0.0
        self.roll_rad = 0.0
        self._started = False

    def update(
        self, accelerometer_m_s2: np.ndarray, gyro_rad_s: np.ndarray, dt_s: float
    ) -> tuple[float, float]:
        """Fold in one IMU reading taken dt_s after the last; the new (pitch, roll), rad."""
        ax, ay, az = (float(v) for v in accelerometer_m_s2)
        pitch_acc = math.atan2(-ax, math.hypot(ay, az))
        roll_acc = math.atan2(ay, az)
        if not self._started:
            self.pitch_rad, self.roll_rad, self._started = pitch_acc, roll_acc, True
            return self.pitch_rad, self.roll_rad
        w = self.time_constant_s / (self.time_constant_s + dt_s)
        self.pitch_rad = w * (self.pitch_rad + float(gyro_rad_s[1]) * dt_s) + (1 - w) * pitch_acc
        self.roll_rad = w * (self.roll_rad + float(gyro_rad_s[0]) * dt_s) + (1 - w) * roll_acc
        return self.pitch_rad, self.roll_rad
