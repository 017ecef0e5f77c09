"""In-field re-learning: `basestation evolve --from RUN_DIR` starts from an earlier run's best gait."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import read_records

from protocol import GaitFile, TrialSettings, gait_space


@pytest.mark.slow  # real agents over Zenoh
def test_evolve_from_an_earlier_run_walks_its_best_gait_first(tmp_path, procs):
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    params = {**gait_space("locus").defaults, "period_s": 0.55, "stride_m": 0.07}
    gait = GaitFile("locus", params, TrialSettings(ramp_s=0.0), 0.3)
    (earlier / "best_gait.json").write_bytes(gait.to_json())
    run_dir = tmp_path / "again"
    args = ["--from", str(earlier), "--generations", "1", "--population", "2", "--fitness", "true"]
    proc = procs.basestation("evolve", *args, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    first = next(r for r in read_records(run_dir) if r["candidate_id"] == "g000-c00")
    assert first["params"] == params
    config = json.loads((run_dir / "config.json").read_text())
    assert config["from_run"] == str(earlier) and config["strategy_options"]["initial_gait"] == params


def test_evolve_from_refuses_a_second_starting_gait(tmp_path):
    from typer.testing import CliRunner

    from basestation.cli import app

    earlier = tmp_path / "earlier"
    earlier.mkdir()
    gait = GaitFile("locus", dict(gait_space("locus").defaults), None, None)
    (earlier / "best_gait.json").write_bytes(gait.to_json())
    args = ["evolve", "--from", str(earlier), "--agents", "0", "--run-dir", str(tmp_path / "run")]
    result = CliRunner().invoke(app, [*args, "--strategy-option", "initial_gait=null"])
    assert result.exit_code == 2 and "as --from or as the initial_gait option, not both" in result.output
    result = CliRunner().invoke(app, [*args, "--gait", "cpg"])
    assert result.exit_code == 2 and "holds a locus gait, not --gait cpg" in result.output
    alone = ["evolve", "--carry-state", "--agents", "0", "--run-dir", str(tmp_path / "other")]
    result = CliRunner().invoke(app, alone)
    assert (
        result.exit_code == 2
        and "--carry-state carries an earlier run's state: give that run as --from"
        in (" ".join(result.output.split()))
    )


def _told_cmaes(generations: int = 3):
    """A CMA-ES on the locus space told a smooth fitness for some generations."""
    from basestation.strategies import make_strategy

    space = gait_space("locus")
    es = make_strategy("cmaes", space, 5)
    target = space.to_vector(space.defaults) * 1.05
    for _ in range(generations):
        asked = es.ask()
        es.tell(asked, [-float(np.sum((v - target) ** 2)) for v in asked])
    return space, es


def test_a_cmaes_state_carries_its_mean_and_step_size_into_a_new_run():
    from basestation.strategies import make_strategy
    from basestation.strategies.cmaes import CARRIED_SIGMA_MIN

    space, es = _told_cmaes()
    carried = es.carry_over()
    mean = es._es.result.xfavorite
    assert space.to_vector(carried["initial_gait"]) == pytest.approx(es._box.from_unit(mean), abs=1e-12)
    assert carried["sigma0"] == max(es.sigma, CARRIED_SIGMA_MIN) and carried["sigma0"] != 0.15
    again = make_strategy("cmaes", space, 9, **carried)
    assert np.array_equal(again.ask()[0], space.to_vector(carried["initial_gait"]))  # walked first


def test_a_ga_state_carries_its_population_and_other_strategies_nothing():
    from basestation.strategies import make_strategy

    space = gait_space("locus")
    ga = make_strategy("ga", space, 3)
    asked = ga.ask()
    ga.tell(asked, [float(v[0]) for v in asked])
    carried = ga.carry_over()
    np.testing.assert_array_equal(
        [space.to_vector(g) for g in carried["initial_population"]], [m.vector for m in ga.population]
    )
    again = make_strategy("ga", space, 4, **carried)
    assert [v.tolist() for v in again.ask()] == [m.vector.tolist() for m in ga.population]  # all re-walked
    with pytest.raises(ValueError, match=r"initial_population must be null or a list of population \(10\)"):
        make_strategy("ga", space, 4, initial_population=carried["initial_population"][:3])
    assert make_strategy("random", space, 1).carry_over() == {}


@pytest.mark.slow  # real agents over Zenoh
def test_evolve_from_a_cmaes_run_with_its_state_goes_on_from_its_mean(tmp_path, procs):
    """--carry-state: the CMA-ES mean and step size; without it (or for another strategy) the best gait."""
    earlier, again, other = tmp_path / "earlier", tmp_path / "again", tmp_path / "other"
    common = ["--strategy", "cmaes", "--fitness", "true", "--listen", procs.endpoint]
    proc = procs.basestation("evolve", *common, "--generations", "2", "--run-dir", str(earlier))
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    args = ["--from", str(earlier), "--generations", "1", "--slope-deg", "3"]
    proc = procs.basestation("evolve", *common, *args, "--carry-state", "--run-dir", str(again))
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    config = json.loads((again / "config.json").read_text())
    assert config["from_carried"] == ["initial_gait", "sigma0"]
    best = GaitFile.read(earlier / "best_gait.json").params
    start = config["strategy_options"]["initial_gait"]
    assert start != best  # the mean, not the best walk
    assert next(r for r in read_records(again) if r["candidate_id"] == "g000-c00")["params"] == start
    proc = procs.basestation("evolve", *common, *args, "--run-dir", str(other), name="other")
    assert procs.wait(proc, 60) == 0, procs.log("other")
    config = json.loads((other / "config.json").read_text())
    assert config["from_carried"] == [] and config["strategy_options"]["initial_gait"] == best
