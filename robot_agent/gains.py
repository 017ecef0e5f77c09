"""PD gains of torque-motor legs, checked against the joints' inertia, or derived from it.

The agent's PD loop (robot_agent.drive) computes each joint's torque from the state at the start of a
physics step, so it is explicit in MuJoCo's integrators: on a joint of inertia I (kg m^2) with timestep h
(s), tau = kp (q* - q) - kd qd is stable only while 2 h kd / I + h^2 kp / I < 4. The inertia a joint's
motor meets depends on the pose; the least is 1 / (M^-1)_ii (the robot in the air, every other joint free),
the most M_ii (every other joint locked), both at the standing pose. Gains are accepted up to
``STABLE_FRACTION`` of the limit of the lightest joint; the advice is kd from half the critical damping of
the lightest joint (locked) to half the limit.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from sim_field import ProfileError, ProfileWorld

STABLE_FRACTION = 0.8  # kd or kp past this fraction of the stability limit is refused
HOLD_RAD = 0.25  # derived kp: the peak torque at this error, rad


def joint_inertia(world: ProfileWorld, standing_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each leg joint's least and most inertia (kg m^2, LEGS x joints flattened) at the standing pose
    (a scratch MjData: the world's state is untouched)."""
    m = world.model
    d = mujoco.MjData(m)
    d.qpos[world.leg_qpos] = np.asarray(standing_rad).reshape(-1)
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    dof = world.leg_dof
    return 1.0 / np.diag(np.linalg.inv(full))[dof], np.diag(full)[dof]


def kd_range(kp: float, least: np.ndarray, most: np.ndarray, timestep: float) -> tuple[float, float]:
    """(low, high) kd, N m s/rad, advised with this kp: half the critical damping of the lightest joint
    (locked) to half the stability limit of the lightest joint (free)."""
    low = 0.5 * 2.0 * math.sqrt(kp * float(most.min()))
    limit = (4.0 * float(least.min()) - timestep**2 * kp) / (2.0 * timestep)
    return low, 0.5 * limit


def check_gains(world: ProfileWorld, standing_rad: np.ndarray, kp: float, kd: float) -> None:
    """ProfileError if the PD loop with these gains is (nearly) unstable on the lightest joint, suggesting
    a kd range."""
    least, most = joint_inertia(world, standing_rad)
    h, inertia = world.model.opt.timestep, float(least.min())
    margin = (2 * h * kd + h * h * kp) / (4 * inertia)
    if margin < STABLE_FRACTION:
        return
    low, high = kd_range(kp, least, most, h)
    advice = (
        f"with kp {kp:g}, give kd in [{low:.2g}, {high:.2g}]"
        if high > low
        else f"kp {kp:g} is too stiff for this timestep: lower it below {2 * inertia / h**2:.3g}"
    )
    raise ProfileError(
        f"{world.profile.where()}: [motor] kp {kp:g}, kd {kd:g} make the PD loop unstable at the "
        f"{h * 1000:g} ms timestep: the lightest leg joint ({inertia:.3g} kg m^2 at the standing pose) needs "
        f"2 h kd / I + h^2 kp / I below 4 ({STABLE_FRACTION:g} of it accepted), these give "
        f"{4 * margin:.2f}; {advice} (docs/robot_profiles.md, Choosing gains)"
    )


def default_gains(
    world: ProfileWorld, standing_rad: np.ndarray, peak_torque_nm: np.ndarray
) -> tuple[float, float]:
    """Gains for a profile that gives none (N m/rad, N m s/rad): kp puts the weakest joint's peak torque at
    HOLD_RAD of error, kd is the geometric mean of kd_range's ends."""
    least, most = joint_inertia(world, standing_rad)
    h = world.model.opt.timestep
    kp = float(np.min(peak_torque_nm)) / HOLD_RAD
    kp = min(kp, 0.5 * 4 * float(least.min()) / h**2)  # within the stiffness the timestep allows
    low, high = kd_range(kp, least, most, h)
    return kp, math.sqrt(low * high) if high > low else high
