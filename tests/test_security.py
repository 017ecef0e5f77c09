"""The deploy/zenoh/ examples, used as shipped: TLS, mutual TLS, user/password and access control.

Certificates come from deploy/make_certs.sh at test time. Every process and in-process session runs in a
directory holding certs/, as the examples' relative paths expect. "Cannot connect" is checked on the links
(a Zenoh peer with a wrong password opens "successfully" with no link), on the queries (nothing answers)
and on the base station's side (the agent never shows up and walks nothing).
"""

from __future__ import annotations

import json
import subprocess
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import zenoh
from conftest import read_records, wait_until
from test_forgery import GUESSES, PACE, forged, forged_records, submit

from basestation import link
from protocol import (
    Announce,
    Candidate,
    Idle,
    Result,
    WorkRequest,
    any_run_work,
    decode,
    encode,
    event_key,
    result_key,
    work_key,
)
from protocol.transport import agent_settings, basestation_settings
from robot_agent import agent as agent_module

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "deploy" / "zenoh"
RUN_ID = "secure"


def probe(agent_id: str = "probe") -> bytes:
    """A work request of an agent that can run nothing: always answered Idle."""
    return encode(WorkRequest(agent_id, Announce(agent_id, ["none"], ["none"], "", 0, "")))


@pytest.fixture(scope="module")
def secrets(tmp_path_factory) -> Path:
    """A directory with certs/ (deploy/make_certs.sh), the example credentials and a rogue CA's certs."""
    base = tmp_path_factory.mktemp("secure")
    for name in ("certs", "rogue"):
        subprocess.run(
            ["bash", str(ROOT / "deploy" / "make_certs.sh"), str(base / name)],
            check=True,
            capture_output=True,
        )
    (base / "certs" / "credentials.txt").write_text((EXAMPLES / "credentials.example.txt").read_text())
    return base


def variant(secrets: Path, name: str, example: str, **replace: str) -> Path:
    """A copy of an example configuration with some text replaced (a wrong password, other certificates)."""
    text = (EXAMPLES / example).read_text()
    for old, new in replace.items():
        assert old in text, f"{old!r} is not in {example}"
        text = text.replace(old, new)
    path = secrets / name
    path.write_text(text)
    return path


def start(procs, cwd: Path, name: str, *argv: str) -> subprocess.Popen[bytes]:
    return procs.start(name, *argv, cwd=cwd)


def station(procs, secrets: Path, config: str, endpoint: str, run_dir: Path) -> subprocess.Popen[bytes]:
    """A one-generation run of two candidates, waiting for remote agents, with an example configuration."""
    argv = [
        "basestation",
        "evolve",
        "--generations",
        "1",
        "--population",
        "2",
        "--agents",
        "0",
        "--replay-best",
        "0",
    ]
    argv += [
        "--fitness",
        "true",
        "--run-dir",
        str(run_dir),
        "--zenoh-config",
        str(EXAMPLES / config),
        "--listen",
        endpoint,
    ]
    return start(procs, secrets, "basestation", *argv)


def agent(procs, secrets: Path, agent_id: str, config: Path, endpoint: str) -> subprocess.Popen[bytes]:
    argv = ["robot-agent", "run", "--zenoh-config", str(config), "--connect", endpoint, "--id", agent_id]
    return start(procs, secrets, agent_id, *argv)


def open_probe(config: Path, endpoint: str, *, mode: str = "client", timeout_ms: int = 3000):
    """An in-process session from an example configuration (run from the secrets directory); a peer opens
    even when it gets no link, a client fails to open. Returns the session or the ZError."""
    settings = agent_settings([endpoint], config)
    settings.inserts.update({"mode": mode, "connect/timeout_ms": timeout_ms})
    if mode == "peer":
        settings.inserts["listen/endpoints"] = []  # a peer listens on tcp by default
    try:
        return zenoh.open(agent_module.zenoh_config(settings))
    except zenoh.ZError as exc:
        return exc


def links(session: zenoh.Session) -> list:
    return list(session.info.links())


def answers(session: zenoh.Session, timeout_s: float = 2.0, agent_id: str = "probe") -> list:
    """Replies to a work request on an agent's work key of the run (the base station's Idle or Candidate)."""
    key, payload = work_key(RUN_ID, agent_id), probe(agent_id)
    return [r for r in session.get(key, payload=payload, timeout=timeout_s) if r.ok is not None]


def assert_cut_off(config: Path, endpoint: str) -> None:
    """As a client the session cannot open; as a peer it opens with no link, and nothing answers."""
    client = open_probe(config, endpoint, timeout_ms=1500)
    if isinstance(client, zenoh.Session):
        client.close()
        pytest.fail(f"a client with {config.name} connected to {endpoint}")
    with open_probe(config, endpoint, mode="peer", timeout_ms=1000) as peer:
        time.sleep(0.5)
        assert links(peer) == [] and list(peer.info.routers_zid()) == list(peer.info.peers_zid()) == []
        assert answers(peer, timeout_s=0.5) == []


def assert_all_cut_off(configs: list[Path], endpoint: str) -> None:
    """assert_cut_off for each configuration, at the same time (each waits out its connect timeout)."""
    with ThreadPoolExecutor(len(configs)) as pool:
        for done in [pool.submit(assert_cut_off, config, endpoint) for config in configs]:
            done.result()


def assert_linked(config: Path, endpoint: str, agent_id: str = "agent-1") -> list:
    """The session connects and the base station answers it; its links."""
    session = open_probe(config, endpoint)
    assert isinstance(session, zenoh.Session), f"{config.name} cannot connect: {session}"
    with session:
        found = wait_until(lambda: links(session), 5, "a link")
        asked = wait_until(lambda: answers(session, agent_id=agent_id), 5, "the base station's answer")
        assert len(asked) == 1
        return found


def finished_by(run_dir: Path, agent_id: str) -> None:
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["evaluations"] == 2
    assert {r["agent_id"] for r in read_records(run_dir)} == {agent_id}


def never_seen(procs, run_dir: Path, agent_id: str) -> None:
    """The agent never connected: the base station never saw it alive, it logged no connection."""
    events = (run_dir / "events.log").read_text()
    assert f"agent {agent_id} is alive" not in events
    assert f"agent {agent_id} connected" not in procs.log(agent_id)


def test_every_example_loads_through_the_clis_options():
    for path in sorted(EXAMPLES.glob("*.json5")):
        side = path.name.split("-", 1)[0]
        if side == "basestation":
            config = link.zenoh_config(basestation_settings(["tls/127.0.0.1:7447"], path))
            assert json.loads(config.get_json("mode")) == "peer", path.name
        else:
            config = agent_module.zenoh_config(agent_settings(["tls/127.0.0.1:7447"], path))
            assert json.loads(config.get_json("mode")) == "client", path.name
            assert json.loads(config.get_json("connect/timeout_ms")) == -1, path.name
        assert json.loads(config.get_json("scouting/multicast/enabled")) is False, path.name


def test_tls_agents_check_the_base_station_and_every_link_is_tls(secrets, port, monkeypatch):
    monkeypatch.chdir(secrets)
    endpoint = f"tls/localhost:{port}"
    settings = basestation_settings([f"tls/127.0.0.1:{port}"], EXAMPLES / "basestation-tls.json5")
    with zenoh.open(link.zenoh_config(settings)) as station_session:
        queryable = station_session.declare_queryable(
            work_key(RUN_ID),
            lambda q: (q.reply(q.key_expr, encode(Idle(1.0, False))), q.drop()),
        )
        found = assert_linked(EXAMPLES / "agent-tls.json5", endpoint)
        assert all(str(x.dst).startswith("tls/") for x in found), found
        # an agent that trusts another authority refuses this base station
        assert_cut_off(
            variant(secrets, "agent-rogue-ca.json5", "agent-tls.json5", **{"certs/": "rogue/"}), endpoint
        )
        queryable.undeclare()


def test_an_agent_with_the_wrong_password_has_no_link_and_takes_no_work(
    secrets, procs, monkeypatch, tmp_path
):
    monkeypatch.chdir(secrets)
    endpoint, run_dir = procs.endpoint, tmp_path / RUN_ID
    proc = station(procs, secrets, "basestation-usrpwd.json5", endpoint, run_dir)
    wrong = variant(secrets, "agent-wrong.json5", "agent-usrpwd.json5", **{"change-me-agent": "guessed"})
    intruder = agent(procs, secrets, "intruder", wrong, endpoint)  # first in line, retrying for ever
    right = EXAMPLES / "agent-usrpwd.json5"
    procs.robot_specs(
        endpoint=endpoint, config=right, cwd=secrets
    )  # an agent that only describes the robot: the run starts
    wait_until(lambda: (run_dir / "events.log").exists(), 15, "the base station's session")
    found = assert_linked(right, endpoint)  # the right password, from the same file: a link, an answer
    assert all(str(x.dst).startswith("tcp/") for x in found)
    anonymous = variant(
        secrets,
        "agent-anonymous.json5",
        "agent-usrpwd.json5",
        **{'usrpwd: { user: "agent", password: "change-me-agent" },': ""},
    )
    assert_all_cut_off([wrong, anonymous], endpoint)

    agent(procs, secrets, "honest", right, endpoint)
    assert procs.wait(proc, 30) == 0, procs.log("basestation")
    finished_by(run_dir, "honest")
    assert intruder.poll() is None  # still trying to connect, never got in
    never_seen(procs, run_dir, "intruder")


def test_mutual_tls_refuses_an_agent_without_a_client_certificate(secrets, procs, monkeypatch, tmp_path):
    monkeypatch.chdir(secrets)
    endpoint, run_dir = f"tls/localhost:{procs.port}", tmp_path / RUN_ID
    proc = station(procs, secrets, "basestation-mtls.json5", f"tls/127.0.0.1:{procs.port}", run_dir)
    no_cert = EXAMPLES / "agent-tls.json5"  # trusts the base station, shows no certificate
    intruder = agent(procs, secrets, "intruder", no_cert, endpoint)
    rogue = variant(
        secrets, "agent-rogue.json5", "agent-mtls.json5", **{"certs/agent": "rogue/agent"}
    )  # a certificate signed by another authority
    procs.robot_specs(
        endpoint=endpoint, config=EXAMPLES / "agent-mtls.json5", cwd=secrets
    )  # the run starts: see above
    wait_until(lambda: (run_dir / "events.log").exists(), 15, "the base station's session")
    assert_linked(EXAMPLES / "agent-mtls.json5", endpoint)
    assert_all_cut_off([no_cert, rogue], endpoint)

    agent(procs, secrets, "agent-1", EXAMPLES / "agent-mtls.json5", endpoint)
    assert procs.wait(proc, 30) == 0, procs.log("basestation")
    finished_by(run_dir, "agent-1")
    assert intruder.poll() is None
    never_seen(procs, run_dir, "intruder")


def test_with_access_control_an_agent_cannot_publish_events_or_pose_as_the_base_station(
    secrets, procs, monkeypatch, tmp_path
):
    monkeypatch.chdir(secrets)
    endpoint, run_dir = f"tls/localhost:{procs.port}", tmp_path / RUN_ID
    proc = station(procs, secrets, "basestation-acl.json5", f"tls/127.0.0.1:{procs.port}", run_dir)
    procs.robot_specs(
        endpoint=endpoint, config=EXAMPLES / "agent-mtls.json5", cwd=secrets
    )  # the run starts: see above
    wait_until(lambda: (run_dir / "events.log").exists(), 15, "the base station's session")

    seen, lock = [], threading.Lock()

    def note(who):
        def on_sample(sample):
            with lock:
                seen.append((who, str(sample.key_expr), sample.payload.to_bytes()))

        return on_sample

    monitor = open_probe(EXAMPLES / "monitor-mtls.json5", endpoint, timeout_ms=5000)
    intruder = open_probe(secrets / "certs" / "agent-2.json5", endpoint, timeout_ms=5000)  # agent-2's
    assert isinstance(monitor, zenoh.Session) and isinstance(intruder, zenoh.Session)
    with monitor, intruder:
        monitor_subscriber = monitor.declare_subscriber("gaitevo/**", note("monitor"))
        monitor_tokens = monitor.liveliness().declare_subscriber(
            "gaitevo/agents/*", note("token"), history=True
        )
        intruder_subscriber = intruder.declare_subscriber("gaitevo/**", note("intruder"))
        wait_until(
            lambda: answers(intruder, agent_id="agent-2"), 10, "the base station to answer agent-2's request"
        )
        assert answers(intruder, timeout_s=1.0, agent_id="agent-1") == []  # not on another agent's key
        forged = Result(RUN_ID, "g000-c00", 1, "agent-2", 9.9, 9.9, False, None, 1.0, 0.1)
        block = zenoh.CongestionControl.BLOCK
        for key in (
            event_key(RUN_ID, "candidate"),
            event_key(RUN_ID, "result"),
            f"gaitevo/runs/{RUN_ID}/control",
            f"gaitevo/runs/{RUN_ID}/events/stop",
            work_key(RUN_ID, "agent-2"),
            "gaitevo/agents/intruder",
        ):
            intruder.put(key, encode(forged), congestion_control=block)
        bogus = encode(Idle(retry_after_s=3600.0, done=True))  # would send every agent away
        hijack = intruder.declare_queryable(
            "gaitevo/runs/*/work/*", lambda q: (q.reply(work_key(RUN_ID, "agent-1"), bogus), q.drop())
        )
        time.sleep(0.5)
        victim = open_probe(EXAMPLES / "agent-mtls.json5", endpoint, timeout_ms=5000)
        with victim:  # another agent's discovery: only the base station answers, not the impostor
            replies = list(victim.get(any_run_work("agent-1"), payload=probe("agent-1"), timeout=2.0))
        assert [decode(r.ok.payload.to_bytes(), (Candidate, Idle)).done for r in replies if r.ok] == [False]

        agent(procs, secrets, "agent-1", EXAMPLES / "agent-mtls.json5", endpoint)
        assert procs.wait(proc, 30) == 0, procs.log("basestation")
        finished_by(run_dir, "agent-1")
        time.sleep(0.5)
        for declared in (hijack, monitor_subscriber, monitor_tokens, intruder_subscriber):
            declared.undeclare()

    forged_bytes = encode(forged)
    assert [s for s in seen if s[0] != "intruder" and s[2] == forged_bytes] == []  # none got through
    # an agent may not subscribe either: it saw its own puts (a session's own delivery), nothing else
    assert [s for s in seen if s[0] == "intruder" and s[2] != forged_bytes] == []
    assert len([s for s in seen if s[0] == "intruder"]) == 6
    keys = [key for who, key, _ in seen if who == "monitor"]
    assert keys.count(event_key(RUN_ID, "candidate")) == 2 and keys.count(event_key(RUN_ID, "result")) == 2
    assert "gaitevo/agents/agent-1/announce" in keys
    assert ("token", "gaitevo/agents/agent-1") in [(who, key) for who, key, _ in seen]


def test_under_access_control_another_agents_credentials_forge_no_record(
    secrets, procs, monkeypatch, tmp_path
):
    """A holder of agent-3's credentials submits 9.9 m/s under agent-1's and agent-2's ids (on their keys
    and on its own) and asks for their work, all through a run they walk: no record is forged."""
    monkeypatch.chdir(secrets)
    run_dir, certs = tmp_path / "secure", secrets / "certs"
    endpoint = f"tls/localhost:{procs.port}"
    argv = [
        "basestation",
        "evolve",
        "--generations",
        "2",
        "--population",
        "4",
        "--agents",
        "0",
        "--replay-best",
        "0",
    ]
    argv += ["--fitness", "true", "--run-dir", str(run_dir), "--listen", f"tls/127.0.0.1:{procs.port}"]
    proc = procs.start("basestation", *argv, "--zenoh-config", str(EXAMPLES / "basestation-acl.json5"))
    for name in ("agent-1", "agent-2"):
        config = ["--zenoh-config", str(certs / f"{name}.json5"), "--connect", endpoint, *PACE]
        procs.start(name, "robot-agent", "run", "--id", name, *config, cwd=secrets)
    attacker = open_probe(certs / "agent-3.json5", endpoint, timeout_ms=5000)
    assert isinstance(attacker, zenoh.Session)
    tally, candidates, stolen = {}, [], []
    with attacker:
        events = attacker.declare_subscriber("gaitevo/**", lambda s: candidates.append(s))
        victims = ("agent-1", "agent-2")
        announce = {v: Announce(v, ["locus"], ["ers7"], "", 0, "") for v in victims}
        while proc.poll() is None:
            for victim in victims:
                request = encode(WorkRequest(victim, announce[victim]))
                replies = attacker.get(work_key("secure", victim), payload=request, timeout=0.2)
                stolen += [r for r in replies if r.ok is not None]  # Zenoh's timeout is an error reply
                for cid in GUESSES[:2] + GUESSES[10:12]:  # the ids this run hands out
                    payload = forged("secure", cid, 1, victim)
                    submit(attacker, result_key("secure", victim), payload, tally, 0.2)  # the victim's key
                    submit(attacker, result_key("secure", "agent-3"), payload, tally, 0.2)  # its own key
        events.undeclare()
    assert proc.wait() == 0, procs.log("basestation")
    records = read_records(run_dir)
    print(f"access control: {len(forged_records(run_dir))} forged of {len(records)} records; {tally}")
    assert forged_records(run_dir) == [] and len(records) == 6
    assert {r["agent_id"] for r in records} <= {"agent-1", "agent-2"}
    assert candidates == [] and stolen == []  # it could neither read the candidates nor take their work
    # its own key answers (rejected: another agent's outcome), the victims' keys never (access control)
    assert set(tally) == {"no reply", "rejected"} and tally["rejected"] > 0, tally
