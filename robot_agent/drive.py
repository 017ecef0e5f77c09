"""How joint targets reach the joints: position servos take them as they are; torque motors get the
agent's PD loop, run at every physics step as a motor driver would (gains kp, kd from the profile)."""

from __future__ import annotations

import numpy as np

from sim_field import ProfileWorld


class Drive:
    """Holds a world's joints on targets for one control period of ``substeps`` physics steps."""

    def __init__(self, world: ProfileWorld, substeps: int) -> None:
        self.world, self.substeps = world, substeps
        profile = world.profile
        self.motor = profile.actuator == "motor"
        self.kp, self.kd = profile.kp, profile.kd

    def step(self, leg_targets_rad: np.ndarray, head_targets_rad: np.ndarray | None = None) -> None:
        """Command leg targets (4, 3) and head targets (3,) (rad), then advance one control period."""
        world = self.world
        world.set_joint_targets(None if self.motor else leg_targets_rad, head_targets_rad)
        if not self.motor:
            world.step(self.substeps)
            return
        for _ in range(self.substeps):
            q, qd = world.leg_state()
            world.set_leg_torques(self.kp * (leg_targets_rad - q) - self.kd * qd)
            world.step()
