"""Analytic kinematics of a three-joint ERS-7 leg (J1 pitch, J2 abduction, J3 knee), vectorised.

Foot positions are relative to the leg's root (its J1 axis) in the body frame, metres. With the joint
conventions of sim_field.ers7, the foot of a leg with joint angles (t1, t2, t3) is at

    p = Ry(-t1) Rx(side * t2) [ (0, 0, -upper) + Ry(knee * t3) (0, 0, -lower) ]

where Ry/Rx rotate about the body's y/x axes. The inverse solves the knee from the distance to the foot,
abduction from the sideways offset, then pitch from the remaining angle in the sagittal plane.
"""

from __future__ import annotations

import numpy as np

from sim_field.ers7 import J3_LIMIT_DEG, LegGeometry


class UnreachableError(ValueError):
    """A foot target the leg cannot reach."""


def forward(leg: LegGeometry, joints_rad: np.ndarray) -> np.ndarray:
    """Foot positions (..., 3) relative to the leg root for joint angles (..., 3), rad."""
    j = np.asarray(joints_rad, dtype=float)
    t1, t2, t3 = j[..., 0], j[..., 1] * leg.side, j[..., 2] * leg.knee
    # knee-frame vector: upper leg plus the lower leg rotated by the knee about y
    vx = -leg.lower * np.sin(t3)
    vz = -leg.upper - leg.lower * np.cos(t3)
    # abduction about x (y = 0 before it)
    y = -vz * np.sin(t2)
    z = vz * np.cos(t2)
    # pitch about y by -t1
    c, s = np.cos(-t1), np.sin(-t1)
    x_out = vx * c + z * s
    z_out = -vx * s + z * c
    return np.stack([x_out, y, z_out], axis=-1)


def reach_limits(leg: LegGeometry) -> tuple[float, float]:
    """The closest and farthest foot distances from the leg root, m, given the knee's flexion limit."""
    max_flex = np.radians(J3_LIMIT_DEG[1])
    d_min = np.sqrt(leg.upper**2 + leg.lower**2 + 2 * leg.upper * leg.lower * np.cos(max_flex))
    return float(d_min), leg.upper + leg.lower


def inverse(leg: LegGeometry, feet_m: np.ndarray) -> np.ndarray:
    """Joint angles (..., 3), rad, that put the foot at each target (..., 3); UnreachableError if any is not.

    The knee is always flexed (t3 >= 0); pitch is wrapped into (-pi, pi].
    """
    p = np.asarray(feet_m, dtype=float)
    px, py, pz = p[..., 0], p[..., 1], p[..., 2]
    d2 = px * px + py * py + pz * pz
    cos_knee = (d2 - leg.upper**2 - leg.lower**2) / (2 * leg.upper * leg.lower)
    d_min, d_max = reach_limits(leg)
    if np.any(cos_knee > 1 + 1e-12) or np.any(cos_knee < np.cos(np.radians(J3_LIMIT_DEG[1])) - 1e-9):
        bad = np.sqrt(d2.reshape(-1))
        raise UnreachableError(
            f"foot target at distance {bad.min():.4f}..{bad.max():.4f} m from the {leg.name} leg root; "
            f"reachable [{d_min:.4f}, {d_max:.4f}] m"
        )
    t3 = np.arccos(np.clip(cos_knee, -1.0, 1.0))
    h = leg.upper + leg.lower * np.cos(t3)  # length of the leg projected on the abduction plane
    if np.any(np.abs(py) > h):
        raise UnreachableError(f"foot target too far sideways for the {leg.name} leg")
    t2 = np.arcsin(py / h)
    vx = -leg.lower * np.sin(leg.knee * t3)
    vz = -h * np.cos(t2)
    t1 = np.arctan2(vx, vz) - np.arctan2(px, pz)
    t1 = (t1 + np.pi) % (2 * np.pi) - np.pi
    return np.stack([t1, t2 * leg.side, t3], axis=-1)


def clamp_to_reach(leg: LegGeometry, feet_m: np.ndarray, margin_m: float = 1e-4) -> np.ndarray:
    """Targets moved into the reachable workspace, as a real walk engine does: the sideways offset y is kept
    and (x, z) is scaled along its ray from the leg root until the foot is within reach (not beyond the
    stretched leg, not closer than the knee's flexion limit allows, and with the leg long enough in the
    abduction plane for that y). Targets already inside are returned unchanged."""
    p = np.asarray(feet_m, dtype=float)
    y = np.clip(p[..., 1], -0.9 * (leg.upper + leg.lower), 0.9 * (leg.upper + leg.lower))
    d_min_knee, d_max = reach_limits(leg)
    # the abduction plane needs a leg length h = upper + lower cos(t3) of at least |y|
    cos_knee_y = np.clip((np.abs(y) / 0.98 - leg.upper) / leg.lower, -1.0, 1.0)
    d_min_y = np.sqrt(leg.upper**2 + leg.lower**2 + 2 * leg.upper * leg.lower * cos_knee_y)
    d_min = np.maximum(d_min_knee, d_min_y) + margin_m
    r_min = np.sqrt(np.maximum(d_min**2 - y**2, 0.0))
    r_max = np.sqrt(np.maximum((d_max - margin_m) ** 2 - y**2, 0.0))
    r = np.hypot(p[..., 0], p[..., 2])
    scale = np.clip(r, r_min, r_max) / np.maximum(r, 1e-12)
    return np.stack([p[..., 0] * scale, y, p[..., 2] * scale], axis=-1)
