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
from sim_field.jit import njit


@njit
def update(state: np.ndarray, accelerometer_m_s2: np.ndarray, gyro_rad_s: np.ndarray, dt_s: float) -> None:
    """Fold one IMU reading taken dt_s after the last into ``state`` (4,): pitch, roll (rad), started (0 or
    1: the first reading sets the angles from the accelerometer alone) and the time constant (s)."""
    ax, ay, az = accelerometer_m_s2[0], accelerometer_m_s2[1], accelerometer_m_s2[2]
    pitch_acc = math.atan2(-ax, math.hypot(ay, az))
    roll_acc = math.atan2(ay, az)
    if state[2] == 0.0:
        state[0], state[1], state[2] = pitch_acc, roll_acc, 1.0
        return
    w = state[3] / (state[3] + dt_s)
    state[0] = w * (state[0] + gyro_rad_s[1] * dt_s) + (1 - w) * pitch_acc
    state[1] = w * (state[1] + gyro_rad_s[0] * dt_s) + (1 - w) * roll_acc


class Attitude:
    """Pitch and roll, rad, updated once per control step."""

    def __init__(self, time_constant_s: float = 0.5) -> None:
        if not (math.isfinite(time_constant_s) and time_constant_s > 0):
            raise CpgError(f"time_constant_s must be a positive number, got {time_constant_s!r}")
        self.time_constant_s = time_constant_s
        self.state = np.array([0.0, 0.0, 0.0, time_constant_s])  # ``update``'s

    @property
    def pitch_rad(self) -> float:
        return float(self.state[0])

    @property
    def roll_rad(self) -> float:
        return float(self.state[1])

    def update(
        self, accelerometer_m_s2: np.ndarray, gyro_rad_s: np.ndarray, dt_s: float
    ) -> tuple[float, float]:
        """Fold in one IMU reading taken dt_s after the last; the new (pitch, roll), rad."""
        update(self.state, np.asarray(accelerometer_m_s2, float), np.asarray(gyro_rad_s, float), dt_s)
        return self.pitch_rad, self.roll_rad
