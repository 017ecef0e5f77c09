"""A short run with real processes over Zenoh on loopback: every candidate evaluated and recorded once."""

import json
import os
import subprocess
from collections import Counter

from conftest import BIN, SMALL_REMOTE_RUN, read_records

GENERATIONS, POPULATION, CHILDREN = 3, 6, 3  # the GA replaces round(0.5 * 6) members per generation


def cli(*argv: str, timeout_s: float = 30) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / argv[0]), *argv[1:]], capture_output=True, text=True, timeout=timeout_s, check=False
    )


def test_a_short_run_evaluates_every_candidate_exactly_once(tmp_path, procs):
    run_dir = tmp_path / "run"
    args = ["--generations", str(GENERATIONS), "--population", str(POPULATION), "--seed", "3"]
    proc = procs.basestation("evolve", *args, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    assert procs.wait(proc, 60) == 0, procs.log("basestation")  # about 15 s quiet; under load, more
    output = procs.log("basestation")
    assert f"results in {run_dir}" in output and "best_gait.json" in output

    records = read_records(run_dir)
    expected = POPULATION + (GENERATIONS - 1) * CHILDREN
    ids = [r["candidate_id"] for r in records]
    assert len(records) == expected and len(set(ids)) == expected, Counter(ids).most_common(3)
    assert Counter(r["generation"] for r in records) == {0: POPULATION, 1: CHILDREN, 2: CHILDREN}
    assert all(r["outcome"] == "result" and r["attempt"] == 1 for r in records)
    assert len({r["agent_id"] for r in records}) == 2  # both local agents did work
    config = json.loads((run_dir / "config.json").read_text())
    assert config["trial"]["fitness"] == "vision"  # the default: the robots measure themselves
    assert any(r["speed_m_s"] != r["true_speed_m_s"] for r in records)

    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["generations"] == GENERATIONS
    assert summary["evaluations"] == expected
    assert summary["redispatched"] == 0 and summary["rejected_messages"] == 0
    # what the trials cost: each agent's walking thread, against two local agents' cores over the run
    assert all(0 < r["cpu_s"] <= r["wall_s"] + 0.01 for r in records)
    assert summary["trial_cpu_s"] == round(sum(r["cpu_s"] for r in records), 3)
    cores = min(2, os.cpu_count() or 1)
    assert 0.8 * cores * summary["wall_time_s"] < summary["agent_core_s"] <= cores * summary["wall_time_s"]
    assert f"trials used {summary['trial_share']:.0%} of the agents' time" in output
    walks = [r["speed_m_s"] for r in records if not r["fell"] and r["cut_reason"] != "diverged"]
    assert summary["best_speed_m_s"] == max(walks)
    best = next(r for r in records if r["candidate_id"] == summary["best_candidate_id"])
    assert summary["best_true_speed_m_s"] == best["true_speed_m_s"]
    assert summary["initial_speed_m_s"] == next(
        r["speed_m_s"] for r in records if r["candidate_id"] == "g000-c00"
    )
    for name in ("config.json", "checkpoint.json", "generations.csv", "fitness.png", "best_gait.json"):
        assert (run_dir / name).is_file(), name
    assert len((run_dir / "generations.csv").read_text().splitlines()) == 1 + GENERATIONS

    # the replay walks exactly what the run measured: the gait file names its robot, course, time limit,
    # fitness and the best candidate's own trial seed, so the printed command walks the very same trial
    replay = cli("robot-agent", "trial", "--gait", str(run_dir / "best_gait.json"), "--json")
    assert replay.returncode == 0, replay.stderr
    walked = json.loads(replay.stdout)
    assert {k: walked["trial"][k] for k in config["trial"] if k != "must_beat_m_s"} == {
        k: v for k, v in config["trial"].items() if k != "must_beat_m_s"
    }
    assert walked["speed_m_s"] == best["speed_m_s"] and walked["true_speed_m_s"] == best["true_speed_m_s"]
    report = cli("basestation", "report", str(run_dir))
    assert report.returncode == 0, report.stderr
    assert f"{expected} evaluations recorded; complete" in report.stdout
    again = cli("basestation", "resume", str(run_dir))
    assert again.returncode == 0 and "already complete" in again.stdout


def test_bad_command_lines_exit_2_with_a_message(tmp_path):
    missing = cli("basestation", "resume", str(tmp_path / "missing"))
    assert missing.returncode == 2 and "no run directory at" in missing.stderr
    report = cli("basestation", "report", str(tmp_path))
    assert report.returncode == 2 and "is not a run directory" in report.stderr
    listen = cli("basestation", "evolve", "--listen", "nonsense", "--run-dir", str(tmp_path / "r"))
    assert listen.returncode == 2 and "--listen must be" in listen.stderr
    generations = cli("basestation", "evolve", "--generations", "0")
    assert generations.returncode == 2
    agent = cli("robot-agent", "run", "--id", "bad/id")
    assert agent.returncode == 2 and "--id must be" in agent.stderr
    assert not (tmp_path / "r").exists()


def test_an_agent_started_first_serves_one_run_after_another(tmp_path, procs):
    agent = procs.agent("early")  # no base station yet: it keeps trying to connect
    for k in range(2):
        run_dir = tmp_path / f"run{k}"
        args = [*SMALL_REMOTE_RUN, "--seed", str(k)]
        station = procs.basestation("evolve", *args, "--run-dir", str(run_dir), "--listen", procs.endpoint)
        assert procs.wait(station, 30) == 0, procs.log("basestation")
        records = read_records(run_dir)
        assert len(records) == 6 and {r["agent_id"] for r in records} == {"early"}
    agent.terminate()
    assert agent.wait(10) == 0
