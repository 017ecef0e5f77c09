"""Self-localisation on the field: an extended Kalman filter over the robot's pose (x, y, heading).

The walk's odometry predicts (the gait's nominal velocity; a walk slips, so odometry alone drifts), and each
recognised landmark (range and bearing to a beacon or goal of known position, see robot_agent.vision)
corrects. Landmarks are identified by their colours, so there is no data association to guess; an
observation far outside the filter's expectation (Mahalanobis distance) is rejected as a misdetection.
This is the Kalman half of the Markov-Kalman localisation that RoboCup teams used (seed 000, ref. 11).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from robot_agent.vision import Observation

GATE_CHI2 = 13.8  # 99.9% of a two-dimensional chi-square: beyond this an observation is an outlier


def wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class PoseFilter:
    """EKF over (x m, y m, heading rad) in field coordinates, with the covariance as its uncertainty."""

    def __init__(
        self,
        landmarks: Mapping[str, tuple[float, float]],
        pose: tuple[float, float, float],
        sd: tuple[float, float, float] = (0.5, 0.5, 0.5),
        odometry_noise: float = 0.15,
    ) -> None:
        """``pose`` is the initial guess, ``sd`` its standard deviations (m, m, rad); ``odometry_noise`` is
        the relative standard deviation of a predicted motion."""
        self.landmarks = dict(landmarks)
        self.mean = np.array(pose, dtype=float)
        self.cov = np.diag(np.square(sd)).astype(float)
        self.odometry_noise = odometry_noise
        self.accepted = 0
        self.rejected = 0

    @property
    def pose(self) -> tuple[float, float, float]:
        return float(self.mean[0]), float(self.mean[1]), float(self.mean[2])

    @property
    def position_sd_m(self) -> float:
        """Standard deviation of the position estimate (root of the larger covariance eigenvalue), m."""
        return float(math.sqrt(max(np.linalg.eigvalsh(self.cov[:2, :2]))))

    def predict(self, forward_m: float, left_m: float, turn_rad: float) -> None:
        """Move the estimate by a body-frame displacement (odometry over one step)."""
        x, y, th = self.mean
        c, s = math.cos(th), math.sin(th)
        self.mean = np.array(
            [x + c * forward_m - s * left_m, y + s * forward_m + c * left_m, wrap(th + turn_rad)]
        )
        jac = np.array(
            [[1.0, 0.0, -s * forward_m - c * left_m], [0.0, 1.0, c * forward_m - s * left_m], [0, 0, 1]]
        )
        step = math.hypot(forward_m, left_m)
        k = self.odometry_noise
        noise = np.diag(
            [(k * step) ** 2 + 1e-8, (k * step) ** 2 + 1e-8, (k * abs(turn_rad) + 0.2 * k * step) ** 2 + 1e-8]
        )
        self.cov = jac @ self.cov @ jac.T + noise

    def update(self, observation: Observation) -> bool:
        """Correct with one range-and-bearing observation; False if it was gated out as an outlier."""
        lx, ly = self.landmarks[observation.landmark]
        x, y, th = self.mean
        dx, dy = lx - x, ly - y
        q = dx * dx + dy * dy
        r = math.sqrt(q)
        predicted = np.array([r, wrap(math.atan2(dy, dx) - th)])
        jac = np.array([[-dx / r, -dy / r, 0.0], [dy / q, -dx / q, -1.0]])
        noise = np.diag([observation.distance_sd_m**2, observation.bearing_sd_rad**2])
        innovation = np.array(
            [observation.distance_m - predicted[0], wrap(observation.bearing_rad - predicted[1])]
        )
        s = jac @ self.cov @ jac.T + noise
        if float(innovation @ np.linalg.solve(s, innovation)) > GATE_CHI2:
            self.rejected += 1
            return False
        gain = self.cov @ jac.T @ np.linalg.inv(s)
        self.mean = self.mean + gain @ innovation
        self.mean[2] = wrap(self.mean[2])
        self.cov = (np.eye(3) - gain @ jac) @ self.cov
        self.cov = 0.5 * (self.cov + self.cov.T)
        self.accepted += 1
        return True
