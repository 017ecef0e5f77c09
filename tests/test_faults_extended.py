"""Repeated faults in one run: agents SIGKILLed at random and replaced; the base station SIGKILLed and
resumed three times. Every candidate is recorded exactly once and nothing acknowledged is lost.

(test_integration_faults.py has the single faults: one agent killed mid-trial, one base-station kill and
resume compared with an uninterrupted run, one hung agent.)
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import time
from collections import Counter
from pathlib import Path

import zenoh
from conftest import read_records, wait_until

from protocol import Result, decode, event_key
from protocol.transport import agent_settings
from robot_agent.agent import zenoh_config

ACCEPTED = re.compile(r"robot_agent INFO (g\d{3}-c\d{2}) attempt (\d+): (accepted|duplicate)")
WALKING = re.compile(r"robot_agent INFO walking (g\d{3}-c\d{2}) attempt (\d+)")


def evolve(procs, run_dir: Path, generations: int, population: int, seed: int, lease_s: float):
    args = ["--generations", str(generations), "--population", str(population), "--seed", str(seed)]
    args += ["--fitness", "true"]  # these tests are about flow control: the cheapest trial
    args += ["--agents", "0", "--lease-s", str(lease_s), "--run-dir", str(run_dir)]
    return procs.basestation("evolve", *args, "--listen", procs.endpoint)


def expected_count(generations: int, population: int) -> int:
    return population + (generations - 1) * round(0.5 * population)  # the GA replaces half each generation


def check_once(run_dir: Path, expected: int) -> list[dict]:
    records = read_records(run_dir)
    ids = Counter(r["candidate_id"] for r in records)
    assert len(ids) == expected and set(ids.values()) == {1}, ids.most_common(3)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["evaluations"] == expected
    return records


def acknowledged(procs, agent_ids) -> set[tuple[str, int, str]]:
    """(candidate, attempt, agent) of every Result the base station acknowledged as recorded (accepted, or
    duplicate: recorded before), from the agents' logs."""
    return {
        (m.group(1), int(m.group(2)), agent_id)
        for agent_id in agent_ids
        for m in ACCEPTED.finditer(procs.log(agent_id))
    }


def walking(procs, agent_id: str) -> bool:
    """The agent is in the middle of a trial: its last "walking" has no acknowledgement yet."""
    log = procs.log(agent_id)
    walks = list(WALKING.finditer(log))
    return bool(walks) and not ACCEPTED.search(log, walks[-1].end())


def test_agents_killed_at_random_every_few_seconds_lose_nothing(tmp_path, procs):
    generations, population = 4, 6  # 15 candidates: long enough for three kills 3 s apart
    run_dir = tmp_path / "run"
    station = evolve(procs, run_dir, generations, population, seed=11, lease_s=30)
    rng = random.Random(11)
    alive = {f"a{k}": procs.agent(f"a{k}", "--pace", "4") for k in range(3)}  # a trial lasts 1-3 s
    started, killed = 3, []
    wait_until(lambda: (run_dir / "events.log").exists(), 15, "the base station")
    deadline = time.monotonic() + 90
    next_kill = time.monotonic() + 4.0  # the first agents need about 2 s to start
    while station.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
        if time.monotonic() < next_kill:
            continue
        busy = [agent_id for agent_id in sorted(alive) if walking(procs, agent_id)]
        victim = rng.choice(busy or sorted(alive))  # a random agent, mid-trial where there is one
        os.kill(alive[victim].pid, signal.SIGKILL)
        alive.pop(victim).wait()
        killed.append(victim)
        alive[f"a{started}"] = procs.agent(f"a{started}", "--pace", "4")  # its replacement
        started += 1
        next_kill = time.monotonic() + 3.0
    assert procs.wait(station, 30) == 0, procs.log("basestation")

    records = check_once(run_dir, expected_count(generations, population))
    assert len(killed) >= 3, killed
    events = (run_dir / "events.log").read_text()
    # the last one may die as the run ends; a replacement killed before it was up (agents start in 2 s
    # quiet, longer under load) was never alive to the base station
    known = [victim for victim in killed[:-1] if f"agent {victim} is alive" in events]
    assert known and all(f"agent {victim} is gone" in events for victim in known), (known, events)
    summary = json.loads((run_dir / "summary.json").read_text())
    interrupted = [r for r in records if r["attempt"] > 1]
    assert summary["redispatched"] >= 1 and interrupted  # some kills came mid-trial
    agent_ids = [f"a{k}" for k in range(started)]
    assert acknowledged(procs, agent_ids) <= {
        (r["candidate_id"], r["attempt"], r["agent_id"]) for r in records
    }


def test_a_base_station_killed_and_resumed_three_times_loses_nothing_acknowledged(tmp_path, procs):
    generations, population = 3, 6
    expected = expected_count(generations, population)
    run_dir = tmp_path / "run"
    station = evolve(procs, run_dir, generations, population, seed=13, lease_s=10)
    agent_ids = ["steady0", "steady1"]
    agents = [procs.agent(agent_id, "--pace", "8") for agent_id in agent_ids]  # they outlive every restart

    published, snapshots = [], []
    settings = agent_settings([procs.endpoint])  # a monitor that reconnects like an agent
    with zenoh.open(zenoh_config(settings)) as monitor:
        subscriber = monitor.declare_subscriber(
            event_key(run_dir.name, "result"),
            lambda s: published.append(decode(s.payload.to_bytes(), Result)),
        )
        for k in range(1, 4):
            target = len(read_records(run_dir)) + 2
            wait_until(lambda n=target: len(read_records(run_dir)) >= n, 40, f"progress before kill {k}")
            os.kill(station.pid, signal.SIGKILL)
            station.wait()
            snapshots.append(read_records(run_dir))
            assert len(snapshots[-1]) < expected, "the run ended before the kill"
            station = procs.start(f"resume{k}", "basestation", "resume", str(run_dir))
        assert procs.wait(station, 60, "resume3") == 0, procs.log("resume3")
        time.sleep(0.3)
        subscriber.undeclare()

    records = check_once(run_dir, expected)
    for snapshot in snapshots:
        assert (
            records[: len(snapshot)] == snapshot
        )  # what was recorded before a kill stays, unchanged, in order
    recorded = {(r["candidate_id"], r["attempt"], r["agent_id"]): r for r in records}
    acks = acknowledged(procs, agent_ids)
    assert len(acks) >= expected - 3 and acks <= set(recorded)  # every acknowledged result is in the record
    for result in published:
        record = recorded[(result.candidate_id, result.attempt, result.agent_id)]
        assert record["speed_m_s"] == result.speed_m_s
    events = (run_dir / "events.log").read_text()
    assert events.count("session started") == 4
    checkpoint = json.loads((run_dir / "checkpoint.json").read_text())
    assert checkpoint["generation"] == generations
    for agent in agents:
        assert agent.poll() is None  # the agents survived all four sessions
        agent.terminate()
        assert agent.wait(10) == 0
