"""Analytic leg kinematics of the biped (sim_field.biped): ankle position and foot yaw <-> six joint angles.

Chain from the hip joint (in the torso frame, translated to that leg's hip): R_z(yaw) R_x(roll) R_y(pitch),
thigh (0, 0, -THIGH), R_y(knee), shank (0, 0, -SHANK) to the ankle, then R_y(ankle_pitch) R_x(ankle_roll)
to the foot. The inverse keeps the sole parallel to the torso's x-y plane, turned by the hip yaw:
ankle_pitch = -(pitch + knee), ankle_roll = -roll, so the foot's orientation is R_z(yaw).

Inverse: undo the yaw, then roll = atan2(dy, -dz) puts the leg's plane through the ankle, the knee comes
from the hip-ankle distance D (law of cosines, knee >= 0: it flexes backward) and the pitch from the angle
of the hip-ankle line less the thigh's angle to it. Targets out of reach are pulled onto the reachable
shell first (``max_reach``), so the IK always answers.
"""

from __future__ import annotations

import math

import numpy as np

from sim_field.biped import SHANK, THIGH
from sim_field.jit import njit

MAX_EXTENSION = 0.995  # never ask for a fully straight knee (the IK's singularity), fraction of reach
MIN_EXTENSION = 0.35  # nor for a leg folded shorter than this fraction of reach


def rot(axis: str, angle: float) -> np.ndarray:
    """The 3 x 3 rotation of ``angle`` rad about the x, y or z axis."""
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    if axis == "y":
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def forward(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ankle position m relative to the hip joint, foot orientation 3 x 3) of joints q (6,), rad, in
    sim_field.biped.LEG_JOINTS order."""
    yaw, roll, pitch, knee, ankle_pitch, ankle_roll = (float(v) for v in q)
    hip = rot("z", yaw) @ rot("x", roll) @ rot("y", pitch)
    thigh = hip @ np.array([0.0, 0.0, -THIGH])
    shank = hip @ rot("y", knee)
    ankle = thigh + shank @ np.array([0.0, 0.0, -SHANK])
    return ankle, shank @ rot("y", ankle_pitch) @ rot("x", ankle_roll)


@njit
def ankle_joints(x: float, y: float, z: float, yaw_rad: float) -> tuple:
    """``inverse`` as a tuple of six floats, for the engine's compiled step."""
    c, s = math.cos(-yaw_rad), math.sin(-yaw_rad)
    dx, dy, dz = c * x - s * y, s * x + c * y, z  # the yaw undone
    reach = THIGH + SHANK
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    wanted = min(max(length, MIN_EXTENSION * reach), MAX_EXTENSION * reach)
    if length > 0:
        scale = wanted / length
        dx, dy, dz = dx * scale, dy * scale, dz * scale
    else:
        dx, dy, dz = 0.0, 0.0, -wanted
    roll = math.atan2(dy, -dz)
    cos_knee = (wanted**2 - THIGH**2 - SHANK**2) / (2.0 * THIGH * SHANK)
    knee = math.acos(min(max(cos_knee, -1.0), 1.0))
    plane = math.hypot(dy, dz)  # the hip-ankle line's length below the hip in the rolled plane
    line = math.atan2(-dx, plane)  # its angle from straight down, positive behind
    pitch = line - math.atan2(SHANK * math.sin(knee), THIGH + SHANK * math.cos(knee))
    return yaw_rad, roll, pitch, knee, -(pitch + knee), -roll


def inverse(ankle_m: np.ndarray, yaw_rad: float = 0.0) -> np.ndarray:
    """Joints (6,), rad, putting the ankle at ``ankle_m`` (relative to the hip joint, torso frame) with the
    sole flat and turned by ``yaw_rad``."""
    x, y, z = (float(v) for v in ankle_m)
    return np.array(ankle_joints(x, y, z, float(yaw_rad)))
