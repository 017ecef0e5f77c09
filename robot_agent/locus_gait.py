"""The foot-locus walk engine of seed 000 (Fig. 2): each foot follows a closed locus in the body frame.

A trot: diagonal legs (lf+rh, rf+lh) move in phase, half a period apart. Within a period a foot spends
the duty factor on the ground, sliding backwards along a straight stance stroke of length ``stride_m``,
and the rest in the air, returning along an arc of height ``front_lift_m``/``rear_lift_m``.
``locus_shape`` moves the arc from a half-ellipse-like bump (0) towards a rounded rectangle (1), the
"modified elliptical" locus; the swing is timed with half-cosine ramps, so no target asks a joint for an
unbounded speed. Foot positions are relative to each leg's root (robot_agent.robots.quadruped), and go
through the robot's leg IK (robot_agent.kinematics): a target beyond the leg's reach ends at the nearest
reachable point within the joint limits, so every gait in the robot's space yields joint targets within
them.

The engine is open loop: joint targets are a function of time alone, so ``start`` computes a whole trial's
targets at once and ``targets`` only looks them up (robot_agent.engines describes the interface every walk
engine offers the trial). At full amplitude the path repeats every period, so its IK is solved once, on
TABLE_STEPS phases of a period, and the control steps interpolate that table; the ramp-in's steps are
solved one by one. Both are kept by the engine, so planning the same trial again (the agent's safety
check, then the walk, on one engine) solves nothing twice: the IK is most of a short trial's cost.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from protocol import LOCUS
from robot_agent.closed_loop import Record, play
from sim_field import LEGS, Sensors
from sim_field.jit import Bound
from sim_field.native import Physics

if TYPE_CHECKING:
    from robot_agent.engines import LegRobot

PHASE_OFFSET = np.array([{"lf": 0.0, "rh": 0.0, "rf": 0.5, "lh": 0.5}[leg] for leg in LEGS])  # trot
TABLE_STEPS = 256  # phases of one period at which the IK of the full-amplitude path is solved


def _smooth_ramp(v: np.ndarray) -> np.ndarray:
    """0 for v <= 0, 1 for v >= 1, a half cosine between: zero velocity at both ends."""
    return 0.5 * (1.0 - np.cos(np.pi * np.clip(v, 0.0, 1.0)))


class LocusGait:
    """A locus gait for a quadruped, from parameters its locus space (protocol.LOCUS scaled to the robot)
    validates; ProtocolError on bad ones."""

    kind = LOCUS.kind

    def __init__(self, params: Mapping[str, object], robot: LegRobot) -> None:
        self.robot = robot
        self.params = robot.gait_space(self.kind).validate(params)
        self._plan = np.empty((0, 4, 3))
        self._solutions: dict[tuple, np.ndarray] = {}  # what was solved -> joint angles (read-only)

    def locus(self, phase: np.ndarray, front: bool) -> tuple[np.ndarray, np.ndarray]:
        """Foot offset (x, z) from the locus centre, m, at phase in [0, 1) (0 = touch-down at the front)."""
        p = self.params
        stride = p["stride_m"]
        lift = p["front_lift_m"] if front else p["rear_lift_m"]
        duty = p["duty_factor"]
        stance = phase < duty
        u_stance = phase / duty
        u_swing = np.clip((phase - duty) / (1.0 - duty), 0.0, 1.0)
        # shape 0: lift and advance together (an arc close to a half-ellipse);
        # shape 1: lift in the first fifth, advance, lower in the last fifth (a rounded rectangle)
        shape = p["locus_shape"]
        edge = 0.2 * shape  # fraction of the swing spent only lifting (and only lowering)
        rise = 0.5 - 0.3 * shape  # fraction of the swing over which the foot rises to full lift
        advance = _smooth_ramp((u_swing - edge) / (1.0 - 2.0 * edge))
        x_swing = -0.5 * stride + stride * advance
        z_swing = lift * _smooth_ramp(u_swing / rise) * _smooth_ramp((1.0 - u_swing) / rise)
        x = np.where(stance, 0.5 * stride - stride * u_stance, x_swing)
        z = np.where(stance, 0.0, z_swing)
        return x, z

    def feet(self, time_s: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
        """Foot targets (n, 4, 3) relative to each leg root, m, at times (n,) with the locus scaled by
        amplitude (n,) in [0, 1] (0 = standing still on the neutral stance, used for the ramp-in)."""
        p = self.params
        t = np.asarray(time_s, dtype=float)
        a = np.asarray(amplitude, dtype=float)
        out = np.empty((t.size, 4, 3))
        for i, leg in enumerate(self.robot.legs):
            end = "front" if leg.front else "rear"
            phase = (t / p["period_s"] + PHASE_OFFSET[i]) % 1.0
            x, z = self.locus(phase, leg.front)
            out[:, i, 0] = p[f"{end}_x_m"] + a * x
            out[:, i, 1] = leg.side * p[f"{end}_y_m"]
            out[:, i, 2] = -p[f"{end}_height_m"] + a * z
        return out

    def joint_targets(self, time_s: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
        """Joint targets (n, 4, 3), rad, for the foot targets of ``feet``; always within the joint limits.
        At full amplitude they are interpolated in the IK table of one period (see the module docstring)."""
        t = np.asarray(time_s, dtype=float)
        a = np.asarray(amplitude, dtype=float)
        out = np.empty((t.size, 4, 3))
        full = a >= 1.0
        ramp = self._ramp(t[~full], a[~full]) if not full.all() else ()
        self._solve(ramp, self._period() if full.any() else ())
        if ramp:
            out[~full] = self._solutions[ramp[0]]
        if full.any():
            period = self.params["period_s"]
            table = self._solutions[self._period()[0]]
            u = (t[full] / period % 1.0) * TABLE_STEPS
            i = np.minimum(u.astype(int), TABLE_STEPS - 1)
            w = (u - i)[:, None, None]
            out[full] = table[i] * (1.0 - w) + table[i + 1] * w
        return out

    def _ramp(self, t: np.ndarray, a: np.ndarray) -> tuple[tuple, Callable[[], np.ndarray]]:
        """The ramp-in's steps at times t (s) and amplitudes a below 1: (key, their foot targets)."""
        return ("ramp", t.tobytes(), a.tobytes()), lambda: self.feet(t, a)

    def _period(self) -> tuple[tuple, Callable[[], np.ndarray]]:
        """The full-amplitude path at TABLE_STEPS phases of one period: (key, its foot targets). Its table
        (``_solutions``) has the first phase again at the end: the path closes on itself."""
        period = self.params["period_s"]
        return ("period",), lambda: self.feet(np.arange(TABLE_STEPS) * (period / TABLE_STEPS), 1.0)

    def _solve(self, *wanted: tuple) -> None:
        """Solve the IK of each (key, foot targets) not solved yet, all in one batch (each target is solved
        on its own: batching only saves the solver's per-call cost), and keep them (read-only) under their
        keys for the engine's lifetime: the period table and the ramp-ins of the trials planned."""
        todo = [(key, feet()) for key, feet in (w for w in wanted if w) if key not in self._solutions]
        if not todo:
            return
        angles = self.robot.inverse(np.concatenate([feet for _, feet in todo]))
        start = 0
        for key, feet in todo:
            solved = angles[start : start + len(feet)]
            start += len(feet)
            if key == ("period",):
                solved = np.concatenate([solved, solved[:1]])
            solved.setflags(write=False)
            self._solutions[key] = solved

    def nominal_speed_m_s(self) -> float:
        """The forward speed the gait would walk if no foot slipped: stride over stance time (odometry)."""
        p = self.params
        return p["stride_m"] / (p["duty_factor"] * p["period_s"])

    def standing_joints(self) -> np.ndarray:
        """Joint angles (4, 3), rad, of the neutral stance the gait starts from (solved with the first
        trial's plan if start() came first)."""
        return self.joint_targets(np.zeros(1), np.zeros(1))[0]

    def stance_height_m(self) -> float:
        """Torso height above the carpet standing on the neutral stance, m (where the trial puts it)."""
        return self.robot.stance_height_m(self.params["front_height_m"], self.params["rear_height_m"])

    def start(self, times_s: np.ndarray, amplitudes: np.ndarray) -> None:
        """Plan a trial: the joint targets at every control step's time and ramp amplitude (its ramp-in,
        the period table and the standing pose solved in one batch)."""
        t, a = np.asarray(times_s, dtype=float), np.asarray(amplitudes, dtype=float)
        ramp = a < 1.0
        self._solve(
            self._ramp(np.zeros(1), np.zeros(1)),
            self._ramp(t[ramp], a[ramp]) if ramp.any() else (),
            self._period() if not ramp.all() else (),
        )
        self._plan = self.joint_targets(t, a)
        self._play = Bound(play)  # this walk's arguments' types

    @property
    def plan(self) -> np.ndarray:
        """The planned trial's joint targets (steps, 4, 3), rad (read-only)."""
        return self._plan

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Joint targets (4, 3), rad, for control step ``step`` of the planned trial (open loop: the
        sensors are not used)."""
        return self._plan[step]

    def roll(
        self, first: int, physics: Physics, substeps: int, noise: np.ndarray, record: Record, imu: np.ndarray
    ) -> None:
        """Walk planned control steps first... (one per row of ``noise``) in compiled code
        (robot_agent.closed_loop.play; open loop: the IMU history ``imu`` is not read)."""
        self._play(self._plan[first : first + len(noise)], physics, substeps, noise, record)
