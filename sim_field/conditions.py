"""Field conditions on a built world: the carpet's friction and softness, a slope, a payload on the torso.

A world is built once and reused between trials; ``FieldPhysics(model, root_body)`` keeps the nominal
values of what it changes, and ``apply`` sets the world's model to the nominal field changed by the given
factors and amounts, starting each time from the nominal values kept: a world walked on other conditions and
then on the nominal field is the nominal world again, bit for bit (tests/test_field_conditions.py).

- Carpet friction and softness are factors on every geom's sliding friction and contact time constant
  (solref[0]). MuJoCo gives a contact of two geoms the parameters of the one with the higher priority, or
  mixes them (the larger friction, the solmix-weighted mean of solref); scaling both sides' parameters
  scales the contact's by the factor whichever rule applies. The robot touches nothing but the carpet on
  a trial (its own geoms do not collide with each other), so these are its contacts with the carpet. A
  softer carpet is a slower, weaker contact spring: its stiffness falls with the time constant squared.
- A slope is gravity tilted by the slope's angle towards the walking direction (``heading_rad``, the
  yaw the robot walks at): walking on a tilted plane is walking on a level one under tilted gravity, the
  accelerometer reading the tilt as it would. Positive degrees are uphill.
- A payload is a point mass at the torso's centre of mass (the root body's mass grows, its centre and
  inertia about it stay); MuJoCo's derived constants (subtree masses, inverse weights) are recomputed.
- Domain randomisation (off by default) draws each trial's friction, softness, masses and motor
  strength from the trial's seed within RANDOMISE, on top of the conditions: a trial stays the same for
  its seed. It also randomises the sensor latency, within SENSOR_LATENCY_S below; that draw is the
  agent's (robot_agent.latency: the robot's sensing, not the world's), from the same seed.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

# Domain randomisation (``randomise``): each trial's physics drawn uniformly within these factors of the
# nominal, from the trial's seed: the friction and the contact time constant of every geom (one draw each),
# the mass and inertia of every body, the strength (gain, bias and force limit) of every actuator.
RANDOMISE = {"friction": (0.7, 1.3), "softness": (1.0, 2.0), "mass": (0.9, 1.1), "strength": (0.85, 1.15)}
RANDOMISE_STREAM = 0x0D0  # the draws' own stream of the trial seed: the trial's other draws are untouched
# ... and the delay of the IMU readings and camera frames the robot's controllers and perception act on, s: a
# whole number of control steps drawn uniformly within this (0-3 steps at the ERS-7's 8 ms) by
# robot_agent.latency. An assumption sized from published figures for the IMU, not a measurement of an
# ERS-7: a MEMS IMU's own digital low-pass filter delays its readings by 0-19 ms over its settings
# (InvenSense MPU-6000/6050 register map, register 26 DLPF_CFG: 0.98-18.6 ms for the gyro, 0-19.0 ms for the
# accelerometer), and a reading waits up to one control step (8 ms) for the controller's next frame. The
# camera's frames are delayed as much (an assumption: no figure for the ERS-7's image pipeline at hand).
SENSOR_LATENCY_S = (0.0, 0.024)


class FieldPhysics:
    """The nominal values of what conditions change in a model, and ``apply`` to change them."""

    def __init__(self, model: mujoco.MjModel, root_body: int) -> None:
        self.model, self.root_body = model, root_body
        self.friction = model.geom_friction[:, 0].copy()
        self.timeconst = model.geom_solref[:, 0].copy()
        self.gravity = model.opt.gravity.copy()
        self.mass, self.inertia = model.body_mass.copy(), model.body_inertia.copy()
        self.gain, self.bias = model.actuator_gainprm[:, 0].copy(), model.actuator_biasprm[:, 1:3].copy()
        self.forcerange = model.actuator_forcerange.copy()

    def apply(
        self,
        carpet_friction: float = 1.0,
        carpet_softness: float = 1.0,
        slope_deg: float = 0.0,
        payload_kg: float = 0.0,
        randomise: bool = False,
        heading_rad: float = 0.0,
        seed: int = 0,
    ) -> None:
        """Set the model to the nominal field with these conditions: friction and contact time constant
        factors, a slope (degrees, positive uphill along ``heading_rad``), a payload (kg) at the torso's
        centre of mass, and with ``randomise`` the physics drawn from ``seed`` within RANDOMISE. The
        defaults give the nominal model exactly. Call before placing the robot."""
        m = self.model
        draw = _Draws(seed, randomise)
        m.geom_friction[:, 0] = self.friction * (carpet_friction * draw.one("friction"))
        m.geom_solref[:, 0] = self.timeconst * (carpet_softness * draw.one("softness"))
        if slope_deg == 0.0:
            m.opt.gravity[:] = self.gravity
        else:
            g, slope = float(np.linalg.norm(self.gravity)), math.radians(slope_deg)
            along = -g * math.sin(slope)  # uphill: gravity pulls back against the walking direction
            m.opt.gravity[:] = (
                along * math.cos(heading_rad),
                along * math.sin(heading_rad),
                -g * math.cos(slope),
            )
        strength = draw.each("strength", m.nu)
        m.actuator_gainprm[:, 0] = self.gain * strength
        m.actuator_biasprm[:, 1:3] = self.bias * strength[:, None]
        m.actuator_forcerange[:] = self.forcerange * strength[:, None]
        scale = draw.each("mass", m.nbody)
        mass, inertia = self.mass * scale, self.inertia * scale[:, None]
        mass[self.root_body] += payload_kg
        if not (np.array_equal(mass, m.body_mass) and np.array_equal(inertia, m.body_inertia)):
            m.body_mass[:], m.body_inertia[:] = mass, inertia
            mujoco.mj_setConst(m, mujoco.MjData(m))  # its own data: setConst works in the data it is given


class _Draws:
    """A trial's randomisation factors, from its seed's own stream (all 1 when not randomising)."""

    def __init__(self, seed: int, randomise: bool) -> None:
        self.rng = np.random.default_rng([seed, RANDOMISE_STREAM]) if randomise else None

    def one(self, name: str) -> float:
        return 1.0 if self.rng is None else float(self.rng.uniform(*RANDOMISE[name]))

    def each(self, name: str, n: int) -> np.ndarray:
        return np.ones(n) if self.rng is None else self.rng.uniform(*RANDOMISE[name], n)
