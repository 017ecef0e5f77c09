"""The quadruped CPG walk engine: seed 001's coordinated Matsuoka oscillators driving a trot (kind "cpg").

Oscillators (robot_agent.cpg.coordination), all of unit amplitude, designed by the paper's rules:
- a main oscillator at the gait's frequency F, the clock, coordinating the twelve others by eqs. 7-11;
- per leg a fore-aft oscillator X1 at F and a harmonic oscillator X3 at 3F, summed as the paper sums two
  coordinated oscillators into one target trajectory (its Figs. 9-11): the foot's x is
  ``x_centre + stride / 2 * (X1 - h X3) / peak`` with h = ``harmonic`` (1/9 turns the near-sine X1 into a
  near-triangle, a stance at near-constant speed) and ``peak`` the sum's amplitude. The foot swings forward
  while X1 rises and pushes backward while it falls;
- per leg a lift oscillator Z leading X1 by ``lift_phase_rad``: the foot's height above the stance line is
  ``lift * (Z - val) / (1 - val)`` where Z >= val and 0 elsewhere, val = ``lift_threshold`` (the seed's
  eq. 12, which makes its double support).
Trot phase offsets: lf is in phase with the main oscillator, rf and lh lag it by pi (diagonal pairs
alternate), and each hind leg lags its diagonal fore leg by ``hind_phase_rad``.

Sensory feedback, as seed 001 feeds pitch and roll through the g_j inputs (Sec. IV-B): the body's pitch
(nose down positive) from the IMU (robot_agent.cpg.attitude) goes into every fore-aft oscillator with gain
``pitch_gain``; its roll (left side up positive) into the lift oscillators, with the sign of the leg's side,
with gain ``roll_gain``. The coordination pulls the oscillators back onto their phase relation afterwards.

The engine is closed loop: ``targets`` integrates the oscillators over one control period at a time with
the sensors of the moment, in one compiled call (``_targets``). The foot targets follow the outputs up to
MARGIN amplitudes and stay TOP_M below the leg roots; they become joint targets by the leg IK
(robot_agent.kinematics.solve) from the last step's joints, a few Newton steps, or from the standing pose
for a target out of reach (the nearest point on the standing pose's branch, as robot.inverse gives it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from protocol import CPG
from robot_agent.closed_loop import Record, control_step
from robot_agent.cpg.attitude import Attitude, update
from robot_agent.cpg.coordination import CoordinatedCpg, Target, coordinate, kernel_arguments
from robot_agent.cpg.matsuoka import CpgError, advance
from robot_agent.cpg.rules import design
from robot_agent.kinematics import REACHED_M, solve
from robot_agent.latency import delayed
from sim_field import LEGS, Sensors
from sim_field.jit import Bound, njit
from sim_field.native import Physics

if TYPE_CHECKING:
    from robot_agent.engines import LegRobot

TROT_LAG_RAD = np.where(np.isin(LEGS, ("rf", "lh")), math.pi, 0.0)  # the diagonal pair half a cycle behind
X1, X3, Z = 1, 5, 9  # each group's first oscillator, one a leg in LEGS order; 0 is the main oscillator
# rows of CpgGait._feet, the foot formulas' constants (one column a leg)
CENTRE_X, X_LOW, X_HIGH, OUT_Y, STANCE_Z, TOP_Z, X_SCALE, HARMONIC, LIFT_SCALE, THRESHOLD = range(10)
PITCH_GAIN, ROLL_GAIN = 10, 11
MARGIN = 1.5  # foot targets follow the oscillators' outputs up to this many amplitudes (x and lift)
TOP_M = 0.03  # no foot target nearer than this below its leg root (the ERS-7's; scaled by robot size)
ATTITUDE_TIME_CONSTANT_S = 0.5
SUBSTEPS = 2  # exact steps per control period: the 3F oscillators run at up to 12 Hz


def harmonic_peak(h: float) -> float:
    """The amplitude of sin(t) - h sin(3 t), the fore-aft sum's shape for unit oscillators."""
    t = np.linspace(0.0, math.pi, 721)
    return float(np.max(np.sin(t) - h * np.sin(3 * t)))


@njit
def _targets(
    bank: tuple, coordination: tuple, attitude: np.ndarray, feet: np.ndarray, legs: tuple, sensed: tuple
) -> np.ndarray:
    """One control step of the engine (CpgGait.targets): joint targets (4, 3), rad. ``bank``: the Bank's
    z, matrices, which, region, y, substeps; ``coordination``: the CoordinatedCpg's targets, phase map
    table, track, external and whether coordinated; ``attitude``: Attitude.state; ``feet`` (12, 4): the
    foot formulas' constants (rows CENTRE_X...ROLL_GAIN); ``legs``: the legs' geometry (4, 8, 3), low and
    high (4, 3), damping (4,), the standing pose (4, 3), and the last step's joints and foot targets (4, 3),
    both overwritten; ``sensed``: accelerometer, gyro (3,), the control period (s) and the ramp-in
    amplitude now."""
    z, matrices, which, region, y, substeps = bank
    targets, phase_map, track, external, coordinated = coordination
    geometry, low, high, damping2, standing, joints, targets_m = legs
    accelerometer, gyro, dt_s, amplitude = sensed
    update(attitude, accelerometer, gyro, dt_s)
    for leg in range(4):
        external[X1 + leg] = feet[PITCH_GAIN, leg] * attitude[0]  # the pitch
        external[Z + leg] = feet[ROLL_GAIN, leg] * attitude[1]  # the roll, with the leg's side
    coordinate(z, y, targets, phase_map, track, external, coordinated)
    advance(z, matrices, which, region, y, substeps)
    for leg in range(4):
        x = feet[CENTRE_X, leg] + amplitude * feet[X_SCALE, leg] * (
            y[X1 + leg] - feet[HARMONIC, leg] * y[X3 + leg]
        )
        x = min(max(x, feet[X_LOW, leg]), feet[X_HIGH, leg])
        lift = max(y[Z + leg] - feet[THRESHOLD, leg], 0.0)
        z = min(feet[STANCE_Z, leg] + amplitude * feet[LIFT_SCALE, leg] * lift, feet[TOP_Z, leg])
        target = targets_m[leg, 0], targets_m[leg, 1], targets_m[leg, 2] = x, feet[OUT_Y, leg], z
        # from the last step's joints (a few Newton steps); a target out of reach from the standing pose,
        # as robot.inverse solves it, so that the foot ends at the nearest point on the standing branch
        if solve(geometry[leg], low[leg], high[leg], damping2[leg], target, joints[leg]) > REACHED_M:
            joints[leg] = standing[leg]
            solve(geometry[leg], low[leg], high[leg], damping2[leg], target, joints[leg])
    return joints.copy()


@njit
def _roll(bank, coordination, attitude, feet, legs, dt_s, amplitudes, physics, substeps, noise, record, imu):
    """Control steps with these ramp-in amplitudes, engine and physics together (robot_agent.closed_loop):
    _targets from the Record's last reading as late as the IMU history ``imu`` delays it
    (robot_agent.latency.delayed), then closed_loop.control_step."""
    for i in range(amplitudes.size):
        accelerometer, gyro = delayed(imu, record.accelerometer[i], record.gyro[i])
        sensed = (accelerometer, gyro, dt_s, amplitudes[i])
        targets = _targets(bank, coordination, attitude, feet, legs, sensed)
        control_step(physics, substeps, targets, noise, i, record)


class CpgGait:
    """A CPG gait for a quadruped, from parameters its cpg space (protocol.CPG scaled to the robot)
    validates; ProtocolError on bad ones."""

    kind = CPG.kind

    def __init__(self, params: Mapping[str, object], robot: LegRobot) -> None:
        self.robot = robot
        self.params = p = robot.gait_space(self.kind).validate(params)
        front, self.side = robot.front, robot.side
        self.leg_lag = TROT_LAG_RAD + ~front * p["hind_phase_rad"]  # each leg's lag behind main, rad
        self.centre_x = np.where(front, p["front_x_m"], p["rear_x_m"])
        self.out_y = self.side * np.where(front, p["front_y_m"], p["rear_y_m"])
        self.height = np.where(front, p["front_height_m"], p["rear_height_m"])
        self.lift = np.where(front, p["front_lift_m"], p["rear_lift_m"])
        self.x_scale = 0.5 * p["stride_m"] / harmonic_peak(p["harmonic"])
        self.val = p["lift_threshold"]
        feet = self._feet = np.zeros((12, 4))  # the foot formulas' constants of the module docstring
        feet[CENTRE_X], feet[OUT_Y], feet[STANCE_Z] = self.centre_x, self.out_y, -self.height
        reach_x = MARGIN * (1.0 + p["harmonic"]) * self.x_scale
        feet[X_LOW], feet[X_HIGH] = self.centre_x - reach_x, self.centre_x + reach_x
        reach_z = self.lift * (MARGIN - self.val) / (1.0 - self.val)
        feet[TOP_Z] = np.minimum(-self.height + reach_z, -TOP_M * robot.scale)
        feet[X_SCALE], feet[HARMONIC] = self.x_scale, p["harmonic"]
        feet[LIFT_SCALE], feet[THRESHOLD] = self.lift / (1.0 - self.val), self.val
        feet[PITCH_GAIN], feet[ROLL_GAIN] = p["pitch_gain"], p["roll_gain"] * self.side
        legs = robot.legs
        self._legs = (
            np.stack([leg.geometry for leg in legs]),
            np.stack([leg.low for leg in legs]).astype(float),
            np.stack([leg.high for leg in legs]).astype(float),
            np.array([leg.damping2 for leg in legs]),
        )
        self._joints = np.zeros((4, 3))  # the last step's joint targets: the next step's IK starts there
        self.feet_m = np.zeros((4, 3))  # the last step's foot targets, m, relative to the leg roots
        self.cpg: CoordinatedCpg | None = None
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)
        self._amplitude = np.zeros(0)
        self._dt = 0.0

    def standing_joints(self) -> np.ndarray:
        """Joint angles (4, 3), rad, of the neutral stance (every foot at its centre, on the stance line)."""
        return self.robot.inverse(np.column_stack([self.centre_x, self.out_y, -self.height])[None])[0]

    def stance_height_m(self) -> float:
        """Torso height above the carpet standing on the neutral stance, m."""
        return self.robot.stance_height_m(self.params["front_height_m"], self.params["rear_height_m"])

    def nominal_speed_m_s(self) -> float:
        """Odometry: the stride covered in each half cycle of stance, m/s."""
        return 2.0 * self.params["stride_m"] * self.params["frequency_hz"]

    def oscillators(self, dt_s: float) -> CoordinatedCpg:
        """The coordinated CPG of this gait, stepped every dt_s (s), on its limit cycles at trot phases."""
        p = self.params
        base, fast = design(p["frequency_hz"], 1.0), design(3.0 * p["frequency_hz"], 1.0)
        targets = [(base, Target(1.0, -lag)) for lag in self.leg_lag]
        targets += [(fast, Target(3.0, -3.0 * lag)) for lag in self.leg_lag]
        targets += [(base, Target(1.0, p["lift_phase_rad"] - lag)) for lag in self.leg_lag]
        cpg = CoordinatedCpg(base, targets, p["coupling_k"], dt_s, SUBSTEPS)
        cpg.start()
        return cpg

    def start(self, times_s: np.ndarray, amplitudes: np.ndarray) -> None:
        """Build the oscillators for the control period of the step times (s, the first one period after
        0) and keep the ramp-in amplitudes; the IK starts from the standing pose."""
        times_s = np.asarray(times_s, dtype=float)
        if times_s.size < 1 or not times_s[0] > 0:
            raise CpgError("the CPG engine needs step times starting one control period after 0")
        self._dt = float(times_s[0])
        self._amplitude = np.asarray(amplitudes, dtype=float)
        self.cpg = cpg = self.oscillators(self._dt)
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)
        standing = self.standing_joints()
        self._joints[:] = standing
        b = cpg.bank
        self._bank = (b.z, b.matrices, b.which, b.region, b.y, b.substeps)
        self._targets, self._roll = Bound(_targets), Bound(_roll)  # this walk's arguments' types
        self._legs_now = (*self._legs, standing, self._joints, self.feet_m)

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Joint targets (4, 3), rad, after integrating the oscillators over control step ``step`` with the
        pitch and roll of ``sensors`` fed back."""
        coordination = kernel_arguments(self.cpg, "targets")
        sensed = (sensors.accelerometer_m_s2, sensors.gyro_rad_s, self._dt, float(self._amplitude[step]))
        args = (self._bank, coordination, self.attitude.state, self._feet, self._legs_now)
        return self._targets(*args, sensed)

    def roll(
        self, first: int, physics: Physics, substeps: int, noise: np.ndarray, record: Record, imu: np.ndarray
    ) -> None:
        """Walk control steps first... (one per row of ``noise``) as targets() and the trial's step-by-step
        loop would, in compiled code (robot_agent.closed_loop); the Record's row 0 holds the reading
        before step ``first``, ``imu`` the trial's IMU history (robot_agent.latency.ImuDelay.history)."""
        coordination = kernel_arguments(self.cpg, "roll")
        amplitudes = self._amplitude[first : first + len(noise)]
        args = (self._bank, coordination, self.attitude.state, self._feet, self._legs_now, self._dt)
        self._roll(*args, amplitudes, physics, substeps, noise, record, imu)
