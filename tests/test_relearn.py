"""In-field re-learning: `basestation evolve --from RUN_DIR` starts from an earlier run's best gait."""

from __future__ import annotations

import json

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
