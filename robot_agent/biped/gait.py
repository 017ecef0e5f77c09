"""Seed 001's biped walk engine (gait kind "biped"): four coordinated Matsuoka oscillators in Cartesian space.

The trajectories live in the stance ankle's frame (x forward, y left, z up), as in the seed's Figs. 12-14:
- O1, the main oscillator, at the stride frequency F: the stance hip's x. The pelvis moves from
  ``-HIP_X_M`` to ``+HIP_X_M`` over the stance foot during each step; with s = +1 for a left and -1 for a
  right support, hip x = s * HIP_X_M * O1, so the trajectory is inverted at each support switch and stays
  continuous (Fig. 13: the left support takes O1's rising half, the right its falling half negated);
- O2 at F, leading O1 by pi/2: the stance hip's y, the pelvis swaying ``SWAY_M`` over the stance foot;
- O3 at F, in phase with O1: the swing foot's x, s * 2 HIP_X_M * O3 (the swing foot lands a step ahead);
- O4 at 2F, peaking at mid-step: the swing foot's height, ``LIFT_M * (O4 - val) / (1 - val)`` where
  O4 >= val and 0 elsewhere (eq. 12; val = ``LIFT_THRESHOLD`` makes the double support).
Hip height (``HIP_HEIGHT_M``) and the swing foot's y (``HIP_WIDTH`` beside the stance foot) are constant.
O1 coordinates O2..O4 by the seed's error feedback (robot_agent.cpg.coordination, eqs. 7-11, K = ``K``).

Support switching from the foot switches: a step is the half cycle of O1 in which one foot stands; the
support passes to the swing foot when it touches down after having been in the air, from 80% of its step
on, or (a foot that never lands) at 120% of its step regardless.

Sensory feedback (Sec. IV-B) through the g_j inputs: the torso's pitch (nose down positive, from the IMU
through robot_agent.cpg.attitude) into all four oscillators, its roll (left side up positive) into O2, each
scaled by its gain in protocol.BIPED. The inputs of the inverted oscillators O1 and O3 are multiplied by s,
so that a gain acts the same way in the stance foot's frame in either support. The pitch is low-passed
over one stride (``PITCH_FILTER_S``) first: it swings about 0.15 rad within every step, the walk's own
rhythm, and fed back unfiltered that swing made nearly every pitch gain beyond 0.25 fall within seconds
(one-gain scans); filtered, only the lean is fed back. The roll is fed back as measured.

The gait's shape is fixed (the constants below, chosen by hand so that the robot walks about 0.3 m/s when
balanced and is marginally unstable without feedback); the search tunes the feedback gains.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from protocol import BIPED
from robot_agent.biped.kinematics import ankle_joints, inverse
from robot_agent.closed_loop import Record, control_step
from robot_agent.cpg.attitude import Attitude, update
from robot_agent.cpg.coordination import CoordinatedCpg, Target, coordinate, kernel_arguments
from robot_agent.cpg.matsuoka import CpgError, advance
from robot_agent.cpg.rules import design
from robot_agent.latency import delayed
from sim_field import Sensors
from sim_field.biped import ANKLE_HEIGHT, HIP_WIDTH, LEG_JOINTS, LEGS, joint_limits_rad
from sim_field.jit import Bound, njit
from sim_field.native import Physics

FREQUENCY_HZ = 1.2  # strides (two steps) per second
HIP_X_M = 0.065  # the stance hip's travel each side of the stance ankle: steps of 2 HIP_X_M
SWAY_M = 0.025  # the pelvis's sideways sway over the stance foot
LIFT_M = 0.03  # the swing foot's highest lift
LIFT_THRESHOLD = 0.15  # val of eq. 12
HIP_HEIGHT_M = 0.215  # hip joints above the ankles
K = 3.0  # eq. 7's gain; over 10 seeds, roll gains walked in [1.5, 2.5] with K = 1.5, in [1.5, 5] with 3
PITCH_FILTER_S = 1.0 / FREQUENCY_HZ  # the pitch fed back is low-passed over a stride, s
ATTITUDE_TIME_CONSTANT_S = 0.5
SUBSTEPS = 2
SWITCH_WINDOW = (0.8, 1.2)  # a touch-down switches support from 80% of the step; 120%: switch anyway
HIP_X, HIP_Y, FOOT_X, FOOT_Z = range(4)  # oscillator indices, O1..O4
_LIMITS = joint_limits_rad()
LOW = np.array([[_LIMITS[f"{leg}_{j}"][0] for j in LEG_JOINTS] for leg in LEGS])  # (2, 6), rad
HIGH = np.array([[_LIMITS[f"{leg}_{j}"][1] for j in LEG_JOINTS] for leg in LEGS])
PITCH, STEP, AIRBORNE = range(3)  # BipedGait.state: the low-passed pitch (rad), steps taken, foot in the air


@njit
def _targets(
    bank: tuple,
    coordination: tuple,
    attitude: np.ndarray,
    state: np.ndarray,
    gains: np.ndarray,
    sensed: tuple,
) -> np.ndarray:
    """One control step of the engine (BipedGait.targets): joint targets (2, 6), rad. ``bank`` and
    ``coordination`` as robot_agent.cpg.quadruped's; ``attitude``: Attitude.state; ``state``: BipedGait's,
    updated; ``gains`` (3, 12): the pitch gains of O1..O4 and the roll gain (row 0), the joint limits low
    and high of both legs (rows 1, 2); ``sensed``: accelerometer, gyro (3,), foot switches (2,), the
    control period (s), the ramp-in amplitude now, and the pelvis and swing-ankle trajectories (3,) to
    overwrite."""
    z, matrices, which, region, y, substeps = bank
    targets, phase_map, track, external, coordinated = coordination
    accelerometer, gyro, contact, dt_s, amplitude, pelvis, swing = sensed
    update(attitude, accelerometer, gyro, dt_s)
    state[PITCH] += dt_s / (PITCH_FILTER_S + dt_s) * (attitude[0] - state[PITCH])
    # the support passes to the swing foot when it lands in the switch window (or the window ends)
    progress = (track[2] + math.pi / 2) / math.pi - state[STEP]  # 0.5: mid-step
    swing_foot = 1 if state[STEP] % 2 == 0 else 0  # of (left, right)
    if not contact[swing_foot]:
        state[AIRBORNE] = 1.0
    landed = state[AIRBORNE] == 1.0 and contact[swing_foot] and progress >= SWITCH_WINDOW[0]
    if landed or progress >= SWITCH_WINDOW[1]:
        state[STEP] += 1.0
        state[AIRBORNE] = 0.0
    s = 1.0 if state[STEP] % 2 == 0 else -1.0
    for i in range(4):
        external[i] = gains[0, i] * state[PITCH]
    external[HIP_X] *= s
    external[FOOT_X] *= s
    external[HIP_Y] += gains[0, 4] * attitude[1]
    coordinate(z, y, targets, phase_map, track, external, coordinated)
    advance(z, matrices, which, region, y, substeps)
    # the trajectories in the stance ankle's frame, then each ankle from its hip
    lift = max(y[FOOT_Z] - LIFT_THRESHOLD, 0.0) * LIFT_M / (1.0 - LIFT_THRESHOLD)
    pelvis[0] = amplitude * s * HIP_X_M * y[HIP_X]
    pelvis[1] = amplitude * SWAY_M * y[HIP_Y] - s * HIP_WIDTH / 2
    pelvis[2] = HIP_HEIGHT_M
    swing[0], swing[1], swing[2] = amplitude * s * 2.0 * HIP_X_M * y[FOOT_X], -s * HIP_WIDTH, amplitude * lift
    half = s * HIP_WIDTH / 2
    stance_q = ankle_joints(-pelvis[0], -(pelvis[1] + half), -pelvis[2], 0.0)
    swing_q = ankle_joints(swing[0] - pelvis[0], swing[1] - (pelvis[1] - half), swing[2] - pelvis[2], 0.0)
    out = np.empty((2, 6))
    left, right = (stance_q, swing_q) if s > 0 else (swing_q, stance_q)
    for j in range(6):
        out[0, j] = min(max(left[j], gains[1, j]), gains[2, j])
        out[1, j] = min(max(right[j], gains[1, 6 + j]), gains[2, 6 + j])
    return out


@njit
def _roll(
    bank,
    coordination,
    attitude,
    state,
    gains,
    trajectories,
    dt_s,
    amplitudes,
    physics,
    substeps,
    noise,
    record,
    imu,
):
    """Control steps with these ramp-in amplitudes, engine and physics together (robot_agent.closed_loop):
    _targets from the Record's last reading, its IMU as late as the history ``imu`` delays it
    (robot_agent.latency.delayed), then closed_loop.control_step; ``trajectories``: the pelvis and
    swing-ankle arrays to overwrite."""
    pelvis, swing = trajectories
    for i in range(amplitudes.size):
        accelerometer, gyro = delayed(imu, record.accelerometer[i], record.gyro[i])
        sensed = (
            accelerometer,
            gyro,
            record.contact[i],
            dt_s,
            amplitudes[i],
            pelvis,
            swing,
        )
        targets = _targets(bank, coordination, attitude, state, gains, sensed)
        control_step(physics, substeps, targets, noise, i, record)


class BipedGait:
    """A biped gait from validated feedback gains (protocol.BIPED); ProtocolError on bad ones."""

    kind = BIPED.kind

    def __init__(self, params: Mapping[str, object]) -> None:
        self.params = p = BIPED.validate(params)
        self.pitch_gains = np.array(
            [p["pitch_hip_x"], p["pitch_hip_y"], p["pitch_foot_x"], p["pitch_foot_z"]]
        )
        self.roll_gain = p["roll_hip_y"]
        self._gains = np.zeros((3, 12))  # ``_targets``'s: gains, then the joint limits of both legs
        self._gains[0, :4], self._gains[0, 4] = self.pitch_gains, self.roll_gain
        self._gains[1], self._gains[2] = LOW.reshape(-1), HIGH.reshape(-1)
        self.cpg: CoordinatedCpg | None = None
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)
        self.state = np.zeros(3)  # PITCH, STEP, AIRBORNE
        self.pelvis_m = np.zeros(3)  # the last control step's trajectories (refilled in place), m
        self.swing_m = np.zeros(3)
        self._amplitude = np.zeros(0)
        self._dt = 0.0

    @property
    def step(self) -> int:
        """Steps taken: even for a left support, odd for a right one."""
        return int(self.state[STEP])

    @property
    def support(self) -> int:
        """+1 while the left foot stands, -1 while the right one does."""
        return 1 if self.step % 2 == 0 else -1

    def standing_joints(self) -> np.ndarray:
        """Joints (2, 6), rad, of the neutral stance: feet under the hips, HIP_HEIGHT_M below them."""
        q = inverse(np.array([0.0, 0.0, -HIP_HEIGHT_M]))
        return np.stack([q, q])

    def stance_height_m(self) -> float:
        """Torso origin (the hip line) above the floor standing, m."""
        return HIP_HEIGHT_M + ANKLE_HEIGHT

    def oscillators(self, dt_s: float) -> CoordinatedCpg:
        """O1..O4 of unit amplitude, stepped every dt_s, started mid left support (O1's time phase 0; the
        ramp-in amplitude starts at 0, so the feet start side by side)."""
        base, double = design(FREQUENCY_HZ, 1.0), design(2.0 * FREQUENCY_HZ, 1.0)
        targets = [
            (base, Target(1.0, math.pi / 2)),  # O2: the sway peaks at mid-step, over the stance foot
            (base, Target(1.0, 0.0)),  # O3: the swing foot with the hip
            (double, Target(2.0, math.pi / 2)),  # O4: highest at mid-step, lowest at the switches
        ]
        cpg = CoordinatedCpg(base, targets, K, dt_s, SUBSTEPS)
        cpg.start(0.0)
        return cpg

    def start(self, times_s: np.ndarray, amplitudes: np.ndarray) -> None:
        """Build the oscillators for the control period of the step times (s, the first one period after
        0) and keep the ramp-in amplitudes (0..1)."""
        times_s = np.asarray(times_s, dtype=float)
        if times_s.size < 1 or not times_s[0] > 0:
            raise CpgError("the biped engine needs step times starting one control period after 0")
        self._dt = float(times_s[0])
        self._amplitude = np.asarray(amplitudes, dtype=float)
        self.cpg = cpg = self.oscillators(self._dt)
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)
        self.state[:] = 0.0
        b = cpg.bank
        self._bank = (b.z, b.matrices, b.which, b.region, b.y, b.substeps)
        self._targets, self._roll = Bound(_targets), Bound(_roll)  # this walk's arguments' types

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Joint targets (2, 6), rad, after integrating the oscillators over control step ``step`` with the
        pitch and roll of ``sensors`` fed back and the support switched by the foot contacts; clipped to the
        joint limits."""
        coordination = kernel_arguments(self.cpg, "targets")
        sensed = (
            sensors.accelerometer_m_s2,
            sensors.gyro_rad_s,
            sensors.foot_contact,
            self._dt,
            float(self._amplitude[step]),
            self.pelvis_m,
            self.swing_m,
        )
        return self._targets(self._bank, coordination, self.attitude.state, self.state, self._gains, sensed)

    def roll(
        self, first: int, physics: Physics, substeps: int, noise: np.ndarray, record: Record, imu: np.ndarray
    ) -> None:
        """Walk control steps first... (one per row of ``noise``) as targets() and the trial's step-by-step
        loop would, in compiled code (robot_agent.closed_loop); the Record's row 0 holds the reading
        before step ``first``, ``imu`` the trial's IMU history (robot_agent.latency.ImuDelay.history)."""
        coordination = kernel_arguments(self.cpg, "roll")
        amplitudes = self._amplitude[first : first + len(noise)]
        args = (self._bank, coordination, self.attitude.state, self.state, self._gains)
        shape = (self.pelvis_m, self.swing_m)
        self._roll(*args, shape, self._dt, amplitudes, physics, substeps, noise, record, imu)
