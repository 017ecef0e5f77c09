"""Field conditions on a built world: the carpet's friction and softness, a slope, a payload on the torso.

A world is built once and reused between trials; ``FieldConditions(model)`` keeps the nominal values of
what it changes, and ``apply`` sets the world's model to the nominal field changed by the given factors
and amounts, starting each time from the nominal values kept: a world walked on other conditions and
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
"""

from __future__ import annotations

import math

import mujoco
import numpy as np


class FieldConditions:
    """The nominal values of what conditions change in a model, and ``apply`` to change them."""

    def __init__(self, model: mujoco.MjModel, root_body: int) -> None:
        self.model, self.root_body = model, root_body
        self.friction = model.geom_friction[:, 0].copy()
        self.timeconst = model.geom_solref[:, 0].copy()
        self.gravity = model.opt.gravity.copy()
        self.mass = model.body_mass[root_body]
        self._payload_kg = 0.0  # the payload the model has now

    def apply(
        self,
        carpet_friction: float = 1.0,
        carpet_softness: float = 1.0,
        slope_deg: float = 0.0,
        payload_kg: float = 0.0,
        heading_rad: float = 0.0,
    ) -> None:
        """Set the model to the nominal field with these conditions: friction and contact time constant
        factors, a slope (degrees, positive uphill along ``heading_rad``), a payload (kg) at the torso's
        centre of mass. The defaults give the nominal model exactly. Call before placing the robot."""
        m = self.model
        m.geom_friction[:, 0] = self.friction * carpet_friction
        m.geom_solref[:, 0] = self.timeconst * carpet_softness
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
        if payload_kg != self._payload_kg:
            m.body_mass[self.root_body] = self.mass + payload_kg
            mujoco.mj_setConst(m, mujoco.MjData(m))  # its own data: setConst works in the data it is given
            self._payload_kg = payload_kg
