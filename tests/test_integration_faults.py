"""Killed processes: an agent dies mid-trial, the base station dies mid-run; nothing acknowledged is lost."""

import json
import os
import signal
import subprocess
from collections import Counter

from conftest import BIN, read_records, wait_until

GENERATIONS, POPULATION, CHILDREN = 3, 6, 3
EXPECTED = POPULATION + (GENERATIONS - 1) * CHILDREN


def evolve_args(run_dir, endpoint, *extra):
    args = ["evolve", "--generations", str(GENERATIONS), "--population", str(POPULATION), "--seed", "5"]
    args += ["--fitness", "true"]  # flow control: the cheapest trial
    return [*args, "--run-dir", str(run_dir), "--listen", endpoint, *extra]


def check_complete(run_dir):
    records = read_records(run_dir)
    ids = [r["candidate_id"] for r in records]
    assert len(ids) == EXPECTED and len(set(ids)) == EXPECTED, Counter(ids).most_common(3)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["evaluations"] == EXPECTED
    assert summary["generations"] == GENERATIONS
    return records, summary


def test_an_agent_killed_mid_trial_has_its_candidate_redispatched(tmp_path, procs):
    run_dir = tmp_path / "run"
    station = procs.basestation(*evolve_args(run_dir, procs.endpoint, "--agents", "0", "--lease-s", "20"))
    slow = procs.agent("slow", "--pace", "0.5")  # a 5 s walk takes 10 s: certainly mid-trial when killed
    wait_until(
        lambda: "walking g000-c00 attempt 1" in procs.log("slow"), 15, "the slow agent to take a candidate"
    )
    os.kill(slow.pid, signal.SIGKILL)
    slow.wait()
    procs.agent("fast")
    assert procs.wait(station, 25) == 0, procs.log("basestation")

    records, summary = check_complete(run_dir)
    assert summary["redispatched"] >= 1
    first = next(r for r in records if r["candidate_id"] == "g000-c00")
    assert (first["agent_id"], first["attempt"]) == ("fast", 2)
    events = (run_dir / "events.log").read_text()
    assert "agent slow is gone; re-queued g000-c00" in events  # liveliness, long before the 20 s lease


def test_a_killed_base_station_resumes_with_every_acknowledged_result(tmp_path, procs):
    run_dir = tmp_path / "run"
    station = procs.basestation(*evolve_args(run_dir, procs.endpoint, "--agent-pace", "8"))
    wait_until(lambda: len(read_records(run_dir)) >= 8, 25, "8 recorded results")
    os.kill(station.pid, signal.SIGKILL)
    station.wait()
    before = read_records(run_dir)
    assert POPULATION <= len(before) < EXPECTED
    assert (
        not (run_dir / "summary.json").exists()
        or not json.loads((run_dir / "summary.json").read_text())["finished"]
    )

    resumed = subprocess.run(
        [str(BIN / "basestation"), "resume", str(run_dir)],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    records, _ = check_complete(run_dir)
    assert records[: len(before)] == before  # every record written before the kill, unchanged, in order
    assert "session started" in (run_dir / "events.log").read_text()
    checkpoint = json.loads((run_dir / "checkpoint.json").read_text())
    assert checkpoint["generation"] == GENERATIONS
    assert wait_until(lambda: not procs.agents_on_port(), 10, "the first session's agents to exit")

    # the same seed stream: an uninterrupted run of the same seed walks the same gaits at the same speeds
    straight = tmp_path / "straight"
    proc = procs.basestation(*evolve_args(straight, procs.endpoint), name="straight")
    assert procs.wait(proc, 25, "straight") == 0, procs.log("straight")

    def key(r):
        return r["candidate_id"], r["params"], r["seed"], r["speed_m_s"]

    assert sorted(map(key, read_records(straight))) == sorted(map(key, records))


def test_a_hung_agent_keeps_its_token_but_loses_its_lease_and_its_late_result_is_ignored(tmp_path, procs):
    run_dir = tmp_path / "run"
    station = procs.basestation(*evolve_args(run_dir, procs.endpoint, "--agents", "0", "--lease-s", "3"))
    hung = procs.agent("hung", "--pace", "2")  # its first trial takes about 2.4 s, more than the lease
    wait_until(lambda: "walking g000-c00 attempt 1" in procs.log("hung"), 15, "the agent to take a candidate")
    os.kill(
        hung.pid, signal.SIGSTOP
    )  # its transport stays up: only the lease deadline can free the candidate
    fast = procs.agent("fast", "--pace", "4")  # slow enough that the run is still on when the hung one wakes
    first = wait_until(
        lambda: next((r for r in read_records(run_dir) if r["candidate_id"] == "g000-c00"), None),
        20,
        "g000-c00 to be recorded from another agent",
    )
    assert (first["agent_id"], first["attempt"]) == ("fast", 2)
    os.kill(hung.pid, signal.SIGCONT)  # it wakes, finishes its trial and submits attempt 1: too late
    procs.agent("finisher")  # unpaced, to walk the rest of the run quickly once it is up
    wait_until(lambda: "late of g000-c00" in procs.log("hung"), 15, "the hung agent's late submission")
    assert station.poll() is None  # answered by the live run, not by a finished one
    for slow in (hung, fast):  # leave the rest to the finisher; a clean exit hands back what they hold
        slow.terminate()
        assert slow.wait(10) == 0
    assert procs.wait(station, 40) == 0, procs.log("basestation")

    records, summary = check_complete(run_dir)
    assert summary["redispatched"] >= 1
    assert [r for r in records if r["candidate_id"] == "g000-c00"] == [first]  # the late result is ignored
    events = (run_dir / "events.log").read_text()
    expired = events.index("lease expired for g000-c00; re-queued")
    assert events.index("agent hung is gone") > expired  # hung, it kept its token: only the lease freed it
