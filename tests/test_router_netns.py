"""Robots on other hosts, through a Zenoh router: the base station, the router and the agents each in a
network namespace of their own (benchmarks/netns_lab.py: veth links, a bridge, addresses 10.77.0.0/24
and 10.77.1.0/24), so every message crosses real interfaces, and the robots reach the base station only
through the router process (deploy/router/zenoh_router.py, the Python package's router mode; the
router's host forwards no packets). Faults: a robot's link down longer than its lease, the base
station's link down 10 s, the router restarted, the base station killed and resumed while the agents
walk on. Each run records every candidate exactly once and loses no acknowledged result.

Needs root and `ip netns` (as the development machines and CI have); skipped otherwise, saying why.
Agents walk the cheapest trial (--fitness true), paced so that a fault lands mid-walk.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from conftest import BIN, read_records, wait_until

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
import netns_lab

ROOT = Path(__file__).resolve().parents[1]
ROUTER = ROOT / "deploy" / "router" / "zenoh_router.py"
WHY_NOT = netns_lab.unavailable()
pytestmark = pytest.mark.skipif(WHY_NOT is not None, reason=f"needs network namespaces: {WHY_NOT}")

STATION_ENDPOINT = f"tcp/{netns_lab.STATION_ADDRESS}:{netns_lab.PORT}"
ROUTER_ENDPOINT = f"tcp/{netns_lab.ROUTER_ROBOTS_ADDRESS}:{netns_lab.PORT}"
GENERATIONS, POPULATION = 3, 6
EXPECTED = POPULATION + (GENERATIONS - 1) * POPULATION // 2  # the GA replaces half each generation
ACKED = re.compile(r"robot_agent INFO (g\d{3}-c\d{2}) attempt (\d+): (accepted|duplicate)")


def tls(endpoint: str) -> str:
    return endpoint.replace("tcp/", "tls/", 1)


@pytest.fixture(scope="module")
def lab():
    made = netns_lab.Lab(robots=3)
    try:
        yield made
    finally:
        made.close()


class Net:
    """The lab's processes of one test: the base station, the router and agents on their hosts."""

    def __init__(self, lab: netns_lab.Lab, procs, run_dir: Path) -> None:
        self.lab, self.procs, self.run_dir = lab, procs, run_dir
        self.agent_ids: list[str] = []
        self.tls: Path | None = None  # with mutual TLS: the directory holding certs/, where all run

    def basestation(self, *args: str, name: str = "basestation"):
        plain = ("--insecure",) if self.tls is None else ()
        argv = [str(BIN / "basestation"), *args, *plain]
        return self.procs.start(name, *self.lab.argv(self.lab.station, argv), cwd=self.tls)

    def evolve(self, lease_s: float):
        args = ["evolve", "--agents", "0", "--generations", str(GENERATIONS), "--population", str(POPULATION)]
        args += [
            "--seed",
            "3",
            "--fitness",
            "true",
            "--lease-s",
            str(lease_s),
            "--run-dir",
            str(self.run_dir),
            "--replay-best",  # the counts below are the search's own: no final replay
            "0",
        ]
        if self.tls is None:
            return self.basestation(*args, "--listen", STATION_ENDPOINT)
        config = ROOT / "deploy" / "zenoh" / "basestation-mtls.json5"
        return self.basestation(*args, "--zenoh-config", str(config), "--listen", tls(STATION_ENDPOINT))

    def router(self, name: str = "router"):
        argv = [sys.executable, str(ROUTER)]
        if self.tls is None:
            argv += ["--listen", ROUTER_ENDPOINT, "--connect", STATION_ENDPOINT]
        else:
            argv += ["--config", str(ROOT / "deploy" / "router" / "router-mtls.json5")]
            argv += ["--listen", tls(ROUTER_ENDPOINT), "--connect", tls(STATION_ENDPOINT)]
        proc = self.procs.start(name, *self.lab.argv(self.lab.router, argv), cwd=self.tls)
        wait_until(lambda: " up" in self.procs.log(name), 20, "the router")
        return proc

    def agent(self, k: int, pace: float):
        """Agent k on robot host k: a{k}, or with TLS make_certs.sh's agent-{k+1} with its certificate."""
        agent_id = f"a{k}" if self.tls is None else f"agent-{k + 1}"
        self.agent_ids.append(agent_id)
        argv = [str(BIN / "robot-agent"), "run", "--id", agent_id, "--pace", str(pace)]
        if self.tls is None:
            argv += ["--connect", ROUTER_ENDPOINT]
        else:
            argv += ["--zenoh-config", f"certs/{agent_id}.json5", "--connect", tls(ROUTER_ENDPOINT)]
        return self.procs.start(agent_id, *self.lab.argv(self.lab.robots[k], argv), cwd=self.tls)

    def walking(self, agent_id: str) -> str | None:
        """The candidate the agent last started walking, or None."""
        found = re.findall(r"walking (g\d{3}-c\d{2}) attempt \d+", self.procs.log(agent_id))
        return found[-1] if found else None

    def acknowledged(self) -> set[tuple[str, int, str]]:
        """(candidate, attempt, agent) of each result the base station acknowledged (the agents' logs)."""
        return {
            (m.group(1), int(m.group(2)), agent_id)
            for agent_id in self.agent_ids
            for m in ACKED.finditer(self.procs.log(agent_id))
        }

    def check_complete(self, station, timeout_s: float = 60) -> list[dict]:
        """The run finishes; every candidate recorded once; every acknowledged result among the records."""
        assert self.procs.wait(station, timeout_s) == 0, self.procs.log("basestation")[-3000:]
        records = read_records(self.run_dir)
        ids = Counter(r["candidate_id"] for r in records)
        assert len(ids) == EXPECTED and set(ids.values()) == {1}, ids.most_common(3)
        summary = json.loads((self.run_dir / "summary.json").read_text())
        assert summary["finished"] and summary["evaluations"] == EXPECTED
        recorded = {(r["candidate_id"], r["attempt"], r["agent_id"]) for r in records}
        assert self.acknowledged() <= recorded
        return records


@pytest.fixture
def net(lab, procs, tmp_path):
    return Net(lab, procs, tmp_path / "run")


def test_the_robots_reach_the_base_station_only_through_the_router(net, procs):
    for k in range(3):
        net.agent(k, pace=0)
    station = net.evolve(lease_s=20)
    time.sleep(3)  # the agents knock on a router that is not there yet: the run cannot start
    assert not net.run_dir.exists() or read_records(net.run_dir) == []
    net.router()
    records = net.check_complete(station)
    assert {r["agent_id"] for r in records} <= {"a0", "a1", "a2"}


def test_with_mutual_tls_on_both_sides_of_the_router_the_run_completes(net, tmp_path):
    net.tls = tmp_path
    names = [netns_lab.STATION_ADDRESS, netns_lab.ROUTER_ROBOTS_ADDRESS]  # what the links are made to
    make_certs = ["bash", str(ROOT / "deploy" / "make_certs.sh"), str(tmp_path / "certs"), *names]
    subprocess.run(make_certs, check=True, capture_output=True)
    net.router()
    station = net.evolve(lease_s=20)
    for k in range(3):
        net.agent(k, pace=0)
    records = net.check_complete(station)
    assert {r["agent_id"] for r in records} <= {"agent-1", "agent-2", "agent-3"}
    config = json.loads((net.run_dir / "config.json").read_text())
    assert config["listen"] == [tls(STATION_ENDPOINT)] and config["zenoh_config"].endswith("mtls.json5")


def test_a_robot_cut_off_longer_than_its_lease_has_its_candidate_walked_again_then_rejoins(net, lab, procs):
    net.router()
    station = net.evolve(lease_s=4)
    net.agent(0, pace=2)  # a walk of about 2.5 s, inside the lease: mid-walk when its link goes
    cid = wait_until(lambda: net.walking("a0"), 30, "a0 to take a candidate")
    lab.down(lab.robots[0])
    cut_at = time.monotonic()
    net.agent(1, pace=4)
    first = wait_until(
        lambda: next((r for r in read_records(net.run_dir) if r["candidate_id"] == cid), None),
        30,
        f"{cid} to be recorded from another agent",
    )
    assert (first["agent_id"], first["attempt"]) == ("a1", 2)
    assert time.monotonic() - cut_at > 4  # longer than the lease
    lab.up(lab.robots[0])
    wait_until(lambda: f"late of {cid}" in procs.log("a0"), 40, "a0's late result to be answered")
    rejoined = len(re.findall(r"walking g", procs.log("a0")))
    wait_until(lambda: len(re.findall(r"walking g", procs.log("a0"))) > rejoined, 30, "a0 to walk again")
    records = net.check_complete(station)
    assert [r for r in records if r["candidate_id"] == cid] == [first]  # the late result is not recorded
    assert any(r["agent_id"] == "a0" for r in records)  # it rejoined and worked
    assert f"lease expired for {cid}" in (net.run_dir / "events.log").read_text()


def test_the_base_station_cut_off_for_10_s_mid_run_finds_its_agents_waiting(net, lab):
    net.router()
    station = net.evolve(lease_s=30)
    for k in range(3):
        net.agent(k, pace=4)
    wait_until(lambda: len(read_records(net.run_dir)) >= 3, 40, "3 recorded results")
    lab.down(lab.station)
    time.sleep(1)  # what was under way when the link went is in the records by now, or never
    during = len(read_records(net.run_dir))
    time.sleep(9)
    assert len(read_records(net.run_dir)) == during < EXPECTED  # nothing got through the cut
    lab.up(lab.station)
    records = net.check_complete(station, timeout_s=90)
    assert len(records) > during  # the same agents went on after it


def test_a_router_restarted_mid_run_loses_nothing(net, procs):
    router = net.router()
    station = net.evolve(lease_s=30)
    for k in range(3):
        net.agent(k, pace=4)
    wait_until(lambda: len(read_records(net.run_dir)) >= 3, 40, "3 recorded results")
    router.send_signal(signal.SIGKILL)
    router.wait()
    during = len(read_records(net.run_dir))
    time.sleep(2)
    net.router(name="router-again")
    records = net.check_complete(station, timeout_s=90)
    assert len(records) > during and during < EXPECTED


def test_a_base_station_killed_and_resumed_accepts_what_its_agents_walked_meanwhile(net, procs):
    net.router()
    station = net.evolve(lease_s=60)
    slow = [net.agent(k, pace=0.7) for k in (0, 1)]  # walks of about 7 s, under way when it dies
    wait_until(lambda: len(read_records(net.run_dir)) >= 1, 60, "a first recorded result")
    walking = {a: net.walking(a) for a in ("a0", "a1")}
    recorded = {r["candidate_id"] for r in read_records(net.run_dir)}
    in_flight = {a: cid for a, cid in walking.items() if cid is not None and cid not in recorded}
    assert in_flight, (walking, recorded)
    os.kill(station.pid, signal.SIGKILL)
    station.wait()
    lines = (net.run_dir / "leases.jsonl").read_text().splitlines()
    leases = {(lease["candidate_id"], lease["agent_id"]) for lease in map(json.loads, lines)}
    assert {(cid, agent_id) for agent_id, cid in in_flight.items()} <= leases  # kept by the killed session
    resumed = net.basestation("resume", str(net.run_dir), name="resumed")
    for agent_id, cid in in_flight.items():  # accepted by the resumed run, under the lease it walked
        wait_until(
            lambda a=agent_id, c=cid: f"{c} attempt 1: accepted" in procs.log(a), 60, f"{cid} accepted"
        )
    for agent in slow:  # the slow walkers leave (handing back what they hold) to a fast one
        agent.terminate()
        assert agent.wait(20) == 0
    net.agent(2, pace=0)
    assert procs.wait(resumed, 90, "resumed") == 0, procs.log("resumed")[-3000:]
    records = read_records(net.run_dir)
    ids = Counter(r["candidate_id"] for r in records)
    assert len(ids) == EXPECTED and set(ids.values()) == {1}
    for agent_id, cid in in_flight.items():
        (record,) = [r for r in records if r["candidate_id"] == cid]
        assert (record["agent_id"], record["attempt"]) == (agent_id, 1)  # not walked again
        assert not any(f"walking {cid} attempt 2" in procs.log(a) for a in net.agent_ids)
    events = (net.run_dir / "events.log").read_text()
    assert "not dispatched" not in events
    assert "holding under the leases of the session before: " in events
