"""How joint targets reach the joints: position servos take them as they are; torque motors get the
agent's PD loop, run at every physics step as a motor driver would (gains kp, kd from the robot), its
torque within the motor's speed-torque limit where the robot has one. ``JointLog`` keeps what the joints
did over a walk: the peak joint speed and how often the motors were at their torque limit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_field import World

AT_LIMIT = 0.999  # a torque this close to its limit counts as at the limit


@dataclass(frozen=True)
class SpeedTorque:
    """A DC motor's speed-torque limit per leg joint (legs x joints flattened): the torque that speeds a
    joint up falls linearly from ``peak_nm`` at rest to 0 at ``no_load_rad_s``; braking torque stays at
    ``peak_nm``."""

    no_load_rad_s: np.ndarray
    peak_nm: np.ndarray

    def bounds(self, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) torque, N m, at joint speeds qd (rad/s)."""
        ratio = qd / self.no_load_rad_s
        return -self.peak_nm * np.clip(1.0 + ratio, 0.0, 1.0), self.peak_nm * np.clip(1.0 - ratio, 0.0, 1.0)


class JointLog:
    """The peak leg joint speed (rad/s) and the fraction of samples x joints at the torque limit since
    ``reset``; ``torque_limit_nm`` (joints,) is what a servo's torque is held against."""

    def __init__(self, torque_limit_nm: np.ndarray) -> None:
        self.torque_limit_nm = torque_limit_nm
        self.reset()

    def reset(self) -> None:
        self.peak_rad_s, self.at_limit, self.samples = 0.0, 0, 0
        self._servos: list[tuple[np.ndarray, np.ndarray]] = []  # summed up at the summary

    def add_servos(self, qd: np.ndarray, torque_nm: np.ndarray) -> None:
        """Samples (..., joints) of servos' joint speeds and torques, kept as they are and judged at the
        summary: a walk stepped in Python adds one every control step, where numpy's reductions would
        cost a third of the physics."""
        self._servos.append((qd, torque_nm))

    def add(self, qd: np.ndarray, at_limit: np.ndarray) -> None:
        """Samples (..., joints) of joint speeds and whether each joint's torque was at its limit."""
        if qd.size:
            self.peak_rad_s = max(self.peak_rad_s, float(np.abs(qd).max()))
        self.at_limit += int(np.count_nonzero(at_limit))
        self.samples += at_limit.size

    def summary(self) -> dict[str, float]:
        """The trial's keys: peak_joint_speed_rad_s and torque_limit_fraction."""
        if self._servos:
            qd = np.concatenate([np.atleast_2d(speeds) for speeds, _ in self._servos])
            torque = np.concatenate([np.atleast_2d(torques) for _, torques in self._servos])
            self._servos = []
            self.add(qd, np.abs(torque) >= AT_LIMIT * self.torque_limit_nm)
        fraction = self.at_limit / self.samples if self.samples else 0.0
        return {"peak_joint_speed_rad_s": self.peak_rad_s, "torque_limit_fraction": fraction}


class Drive:
    """Holds a world's joints on targets for one control period of ``substeps`` physics steps; ``gains``
    (kp N m/rad, kd N m s/rad) for legs on torque motors, None for position servos; ``limit`` the motors'
    speed-torque limit (None: only the actuators' own). ``log`` records every period (servos: the torque
    sensors at the period's end) or physics step (motors)."""

    def __init__(
        self,
        world: World,
        substeps: int,
        gains: tuple[float, float] | None = None,
        limit: SpeedTorque | None = None,
    ) -> None:
        self.world, self.substeps = world, substeps
        self.motor = gains is not None
        self.kp, self.kd = gains if gains is not None else (0.0, 0.0)
        self.limit = limit
        self.log = JointLog(world.leg_torque_limit)

    def step(self, leg_targets_rad: np.ndarray, head_targets_rad: np.ndarray | None = None) -> None:
        """Command leg targets (legs, joints) and head targets (rad), then advance one control period."""
        world = self.world
        world.set_joint_targets(None if self.motor else leg_targets_rad, head_targets_rad)
        if not self.motor:
            world.step(self.substeps)
            if world.leg_torque_adr is not None:  # copies of the live state
                data = world.data
                self.log.add_servos(data.qvel[world.leg_dof], data.sensordata[world.leg_torque_adr])
            return
        targets = np.asarray(leg_targets_rad).reshape(-1)
        actuator_limit = world.leg_torque_limit
        for _ in range(self.substeps):
            q, qd = world.leg_state()
            qd = qd.reshape(-1)
            torque = self.kp * (targets - q.reshape(-1)) - self.kd * qd
            low, high = (-actuator_limit, actuator_limit) if self.limit is None else self.limit.bounds(qd)
            low, high = np.maximum(low, -actuator_limit), np.minimum(high, actuator_limit)
            clipped = np.clip(torque, low, high)
            self.log.add(qd, (torque <= low) | (torque >= high))
            world.set_leg_torques(clipped)
            world.step()

    def log_sensors(self, qd: np.ndarray, sensordata: np.ndarray) -> None:
        """Log samples (..., leg dofs) of joint speeds and (..., nsensordata) sensor readings of servos."""
        world = self.world
        if world.leg_torque_adr is not None:
            self.log.add_servos(qd, sensordata[..., world.leg_torque_adr])
