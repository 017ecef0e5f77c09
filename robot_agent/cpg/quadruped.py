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
the sensors of the moment; foot targets become joint targets through the IK tables of
robot_agent.cpg.leg_table (robot_agent.kinematics, clamped to reach and to the joint limits).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from protocol import CPG
from robot_agent.cpg.attitude import Attitude
from robot_agent.cpg.coordination import CoordinatedCpg, Target
from robot_agent.cpg.leg_table import LegTable
from robot_agent.cpg.matsuoka import CpgError
from robot_agent.cpg.rules import design
from sim_field import LEGS, Sensors

if TYPE_CHECKING:
    from robot_agent.engines import LegRobot

TROT_LAG_RAD = np.where(np.isin(LEGS, ("rf", "lh")), math.pi, 0.0)  # the diagonal pair half a cycle behind
X1, X3, Z = slice(1, 5), slice(5, 9), slice(9, 13)  # oscillator indices; 0 is the main oscillator
TABLE_CELL_M = 0.002
TABLE_MARGIN = 1.5  # the IK box holds oscillator outputs up to this many amplitudes
TABLE_TOP_M = 0.03  # no foot target nearer than this below its leg root (the ERS-7's; scaled by robot size)
ATTITUDE_TIME_CONSTANT_S = 0.5
SUBSTEPS = 2  # exact steps per control period: the 3F oscillators run at up to 12 Hz


def harmonic_peak(h: float) -> float:
    """The amplitude of sin(t) - h sin(3 t), the fore-aft sum's shape for unit oscillators."""
    t = np.linspace(0.0, math.pi, 721)
    return float(np.max(np.sin(t) - h * np.sin(3 * t)))


class CpgGait:
    """A CPG gait for a quadruped, from parameters its cpg space (protocol.CPG scaled to the robot)
    validates; ProtocolError on bad ones."""

    kind = CPG.kind
    open_loop = False  # the body's pitch and roll are fed back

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
        self.table = self._table()
        # the foot formulas of the module docstring in the IK table's cells: x from the outputs through
        # the read-out matrix (X1 - h X3, scaled), z from the lift outputs above the threshold
        per_cell = 1.0 / TABLE_CELL_M
        self._x_origin = (self.centre_x - self.table.x_low) * per_cell
        self._x_readout = np.zeros((4, 13))
        self._x_readout[:, X1] = np.eye(4) * self.x_scale * per_cell
        self._x_readout[:, X3] = -np.eye(4) * self.x_scale * per_cell * p["harmonic"]
        self._z_origin = (-self.height - self.table.z_low) * per_cell
        self._z_scale = self.lift / (1.0 - self.val) * per_cell
        self._cells = np.zeros((2, 4))
        self.cpg: CoordinatedCpg | None = None
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)
        self._amplitude = np.zeros(0)
        self._dt = 0.0

    def _table(self) -> LegTable:
        """IK tables over the box the feet can be asked to reach: oscillator outputs up to TABLE_MARGIN
        amplitudes, the box's top kept TABLE_TOP_M below the leg roots."""
        p = self.params
        reach_x = TABLE_MARGIN * (1.0 + p["harmonic"]) * self.x_scale + TABLE_CELL_M
        reach_z = float(self.lift.max()) * (TABLE_MARGIN - self.val) / (1.0 - self.val) + TABLE_CELL_M
        bottom = -self.height - TABLE_CELL_M
        top = np.minimum(bottom + reach_z + TABLE_CELL_M, -TABLE_TOP_M * self.robot.scale)
        span = (2.0 * reach_x + TABLE_CELL_M, float(np.max(top - bottom)))
        return LegTable(self.robot, self.out_y, self.centre_x - reach_x, top - span[1], span, TABLE_CELL_M)

    def standing_joints(self) -> np.ndarray:
        """Joint angles (4, 3), rad, of the neutral stance (every foot at its centre, on the stance line)."""
        return self.table.joints(self.centre_x, -self.height)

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
        0) and keep the ramp-in amplitudes."""
        times_s = np.asarray(times_s, dtype=float)
        if times_s.size < 1 or not times_s[0] > 0:
            raise CpgError("the CPG engine needs step times starting one control period after 0")
        self._dt = float(times_s[0])
        self._amplitude = np.asarray(amplitudes, dtype=float)
        self.cpg = self.oscillators(self._dt)
        self.attitude = Attitude(ATTITUDE_TIME_CONSTANT_S)

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Joint targets (4, 3), rad, after integrating the oscillators over control step ``step`` with the
        pitch and roll of ``sensors`` fed back."""
        if self.cpg is None:
            raise CpgError("start() must be called before targets()")
        pitch, roll = self.attitude.update(sensors.accelerometer_m_s2, sensors.gyro_rad_s, self._dt)
        ext = self.cpg.external
        ext[X1] = self.params["pitch_gain"] * pitch
        ext[Z] = (self.params["roll_gain"] * roll) * self.side
        out = self.cpg.step()
        amplitude, cells = float(self._amplitude[step]), self._cells
        np.add(self._x_origin, amplitude * (self._x_readout @ out), out=cells[0])
        lift = np.maximum(out[Z] - self.val, 0.0)
        np.add(self._z_origin, (amplitude * self._z_scale) * lift, out=cells[1])
        return self.table.at_cells(cells)
