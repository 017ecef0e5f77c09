"""Sensor latency (robot_agent.latency): drawn per trial with domain randomisation, the IMU read that late
by the closed-loop engines and the perception, bit for bit the same whether the walk is rolled or stepped."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from protocol import FieldConditions, TrialSettings
from robot_agent.latency import ImuDelay, latency_steps
from robot_agent.perception import Perception
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import Sensors, build_world
from sim_field.camera import HeadCamera
from sim_field.conditions import SENSOR_LATENCY_S

ERS7 = robot("ers7")
PERIOD_S = 0.008  # the ERS-7's control period


@pytest.fixture(scope="module")
def trial():
    trial = Trial(ERS7)
    yield trial
    trial.close()


def _same(a, b):
    return dataclasses.replace(a, wall_s=0.0) == dataclasses.replace(b, wall_s=0.0)


def test_the_latency_is_drawn_from_the_trial_seed_within_the_range_and_only_when_randomising():
    assert SENSOR_LATENCY_S == (0.0, 0.024)  # 0-3 steps of 8 ms, as README and PROTOCOL.md state
    drawn = [latency_steps(seed, True, PERIOD_S) for seed in range(200)]
    assert drawn == [latency_steps(seed, True, PERIOD_S) for seed in range(200)]  # the same seed, the same
    assert set(drawn) == {0, 1, 2, 3}  # every whole step of 0-24 ms, and none beyond
    assert 30 < drawn.count(0) < 70 and 30 < drawn.count(3) < 70  # uniform: 50 each expected
    assert all(latency_steps(seed, False, PERIOD_S) == 0 for seed in range(50))
    assert set(latency_steps(seed, True, 0.004) for seed in range(200)) == set(range(7))  # 0-24 ms at 4 ms


def test_a_trial_draws_its_latency_when_randomising_and_no_other_draw_moves(trial):
    """The locus gait is open loop and ground truth reads no delayed sensor: a randomised trial walked at
    its drawn latency is the same walk as at latency 0, so the latency's draw moved none of the trial's
    others (placement, IMU noise, randomised physics)."""
    shaken = TrialSettings(seed=3, fitness="true", camera_hz=0.0, conditions=FieldConditions(randomise=True))
    params = ERS7.gait_space("locus").defaults
    drawn = trial.walk("locus", params, shaken)
    assert trial.latency_steps == latency_steps(3, True, trial.control_period_s) == 2  # seed 3's draw
    assert _same(trial.walk("locus", params, shaken, sensor_latency_steps=0), drawn)
    trial.walk("locus", params, shaken.replace(conditions=FieldConditions()))
    assert trial.latency_steps == 0


def _reading(k: int) -> Sensors:
    """A made-up reading k: accelerometer (k, k + 0.1, k + 0.2), gyro (-k, ...), the foot switches k odd."""
    return Sensors(
        float(k),
        np.zeros((4, 3)),
        np.full(3, float(k)),
        k + np.array([0.0, 0.1, 0.2]),
        -k - np.array([0.0, 0.1, 0.2]),
        np.full(4, k % 2 == 1),
    )


@pytest.mark.parametrize("steps", [0, 1, 3])
def test_the_imu_is_read_as_it_was_steps_ago_the_rest_of_the_reading_as_it_is(steps):
    delay = ImuDelay(steps)
    delay.start(_reading(-1))
    for k in range(10):
        now, late = _reading(k), delay.sensors(_reading(k))
        then = _reading(max(k - steps, -1))  # before the walk: the first reading
        assert np.array_equal(late.accelerometer_m_s2, then.accelerometer_m_s2)
        assert np.array_equal(late.gyro_rad_s, then.gyro_rad_s)
        assert late.time_s == now.time_s and np.array_equal(late.foot_contact, now.foot_contact)
        assert np.array_equal(late.head_joints_rad, now.head_joints_rad)
    # a rolled walk's perception: the same delayed readings, chunk after chunk
    rolled = ImuDelay(steps)
    rolled.start(_reading(-1))
    seen = []
    for k0, k1 in ((0, 1), (1, 5), (5, 10)):
        accelerometer, gyro = rolled.perceived(
            np.array([_reading(k).accelerometer_m_s2 for k in range(k0, k1)]),
            np.array([_reading(k).gyro_rad_s for k in range(k0, k1)]),
        )
        seen += [(a.tolist(), g.tolist()) for a, g in zip(accelerometer, gyro, strict=True)]
    expected = [_reading(max(k - steps, -1)) for k in range(10)]
    assert seen == [(r.accelerometer_m_s2.tolist(), r.gyro_rad_s.tolist()) for r in expected]


@pytest.mark.parametrize("steps", [-1, 1.5, True, "2", None])
def test_a_latency_that_is_not_a_whole_number_of_steps_is_refused(trial, steps):
    match = r"sensor latency must be a whole number of control steps >= 0, got"
    with pytest.raises(ValueError, match=match):
        ImuDelay(steps)
    if steps is not None:  # None: the trial's own draw
        with pytest.raises(ValueError, match=match):
            trial.walk(
                "cpg", ERS7.gait_space("cpg").defaults, ERS7.settings("true"), sensor_latency_steps=steps
            )


@pytest.mark.parametrize("name, kind, gains", [("ers7", "cpg", {}), ("biped", "biped", {"roll_hip_y": 2.0})])
def test_a_closed_loop_walk_feeds_back_the_late_imu(name, kind, gains):
    """The CPG and the biped (with a roll gain: its defaults feed nothing back) feed the IMU back: a
    latency changes the walk (and the walk it gives is the one it gives again)."""
    chosen = robot(name)
    trial, params = Trial(chosen), chosen.gait_space(kind).defaults | gains
    settings = chosen.settings("true", seed=2, time_limit_s=3.0)
    walks = [trial.walk(kind, params, settings, sensor_latency_steps=k) for k in (0, 3, 3)]
    assert walks[0].true_speed_m_s != walks[1].true_speed_m_s
    assert _same(walks[1], walks[2])
    assert _same(walks[0], trial.walk(kind, params, settings))  # no randomisation: latency 0


@pytest.mark.parametrize("latency", [0, 2, 5])
def test_a_camera_frame_is_looked_at_latency_steps_after_it_was_taken(latency):
    """Frames every 4 steps; each corrects the pose filter and re-aims the head ``latency`` steps after it
    was taken (a latency beyond the frame interval keeps frames waiting in turn)."""
    world = build_world(seed=1)
    world.place(np.zeros((4, 3)), np.zeros(3), -0.8, 0.4, 0.115, 0.0)
    with HeadCamera(world) as camera:
        perception = Perception(camera, (-0.8, 0.4, 0.0), (0.1, 0.1, 0.1), 4, True, latency)
        looked = []
        for step in range(20):
            perception.step(0.0, 0.008, step * 0.008, world.sensors())
            looked += [step] * (len(perception.sightings) - len(looked))
    assert looked == [step for step in range(20) if step >= latency and (step - latency) % 4 == 0]
    assert [s.time_s for s in perception.sightings] == [0.008 * (step - latency) for step in looked]


def test_a_walk_measured_by_vision_sees_with_the_late_camera(trial):
    """The locus gait is open loop, but what it measures by vision comes through the late frames."""
    settings = ERS7.settings("vision", seed=4, time_limit_s=4.0)
    params = ERS7.gait_space("locus").defaults
    on_time, late = (trial.walk("locus", params, settings, sensor_latency_steps=k) for k in (0, 3))
    assert on_time.speed_m_s != late.speed_m_s
