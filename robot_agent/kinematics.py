"""Kinematics of any three-hinge leg, from the model: forward by a product of rotations, inverse by damped
least squares on the analytic Jacobian, both vectorised over many targets.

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

Cost: the chain is three rotation matrices (n, 3, 3) and their products, plus one batch of cross
products, per iteration; about 6-8 iterations to 1e-10 m for targets along a gait (15 for random gaits,
many of whose targets are out of reach). The locus engine solves about 400 targets per leg per gait (one
period's table, the ramp-in, the stance), every leg in one batch (``solve_legs``: each target is still
solved on its own, so a batch gives each leg's own results bit for bit): about 8 ms on the ERS-7 for
gaits near the default, against 21 ms for twelve batches of one leg and one kind of target.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from sim_field import LegFrames

TOLERANCE_M = 1e-10  # a target is reached when the foot is this close to it
MAX_ITERATIONS = 60
REACHED_M = 1e-7  # a target missed by more than this is tried again from other seeds
RETRY_SEEDS = np.array(list(itertools.product((0.15, 0.5, 0.85), repeat=3)))  # fractions of each range
STALL_M = 1e-9  # a step that brings the foot no nearer than this: as near as the limits and reach allow
DAMPING = 1e-4  # damping of the least-squares steps, as a fraction of the leg's length


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products over the last axis of (..., 3) arrays (np.cross costs several times more on small
    arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _step(jac: np.ndarray, err: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """Damped least-squares joint steps (n, 3) for foot errors (n, 3) with Jacobians (n, 3, 3)."""
    jt = np.swapaxes(jac, 1, 2)
    return np.linalg.solve(jt @ jac + damping, jt @ err[:, :, None])[:, :, 0]


def _rodrigues(axis: np.ndarray) -> np.ndarray:
    """The three matrices (3, 3, 3) of Rodrigues' formula for a unit axis (3,): R(angle) = cos * [0] +
    sin * [1] + [2], that is I - w w^T, the cross-product matrix [w]x and w w^T."""
    x, y, z = axis
    outer = np.outer(axis, axis)
    return np.stack([np.eye(3) - outer, np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]), outer])


def _rotations(rodrigues: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) about an axis (its _rodrigues matrices, (n, 3, 3, 3) or (3, 3, 3)) by
    angles as cos, sin (n,)."""
    return (
        cos[:, None, None] * rodrigues[..., 0, :, :]
        + sin[:, None, None] * rodrigues[..., 1, :, :]
        + (rodrigues[..., 2, :, :])
    )


@dataclass(frozen=True)
class _Rows:
    """The constants of the legs a batch of targets belongs to, one row per target (every array's first
    axis): frames, limits and damping. A batch may mix legs: each target is solved on its own, with the
    very arithmetic of a batch of one leg (numpy's matmul gives a tiled vector the results of a shared one),
    so batching only saves the solver's per-call cost."""

    reference: np.ndarray  # (n, 3) reference joint angles, rad
    anchors: np.ndarray  # (n, 3 joints, 3) hinge anchors, m
    axes: np.ndarray  # (n, 3 joints, 3) unit hinge axes
    foot: np.ndarray  # (n, 3) foot point at the reference pose, m
    rodrigues: np.ndarray  # (n, 3 joints, 3, 3, 3) _rodrigues of each axis
    low: np.ndarray  # (n, 3) joint limits, rad
    high: np.ndarray
    damping2: np.ndarray  # (n, 3, 3) squared damping of the least-squares steps, m^2

    def take(self, rows: np.ndarray) -> _Rows:
        return _Rows(*(getattr(self, f.name)[rows] for f in fields(self)))

    @staticmethod
    def join(parts: Sequence[_Rows]) -> _Rows:
        return _Rows(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(_Rows)))


def _chain(q: np.ndarray, c: _Rows) -> tuple[np.ndarray, np.ndarray]:
    """Foot positions (n, 3) relative to the leg roots and the Jacobians (n, 3, 3) at joint angles (n, 3)
    of legs whose constants are c's rows."""
    d = q - c.reference
    cos, sin = np.cos(d), np.sin(d)
    r1, r2, r3 = c.anchors[:, 0], c.anchors[:, 1], c.anchors[:, 2]
    w1, w2, w3 = c.axes[:, 0], c.axes[:, 1], c.axes[:, 2]
    rot1 = _rotations(c.rodrigues[:, 0], cos[:, 0], sin[:, 0])
    rot12 = rot1 @ _rotations(c.rodrigues[:, 1], cos[:, 1], sin[:, 1])  # joints 1 and 2 together
    rot123 = rot12 @ _rotations(c.rodrigues[:, 2], cos[:, 2], sin[:, 2])
    # the foot, and the anchors of joints 2 and 3 as the joints above them have moved them, from r1
    b2 = _apply(rot1, r2 - r1)
    b3 = _apply(rot12, r3 - r2) + b2
    p = _apply(rot123, c.foot - r3) + b3
    # column i of the Jacobian: the turned axis of joint i crossed with the foot from its anchor
    axes = np.stack([w1, _apply(rot1, w2), _apply(rot12, w3)], axis=1)  # (n, joint, xyz)
    arms = np.stack([p, p - b2, p - b3], axis=1)
    return p, np.swapaxes(_cross(axes, arms), 1, 2)


def _apply(rotations: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotations (n, 3, 3) applied to vectors (n, 3)."""
    return (rotations @ vectors[:, :, None])[:, :, 0]


def _solve(targets: np.ndarray, q: np.ndarray, c: _Rows) -> tuple[np.ndarray, np.ndarray]:
    """Damped Newton from joint angles q (n, 3) towards targets (n, 3), clipped to the limits: the joint
    angles and each target's distance at them, m (inf for a target still moving after MAX_ITERATIONS)."""
    active = np.arange(targets.shape[0])
    best = np.full(targets.shape[0], np.inf)  # each target's distance after the previous step, m
    rows = c
    for _ in range(MAX_ITERATIONS):
        p, jac = _chain(q[active], rows)
        err = targets[active] - p
        err2 = np.einsum("ij,ij->i", err, err)
        distance = np.sqrt(err2)
        # go on while a target is not reached and the last step brought the foot nearer to it
        moving = (distance > TOLERANCE_M) & (distance < best[active] - STALL_M)
        best[active] = distance
        active, err, err2, jac = active[moving], err[moving], err2[moving], jac[moving]
        if not active.size:
            return q, best
        rows = rows.take(moving)
        lm = err2[:, None, None] * np.eye(3) + rows.damping2  # Levenberg-Marquardt: damping |e|^2
        new = q[active] + _step(jac, err, lm)
        held = (new < rows.low) | (new > rows.high)
        stuck = np.flatnonzero(held.any(axis=1))
        if stuck.size:  # a joint that reaches its limit stays there; the others take the step again
            free = ~held[stuck]
            new[stuck] = q[active[stuck]] + _step(jac[stuck] * free[:, None, :], err[stuck], lm[stuck])
        q[active] = np.clip(new, rows.low, rows.high)
    best[active] = np.inf  # stepped last: not measured at its final angles
    return q, best


def solve_legs(legs: Sequence[Leg], feet_m: np.ndarray, seeds_rad: np.ndarray) -> np.ndarray:
    """Joint angles (n, legs, 3) within each leg's limits for foot targets (n, legs, 3) relative to the
    leg roots, from each leg's seed (legs, 3), on its branch (Leg.inverse with a seed), all legs in one
    batch."""
    n = feet_m.shape[0]
    rows = _Rows.join([leg.rows(n) for leg in legs])
    targets = np.concatenate([feet_m[:, i] for i in range(len(legs))])
    q, _ = _solve(targets, np.repeat(np.asarray(seeds_rad, dtype=float), n, axis=0), rows)
    return np.stack(np.split(q, len(legs)), axis=1)


@dataclass(frozen=True)
class Leg:
    """One leg's kinematics. Foot positions (m) are relative to the leg root (the first joint's anchor) in
    the root body's frame; angles (rad) are the joints' own, in the order the profile lists them."""

    name: str
    frames: LegFrames
    low: np.ndarray  # (3,) joint limits, rad
    high: np.ndarray

    @cached_property
    def _rodrigues(self) -> tuple[np.ndarray, ...]:
        return tuple(_rodrigues(w) for w in self.frames.axes)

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

    def rows(self, n: int) -> _Rows:
        """This leg's constants for a batch of n targets."""
        f = self.frames
        one = _Rows(
            f.reference_rad,
            np.asarray(f.anchors),
            np.asarray(f.axes),
            np.asarray(f.foot),
            np.stack(self._rodrigues),
            self.low,
            self.high,
            (DAMPING * self.length_m) ** 2 * np.eye(3),
        )
        shared = (getattr(one, k.name) for k in fields(one))
        return _Rows(*(np.broadcast_to(a, (n, *a.shape)) for a in shared))

    def _chain(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Foot positions (n, 3) relative to the root and the Jacobians (n, 3, 3) at joint angles (n, 3)."""
        return _chain(q, self.rows(len(q)))

    def forward(self, joints_rad: np.ndarray) -> np.ndarray:
        """Foot positions (..., 3) relative to the leg root for joint angles (..., 3)."""
        q = np.asarray(joints_rad, dtype=float)
        return self._chain(q.reshape(-1, 3))[0].reshape(q.shape)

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
        targets = targets.reshape(-1, 3)
        seed = 0.5 * (self.low + self.high) if seed_rad is None else np.asarray(seed_rad, dtype=float)
        q, _ = _solve(targets, np.tile(seed, (targets.shape[0], 1)), self.rows(len(targets)))
        miss = np.linalg.norm(self._chain(q)[0] - targets, axis=-1)
        retry = np.flatnonzero(miss > REACHED_M) if seed_rad is None else np.zeros(0, dtype=int)
        if retry.size:
            seeds = self.low + RETRY_SEEDS * (self.high - self.low)
            again = np.repeat(targets[retry], len(seeds), axis=0)
            many, _ = _solve(again, np.tile(seeds, (retry.size, 1)), self.rows(len(again)))
            many_miss = np.linalg.norm(self._chain(many)[0] - again, axis=-1)
            many, many_miss = (
                many.reshape(retry.size, len(seeds), 3),
                many_miss.reshape(retry.size, len(seeds)),
            )
            best = np.argmin(many_miss, axis=1)
            better = many_miss[np.arange(retry.size), best] < miss[retry]
            q[retry[better]] = many[better, best[better]]
            miss[retry[better]] = many_miss[better, best[better]]
        return q.reshape(shape), miss.reshape(shape[:-1])
