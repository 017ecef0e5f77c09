"""Self-localisation on the field: an extended Kalman filter over the robot's pose (x, y, heading) and the
scale of its odometry.

The walk's odometry predicts: the gait's nominal velocity, times a scale factor k that the filter learns,
because a walk slips (a fast, slippery gait may make a third of the ground its feet sweep), and the gyro's
yaw rate turns the heading (a trot's body swings by tens of degrees a step). Each recognised landmark
(range and bearing to a beacon or goal of known position, see robot_agent.vision) corrects. Landmarks are
identified by their colours, so there is no data association to guess; an observation far outside the
filter's expectation (Mahalanobis distance) is rejected as a misdetection. This is the Kalman half of the
Markov-Kalman localisation that RoboCup teams used (seed 000, ref. 11).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from robot_agent.vision import Observation

GATE_CHI2 = 13.8  # 99.9% of a two-dimensional chi-square: beyond this an observation is an outlier
LOST_AFTER_REJECTIONS = 6  # this many outliers in a row mean the estimate, not the camera, is wrong
LOST_SD_M, LOST_SD_RAD = 0.3, 0.3  # uncertainty added when lost


def wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class PoseFilter:
    """EKF over (x m, y m, heading rad, odometry scale k) in field coordinates, with its covariance."""

    def __init__(
        self,
        landmarks: Mapping[str, tuple[float, float]],
        pose: tuple[float, float, float],
        sd: tuple[float, float, float] = (0.5, 0.5, 0.5),
        scale_sd: float = 0.3,
        odometry_noise: float = 0.1,
        scale_drift_per_s: float = 0.05,
        turn_drift_rad_per_s: float = 0.05,
    ) -> None:
        """``pose`` is the initial guess and ``sd`` its standard deviations (m, m, rad); the odometry scale
        starts at 1 with ``scale_sd``. ``odometry_noise`` is the relative standard deviation of a predicted
        step; the scale and heading may wander by the given standard deviations per square-root second."""
        self.landmarks = dict(landmarks)
        self.mean = np.array([*pose, 1.0], dtype=float)
        self.cov = np.diag(np.square([*sd, scale_sd])).astype(float)
        self.odometry_noise = odometry_noise
        self.scale_drift = scale_drift_per_s
        self.turn_drift = turn_drift_rad_per_s
        self.accepted = 0
        self.rejected = 0
        self._rejected_in_a_row = 0

    @property
    def pose(self) -> tuple[float, float, float]:
        return float(self.mean[0]), float(self.mean[1]), float(self.mean[2])

    @property
    def odometry_scale(self) -> float:
        return float(self.mean[3])

    @property
    def position_sd_m(self) -> float:
        """Standard deviation of the position estimate (root of the larger covariance eigenvalue), m; in
        closed form, as a trial asks for it every control step."""
        a, b, d = self.cov[0, 0], self.cov[0, 1], self.cov[1, 1]
        return math.sqrt(max(0.0, 0.5 * (a + d) + math.hypot(0.5 * (a - d), b)))

    def predict(self, forward_m: float, turn_rad: float, dt_s: float) -> None:
        """Move the estimate by the odometry's forward step (m, scaled by k) and the gyro's turn (rad) over
        dt_s seconds."""
        x, y, th, k = self.mean
        c, s = math.cos(th), math.sin(th)
        step = k * forward_m
        self.mean = np.array([x + c * step, y + s * step, wrap(th + turn_rad), k])
        jac = np.eye(4)
        jac[0, 2], jac[1, 2] = -s * step, c * step
        jac[0, 3], jac[1, 3] = c * forward_m, s * forward_m
        var_step = (self.odometry_noise * step) ** 2 + 1e-10
        noise = np.diag([var_step, var_step, self.turn_drift**2 * dt_s, self.scale_drift**2 * dt_s])
        self.cov = jac @ self.cov @ jac.T + noise

    def update(self, observation: Observation) -> bool:
        """Correct with one range-and-bearing observation; False if it was gated out as an outlier."""
        lx, ly = self.landmarks[observation.landmark]
        x, y, th, _ = self.mean
        dx, dy = lx - x, ly - y
        q = dx * dx + dy * dy
        r = math.sqrt(q)
        predicted = np.array([r, wrap(math.atan2(dy, dx) - th)])
        jac = np.array([[-dx / r, -dy / r, 0.0, 0.0], [dy / q, -dx / q, -1.0, 0.0]])
        noise = np.diag([observation.distance_sd_m**2, observation.bearing_sd_rad**2])
        innovation = np.array(
            [observation.distance_m - predicted[0], wrap(observation.bearing_rad - predicted[1])]
        )
        s = jac @ self.cov @ jac.T + noise
        if float(innovation @ np.linalg.solve(s, innovation)) > GATE_CHI2:
            self.rejected += 1
            self._rejected_in_a_row += 1
            if self._rejected_in_a_row >= LOST_AFTER_REJECTIONS:  # lost: widen the belief, look again
                self.cov[:3, :3] += np.diag([LOST_SD_M**2, LOST_SD_M**2, LOST_SD_RAD**2])
                self._rejected_in_a_row = 0
            return False
        self._rejected_in_a_row = 0
        gain = self.cov @ jac.T @ np.linalg.inv(s)
        self.mean = self.mean + gain @ innovation
        self.mean[2] = wrap(self.mean[2])
        self.cov = (np.eye(4) - gain @ jac) @ self.cov
        self.cov = 0.5 * (self.cov + self.cov.T)
        self.accepted += 1
        return True
