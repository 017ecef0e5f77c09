"""Joint targets for foot positions, tabulated through the robot's leg IK and read by interpolation.

A closed-loop engine needs inverse kinematics every 8 ms control step, and a call of the IK costs more than
the whole oscillator bank. Each leg's feet move in a plane of constant sideways offset y, so the engine
tabulates, for each leg, ``LegRobot.inverse`` (from the standing pose, within the joint limits, the nearest
reachable point for a target out of reach) over a grid of (x, z) covering the gait's box; a step then
interpolates the four legs' tables bilinearly. Targets outside the box are moved onto its edge.
Interpolating between in-limit joint targets stays within the joint limits (a convex combination).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from robot_agent.cpg.matsuoka import CpgError

if TYPE_CHECKING:
    from robot_agent.engines import LegRobot


class LegTable:
    """IK tables for the four legs (LEGS order) over boxes x in [x_low, x_low + span_x], z likewise, m."""

    def __init__(
        self,
        robot: LegRobot,
        y_m: np.ndarray,
        x_low_m: np.ndarray,
        z_low_m: np.ndarray,
        span_m: tuple[float, float],
        cell_m: float,
    ) -> None:
        if not cell_m > 0 or min(span_m) < cell_m:
            raise CpgError(f"table spans {span_m} m must be at least one cell of {cell_m} m")
        self.cell_m = float(cell_m)
        self.nx = int(np.ceil(span_m[0] / cell_m)) + 1
        self.nz = int(np.ceil(span_m[1] / cell_m)) + 1
        self.x_low = np.asarray(x_low_m, dtype=float)
        self.z_low = np.asarray(z_low_m, dtype=float)
        gx, gz = np.meshgrid(np.arange(self.nx) * cell_m, np.arange(self.nz) * cell_m, indexing="ij")
        feet = np.stack(
            [
                self.x_low[:, None, None] + gx,
                np.broadcast_to(np.asarray(y_m, dtype=float)[:, None, None], (4, *gx.shape)),
                self.z_low[:, None, None] + gz,
            ],
            axis=-1,
        )  # (4, nx, nz, 3)
        joints = robot.inverse(np.moveaxis(feet, 0, 2).reshape(-1, 4, 3))  # (nx nz, 4, 3)
        grid = np.moveaxis(joints.reshape(self.nx, self.nz, 4, 3), 2, 0)
        # bilinear patch per cell: q = p00 + (p10 - p00) wx + (p01 - p00) wz + (p11 - p10 - p01 + p00) wx wz
        p00, p10 = grid[:, :-1, :-1], grid[:, 1:, :-1]
        p01, p11 = grid[:, :-1, 1:], grid[:, 1:, 1:]
        patches = np.stack(
            [p00, p10 - p00, p01 - p00, p11 - p10 - p01 + p00], axis=-2
        )  # (4, nx-1, nz-1, 4, 3)
        self._patches = patches.reshape(-1, 4, 3)
        self._base = np.arange(4) * (self.nx - 1) * (self.nz - 1)
        self._weights = np.ones((4, 4))  # per leg: 1, wx, wz, wx wz
        self._strides = np.array([self.nz - 1, 1])
        self._cell_max = np.array([[self.nx - 1.000001], [self.nz - 1.000001]])
        self._per_cell = 1.0 / self.cell_m

    def joints(self, x_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
        """Joint targets (4, 3), rad, for the feet at (x, z) (4,) each, m, relative to their leg roots."""
        cells = np.stack([(x_m - self.x_low) * self._per_cell, (z_m - self.z_low) * self._per_cell])
        return self.at_cells(cells)

    def at_cells(self, cells: np.ndarray) -> np.ndarray:
        """Joint targets (4, 3), rad, at grid coordinates (2, 4): rows (x - x_low, z - z_low) in cells, per
        leg (overwritten: clipped into the grid)."""
        np.maximum(cells, 0.0, out=cells)
        np.minimum(cells, self._cell_max, out=cells)
        index = cells.astype(np.intp)
        w = self._weights
        np.subtract(cells, index, out=w[:, 1:3].T)
        np.multiply(w[:, 1], w[:, 2], out=w[:, 3])
        return np.einsum("lk,lkj->lj", w, self._patches[self._base + self._strides @ index])
