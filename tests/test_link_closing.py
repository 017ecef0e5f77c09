"""The link on a real loopback Zenoh session: a long-polled work request, and queries that arrive while the
link is closing get an answer (Idle, or an error reply to submit again) instead of an exception in Zenoh."""

import socket
import time

import pytest
import zenoh
from test_flow_control import RUN, pending, request, result

from basestation.flow_control import Dispatcher
from basestation.link import PARK_S, StationSession
from protocol import Candidate, Idle, decode, result_key, work_key
from protocol.transport import agent_settings, basestation_settings
from robot_agent.agent import zenoh_config


@pytest.fixture
def link_and_client():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    dispatcher = Dispatcher(RUN, print)
    station = StationSession(basestation_settings([f"tcp/127.0.0.1:{port}"]))
    link = station.serve(dispatcher)
    client = zenoh.open(zenoh_config(agent_settings([f"tcp/127.0.0.1:{port}"])))
    time.sleep(0.3)
    yield dispatcher, link, client
    client.close()
    link.close()
    station.close()


def ask(client, key: str, payload: bytes) -> tuple[zenoh.Reply, float]:
    start = time.monotonic()
    replies = list(client.get(key, payload=payload, timeout=5.0))
    return replies[0], time.monotonic() - start


def test_a_parked_work_request_is_answered_when_work_is_added(link_and_client):
    dispatcher, _, client = link_and_client
    dispatcher.agent_up("a")
    start = time.monotonic()
    replies = client.get(work_key(RUN, "a"), payload=request("a"), timeout=5.0)
    time.sleep(0.3)
    dispatcher.add([pending(0)])
    reply = next(iter(replies))
    assert isinstance(decode(reply.ok.payload.to_bytes(), (Candidate, Idle)), Candidate)
    assert 0.3 <= time.monotonic() - start < PARK_S


def test_queries_arriving_while_the_link_closes_are_answered(link_and_client):
    dispatcher, link, client = link_and_client
    for agent in ("a", "b"):
        dispatcher.agent_up(agent)
    dispatcher.add([pending(0)])
    leased = dispatcher.handle_work(request("a"))
    link._parked.shutdown()  # as close() leaves them, with the queryables still declared
    dispatcher.close()
    reply, took = ask(client, work_key(RUN, "b"), request("b"))
    assert isinstance(decode(reply.ok.payload.to_bytes(), (Candidate, Idle)), Idle) and took < PARK_S
    reply, _ = ask(client, result_key(RUN, "a"), result(leased, "a"))
    assert reply.err is not None and b"shutting down" in reply.err.payload.to_bytes()
