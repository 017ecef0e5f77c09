"""The quadruped CPG walk engine (gait kind "cpg"): it walks, closed loop, within the joint limits, and
through the trial, the agent's engine registry and `robot-agent trial`."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from protocol import CPG, ProtocolError
from robot_agent.cli import app
from robot_agent.cpg.attitude import Attitude
from robot_agent.cpg.contact_phase import relation_errors, relation_events
from robot_agent.cpg.quadruped import CpgGait
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import LEGS, Sensors

ROBOT = robot("ers7")
JOINT_LOW, JOINT_HIGH = ROBOT.low, ROBOT.high

AGENT = str(Path(sys.executable).with_name("robot-agent"))
FAST = ROBOT.settings("true")  # 1 m, 12 s, no camera


def sensors(pitch=0.0, roll=0.0, rate=(0.0, 0.0, 0.0)) -> Sensors:
    """An IMU reading of a body at rest tilted by pitch (nose down) and roll (left side up), rad."""
    g = 9.81
    acc = np.array(
        [-g * math.sin(pitch), g * math.sin(roll) * math.cos(pitch), g * math.cos(roll) * math.cos(pitch)]
    )
    return Sensors(0.0, np.zeros((4, 3)), np.zeros(3), acc, np.array(rate), np.zeros(4, bool))


@pytest.fixture(scope="module")
def trial():
    return Trial(ROBOT)


def test_the_default_cpg_gait_walks_forward_without_falling(trial):
    for seed in (0, 1):
        result = trial.walk("cpg", CPG.defaults, FAST.replace(seed=seed))
        assert not result.fell and result.cut_reason is None
        assert 0.28 <= result.true_speed_m_s <= 0.36  # measured 0.32 m/s


def test_it_trots_diagonal_pairs_half_a_cycle_apart(trial):
    times, contacts = [], []
    touch = [trial.world.model.sensor(f"gaitevo_{leg}_touch").adr[0] for leg in LEGS]

    def record(world, t):
        times.append(t)
        contacts.append(world.data.sensordata[touch] > 0.0)

    trial.walk("cpg", CPG.defaults, FAST, on_control_step=record)
    events = relation_events(np.array(times), np.array(contacts))
    lags = [np.mod(lag[at > 2.0], 1.0) for at, lag in events]  # rh behind lf, lh behind rf, rf behind lf
    assert abs(np.median(lags[2]) - 0.5) < 0.05
    for diagonal in lags[:2]:
        assert min(np.median(diagonal), 1 - np.median(diagonal)) < 0.12
    t, errors = relation_errors(events, (2.0, 6.0))
    assert np.percentile(errors[t > 2.0], 90) < 0.5


def test_the_engine_is_closed_loop_and_its_targets_stay_within_the_joint_limits():
    rng = np.random.default_rng(5)
    for k in range(6):
        params = CPG.from_vector(rng.uniform(CPG.lows, CPG.highs) if k else CPG.highs)
        engine = CpgGait(params, ROBOT)
        n = 250
        engine.start(np.arange(1, n + 1) * 0.008, np.clip(np.arange(n) / 100, 0, 1))
        for step in range(n):
            tilt = sensors(pitch=0.3 * math.sin(step / 7), roll=0.3 * math.cos(step / 5))
            joints = engine.targets(step, tilt)
            assert np.all(joints >= JOINT_LOW - 1e-12) and np.all(joints <= JOINT_HIGH + 1e-12)
    fed, blind = (
        CpgGait(dict(CPG.defaults, pitch_gain=3.0), ROBOT),
        CpgGait(dict(CPG.defaults, pitch_gain=3.0), ROBOT),
    )
    for engine in (fed, blind):
        engine.start(np.arange(1, 101) * 0.008, np.ones(100))
    a = [fed.targets(k, sensors(pitch=0.2)) for k in range(100)]
    b = [blind.targets(k, sensors()) for k in range(100)]
    assert np.abs(np.array(a) - np.array(b)).max() > 0.05  # the sensors change the targets


def test_the_joint_targets_are_the_leg_ik_of_the_foot_targets():
    """Each step's joints put the feet on that step's targets where they are reachable (the IK starts from
    the last step's joints), the same joints as the robot's IK from the standing pose."""
    engine = CpgGait(CPG.defaults, ROBOT)
    n = 300
    engine.start(np.arange(1, n + 1) * 0.008, np.clip(np.arange(n) / 100, 0, 1))
    for step in range(n):
        joints = engine.targets(step, sensors(pitch=0.1 * math.sin(step / 7), roll=0.1 * math.cos(step / 5)))
        want = ROBOT.inverse(engine.feet_m[None])[0]
        np.testing.assert_allclose(joints, want, atol=1e-6)
        for i, leg in enumerate(ROBOT.legs):
            np.testing.assert_allclose(leg.forward(joints[i]), engine.feet_m[i], atol=1e-9)


def test_pitch_and_roll_from_the_imu():
    att = Attitude(time_constant_s=0.2)
    for _ in range(200):
        pitch, roll = att.update(sensors(pitch=0.1, roll=-0.2).accelerometer_m_s2, np.zeros(3), 0.008)
    assert pitch == pytest.approx(0.1, abs=1e-3) and roll == pytest.approx(-0.2, abs=1e-3)
    reading = sensors(pitch=0.1, roll=-0.2, rate=(0.5, -1.0, 0.0))
    pitch, roll = att.update(reading.accelerometer_m_s2, reading.gyro_rad_s, 0.008)
    assert pitch < 0.1 and roll > -0.2  # the gyro moves the estimate at once


def test_the_engine_is_registered_and_validates_its_parameters():
    assert isinstance(ROBOT.engine("cpg", CPG.defaults), CpgGait)
    with pytest.raises(ProtocolError, match=r"coupling_k must be in \[0.2, 4.0\] 1, got 9.0"):
        ROBOT.engine("cpg", dict(CPG.defaults, coupling_k=9.0))


def test_the_same_seed_walks_the_same_cpg_trial(trial):
    settings = FAST.replace(seed=3)
    a, b = trial.walk("cpg", CPG.defaults, settings), trial.walk("cpg", CPG.defaults, settings)
    assert a.true_speed_m_s == b.true_speed_m_s and a.duration_s == b.duration_s


def _trial_cli(*args):
    proc = subprocess.run(
        [AGENT, "trial", "--fitness", "true", "--json", *args], capture_output=True, text=True
    )
    return proc.returncode, proc.stdout, proc.stderr


@pytest.mark.slow
def test_robot_agent_trial_runs_the_cpg_by_kind_or_gait_file(tmp_path):
    code, out, err = _trial_cli("--kind", "cpg")
    assert code == 0, err
    default_speed = json.loads(out)["true_speed_m_s"]
    assert default_speed > 0.28
    gait = tmp_path / "best_gait.json"
    gait.write_text(json.dumps({"gait_kind": "cpg", "params": dict(CPG.defaults, stride_m=0.05)}))
    code, out, err = _trial_cli("--gait", str(gait))
    assert code == 0, err
    assert 0.15 < json.loads(out)["true_speed_m_s"] < default_speed
    refused = CliRunner().invoke(app, ["trial", "--gait", str(gait), "--kind", "locus"])  # in this process
    assert refused.exit_code == 2 and "has gait_kind 'cpg', but --kind is 'locus'" in refused.stderr
    unknown = CliRunner().invoke(app, ["trial", "--kind", "trot"])
    assert unknown.exit_code == 2 and "unknown gait kind 'trot'; known: locus, cpg" in unknown.stderr
