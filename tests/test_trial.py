"""The speed trial: the calibrated default gait, determinism, and each way a trial ends early."""

import dataclasses

import numba
import numpy as np
import pytest

from protocol import LOCUS, ProtocolError, gait_space
from robot_agent.locus_gait import LocusGait
from robot_agent.robots import robot
from robot_agent.trial import ROLL_STEPS, Trial
from sim_field import native
from sim_field.jit import Bound

ERS7 = robot("ers7")


@pytest.fixture(scope="module")
def trial():
    return Trial(ERS7)


def walk(trial, params, seed=0, fitness=None, **settings):
    """One locus trial with the robot's settings for a fitness (default vision), overridden."""
    return trial.walk("locus", params, trial.robot.settings(fitness, seed=seed, **settings))


def _same(a, b):
    return dataclasses.replace(a, wall_s=0.0) == dataclasses.replace(b, wall_s=0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_gait_walks_the_papers_starting_speed(trial, seed):
    result = walk(trial, LOCUS.defaults, seed)
    assert not result.fell and result.cut_reason is None
    assert 0.24 <= result.true_speed_m_s <= 0.30


@pytest.mark.slow
def test_same_gait_and_seed_give_the_same_result_bit_for_bit(trial):
    params = dict(LOCUS.defaults, period_s=0.4, stride_m=0.08)
    a, b = walk(trial, params, 7), walk(trial, params, 7)
    assert _same(a, b)
    assert _same(walk(Trial(ERS7), params, 7), a)  # a fresh world too
    assert not _same(walk(trial, params, 8), a)  # the seed matters


def test_a_gait_that_does_not_move_is_cut_at_the_time_limit(trial):
    result = walk(trial, dict(LOCUS.defaults, stride_m=0.0), time_limit_s=3.0)
    assert result.cut_reason == "time" and not result.fell
    assert abs(result.true_speed_m_s) < 0.02
    assert result.duration_s == pytest.approx(3.0)


def test_a_robot_knocked_over_is_a_fall(trial):
    def push(world, t):
        if 1.5 < t < 1.7:
            world.data.xfrc_applied[world.model.body("torso").id, :3] = (0.0, 40.0, 0.0)
            world.data.xfrc_applied[world.model.body("torso").id, 3:] = (3.0, 0.0, 0.0)
        else:
            world.data.xfrc_applied[:] = 0.0

    engine = ERS7.engine("locus", LOCUS.defaults)
    result = trial.run(engine, ERS7.settings(), on_control_step=push)
    assert result.fell and result.cut_reason == "fall"
    assert result.duration_s < 3.0


def test_a_diverging_simulation_ends_the_trial_with_the_reason(trial):
    def blow_up(world, t):
        if t > 1.2:
            world.data.qvel[0] = np.nan

    result = trial.run(ERS7.engine("locus", LOCUS.defaults), ERS7.settings(), on_control_step=blow_up)
    assert result.cut_reason == "diverged" and "non-finite" in result.detail
    assert result.speed_m_s == 0.0 and result.duration_s < 1.3


# An evolved gait (basestation evolve --fitness vision, seed 5) that sits back and slides slowly backwards
# with the head camera looking at the sky: on odometry alone the robot believed it crossed the finish at
# its gait's nominal 0.56 m/s.
SKY_GAZER = {
    "period_s": 0.2832,
    "stride_m": 0.0748,
    "front_lift_m": 0.0104,
    "rear_lift_m": 0.0422,
    "front_x_m": -0.0332,
    "rear_x_m": -0.0171,
    "front_y_m": 0.0138,
    "rear_y_m": 0.0198,
    "front_height_m": 0.0759,
    "rear_height_m": 0.086,
    "duty_factor": 0.474,
    "locus_shape": 0.2031,
}


def test_a_robot_that_cannot_see_where_it_is_is_cut_as_lost(trial):
    result = walk(trial, SKY_GAZER, 1)
    assert result.cut_reason == "lost" and not result.fell
    assert "sd" in result.detail
    assert result.true_speed_m_s < 0.0 and result.speed_m_s == 0.0  # it measured nothing
    assert result.duration_s < 4.0  # cut, not walked to a believed finish at 4.6 s


def test_a_lost_cut_needs_the_robots_own_measurement(trial):
    settings = ERS7.settings("true", seed=1).replace(camera_hz=30.0)  # the camera runs, the truth measures
    truth = trial.walk("locus", SKY_GAZER, settings)
    assert truth.cut_reason != "lost"  # the ground truth never gets lost


def test_the_course_length_is_respected(trial):
    short = walk(trial, LOCUS.defaults, course_m=0.5)
    full = walk(trial, LOCUS.defaults)
    assert short.duration_s < full.duration_s
    assert short.true_speed_m_s == pytest.approx(full.true_speed_m_s, rel=0.1)


def test_bad_trial_settings_are_refused():
    with pytest.raises(ProtocolError, match=r"course_m must be finite and in \(0, 10\] m, got -1"):
        ERS7.settings(course_m=-1)


def test_a_trial_with_a_camera_the_robot_lacks_is_refused():
    biped = robot("biped")
    with pytest.raises(ValueError, match="robot 'biped' has no camera on a pan-tilt head"):
        Trial(biped).walk("biped", biped.gait_space().defaults, biped.settings().replace(camera_hz=30.0))


def _rolls(monkeypatch, engine_class, before=None):
    """Count the chunks a closed-loop engine class rolls; ``before(n)`` runs before the n-th (from 0)."""
    roll, chunks = engine_class.roll, []

    def counted(self, *args):
        if before is not None:
            before(len(chunks))
        chunks.append(1)
        return roll(self, *args)

    monkeypatch.setattr(engine_class, "roll", counted)
    return chunks


def test_a_planned_walk_rolled_in_compiled_code_is_the_step_by_step_walk_bit_for_bit(trial, monkeypatch):
    """No camera, no hook: the locus gait's plan is played with the physics in compiled code a chunk at a
    time (robot_agent.closed_loop.play). A hook that does nothing forces the step-by-step loop; every way
    a walk ends must come out the same."""
    chunks = _rolls(monkeypatch, LocusGait)
    rng = np.random.default_rng(4)
    gaits = [LOCUS.defaults, dict(LOCUS.defaults, stride_m=0.0), SKY_GAZER]
    gaits += [LOCUS.from_vector(rng.uniform(LOCUS.lows, LOCUS.highs)) for _ in range(12)]
    ends = set()
    for k, params in enumerate(gaits):
        must_beat = 0.3 if k % 3 == 1 else None
        settings = ERS7.settings("true", seed=k, must_beat_m_s=must_beat, time_limit_s=6.0)
        before = len(chunks)
        rolled = trial.walk("locus", params, settings)
        after = len(chunks)
        stepped = trial.walk("locus", params, settings, on_control_step=lambda world, t: None)
        assert after > before and len(chunks) == after  # the first walk rolled, the second stepped
        assert _same(rolled, stepped), (k, rolled, stepped)
        ends.add(rolled.cut_reason)
    assert {None, "fall", "time", "hopeless"} <= ends  # the gaits end in every usual way


def test_a_walk_that_sees_rolled_between_frames_is_the_step_by_step_walk_bit_for_bit(trial, monkeypatch):
    """With the head camera the physics is rolled in compiled code from one frame to the next and the
    robot's perception moves with each step between: measuring by vision (walks that finish, are lost or
    fall) or by ground truth with the camera on, the locus and the CPG gaits, the walk is the one the
    step-by-step loop (forced by a hook that does nothing) walks, frame for frame."""
    chunks = _rolls(monkeypatch, LocusGait)
    cases = [("locus", LOCUS.defaults, "vision"), ("locus", SKY_GAZER, "vision")]
    falls = LOCUS.from_vector(
        np.random.default_rng(3).uniform(LOCUS.lows, LOCUS.highs, (2, len(LOCUS.lows)))[1]
    )
    cases += [("locus", falls, "vision")]
    cases += [("locus", LOCUS.defaults, "true"), ("cpg", gait_space("cpg").defaults, "vision")]
    ends = set()
    for k, (kind, params, fitness) in enumerate(cases):
        settings = ERS7.settings(fitness, seed=k, time_limit_s=4.0).replace(camera_hz=30.0)
        before = len(chunks)
        rolled = trial.walk(kind, params, settings)
        seen = trial.perception.observations
        stepped = trial.walk(kind, params, settings, on_control_step=lambda world, t: None)
        assert kind != "locus" or len(chunks) > before  # the locus gait's walks rolled
        assert _same(rolled, stepped), (k, rolled, stepped)
        assert trial.perception.observations == seen  # the same landmarks seen
        ends.add(rolled.cut_reason)
    assert {"lost", "fall"} <= ends, ends


@pytest.mark.parametrize("name, kind", [("ers7", "cpg"), ("biped", "biped")])
def test_a_closed_loop_walk_rolled_in_compiled_code_is_the_step_by_step_walk_bit_for_bit(
    monkeypatch, name, kind
):
    """No camera, no hook: a CPG engine and the physics run together in compiled code a chunk at a time
    (robot_agent.closed_loop). A hook that does nothing forces the step-by-step loop; walks that finish,
    fall, run out of time or are hopeless must come out the same."""
    chosen = robot(name)
    trial, space = Trial(chosen), chosen.gait_space(kind)
    engine_class = type(chosen.engine(kind, space.defaults))
    chunks = _rolls(monkeypatch, engine_class)
    rng = np.random.default_rng(8)
    gaits = [space.defaults] + [space.from_vector(rng.uniform(space.lows, space.highs)) for _ in range(5)]
    ends = set()
    for k, params in enumerate(gaits):
        settings = chosen.settings("true", seed=k, must_beat_m_s=0.3 if k == 2 else None, time_limit_s=5.0)
        before = len(chunks)
        rolled = trial.walk(kind, params, settings)
        after = len(chunks)
        stepped = trial.walk(kind, params, settings, on_control_step=lambda world, t: None)
        assert after > before and len(chunks) == after  # the first walk rolled, the second stepped
        assert _same(rolled, stepped), (k, rolled, stepped)
        ends.add(rolled.cut_reason)
    assert len(ends) >= 2, ends


@pytest.mark.parametrize(
    "name, kind, fitness",
    [
        ("ers7", "cpg", "true"),
        ("biped", "biped", "true"),
        ("ers7", "cpg", "vision"),
        ("ers7", "locus", "vision"),
    ],
)
def test_a_walk_with_sensor_latency_rolled_in_compiled_code_is_the_step_by_step_walk_bit_for_bit(
    monkeypatch, name, kind, fitness
):
    """A sensor latency of 1-3 control steps (robot_agent.latency): the engines' kernels read the IMU from
    the trial's history, a rolled walk's perception its late rows chunk after chunk and its camera's frames
    that many steps after they were taken (its chunks end there too); the step-by-step loop (forced by a
    hook that does nothing) delays each reading and frame itself. Both walk the same walk."""
    chosen = robot(name)
    trial, space = Trial(chosen), chosen.gait_space(kind)
    chunks = _rolls(monkeypatch, type(chosen.engine(kind, space.defaults)))
    rng = np.random.default_rng(8)  # the CPG's walks: time, finished, fall
    gaits = [space.defaults] + [space.from_vector(rng.uniform(space.lows, space.highs)) for _ in range(2)]
    if kind == "locus":  # walks that finish, are lost and fall
        gaits = [LOCUS.defaults, SKY_GAZER, LOCUS.from_vector(rng.uniform(LOCUS.lows, LOCUS.highs))]
    ends = set()
    for k, params in enumerate(gaits):
        settings = chosen.settings(fitness, seed=k, time_limit_s=4.0)
        if fitness == "vision":
            settings = settings.replace(camera_hz=30.0)
        latency = 1 + k % 3
        before = len(chunks)
        rolled = trial.walk(kind, params, settings, sensor_latency_steps=latency)
        after = len(chunks)
        stepped = trial.walk(
            kind, params, settings, on_control_step=lambda world, t: None, sensor_latency_steps=latency
        )
        assert after > before and len(chunks) == after  # the first walk rolled, the second stepped
        assert _same(rolled, stepped), (k, rolled, stepped)
        ends.add(rolled.cut_reason)
    assert len(ends) >= 2, ends


@pytest.mark.parametrize("kind", ["locus", "cpg"])
def test_mujocos_warning_during_a_roll_ends_the_walk_where_stepping_would(monkeypatch, kind):
    """A bad-acceleration warning before the third chunk: the walk is cut "diverged" at the first
    divergence check after it, as the step-by-step loop cuts it when the warning comes at that step."""
    trial = Trial(ERS7)
    settings = ERS7.settings("true", seed=1)
    params = gait_space(kind).defaults
    calls = []

    def warn_after_two_chunks(world, t):  # after step 2 * ROLL_STEPS - 1, the third chunk's eve
        calls.append(t)
        if len(calls) == 2 * ROLL_STEPS:
            world.instability_warnings += 1

    stepped = trial.walk(kind, params, settings, on_control_step=warn_after_two_chunks)

    def warn(chunk):
        if chunk == 2:
            trial.world.instability_warnings += 1

    chunks = _rolls(monkeypatch, type(ERS7.engine(kind, params)), warn)
    rolled = trial.walk(kind, params, settings)
    assert len(chunks) == 3 and stepped.cut_reason == "diverged" and "MuJoCo" in stepped.detail
    assert _same(rolled, stepped)


def test_without_mujocos_library_for_compiled_code_a_closed_loop_walk_is_stepped_the_same(monkeypatch):
    """A mujoco whose shared library is not where its wheels ship it (sim_field.native.AVAILABLE False):
    the trial steps the walk from Python, with the same result, and World.physics() says why it cannot."""
    trial, params = Trial(ERS7), gait_space("cpg").defaults
    settings = ERS7.settings("true", seed=2, time_limit_s=3.0)
    rolled = trial.walk("cpg", params, settings)
    monkeypatch.setattr(native, "AVAILABLE", False)
    monkeypatch.setattr(native, "UNAVAILABLE", "no MuJoCo shared library in /nowhere")
    chunks = _rolls(monkeypatch, type(ERS7.engine("cpg", params)))
    assert _same(trial.walk("cpg", params, settings), rolled) and not chunks
    with pytest.raises(RuntimeError, match="not available to compiled code: no MuJoCo shared library in /no"):
        trial.world.physics()


def test_mujocos_shared_library_is_found_by_the_names_its_wheels_give_it(tmp_path):
    assert native.find_library(tmp_path) is None
    (tmp_path / "libmujoco_filament.so").touch()  # the renderer's plug-in, not MuJoCo
    assert native.find_library(tmp_path) is None
    for name in ("libmujoco.so.4.2.0", "libmujoco.3.3.0.dylib", "mujoco.dll"):
        (tmp_path / name).touch()
    assert native.find_library(tmp_path).name == "libmujoco.so.4.2.0"
    assert native.AVAILABLE and native.UNAVAILABLE is None  # this machine's mujoco, from pip


def test_a_bound_kernel_keeps_the_machine_code_of_its_first_call():
    """sim_field.jit.Bound: after the first call the engines' kernels go straight to its machine code,
    with no dispatch (which would compile the kernel again for an integer where the first call had a
    float: a Bound converts it instead)."""

    @numba.njit
    def kernel(pair, scale):
        return (pair[0] * scale).sum() + pair[1]

    bound = Bound(kernel)
    assert bound((np.arange(3.0), 2.0), 1.5) == 6.5
    assert bound((np.ones(3), -1.0), 4) == 11.0
    assert len(kernel.signatures) == 1
    assert kernel((np.ones(3), -1.0), 4) == 11.0 and len(kernel.signatures) == 2  # dispatch compiles
