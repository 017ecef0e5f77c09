"""Leg kinematics: the analytic IK inverts the analytic FK, and the FK is the simulated robot's."""

import numpy as np
import pytest

from protocol import LOCUS
from robot_agent import kinematics
from robot_agent.locus_gait import LocusGait
from sim_field import build_world
from sim_field.ers7 import LEG_GEOMETRY, LEGS


def _random_gaits(n: int, seed: int = 0) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    return [LOCUS.from_vector(rng.uniform(LOCUS.lows, LOCUS.highs)) for _ in range(n)]


def test_ik_round_trip_over_the_whole_parameter_range():
    """For gaits drawn from the whole space (bounds included), FK(IK(target)) hits every reachable target."""
    gaits = [
        *_random_gaits(150),
        LOCUS.from_vector(LOCUS.lows),
        LOCUS.from_vector(LOCUS.highs),
        LOCUS.defaults,
    ]
    t = np.linspace(0.0, 1.0, 101)
    worst = 0.0
    for params in gaits:
        gait = LocusGait(params)
        feet = gait.feet(t * params["period_s"], np.ones_like(t))
        for i, name in enumerate(LEGS):
            leg = LEG_GEOMETRY[name]
            target = kinematics.clamp_to_reach(leg, feet[:, i])
            reached = kinematics.forward(leg, kinematics.inverse(leg, target))
            worst = max(worst, float(np.abs(reached - target).max()))
    assert worst < 1e-6


def test_default_gait_needs_no_clamping():
    """The hand-tuned gait's feet are all inside the workspace: what it asks for is what it gets."""
    params = LOCUS.defaults
    t = np.linspace(0.0, params["period_s"], 200)
    feet = LocusGait(params).feet(t, np.ones_like(t))
    for i, name in enumerate(LEGS):
        leg = LEG_GEOMETRY[name]
        np.testing.assert_array_equal(kinematics.clamp_to_reach(leg, feet[:, i]), feet[:, i])


def test_forward_kinematics_matches_the_mujoco_model():
    world = build_world(field=False)
    rng = np.random.default_rng(1)
    for _ in range(5):
        joints = np.column_stack(
            [rng.uniform(-1.5, 1.5, 4), rng.uniform(-0.15, 1.5, 4), rng.uniform(-0.4, 2.1, 4)]
        )
        world.place(joints, np.zeros(3), 0.0, 0.0, 0.5, 0.0)
        torso = world.data.body("torso").xpos
        for i, name in enumerate(LEGS):
            site = world.data.geom(f"{name}_foot").xpos - torso - np.array(LEG_GEOMETRY[name].root)
            np.testing.assert_allclose(kinematics.forward(LEG_GEOMETRY[name], joints[i]), site, atol=1e-12)


def test_unreachable_target_is_refused():
    leg = LEG_GEOMETRY["lf"]
    with pytest.raises(kinematics.UnreachableError, match="reachable"):
        kinematics.inverse(leg, np.array([0.0, 0.0, -0.5]))
    with pytest.raises(kinematics.UnreachableError, match="reachable"):
        kinematics.inverse(leg, np.array([0.0, 0.0, -0.01]))


def test_clamp_keeps_the_ray_and_the_sideways_offset():
    leg = LEG_GEOMETRY["rh"]
    far = np.array([0.2, -0.02, -0.2])
    clamped = kinematics.clamp_to_reach(leg, far)
    assert clamped[1] == far[1]
    assert np.linalg.norm(clamped) < leg.upper + leg.lower
    assert clamped[0] * far[2] - clamped[2] * far[0] == pytest.approx(0.0, abs=1e-12)  # same ray in x-z
