"""`basestation evolve` options and `basestation strategies`: clear errors before any run directory exists
(those that need the robot's description once an agent gave it)."""

import time

import pytest
from typer.testing import CliRunner

from basestation.cli import app
from basestation.run_config import new_config
from protocol import ProtocolError
from robot_agent.simulation import describe
from sim_field.profile import BUILTIN_DIR

runner = CliRunner()


def test_strategies_lists_every_strategy_and_option():
    result = runner.invoke(app, ["strategies"])
    assert result.exit_code == 0
    for text in (
        "ga:",
        "cmaes:",
        "uh_cmaes:",
        "lra_cmaes:",
        "bayes:",
        "reevaluations = 2",
        "When trials are scarce use cmaes",
        "kohl_stone:",
        "random:",
        "sigma0 = 0.",
        "epsilon = ",
        "sampling = local",
    ):
        assert text in result.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--strategy", "pso"],
            "unknown strategy 'pso'; known: ga, cmaes, uh_cmaes, lra_cmaes, bayes, kohl_stone, random",
        ),
        (["--strategy-option", "sigma0"], "must look like KEY=VALUE, got 'sigma0'"),
        (
            ["--strategy", "cmaes", "--strategy-option", "r_os=0.5"],
            "unknown option 'r_os' for strategy 'cmaes'",
        ),
        (["--strategy", "random", "--reevaluate", "2"], "keeps evaluated survivors"),
        (["--population", "6", "--strategy-option", "population=4"], "not both"),
        (["--fitness", "guess"], "--fitness must be one of"),
        (["--course-m", "-1"], "--course-m must be finite and in (0, 10] m, got -1.0"),
        (["--time-limit-s", "0"], "--time-limit-s must be finite and in (0, 600] s, got 0.0"),
        (["--generations", "0"], "Invalid value for '--generations': must be at least 1, got 0"),
        (["--lease-s", "0"], "Invalid value for '--lease-s': must be in [0.1, 86400], got 0"),
        (["--seed", "-3"], "Invalid value for '--seed': must be at least 0, got -3"),
        (["--robot", "missing/robot.toml"], "robot profile 'missing/robot.toml' does not exist"),
        (["--strategy-option", "population=100000"], "population must be at most 10,000, got 100,000"),
        (["--strategy", "cmaes", "--strategy-option", "population=20000"], "at most 10,000"),
        (["--replay-best", "101"], "Invalid value for '--replay-best': must be in [0, 100], got 101"),
        (["--from", "nowhere"], "--from nowhere: no best_gait.json there"),
        (["--replay-trials", "0"], "Invalid value for '--replay-trials': must be in [1, 100], got 0"),
    ],
)
def test_bad_evolve_options_exit_2_with_a_message(tmp_path, args, message):
    """Checked before any agent is asked (there is none here)."""
    run_dir = tmp_path / "run"
    result = runner.invoke(app, ["evolve", *args, "--run-dir", str(run_dir), "--agents", "0"])
    assert result.exit_code == 2, result.output
    assert message in " ".join(result.output.split())
    assert not run_dir.exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--strategy", "cmaes", "--strategy-option", "sigma0=2"], "sigma0 must be a number in (0.0, 1.0]"),
        (["--gait", "hexapod"], "robot 'ers7' walks gait kinds locus, cpg, got 'hexapod'"),
        (["--robot", "biped", "--fitness", "vision"], "robot 'biped' measures fitness true, got 'vision'"),
    ],
)
def test_options_the_robot_refuses_exit_2_once_an_agent_described_it(tmp_path, procs, args, message):
    procs.robot_specs()
    run_dir = tmp_path / "run"
    argv = ["evolve", *args, "--run-dir", str(run_dir), "--agents", "0", "--listen", procs.endpoint]
    result = runner.invoke(app, argv)
    assert result.exit_code == 2, result.output
    assert "waiting for an agent that walks" in result.output
    assert message in " ".join(result.output.split())
    assert not run_dir.exists() and not list(tmp_path.glob(".run.agents"))


def test_a_robot_no_agent_walks_is_given_up_after_the_wait(tmp_path, procs):
    procs.robot_specs()  # ers7 and biped only
    run_dir = tmp_path / "run"
    argv = ["--robot", "nope", "--robot-wait-s", "1.5", "--agents", "0", "--listen", procs.endpoint]
    result = runner.invoke(app, ["evolve", *argv, "--run-dir", str(run_dir)])
    assert result.exit_code == 1, result.output
    said = " ".join(result.output.split())
    assert "no agent that walks robot 'nope' answered within 1.5 s: check the name" in said
    assert not run_dir.exists()


@pytest.mark.parametrize(("option", "bound"), [("--population", "10001"), ("--agents", "33")])
def test_population_and_agents_have_upper_bounds(tmp_path, option, bound):
    run_dir = tmp_path / "run"
    result = runner.invoke(app, ["evolve", "--agents", "0", option, bound, "--run-dir", str(run_dir)])
    assert result.exit_code == 2 and option in result.output and f"got {bound}" in result.output
    assert not run_dir.exists()


def test_the_fitness_choice_sets_the_camera_and_the_budget_is_checked():
    ers7, biped = describe("ers7"), describe("biped")
    vision = new_config("r", 0, "cmaes", {}, robot=ers7, evaluations=50, generations=None)  # its default
    assert vision["trial"]["fitness"] == "vision" and vision["trial"]["camera_hz"] == 30.0
    assert vision["trial"]["course_m"] == 2.0  # the robot measures itself over a longer course
    assert new_config("r", 0, "ga", {}, robot=ers7, fitness="true")["trial"]["course_m"] == 1.0  # true's
    assert vision["evaluations"] == 50 and vision["generations"] is None
    true = new_config(
        "r",
        0,
        "ga",
        {"population": 6},
        robot=ers7,
        fitness="true",
        course_m=2.0,
        time_limit_s=20.0,
        hopeless_cut=False,
    )
    assert true["trial"]["camera_hz"] == 0.0 and true["trial"]["course_m"] == 2.0
    assert true["strategy_options"]["population"] == 6 and not true["hopeless_cut"]
    with pytest.raises(ValueError, match="needs a budget"):
        new_config("r", 0, "ga", {}, robot=ers7, generations=None)
    assert new_config("r", 0, "ga", {}, robot=biped)["trial"]["fitness"] == "true"  # it has no camera
    with pytest.raises(ValueError, match="robot 'biped' measures fitness true, got 'vision'"):
        new_config("r", 0, "ga", {}, robot=biped, fitness="vision")
    with pytest.raises(ProtocolError, match="robot 'ers7' walks gait kinds locus, cpg, got 'nope'"):
        new_config("r", 0, "ga", {}, robot=ers7, gait_kind="nope")
    assert new_config("r", 0, "ga", {}, robot=ers7)["robot"] == ers7.to_map()  # config.json keeps the spec


def test_a_profile_robot_measures_by_vision_only_with_a_camera_on_a_pan_tilt_head(tmp_path):
    """The default fitness comes from what the profile can see with (as the agents describe it)."""
    ers7 = (BUILTIN_DIR / "ers7.toml").read_text()
    ers7 = ers7.replace('mjcf = "ers7.xml"', f'mjcf = "{BUILTIN_DIR / "ers7.xml"}"')
    head = 'head_joints = ["neck_tilt", "head_pan", "head_tilt"]\n'
    assert head in ers7
    (tmp_path / "seeing.toml").write_text(ers7)
    (tmp_path / "headless.toml").write_text(ers7.replace(head, ""))  # a camera, but fixed: no vision
    seeing = new_config("r", 0, "ga", {}, robot=describe(str(tmp_path / "seeing.toml")))["trial"]
    assert (seeing["fitness"], seeing["course_m"], seeing["camera_hz"]) == ("vision", 2.0, 30.0)
    headless_spec = describe(str(tmp_path / "headless.toml"))
    headless = new_config("r", 0, "ga", {}, robot=headless_spec)["trial"]
    assert (headless["fitness"], headless["course_m"], headless["camera_hz"]) == ("true", 1.0, 0.0)
    with pytest.raises(ValueError, match="robot 'headless' measures fitness true, got 'vision'"):
        new_config("r", 0, "ga", {}, robot=headless_spec, fitness="vision")


@pytest.mark.slow  # a local agent process
def test_a_robot_the_local_agents_do_not_walk_is_given_up_once_they_announced(tmp_path, port):
    run_dir = tmp_path / "run"
    argv = [
        "--robot",
        "nope",
        "--agents",
        "1",
        "--listen",
        f"tcp/127.0.0.1:{port}",
        "--run-dir",
        str(run_dir),
    ]
    started = time.monotonic()
    result = runner.invoke(app, ["evolve", *argv])
    assert result.exit_code == 1, result.output
    said = " ".join(result.output.split())
    assert "no agent described robot 'nope': the local agents do not walk it (they walk biped, ers7" in said
    assert "the local agents' logs are in" in said and time.monotonic() - started < 40  # not the 60 s wait
    assert not run_dir.exists()


def test_an_existing_run_directory_is_refused_before_any_agent_is_asked(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "config.json").write_text("{}")
    result = runner.invoke(app, ["evolve", "--run-dir", str(tmp_path / "run"), "--agents", "0"])
    assert result.exit_code == 2 and "already exists and is not empty" in " ".join(result.output.split())
    assert "waiting for" not in result.output
