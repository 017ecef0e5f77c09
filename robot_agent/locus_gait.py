"""The foot-locus walk engine of seed 000 (Fig. 2): each foot follows a closed locus in the body frame.

A trot: diagonal legs (lf+rh, rf+lh) move in phase, half a period apart. Within a period a foot spends
the duty factor on the ground, sliding backwards along a straight stance stroke of length ``stride_m``,
and the rest in the air, returning along an arc of height ``front_lift_m``/``rear_lift_m``.
``locus_shape`` moves the arc from a half-ellipse-like bump (0) towards a rounded rectangle (1), the
"modified elliptical" locus; the swing is timed with half-cosine ramps, so no target asks a joint for an
unbounded speed. Foot targets go through the analytic IK (robot_agent.kinematics); a target beyond the
leg's reach is moved to the nearest reachable point along its ray, so every gait in the space yields joint
targets within the joint limits.

The engine is open loop: joint targets are a function of time alone, so ``start`` computes a whole trial's
targets at once, vectorised, and ``targets`` only looks them up (robot_agent.engines describes the
interface every walk engine offers the trial).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from protocol import LOCUS
from robot_agent import kinematics
from sim_field import Sensors
from sim_field.ers7 import FOOT_RADIUS, LEG_GEOMETRY, LEGS, joint_limits_rad

PHASE_OFFSET = {"lf": 0.0, "rh": 0.0, "rf": 0.5, "lh": 0.5}  # trot: diagonal pairs in phase

_LIMITS = joint_limits_rad()
LEG_JOINT_LOW = np.array([[_LIMITS[f"{leg}_{j}"][0] for j in ("j1", "j2", "j3")] for leg in LEGS])
LEG_JOINT_HIGH = np.array([[_LIMITS[f"{leg}_{j}"][1] for j in ("j1", "j2", "j3")] for leg in LEGS])


def _smooth_ramp(v: np.ndarray) -> np.ndarray:
    """0 for v <= 0, 1 for v >= 1, a half cosine between: zero velocity at both ends."""
    return 0.5 * (1.0 - np.cos(np.pi * np.clip(v, 0.0, 1.0)))


class LocusGait:
    """A locus gait built from validated parameters (protocol.LOCUS); raises ProtocolError on bad ones."""

    kind = LOCUS.kind

    def __init__(self, params: Mapping[str, object]) -> None:
        self.params = LOCUS.validate(params)
        self._plan = np.empty((0, 4, 3))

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
        for i, name in enumerate(LEGS):
            g = LEG_GEOMETRY[name]
            front = g.front
            phase = (t / p["period_s"] + PHASE_OFFSET[name]) % 1.0
            x, z = self.locus(phase, front)
            centre_x = p["front_x_m"] if front else p["rear_x_m"]
            out_y = p["front_y_m"] if front else p["rear_y_m"]
            height = p["front_height_m"] if front else p["rear_height_m"]
            out[:, i, 0] = centre_x + a * x
            out[:, i, 1] = g.side * out_y
            out[:, i, 2] = -height + a * z
        return out

    def joint_targets(self, time_s: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
        """Joint targets (n, 4, 3), rad, for the foot targets of ``feet``; always within the joint limits."""
        feet = self.feet(time_s, amplitude)
        joints = np.empty_like(feet)
        for i, name in enumerate(LEGS):
            g = LEG_GEOMETRY[name]
            joints[:, i] = kinematics.inverse(g, kinematics.clamp_to_reach(g, feet[:, i]))
        return np.clip(joints, LEG_JOINT_LOW, LEG_JOINT_HIGH)

    def nominal_speed_m_s(self) -> float:
        """The forward speed the gait would walk if no foot slipped: stride over stance time (odometry)."""
        p = self.params
        return p["stride_m"] / (p["duty_factor"] * p["period_s"])

    def standing_joints(self) -> np.ndarray:
        """Joint angles (4, 3), rad, of the neutral stance the gait starts from."""
        return self.joint_targets(np.zeros(1), np.zeros(1))[0]

    def stance_height_m(self) -> float:
        """Torso height above the carpet standing on the neutral stance, m (where the trial puts it)."""
        p = self.params
        return 0.5 * (p["front_height_m"] + p["rear_height_m"]) + FOOT_RADIUS

    def start(self, times_s: np.ndarray, amplitudes: np.ndarray) -> None:
        """Plan a trial: the joint targets at every control step's time and ramp amplitude."""
        self._plan = self.joint_targets(times_s, amplitudes)

    def targets(self, step: int, sensors: Sensors) -> np.ndarray:
        """Joint targets (4, 3), rad, for control step ``step`` of the planned trial (open loop: the
        sensors are not used)."""
        return self._plan[step]
