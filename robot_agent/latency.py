"""Sensor latency: the robot's controllers and its perception act on what it sensed some control steps ago.

A real robot's IMU reading reaches its walk controller late: the sensor's own low-pass filter, the bus and
the frame it waits in for the next control step; a camera frame is recognised after it was exposed. With
domain randomisation (``randomise``, off by default) each trial draws its latency, a whole number of
control steps, uniformly within sim_field.conditions.SENSOR_LATENCY_S (where the range and its sources are
stated), from the trial's seed on a stream of its own (LATENCY_STREAM: no other draw of the trial moves);
without it the latency is 0.

What is delayed, and what is not:
- the accelerometer and gyro that the closed-loop engines (robot_agent.cpg, robot_agent.biped) feed back,
  in the step-by-step loop (``ImuDelay.sensors``) and in their compiled rolls (``delayed``, the same copies
  of the same readings: a rolled walk stays bit for bit the stepped one), and those the perception's dead
  reckoning reads (the gyro's yaw rate, the accelerometer's vertical: ``ImuDelay.perceived``);
- the head camera's frames, by the same number of steps (robot_agent.perception.Perception): a frame's
  landmarks, recognised as the frame and the head were when it was taken, correct the pose filter and
  re-aim the head that many steps later, the filter having predicted on meanwhile (a stale correction, as
  a robot that does not time-stamp its frames makes). One latency for both is an assumption;
- not the foot switches (a biped's support switching) nor the joint encoders; not the fall detector, the
  trial's referee (robot_agent.trial).
A latency of 0 is today's walk exactly: the readings pass through unchanged, each frame is looked at when
it is taken.

Before the walk the delayed readings are the first one, the standing robot's after it settled.
"""

from __future__ import annotations

import numpy as np

from sim_field import Sensors
from sim_field.conditions import SENSOR_LATENCY_S
from sim_field.jit import njit

LATENCY_STREAM = 0x1A7  # the latency draw's own stream of the trial seed (conditions' is RANDOMISE_STREAM)


def latency_steps(seed: int, randomise: bool, control_period_s: float) -> int:
    """A trial's sensor latency in control steps of control_period_s (s): 0 without ``randomise``, else
    drawn from ``seed`` uniformly among the whole steps within SENSOR_LATENCY_S."""
    if not randomise:
        return 0
    low, high = (round(s / control_period_s) for s in SENSOR_LATENCY_S)
    return int(np.random.default_rng([seed, LATENCY_STREAM]).integers(low, high + 1))


@njit
def delayed(history: np.ndarray, accelerometer: np.ndarray, gyro: np.ndarray) -> tuple:
    """Push the IMU's reading now (m/s^2, rad/s) into ``history`` (latency + 1, 6: newest row first,
    accelerometer then gyro) and give the reading latency steps old: (accelerometer, gyro), views of
    history's last row, valid until the next push."""
    for row in range(history.shape[0] - 1, 0, -1):
        history[row] = history[row - 1]
    history[0, :3] = accelerometer
    history[0, 3:] = gyro
    oldest = history[history.shape[0] - 1]
    return oldest[:3], oldest[3:]


def check_steps(steps: int, what: str = "sensor latency") -> int:
    """A latency in control steps as an int; ValueError naming ``what`` unless a whole number >= 0."""
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 0:
        raise ValueError(f"{what} must be a whole number of control steps >= 0, got {steps!r}")
    return int(steps)


class ImuDelay:
    """A trial's IMU latency of ``steps`` control steps (a whole number >= 0; ValueError otherwise)."""

    def __init__(self, steps: int) -> None:
        self.steps = check_steps(steps)
        self.history = np.zeros((self.steps + 1, 6))  # ``delayed``'s: the engine's (and a stepped walk's)
        self._tail = np.zeros((self.steps, 6))  # a rolled walk's perception's last readings, oldest first

    def start(self, first: Sensors) -> None:
        """Start a walk from the reading before its first step: every delayed reading before it is this."""
        reading = np.concatenate([first.accelerometer_m_s2, first.gyro_rad_s])
        self.history[:] = reading
        self._tail[:] = reading

    def sensors(self, now: Sensors) -> Sensors:
        """The reading the engine and the perception act on at this step (the step-by-step loop): ``now``
        with its accelerometer and gyro those of ``steps`` steps ago."""
        accelerometer, gyro = delayed(self.history, now.accelerometer_m_s2, now.gyro_rad_s)
        return now._replace(accelerometer_m_s2=accelerometer.copy(), gyro_rad_s=gyro.copy())

    def perceived(self, accelerometer: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A rolled chunk's readings (n, 3) each, one a step, as the perception reads them: each ``steps``
        steps older (the rows before the chunk from the last call's)."""
        if self.steps == 0:
            return accelerometer, gyro
        readings = np.concatenate([self._tail, np.column_stack([accelerometer, gyro])])
        self._tail[:] = readings[-self.steps :]
        late = readings[: len(accelerometer)]
        return late[:, :3], late[:, 3:]
