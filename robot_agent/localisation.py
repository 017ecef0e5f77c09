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
from sim_field.jit import njit

GATE_CHI2 = 13.8  # 99.9% of a two-dimensional chi-square: beyond this an observation is an outlier
LOST_AFTER_REJECTIONS = 6  # this many outliers in a row mean the estimate, not the camera, is wrong
LOST_SD_M, LOST_SD_RAD = 0.3, 0.3  # uncertainty added when lost


@njit
def wrap(angle: float) -> float:
    """An angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


@njit
def _predict(
    mean: np.ndarray, cov: np.ndarray, forward_m: float, turn_rad: float, dt_s: float, drifts: np.ndarray
) -> None:
    """PoseFilter.predict in place; ``drifts`` = odometry noise, turn and scale drift."""
    x, y, th, k = mean[0], mean[1], mean[2], mean[3]
    c, s = math.cos(th), math.sin(th)
    step = k * forward_m
    mean[0], mean[1], mean[2] = x + c * step, y + s * step, wrap(th + turn_rad)
    jac = np.eye(4)
    jac[0, 2], jac[1, 2] = -s * step, c * step
    jac[0, 3], jac[1, 3] = c * forward_m, s * forward_m
    var_step = (drifts[0] * step) ** 2 + 1e-10
    moved = jac @ cov @ jac.T
    for i, variance in enumerate((var_step, var_step, drifts[1] ** 2 * dt_s, drifts[2] ** 2 * dt_s)):
        moved[i, i] += variance
    cov[:, :] = moved


@njit
def _update(
    mean: np.ndarray,
    cov: np.ndarray,
    landmark_xy: tuple[float, float],
    measured: tuple[float, float, float, float],
) -> bool:
    """PoseFilter.update's correction in place, unless the observation (distance m, bearing rad and their
    sds) lies beyond GATE_CHI2: then False and nothing changes."""
    dx, dy = landmark_xy[0] - mean[0], landmark_xy[1] - mean[1]
    q = dx * dx + dy * dy
    r = math.sqrt(q)
    jac = np.zeros((2, 4))
    jac[0, 0], jac[0, 1], jac[1, 0], jac[1, 1], jac[1, 2] = -dx / r, -dy / r, dy / q, -dx / q, -1.0
    distance_m, bearing_rad, distance_sd_m, bearing_sd_rad = measured
    innovation = np.array([distance_m - r, wrap(bearing_rad - wrap(math.atan2(dy, dx) - mean[2]))])
    s = jac @ cov @ jac.T
    s[0, 0] += distance_sd_m**2
    s[1, 1] += bearing_sd_rad**2
    s_inv = np.linalg.inv(s)
    if innovation @ s_inv @ innovation > GATE_CHI2:
        return False
    gain = cov @ jac.T @ s_inv
    mean += gain @ innovation
    mean[2] = wrap(mean[2])
    corrected = (np.eye(4) - gain @ jac) @ cov
    cov[:, :] = 0.5 * (corrected + corrected.T)
    return True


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
        self._drifts = np.array([odometry_noise, turn_drift_rad_per_s, scale_drift_per_s])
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
        dt_s seconds. (Compiled, as is update: the filter runs at every control step.)"""
        _predict(self.mean, self.cov, forward_m, turn_rad, dt_s, self._drifts)

    def update(self, observation: Observation) -> bool:
        """Correct with one range-and-bearing observation; False if it was gated out as an outlier."""
        measured = (
            observation.distance_m,
            observation.bearing_rad,
            observation.distance_sd_m,
            observation.bearing_sd_rad,
        )
        if not _update(self.mean, self.cov, self.landmarks[observation.landmark], measured):
            self.rejected += 1
            self._rejected_in_a_row += 1
            if self._rejected_in_a_row >= LOST_AFTER_REJECTIONS:  # lost: widen the belief, look again
                self.cov[:3, :3] += np.diag([LOST_SD_M**2, LOST_SD_M**2, LOST_SD_RAD**2])
                self._rejected_in_a_row = 0
            return False
        self._rejected_in_a_row = 0
        self.accepted += 1
        return True
