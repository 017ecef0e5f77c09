"""Key expressions: one place, valid Zenoh keys for every valid id, parsed back exactly, bad ids refused."""

from __future__ import annotations

import subprocess
import sys

import pytest
import zenoh
from hypothesis import given
from hypothesis import strategies as st

from protocol import (
    ANY_AGENT_ANNOUNCE,
    ANY_AGENT_TOKEN,
    ANY_RUN_EVENTS,
    EVENT_KINDS,
    ProtocolError,
    agent_id_from_run_key,
    agent_id_from_token_key,
    agent_token_key,
    announce_key,
    any_run_work,
    check_id,
    event_key,
    result_key,
    run_id_from_key,
    work_key,
)

ids = st.from_regex(r"[A-Za-z0-9_.-]{1,64}", fullmatch=True)


def intersects(pattern: str, key: str) -> bool:
    return zenoh.KeyExpr(pattern).intersects(zenoh.KeyExpr(key))


def test_layout() -> None:
    assert work_key("r1", "a1") == "gaitevo/runs/r1/work/a1"
    assert result_key("r1", "a1") == "gaitevo/runs/r1/result/a1"
    assert work_key("r1") == "gaitevo/runs/r1/work/*"  # the base station's queryables, for every agent
    assert result_key("r1") == "gaitevo/runs/r1/result/*"
    assert event_key("r1", "candidate") == "gaitevo/runs/r1/events/candidate"
    assert event_key("r1", "result") == "gaitevo/runs/r1/events/result"
    assert agent_token_key("a1") == "gaitevo/agents/a1"
    assert announce_key("a1") == "gaitevo/agents/a1/announce"
    assert any_run_work("a1") == "gaitevo/runs/*/work/a1"


@given(run_id=ids, agent_id=ids)
def test_keys_are_valid_zenoh_keys_and_parse_back(run_id: str, agent_id: str) -> None:
    asked = [work_key(run_id, agent_id), result_key(run_id, agent_id)]
    run_keys = asked + [event_key(run_id, kind) for kind in EVENT_KINDS]
    for key in run_keys:
        assert str(zenoh.KeyExpr(key)) == key
        assert run_id_from_key(key) == run_id
        assert run_id_from_key(zenoh.KeyExpr(key)) == run_id
    assert [agent_id_from_run_key(key) for key in asked] == [agent_id, agent_id]
    assert intersects(any_run_work(agent_id), work_key(run_id, agent_id))
    assert intersects(work_key(run_id), work_key(run_id, agent_id))
    assert all(intersects(ANY_RUN_EVENTS, event_key(run_id, kind)) for kind in EVENT_KINDS)
    token, announce = agent_token_key(agent_id), announce_key(agent_id)
    assert agent_id_from_token_key(token) == agent_id
    assert intersects(ANY_AGENT_TOKEN, token) and not intersects(ANY_AGENT_TOKEN, announce)
    assert intersects(ANY_AGENT_ANNOUNCE, announce)
    for pattern in (
        any_run_work(agent_id),
        ANY_RUN_EVENTS,
    ):  # agents and runs never collide, whatever the ids
        assert not intersects(pattern, token) and not intersects(pattern, announce)


@pytest.mark.parametrize("bad", ["", "a/b", "*", "**", "a$b", "a?b", "a#b", "@a", "x" * 65, "é", None, 3])
def test_bad_ids_are_refused(bad: object) -> None:
    for make, what in ((work_key, "run_id"), (result_key, "run_id"), (agent_token_key, "agent_id")):
        with pytest.raises(
            ProtocolError, match=f"{what} must be 1-64 characters from A-Z a-z 0-9 _ . -, got"
        ):
            make(bad)  # type: ignore[arg-type]
    with pytest.raises(ProtocolError, match="name must be 1-64"):
        check_id("name", bad)


def test_bad_event_kind_is_refused() -> None:
    with pytest.raises(
        ProtocolError, match="event kind must be one of candidate, result, error, got 'dispatch'"
    ):
        event_key("r1", "dispatch")


@pytest.mark.parametrize(
    "key",
    [
        "gaitevo/runs/r1",
        "gaitevo/runs/r1/work",
        "gaitevo/runs/r1/work/x/y",
        "gaitevo/runs/*/work/a",
        "gaitevo/runs/r1/events/other",
        "gaitevo/r1/work",
        "other/runs/r1/work",
        "gaitevo/agents/a1",
    ],
)
def test_run_id_from_key_refuses_other_keys(key: str) -> None:
    with pytest.raises(ProtocolError, match="not a gaitevo run key"):
        run_id_from_key(key)


@pytest.mark.parametrize("key", ["gaitevo/agents/a1/announce", "gaitevo/agents/*", "gaitevo/runs/r1/work"])
def test_agent_id_from_token_key_refuses_other_keys(key: str) -> None:
    with pytest.raises(ProtocolError, match="not a gaitevo agent token key"):
        agent_id_from_token_key(key)


def test_protocol_imports_no_zenoh_and_no_other_package() -> None:
    code = "import sys, protocol; print(sorted(m for m in sys.modules if m.split('.')[0] in "
    code += "{'zenoh', 'sim_field', 'robot_agent', 'basestation'}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
