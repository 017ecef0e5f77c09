"""How often an agent asks for work while no base station answers, on a real loopback Zenoh session: a
remote agent backs off to BACKOFF_S's longest pause; a local one (a robot-agent process its base station
started, --parent-pid) keeps asking every LOCAL_BACKOFF_S, so that it walks as soon as the run is served."""

import importlib.util
import itertools
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh
from conftest import wait_until

from basestation.link import zenoh_config as station_config
from protocol.transport import agent_settings, basestation_settings
from robot_agent.agent import BACKOFF_S, LOCAL_BACKOFF_S, Agent
from robot_agent.agent import zenoh_config as agent_config

LISTEN_S = 1.2  # how long the requests are counted from the first
TREADMILL = Path(__file__).parents[1] / "examples" / "evaluators" / "treadmill.py"


@pytest.fixture
def silent_station():
    """A session listening on a free port whose queryable takes every work request and answers none
    (a base station that has not served its run yet); yields (port, the requests' times)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    session = zenoh.open(station_config(basestation_settings([f"tcp/127.0.0.1:{port}"])))
    asked: list[float] = []

    def take(query: zenoh.Query) -> None:
        with query:  # finalised without a reply: the agent's get() ends with nothing
            asked.append(time.monotonic())

    queryable = session.declare_queryable("gaitevo/runs/*/work/*", take)
    yield port, asked
    queryable.undeclare()
    session.close()


def pauses_within(asked: list[float]) -> list[float]:
    """The pauses between the requests of the LISTEN_S after the first, once that much has passed."""
    wait_until(lambda: asked, 30.0, "a first work request")
    time.sleep(LISTEN_S)
    counted = [t for t in asked if t <= asked[0] + LISTEN_S]
    return [b - a for a, b in itertools.pairwise(counted)]


def test_an_unanswered_remote_agent_backs_off(silent_station):
    port, asked = silent_station
    spec = importlib.util.spec_from_file_location("treadmill", TREADMILL)
    treadmill = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(treadmill)
    session = zenoh.open(agent_config(agent_settings([f"tcp/127.0.0.1:{port}"])))
    stop = threading.Event()
    serving = threading.Thread(target=Agent(session, "remote-agent", stop, treadmill.make())._serve)
    try:
        serving.start()
        pauses = pauses_within(asked)
    finally:
        stop.set()
        serving.join(10)
        session.close()
    assert BACKOFF_S == (0.2, 0.5)
    assert 1 <= len(pauses) <= 4, pauses  # pauses of 0.2, 0.4, 0.5, 0.5 s
    assert max(pauses) >= 0.35, pauses


def test_an_unanswered_local_agent_keeps_asking(silent_station):
    port, asked = silent_station
    command = Path(sys.executable).parent / "robot-agent"
    endpoint = f"tcp/127.0.0.1:{port}"
    agent = subprocess.Popen(
        [command, "run", "--connect", endpoint, "--id", "local-agent", "--parent-pid", str(os.getpid())],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        pauses = pauses_within(asked)
    finally:
        agent.terminate()
        agent.wait(10)
    assert LOCAL_BACKOFF_S[1] <= 0.05
    assert len(pauses) >= 8, pauses  # about twenty at 0.05 s; at least 8 on a loaded machine
    assert max(pauses) < 0.3, pauses  # never a remote agent's later pauses (0.4-0.5 s)
