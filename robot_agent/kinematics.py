"""Kinematics of any three-hinge leg, from the model: forward by a product of rotations, inverse by damped
least squares on the analytic Jacobian, both compiled (sim_field.jit) and run over many targets.

A leg is described by its frames at the model's reference pose (sim_field.LegFrames): hinge axes w_i
through anchors r_i and the foot point f, in the root body's frame. Turning joint i by d_i from its
reference angle rotates everything below it about its axis, so (the product-of-exponentials formula)

    p(q) = R1(d1) [ R2(d2) [ R3(d3) (f - r3) + r3 - r2 ] + r2 - r1 ] + r1

whatever the order and directions of the axes. Column i of the Jacobian is w_i' x (p - r_i'), with the
axis and anchor carried along by the rotations of the joints above it. ``inverse`` runs damped Newton
steps from a seed (the standing pose's solution, so every target lands on the standing pose's branch: the
knee bends the same way) within the joint limits (a joint whose step would cross its limit is held there
and the others take the step again); a target beyond reach ends at the nearest reachable point (as a real
walk engine clamps it), and ``inverse`` reports how far that is.

Cost: an iteration is one chain (three rotations, their products and the Jacobian: about 0.15 us) and
one or two 3 x 3 solves; about 6-8 iterations to 1e-10 m from the standing pose for targets along a gait
(15 for random gaits, many of whose targets are out of reach), about 1 us a target; 2-4 from the last
control step's solution, as the closed-loop CPG engine solves its feet every step (``solve``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sim_field import LegFrames
from sim_field.jit import njit

TOLERANCE_M = 1e-10  # a target is reached when the foot is this close to it
MAX_ITERATIONS = 60
REACHED_M = 1e-7  # a target missed by more than this is tried again from other seeds
RETRY_SEEDS = np.array(list(itertools.product((0.15, 0.5, 0.85), repeat=3)))  # fractions of each range
STALL_M = 1e-9  # a step that brings the foot no nearer than this: as near as the limits and reach allow
DAMPING = 1e-4  # damping of the least-squares steps, as a fraction of the leg's length


# The kernels work on 3-vectors and 3 x 3 matrices (row-major) as tuples of floats: numba keeps them in
# registers, where small arrays would cost an allocation or a reference count each.


@njit
def _rotation(w: tuple, angle: float) -> tuple:
    """Rodrigues' formula: the rotation by ``angle`` rad about a unit axis w, cos (I - w w^T) + sin [w]x +
    w w^T."""
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = w
    return (
        c * (1.0 - x * x) + x * x,
        c * (-x * y) + x * y - s * z,
        c * (-x * z) + x * z + s * y,
        c * (-y * x) + y * x + s * z,
        c * (1.0 - y * y) + y * y,
        c * (-y * z) + y * z - s * x,
        c * (-z * x) + z * x - s * y,
        c * (-z * y) + z * y + s * x,
        c * (1.0 - z * z) + z * z,
    )


@njit
def _product(a: tuple, b: tuple) -> tuple:
    """a @ b of two 3 x 3 matrices."""
    return (
        a[0] * b[0] + a[1] * b[3] + a[2] * b[6],
        a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
        a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
        a[3] * b[0] + a[4] * b[3] + a[5] * b[6],
        a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
        a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
        a[6] * b[0] + a[7] * b[3] + a[8] * b[6],
        a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
        a[6] * b[2] + a[7] * b[5] + a[8] * b[8],
    )


@njit
def _turn(a: tuple, v: tuple) -> tuple:
    """a @ v of a 3 x 3 matrix and a 3-vector."""
    return (
        a[0] * v[0] + a[1] * v[1] + a[2] * v[2],
        a[3] * v[0] + a[4] * v[1] + a[5] * v[2],
        a[6] * v[0] + a[7] * v[1] + a[8] * v[2],
    )


@njit
def _cross(w: tuple, a: tuple) -> tuple:
    return (w[1] * a[2] - w[2] * a[1], w[2] * a[0] - w[0] * a[2], w[0] * a[1] - w[1] * a[0])


@njit
def _row(g: np.ndarray, i: int) -> tuple:
    return (g[i, 0], g[i, 1], g[i, 2])


@njit
def _chain(geometry: np.ndarray, q: tuple) -> tuple:
    """(foot, Jacobian's columns 1, 2, 3) at joint angles q: the foot relative to the root. ``geometry``
    (8, 3): the anchors r1..r3, the axes w1..w3, the foot point f, the reference angles."""
    g = geometry
    rot1 = _rotation(_row(g, 3), q[0] - g[7, 0])
    rot12 = _product(rot1, _rotation(_row(g, 4), q[1] - g[7, 1]))  # joints 1 and 2 together
    rot123 = _product(rot12, _rotation(_row(g, 5), q[2] - g[7, 2]))
    # the foot, and the anchors of joints 2 and 3 as the joints above them have moved them, from r1
    b2 = _turn(rot1, (g[1, 0] - g[0, 0], g[1, 1] - g[0, 1], g[1, 2] - g[0, 2]))
    d3 = _turn(rot12, (g[2, 0] - g[1, 0], g[2, 1] - g[1, 1], g[2, 2] - g[1, 2]))
    b3 = (d3[0] + b2[0], d3[1] + b2[1], d3[2] + b2[2])
    df = _turn(rot123, (g[6, 0] - g[2, 0], g[6, 1] - g[2, 1], g[6, 2] - g[2, 2]))
    p = (df[0] + b3[0], df[1] + b3[1], df[2] + b3[2])
    # column i of the Jacobian: the turned axis of joint i crossed with the foot from its anchor
    j1 = _cross(_row(g, 3), p)
    j2 = _cross(_turn(rot1, _row(g, 4)), (p[0] - b2[0], p[1] - b2[1], p[2] - b2[2]))
    j3 = _cross(_turn(rot12, _row(g, 5)), (p[0] - b3[0], p[1] - b3[1], p[2] - b3[2]))
    return p, j1, j2, j3


@njit
def _dot(a: tuple, b: tuple) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def _step(j1: tuple, j2: tuple, j3: tuple, err: tuple, damping: float, free: tuple) -> tuple:
    """The damped least-squares joint step for a foot error with the Jacobian's columns j1..j3, moving only
    the ``free`` joints (1.0, or 0.0 for a held one): (J^T J + damping I) step = J^T err with the held
    joints' columns of J zeroed (Cholesky: the matrix is symmetric positive definite)."""
    f1, f2, f3 = free
    a11, a22, a33 = f1 * _dot(j1, j1) + damping, f2 * _dot(j2, j2) + damping, f3 * _dot(j3, j3) + damping
    a21, a31, a32 = f1 * f2 * _dot(j2, j1), f1 * f3 * _dot(j3, j1), f2 * f3 * _dot(j3, j2)
    b1, b2, b3 = f1 * _dot(j1, err), f2 * _dot(j2, err), f3 * _dot(j3, err)
    l11 = math.sqrt(a11)
    l21, l31 = a21 / l11, a31 / l11
    l22 = math.sqrt(a22 - l21 * l21)
    l32 = (a32 - l31 * l21) / l22
    l33 = math.sqrt(a33 - l31 * l31 - l32 * l32)
    y1 = b1 / l11
    y2 = (b2 - l21 * y1) / l22
    y3 = (b3 - l31 * y1 - l32 * y2) / l33
    x3 = y3 / l33
    x2 = (y2 - l32 * x3) / l22
    x1 = (y1 - l21 * x2 - l31 * x3) / l11
    return x1, x2, x3


@njit
def solve(
    geometry: np.ndarray, low: np.ndarray, high: np.ndarray, damping2: float, target: tuple, q: np.ndarray
) -> float:
    """Damped Newton from joint angles q (3,), overwritten, towards a foot target (x, y, z) within the
    limits [low, high]: steps until the foot is TOLERANCE_M near or a step brings it no nearer (by
    STALL_M), at most MAX_ITERATIONS. Levenberg-Marquardt damping |e|^2 + damping2; a joint whose step
    would cross its limit is held there and the others take the step again. The distance left, m (before
    the last step if MAX_ITERATIONS ran out)."""
    qs = (q[0], q[1], q[2])
    best = distance = np.inf  # the distance after the previous step, m
    for _ in range(MAX_ITERATIONS):
        p, j1, j2, j3 = _chain(geometry, qs)
        err = (target[0] - p[0], target[1] - p[1], target[2] - p[2])
        err2 = _dot(err, err)
        distance = math.sqrt(err2)
        if not (distance > TOLERANCE_M and distance < best - STALL_M):
            break
        best = distance
        d = _step(j1, j2, j3, err, err2 + damping2, (1.0, 1.0, 1.0))
        free = (
            1.0 if low[0] <= qs[0] + d[0] <= high[0] else 0.0,
            1.0 if low[1] <= qs[1] + d[1] <= high[1] else 0.0,
            1.0 if low[2] <= qs[2] + d[2] <= high[2] else 0.0,
        )
        if free != (1.0, 1.0, 1.0):  # a joint that reaches its limit stays there; the others step again
            d = _step(j1, j2, j3, err, err2 + damping2, free)
        qs = (
            min(max(qs[0] + d[0], low[0]), high[0]),
            min(max(qs[1] + d[1], low[1]), high[1]),
            min(max(qs[2] + d[2], low[2]), high[2]),
        )
    q[0], q[1], q[2] = qs
    return distance


@njit
def _solve_all(
    geometry: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    damping2: float,
    targets: np.ndarray,
    q: np.ndarray,
) -> None:
    """``solve`` for each of n targets (n, 3) from joint angles q (n, 3), overwritten."""
    for k in range(targets.shape[0]):
        solve(geometry, low, high, damping2, (targets[k, 0], targets[k, 1], targets[k, 2]), q[k])


@njit
def _forward_all(geometry: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Foot positions (n, 3) relative to the root at joint angles (n, 3)."""
    feet = np.empty_like(q)
    for k in range(q.shape[0]):
        p = _chain(geometry, (q[k, 0], q[k, 1], q[k, 2]))[0]
        feet[k, 0], feet[k, 1], feet[k, 2] = p
    return feet


@dataclass(frozen=True)
class Leg:
    """One leg's kinematics. Foot positions (m) are relative to the leg root (the first joint's anchor) in
    the root body's frame; angles (rad) are the joints' own, in the order the profile lists them."""

    name: str
    frames: LegFrames
    low: np.ndarray  # (3,) joint limits, rad
    high: np.ndarray

    @cached_property
    def geometry(self) -> np.ndarray:
        """(8, 3): the anchors, the axes, the foot point and the reference angles, as kernels take them."""
        f = self.frames
        return np.concatenate([f.anchors, f.axes, f.foot[None], f.reference_rad[None]]).astype(float)

    @cached_property
    def damping2(self) -> float:
        """The least-squares steps' constant damping, squared: (DAMPING * length)^2, m^2."""
        return (DAMPING * self.length_m) ** 2

    @property
    def root(self) -> np.ndarray:
        return self.frames.anchors[0]

    @property
    def front(self) -> bool:
        return self.name[1] == "f"

    @property
    def side(self) -> float:
        """+1 for a left leg, -1 for a right one: the sign of 'outward' along y."""
        return 1.0 if self.name[0] == "l" else -1.0

    @property
    def length_m(self) -> float:
        """The leg's two longest segments between joint anchors and foot (thigh and shank, in most legs)."""
        points = [*self.frames.anchors, self.frames.foot]
        segments = sorted(float(np.linalg.norm(b - a)) for a, b in itertools.pairwise(points))
        return segments[1] + segments[2]

    def forward(self, joints_rad: np.ndarray) -> np.ndarray:
        """Foot positions (..., 3) relative to the leg root for joint angles (..., 3)."""
        q = np.asarray(joints_rad, dtype=float)
        return _forward_all(self.geometry, np.ascontiguousarray(q.reshape(-1, 3))).reshape(q.shape)

    def inverse(
        self, feet_m: np.ndarray, seed_rad: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (..., 3) within the limits that put the foot at (or nearest to) each target (..., 3),
        and each target's remaining distance (...), m.

        With ``seed_rad`` (3,), Newton starts there and stays on its branch: what a walk engine wants (no
        jumps between knee-forward and knee-back; a target out of reach ends at the nearest point on the
        branch). Without, it starts mid-range and a target it cannot reach from there is tried again from
        RETRY_SEEDS spread over the joints' ranges, the nearest result kept (slower: for single poses)."""
        targets = np.asarray(feet_m, dtype=float)
        shape = targets.shape
        targets = np.ascontiguousarray(targets.reshape(-1, 3))
        seed = 0.5 * (self.low + self.high) if seed_rad is None else np.asarray(seed_rad, dtype=float)
        q = self._solve(targets, np.tile(seed, (targets.shape[0], 1)))
        miss = np.linalg.norm(_forward_all(self.geometry, q) - targets, axis=-1)
        retry = np.flatnonzero(miss > REACHED_M) if seed_rad is None else np.zeros(0, dtype=int)
        if retry.size:
            seeds = self.low + RETRY_SEEDS * (self.high - self.low)
            again = np.repeat(targets[retry], len(seeds), axis=0)
            many = self._solve(again, np.tile(seeds, (retry.size, 1)))
            many_miss = np.linalg.norm(_forward_all(self.geometry, many) - again, axis=-1)
            many, many_miss = (
                many.reshape(retry.size, len(seeds), 3),
                many_miss.reshape(retry.size, len(seeds)),
            )
            best = np.argmin(many_miss, axis=1)
            better = many_miss[np.arange(retry.size), best] < miss[retry]
            q[retry[better]] = many[better, best[better]]
            miss[retry[better]] = many_miss[better, best[better]]
        return q.reshape(shape), miss.reshape(shape[:-1])

    def _solve(self, targets: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Damped Newton from joint angles q (n, 3), overwritten, towards targets (n, 3) (``solve``)."""
        _solve_all(self.geometry, self.low, self.high, self.damping2, np.ascontiguousarray(targets), q)
        return q
