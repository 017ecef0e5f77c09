"""How joint targets reach the joints: position servos take them as they are; torque motors get the
agent's PD loop, run at every physics step as a motor driver would (gains kp, kd from the robot)."""

from __future__ import annotations

import numpy as np

from sim_field import World


class Drive:
    """Holds a world's joints on targets for one control period of ``substeps`` physics steps; ``gains``
    (kp N m/rad, kd N m s/rad) for legs on torque motors, None for position servos."""

    def __init__(self, world: World, substeps: int, gains: tuple[float, float] | None = None) -> None:
        self.world, self.substeps = world, substeps
        self.motor = gains is not None
        self.kp, self.kd = gains if gains is not None else (0.0, 0.0)

    def step(self, leg_targets_rad: np.ndarray, head_targets_rad: np.ndarray | None = None) -> None:
        """Command leg targets (legs, joints) and head targets (rad), then advance one control period."""
        world = self.world
        world.set_joint_targets(None if self.motor else leg_targets_rad, head_targets_rad)
        if not self.motor:
            world.step(self.substeps)
            return
        for _ in range(self.substeps):
            q, qd = world.leg_state()
            world.set_leg_torques(self.kp * (leg_targets_rad - q) - self.kd * qd)
            world.step()
