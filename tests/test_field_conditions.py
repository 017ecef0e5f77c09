"""Field conditions (protocol version 7): carpet friction and softness, a slope, a payload, sent with the
trial settings and applied by the agents to their simulated world (sim_field.conditions)."""

from __future__ import annotations

import dataclasses
import json
import math

import msgpack
import numpy as np
import pytest
from conftest import read_records
from typer.testing import CliRunner

from basestation.outcomes import trial_seed
from basestation.run_config import new_config, run_conditions, trial_settings
from protocol import (
    LOCUS,
    NOMINAL_FIELD,
    Candidate,
    FieldConditions,
    GaitFile,
    ProtocolError,
    TrialSettings,
    decode,
    encode,
)
from robot_agent.robots import robot
from robot_agent.trial import Trial

TRUE = {"fitness": "true", "camera_hz": 0.0}
CHANGED = FieldConditions(
    carpet_friction=0.5, carpet_softness=3.0, slope_deg=4.0, payload_kg=0.6, randomise=True
)


@pytest.fixture(scope="module")
def ers7_trial():
    trial = Trial(robot("ers7"))
    yield trial
    trial.close()


def _walk(trial: Trial, conditions: FieldConditions = NOMINAL_FIELD, kind: str = "locus", seed: int = 3):
    """The walk's result, wall time left out (the one field that is not the simulation's)."""
    settings = TrialSettings(seed=seed, conditions=conditions, **TRUE)
    result = trial.walk(kind, robot("ers7").gait_space(kind).defaults, settings)
    return dataclasses.replace(result, wall_s=0.0)


def _foot_contacts(world) -> list[int]:
    """The ids of the contacts between a foot and the carpet now."""
    carpet = world.model.geom("carpet").id
    return [i for i in range(world.data.ncon) if carpet in world.data.contact.geom[i]]


def _standing_contact(trial: Trial, conditions: FieldConditions):
    """The first foot-carpet contact's (friction, solref time constant) once the robot has settled."""
    seen = []

    def first_step(world, t):
        if not seen:
            i = _foot_contacts(world)[0]
            seen.append((world.data.contact.friction[i][0], world.data.contact.solref[i][0]))

    trial.run(
        trial.robot.engine("locus", LOCUS.defaults), TrialSettings(conditions=conditions, **TRUE), first_step
    )
    return seen[0]


def test_friction_and_softness_scale_the_feet_contacts_with_the_carpet(ers7_trial):
    friction, timeconst = _standing_contact(ers7_trial, NOMINAL_FIELD)
    assert (friction, timeconst) == (1.0, 0.01)  # the ERS-7's nominal carpet: friction 1, solref 10 ms
    changed = FieldConditions(carpet_friction=0.4, carpet_softness=2.5)
    assert _standing_contact(ers7_trial, changed) == pytest.approx((0.4, 0.025))


def test_a_slope_tilts_gravity_towards_the_walking_direction_and_a_payload_weighs_on_the_torso():
    trial = Trial(robot("ers7"))
    world = trial.world
    mass = world.model.body_subtreemass[world.root_body]
    world.conditions.apply(slope_deg=5.0, payload_kg=0.6, heading_rad=math.pi / 2)
    g = 9.81
    expected = (0.0, -g * math.sin(math.radians(5)), -g * math.cos(math.radians(5)))  # uphill towards +y
    np.testing.assert_allclose(world.model.opt.gravity, expected, atol=1e-12)
    assert world.model.body_subtreemass[world.root_body] == pytest.approx(mass + 0.6)
    world.conditions.apply()
    assert tuple(world.model.opt.gravity) == (0.0, 0.0, -g)
    assert world.model.body_subtreemass[world.root_body] == mass


def test_a_slope_and_a_payload_slow_the_default_gait_uphill(ers7_trial):
    nominal = _walk(ers7_trial).true_speed_m_s
    assert _walk(ers7_trial, FieldConditions(slope_deg=5.0)).true_speed_m_s < nominal - 0.02
    assert _walk(ers7_trial, FieldConditions(payload_kg=1.0)).true_speed_m_s < nominal - 0.01


@pytest.mark.parametrize("kind", ["locus", "cpg"])  # MuJoCo's rollout, and the CPG's compiled roll
def test_a_world_walked_on_changed_conditions_then_nominal_is_a_fresh_world(ers7_trial, kind):
    fresh = Trial(robot("ers7"))
    model = fresh.world.model
    expected = _walk(fresh, kind=kind)
    changed = _walk(ers7_trial, CHANGED, kind=kind)
    assert changed != expected
    assert _walk(ers7_trial, kind=kind) == expected  # bit for bit: every number of the result
    again = ers7_trial.world.model
    arrays = (
        "geom_friction",
        "geom_solref",
        "body_mass",
        "body_inertia",
        "body_subtreemass",
        "dof_invweight0",
    )
    for name in (*arrays, "actuator_gainprm", "actuator_biasprm", "actuator_forcerange"):
        assert np.array_equal(getattr(again, name), getattr(model, name)), name
    assert np.array_equal(again.opt.gravity, model.opt.gravity)
    import mujoco  # after sim_field: it chooses the renderer before mujoco is imported

    mujoco.mj_setConst(again, mujoco.MjData(again))  # nothing left for MuJoCo to recompute
    assert np.array_equal(again.dof_invweight0, model.dof_invweight0)


def test_randomised_physics_are_drawn_from_the_trial_seed_within_the_ranges(ers7_trial):
    from sim_field.conditions import RANDOMISE

    world = ers7_trial.world
    nominal = world.conditions
    shaken = FieldConditions(randomise=True)
    assert _walk(ers7_trial, shaken, seed=8) == _walk(
        ers7_trial, shaken, seed=8
    )  # the same seed, the same walk
    assert _walk(ers7_trial, shaken, seed=8) != _walk(ers7_trial, shaken, seed=9)
    nominal.apply(randomise=True, seed=8)
    m = world.model
    for factor, (low, high) in (
        (m.geom_friction[:, 0] / nominal.friction, RANDOMISE["friction"]),
        (m.geom_solref[:, 0] / nominal.timeconst, RANDOMISE["softness"]),
        (m.body_mass[1:] / nominal.mass[1:], RANDOMISE["mass"]),
        (m.actuator_forcerange[:, 1] / nominal.forcerange[:, 1], RANDOMISE["strength"]),
    ):
        assert low <= factor.min() and factor.max() <= high and factor.max() != 1.0
    assert len(set(np.round(m.body_mass[1:] / nominal.mass[1:], 12))) > 1  # each body its own draw
    nominal.apply()


def test_conditions_out_of_their_bounds_are_refused_naming_the_bounds():
    with pytest.raises(
        ProtocolError, match=r"FieldConditions.slope_deg must be finite and in \[-10, 10\] degrees"
    ):
        FieldConditions(slope_deg=12)
    with pytest.raises(ProtocolError, match=r"carpet_softness must be finite and in \[1, 5\]"):
        FieldConditions(carpet_softness=0.5)
    with pytest.raises(ProtocolError, match=r"payload_kg must be finite and in \[0, 1\] kg, got -0.1"):
        FieldConditions(payload_kg=-0.1)
    with pytest.raises(ProtocolError, match=r"carpet_friction must be a number"):
        FieldConditions(carpet_friction="low")
    candidate = Candidate(
        "r", 0, "g000-c00", "locus", LOCUS.defaults, TrialSettings(conditions=CHANGED), 1, 30.0
    )
    assert decode(encode(candidate)) == candidate
    wire = candidate.to_map() | {"v": 7, "type": "candidate"}
    wire["trial"]["conditions"]["carpet_friction"] = 3.0
    with pytest.raises(
        ProtocolError, match=r"Candidate.trial.conditions.carpet_friction must be .*\[0.25, 2\]"
    ):
        decode(msgpack.packb(wire))
    del wire["trial"]["conditions"]["carpet_friction"]
    with pytest.raises(ProtocolError, match="is missing field 'carpet_friction'"):
        decode(msgpack.packb(wire))


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--slope-deg", "11", "--slope-deg must be finite and in [-10, 10] degrees, got 11.0"),
        ("--carpet-friction", "0.1", "--carpet-friction must be finite and in [0.25, 2]"),
        ("--payload-kg", "2", "--payload-kg must be finite and in [0, 1] kg, got 2.0"),
    ],
)
def test_both_command_lines_refuse_conditions_out_of_bounds_naming_the_option(
    tmp_path, option, value, message
):
    from basestation.cli import app as basestation
    from robot_agent.cli import app as robot_agent

    evolve = ["evolve", "--agents", "0", "--run-dir", str(tmp_path / "run"), option, value]
    for app, args in ((basestation, evolve), (robot_agent, ["trial", "--fitness", "true", option, value])):
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 2 and message in result.output, result.output
    assert not (tmp_path / "run").exists()


def test_robot_agent_trial_walks_a_changed_field_and_keeps_the_gait_files_otherwise(tmp_path):
    from robot_agent.cli import app

    gait = tmp_path / "best_gait.json"
    measured = TrialSettings(seed=5, conditions=FieldConditions(slope_deg=3.0), **TRUE)
    gait.write_bytes(GaitFile("locus", dict(LOCUS.defaults), measured, 0.2).to_json())
    result = CliRunner().invoke(app, ["trial", "--json", "--gait", str(gait), "--payload-kg", "0.5"])
    assert result.exit_code == 0, result.output
    walked = TrialSettings.from_map(json.loads(result.output)["trial"])
    assert walked.conditions == FieldConditions(slope_deg=3.0, payload_kg=0.5) and walked.seed == 5
    result = CliRunner().invoke(app, ["trial", "--fitness", "true", "--carpet-friction", "0.5"])
    assert "on a changed field (carpet friction x0.5)" in result.output


def test_gait_files_and_runs_from_before_version_7_walked_the_nominal_field(tmp_path):
    old = TrialSettings(**TRUE).to_map()
    del old["conditions"]
    path = tmp_path / "best_gait.json"
    path.write_text(
        json.dumps({"gait_kind": "locus", "params": dict(LOCUS.defaults), "trial": old, "speed_m_s": 0.2})
    )
    assert GaitFile.read(path).trial.conditions == NOMINAL_FIELD
    spec = robot("ers7").spec
    config = new_config("r", 0, "ga", {}, robot=spec, fitness="true", conditions=CHANGED)
    assert config["trial"]["conditions"] == CHANGED.to_map()
    assert run_conditions(config) == CHANGED and trial_settings(config, 9, None).conditions == CHANGED
    del config["trial"]["conditions"]
    assert run_conditions(config) == NOMINAL_FIELD


@pytest.mark.slow  # real agents over Zenoh
def test_agents_walk_on_the_field_the_base_station_sends(tmp_path, procs):
    run_dir = tmp_path / "uphill"
    args = ["--generations", "1", "--population", "2", "--fitness", "true", "--seed", "4"]
    field = ["--slope-deg", "6", "--payload-kg", "0.5", "--carpet-softness", "2"]
    proc = procs.basestation("evolve", *args, *field, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    config = json.loads((run_dir / "config.json").read_text())
    conditions = FieldConditions(slope_deg=6.0, payload_kg=0.5, carpet_softness=2.0)
    assert config["trial"]["conditions"] == conditions.to_map()
    first = next(r for r in read_records(run_dir) if r["candidate_id"] == "g000-c00")  # the default gait
    assert first["seed"] == trial_seed(4, 0, 0) and first["params"] == dict(LOCUS.defaults)
    trial = Trial(robot("ers7"))
    here = _walk(trial, conditions, seed=first["seed"])
    assert first["true_speed_m_s"] == here.true_speed_m_s  # the agent walked exactly these conditions
    assert first["true_speed_m_s"] < _walk(trial, seed=first["seed"]).true_speed_m_s - 0.02
