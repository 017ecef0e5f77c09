"""Walks stepped by compiled code, a chunk of control steps at a time (an engine's ``roll``).

A closed-loop engine (the CPG gaits: robot_agent.cpg, robot_agent.biped) turns what the robot senses into
joint targets at every control step. Its own kernel and the physics run together in compiled code: for
each control step, read the last step's sensors from the Record, compute the targets, hold them for the
control period with MuJoCo's mj_step (sim_field.native, ``control_step``), then record what the robot
senses now, with the IMU noise the trial drew for the chunk, and the state. An open-loop engine (the
locus gait) plays its plan through the same step (``play``). The trial then judges the chunk step by step
(robot_agent.trial): the same walk, bit for bit, as the step-by-step loop with its noise drawn step by
step, without Python at every step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim_field.jit import njit
from sim_field.native import BAD_QACC, STATE, Physics

SOUND, NON_FINITE, UNSTABLE = 0, 1, 2  # Record.health: World.diverged()'s verdicts


class Record(NamedTuple):
    """What a chunk of n control steps went through: row 0 is what the robot sensed before the chunk,
    row i + 1 what it sensed after step i (the IMU with its noise: m/s^2, rad/s; the foot switches), the
    torso's true (x, y), m, the simulation's health (SOUND, NON_FINITE or UNSTABLE), the physics state
    (sim_field.native.STATE) and every sensor's reading then, and the controls held through step i
    (benchmarks/trial_speed.py replays them)."""

    accelerometer: np.ndarray  # (n + 1, 3)
    gyro: np.ndarray  # (n + 1, 3)
    contact: np.ndarray  # (n + 1, feet) bool
    true_xy: np.ndarray  # (n + 1, 2)
    health: np.ndarray  # (n + 1,) int8
    states: np.ndarray  # (n + 1, state size)
    sensordata: np.ndarray  # (n + 1, sensor readings): as the model's sensors read them, without noise
    controls: np.ndarray  # (n + 1, actuators)

    @classmethod
    def empty(cls, steps: int, physics: Physics) -> Record:
        rows = steps + 1
        return cls(
            np.empty((rows, 3)),
            np.empty((rows, 3)),
            np.empty((rows, physics.touch.size), dtype=np.bool_),
            np.empty((rows, 2)),
            np.zeros(rows, dtype=np.int8),
            np.empty((rows, physics.state_size)),
            np.empty((rows, physics.sensordata.size)),
            np.empty((rows, physics.ctrl.size)),
        )


@njit
def control_step(
    physics: Physics, substeps: int, targets: np.ndarray, noise: np.ndarray, i: int, record: Record
) -> None:
    """Control step i of a chunk: hold the legs' targets (legs, joints), rad, for ``substeps`` physics
    steps, then fill the Record's row i + 1, the IMU's noise from ``noise`` row i (6,: accelerometer, then
    gyro), as World.sensors() and World.diverged() would read them."""
    flat = targets.reshape(-1)
    for j in range(physics.leg_act.size):
        physics.ctrl[physics.leg_act[j]] = flat[j]
    row, read = i + 1, physics.sensordata
    record.controls[row] = physics.ctrl
    for _ in range(substeps):
        physics.step(physics.model, physics.data)
    record.sensordata[row] = read
    for a in range(3):
        record.accelerometer[row, a] = read[physics.imu[a]] + noise[i, a]
        record.gyro[row, a] = read[physics.imu[3 + a]] + noise[i, 3 + a]
    for f in range(physics.touch.size):
        record.contact[row, f] = read[physics.touch[f]] > 0.0
    record.true_xy[row, 0] = physics.qpos[physics.root_qpos]
    record.true_xy[row, 1] = physics.qpos[physics.root_qpos + 1]
    if not math.isfinite(physics.qpos.sum() + physics.qvel.sum()):
        record.health[row] = NON_FINITE
    elif physics.warnings[BAD_QACC] > 0:
        record.health[row] = UNSTABLE
    physics.get_state(physics.model, physics.data, record.states[row].ctypes.data, np.int32(STATE))


@njit
def play(plan: np.ndarray, physics: Physics, substeps: int, noise: np.ndarray, record: Record) -> None:
    """An open-loop engine's planned control steps (n, legs, joints), rad, one after the other: its
    ``roll`` (the locus gait's plan needs no engine in the loop)."""
    for i in range(plan.shape[0]):
        control_step(physics, substeps, plan[i], noise, i, record)
