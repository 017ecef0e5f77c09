"""The locus walk engine: the trot's timing and shape, and joint targets within the ERS-7's limits."""

import numpy as np
import pytest

from protocol import LOCUS, ProtocolError
from robot_agent.locus_gait import LocusGait
from robot_agent.robots import robot
from sim_field import LEGS

ROBOT = robot("ers7")
LEG_JOINT_LOW, LEG_JOINT_HIGH = ROBOT.low, ROBOT.high


def test_default_gait_stays_within_joint_limits_without_clipping():
    params = LOCUS.defaults
    gait = LocusGait(params, ROBOT)
    t = np.arange(0.0, 12.0, 0.008)
    feet = gait.feet(t, np.clip(t, 0.0, 1.0))
    for i, leg in enumerate(ROBOT.legs):
        joints, miss = leg.inverse(feet[:, i], ROBOT.standing_rad[i])
        assert miss.max() < 1e-9, leg.name  # reached exactly: no limit held the foot back
        assert np.all(joints >= LEG_JOINT_LOW[i]) and np.all(joints <= LEG_JOINT_HIGH[i]), leg.name


def test_any_gait_in_the_space_gives_targets_within_limits():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 400)
    for _ in range(50):
        gait = LocusGait(LOCUS.from_vector(rng.uniform(LOCUS.lows, LOCUS.highs)), ROBOT)
        q = gait.joint_targets(t, np.ones_like(t))
        assert np.all(np.isfinite(q))
        assert np.all(q >= LEG_JOINT_LOW) and np.all(q <= LEG_JOINT_HIGH)


def test_stance_stroke_is_flat_and_uniform_and_diagonals_are_in_phase():
    params = dict(LOCUS.defaults, duty_factor=0.6)
    gait = LocusGait(params, ROBOT)
    period, duty, stride = params["period_s"], params["duty_factor"], params["stride_m"]
    t = np.linspace(0.0, period, 1201)[:-1]
    feet = gait.feet(t, np.ones_like(t))
    lf = feet[:, LEGS.index("lf")]
    stance = t / period < duty
    assert np.allclose(lf[stance, 2], -params["front_height_m"])  # flat on the stance line
    speed = np.diff(lf[stance, 0]) / np.diff(t[stance])
    np.testing.assert_allclose(speed, -stride / (duty * period), rtol=1e-9)  # slides back uniformly
    assert lf[~stance, 2].max() == pytest.approx(-params["front_height_m"] + params["front_lift_m"], abs=1e-4)
    # lf moves with rh (same locus offsets: the default lifts are equal), rf half a period after lf
    assert params["front_lift_m"] == params["rear_lift_m"]
    rh = feet[:, LEGS.index("rh")]
    offsets = lambda f, x, h: np.column_stack([f[:, 0] - x, f[:, 2] + h])  # noqa: E731
    np.testing.assert_allclose(
        offsets(lf, params["front_x_m"], params["front_height_m"]),
        offsets(rh, params["rear_x_m"], params["rear_height_m"]),
        atol=1e-12,
    )
    rf = feet[:, LEGS.index("rf")]
    half = len(t) // 2
    np.testing.assert_allclose(np.roll(rf, half, axis=0), lf * [1, -1, 1], atol=1e-12)


def test_zero_amplitude_is_the_neutral_stance():
    gait = LocusGait(LOCUS.defaults, ROBOT)
    t = np.linspace(0.0, 1.0, 17)
    q = gait.joint_targets(t, np.zeros_like(t))
    np.testing.assert_allclose(q, np.broadcast_to(gait.standing_joints(), q.shape), atol=1e-12)


def test_bad_parameters_are_refused_with_the_name_and_bounds():
    with pytest.raises(ProtocolError, match=r"stride_m must be in \[0.0, 0.12\] m, got 0.5"):
        LocusGait(dict(LOCUS.defaults, stride_m=0.5), ROBOT)
