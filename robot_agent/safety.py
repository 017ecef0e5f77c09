"""Robot safety: a walk engine's joint targets, planned for a whole trial, checked against the joint limits.

Before a robot moves a joint, its evaluator plans the engine's targets for every control step of the trial
(the schedule the trial then walks, ramp-in included), asking for each step's targets with the sensors of
a robot standing still, and refuses ("unsafe_gait") a candidate any of whose targets, or its standing pose,
would leave the robot's joint limits. The engines keep their targets within the limits themselves; this is
the net under them, as a real robot's servos would break before a simulated one complains. The trial then
walks the very engine that was checked (started again on the same schedule).
"""

from __future__ import annotations

import numpy as np

from robot_agent.engines import WalkEngine
from robot_agent.robots import Robot
from sim_field import Sensors

LIMIT_TOLERANCE_RAD = 1e-6  # a target this far past a limit is rounding, not danger


def unsafe_targets(
    robot: Robot, engine: WalkEngine, times_s: np.ndarray, amplitudes: np.ndarray
) -> str | None:
    """Why the engine's targets over the schedule (control-step times, s, and ramp amplitudes) would leave
    the robot's joint limits, naming the first joint and when, or None if they stay within them."""
    low, high = robot.low, robot.high
    engine.start(times_s, amplitudes)  # first: an engine may solve its standing pose with the plan
    standing = np.asarray(engine.standing_joints(), dtype=float)
    sensors = Sensors(
        time_s=0.0,
        leg_joints_rad=standing,
        head_joints_rad=np.zeros(robot.head_joints),
        accelerometer_m_s2=np.array([0.0, 0.0, 9.81]),
        gyro_rad_s=np.zeros(3),
        foot_contact=np.ones(robot.feet, dtype=bool),
    )
    # copies: an engine may hand out one buffer it refills every step
    planned = [standing] + [np.array(engine.targets(k, sensors), dtype=float) for k in range(times_s.size)]
    odd = next((p.shape for p in planned if p.shape != low.shape), None)
    if odd is not None:
        return f"the engine planned joint targets of shape {odd}, not {low.shape}"
    targets = np.stack(planned)  # (1 + steps, legs, joints): standing first, then every control step
    outside = (targets < low - LIMIT_TOLERANCE_RAD) | (targets > high + LIMIT_TOLERANCE_RAD)
    bad = ~np.isfinite(targets) | outside
    if not bad.any():
        return None
    step, leg, joint = (int(i) for i in np.argwhere(bad)[0])
    name = robot.joint_names[leg][joint]
    when = "standing" if step == 0 else f"at t = {times_s[step - 1]:.3f} s"
    return (
        f"joint target {name} = {targets[step, leg, joint]:.4f} rad {when} is outside its limits "
        f"[{low[leg, joint]:.4f}, {high[leg, joint]:.4f}] rad"
    )
