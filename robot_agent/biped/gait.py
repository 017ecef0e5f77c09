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
from robot_agent.biped.kinematics import inverse
from robot_agent.cpg.attitude import Attitude
from robot_agent.cpg.coordination import CoordinatedCpg, Target
from robot_agent.cpg.matsuoka import CpgError
from robot_agent.cpg.rules import design
from sim_field import Sensors
from sim_field.biped import ANKLE_HEIGHT, HIP_WIDTH, LEG_JOINTS, LEGS, joint_limits_rad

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


class BipedGait:
    """A biped gait from validated feedback gains (protocol.BIPED); ProtocolError on bad ones."""

    kind = BIPED.kind
    open_loop = False  # pitch, roll and the foot switches are fed back

    def __init__(self, params: Mapping[str, object]) -> None:
        self.params = p = BIPED.validate(params)
        self.pitch_gains = np.array(
            [p["pitch_hip_x"], p["pitch_hip_y"], p["pitch_foot_x"], p["pitch_foot_z"]]
        )
        self.roll_gain = p["roll_hip_y"]
        self.cpg: CoordinatedCpg | None = None
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)
        self.step = 0  # steps taken: even for a left support, odd for a right one
        self.pelvis_m = np.zeros(3)  # the last control step's trajectories (``trajectories``), m
        self.swing_m = np.zeros(3)
        self._airborne = False
        self._amplitude = np.zeros(0)
        self._dt = 0.0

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
        self.cpg = self.oscillators(self._dt)
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)
        self.step, self._airborne = 0, False
        self._pitch = 0.0  # low-passed pitch, rad

    def _switch(self, contact: np.ndarray) -> None:
        """Pass the support to the swing foot when it lands in the switch window (or the window ends)."""
        progress = (self.cpg.main_phase + math.pi / 2) / math.pi - self.step  # 0.5: mid-step
        swing = 1 if self.support > 0 else 0  # index of the swing foot in (left, right)
        if not contact[swing]:
            self._airborne = True
        landed = self._airborne and contact[swing] and progress >= SWITCH_WINDOW[0]
        if landed or progress >= SWITCH_WINDOW[1]:
            self.step += 1
            self._airborne = False

    def trajectories(self, amplitude: float) -> tuple[np.ndarray, np.ndarray]:
        """(pelvis centre, swing ankle) in the stance ankle's frame, m, from the oscillators' outputs now."""
        y, s = self.cpg.bank.y, self.support
        lift = max(float(y[FOOT_Z]) - LIFT_THRESHOLD, 0.0) * LIFT_M / (1.0 - LIFT_THRESHOLD)
        hip_x, hip_y = amplitude * s * HIP_X_M * y[HIP_X], amplitude * SWAY_M * y[HIP_Y] - s * HIP_WIDTH / 2
        pelvis = np.array([hip_x, hip_y, HIP_HEIGHT_M])
        swing = np.array([amplitude * s * 2.0 * HIP_X_M * y[FOOT_X], -s * HIP_WIDTH, amplitude * lift])
        return pelvis, swing

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Joint targets (2, 6), rad, after integrating the oscillators over control step ``step`` with the
        pitch and roll of ``sensors`` fed back and the support switched by the foot contacts; clipped to the
        joint limits."""
        if self.cpg is None:
            raise CpgError("start() must be called before targets()")
        pitch, roll = self.attitude.update(sensors.accelerometer_m_s2, sensors.gyro_rad_s, self._dt)
        self._pitch += self._dt / (PITCH_FILTER_S + self._dt) * (pitch - self._pitch)
        self._switch(sensors.foot_contact)
        s = self.support
        ext = self.cpg.external
        ext[:] = self.pitch_gains * self._pitch
        ext[HIP_X] *= s
        ext[FOOT_X] *= s
        ext[HIP_Y] += self.roll_gain * roll
        self.cpg.step()
        self.pelvis_m, self.swing_m = pelvis, swing = self.trajectories(float(self._amplitude[step]))
        stance_hip = pelvis + np.array([0.0, s * HIP_WIDTH / 2, 0.0])
        swing_hip = pelvis - np.array([0.0, s * HIP_WIDTH / 2, 0.0])
        stance_q, swing_q = inverse(-stance_hip), inverse(swing - swing_hip)
        return np.clip(np.stack([stance_q, swing_q] if s > 0 else [swing_q, stance_q]), LOW, HIGH)
