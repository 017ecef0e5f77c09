"""Every Zenoh key expression of the system, in one place (see PROTOCOL.md for who declares what).

Runs and agents live in separate subtrees, so that no run id can ever collide with an agent key:

    gaitevo/runs/{run_id}/work/{agent_id}   base-station queryable: WorkRequest -> Candidate | Idle
    gaitevo/runs/{run_id}/result/{agent_id} base-station queryable: Result | ErrorReport -> Ack
    gaitevo/runs/{run_id}/events/{kind}     base-station puts: each dispatched Candidate, each accepted Result
    gaitevo/agents/{agent_id}               the agent's liveliness token
    gaitevo/agents/{agent_id}/announce      the agent's Announce put (for monitors)
    gaitevo/robots/{robot}                  agents' queryable: (no payload) -> RobotSpec of a robot they walk

The asking agent's id ends its work and result keys, so that access control can bind each agent's
credentials to its own keys (deploy/zenoh/basestation-acl.json5): the base station refuses a request whose
payload names another agent than its key. Identifiers become key chunks, hence the pattern: no '/', '*',
'$', '?', '#', '@' and nothing empty.
Functions here take plain strings and never import zenoh; pass str(key_expr) from a zenoh reply.
"""

from __future__ import annotations

import re
from reprlib import repr as show

from protocol.errors import ProtocolError

PREFIX = "gaitevo"
ID_PATTERN = r"[A-Za-z0-9_.-]{1,64}"
ID_RE = re.compile(ID_PATTERN)
ID_ALLOWED = "1-64 characters from A-Z a-z 0-9 _ . -"
EVENT_KINDS = ("candidate", "result", "error")

ANY_RUN_EVENTS = f"{PREFIX}/runs/*/events/*"
ANY_AGENT_TOKEN = f"{PREFIX}/agents/*"
ANY_AGENT_ANNOUNCE = f"{PREFIX}/agents/*/announce"
ANY_ROBOT = f"{PREFIX}/robots/*"

_RUN_KEY_RE = re.compile(
    rf"{PREFIX}/runs/({ID_PATTERN})/(?:(?:work|result)/({ID_PATTERN})|events/(?:{'|'.join(EVENT_KINDS)}))"
)
_AGENT_TOKEN_RE = re.compile(rf"{PREFIX}/agents/({ID_PATTERN})")
_ROBOT_KEY_RE = re.compile(rf"{PREFIX}/robots/({ID_PATTERN})")


def check_id(what: str, value: object) -> str:
    """Return value if it is a valid identifier (it will become a key chunk), else raise ProtocolError."""
    if not isinstance(value, str) or not ID_RE.fullmatch(value):
        raise ProtocolError(f"{what} must be {ID_ALLOWED}, got {show(value)}")
    return value


def work_key(run_id: str, agent_id: str = "*") -> str:
    """Where an agent get()s work for one run ("*": the base station's queryable for every agent)."""
    return f"{PREFIX}/runs/{check_id('run_id', run_id)}/work/{_agent_chunk(agent_id)}"


def result_key(run_id: str, agent_id: str = "*") -> str:
    """Where an agent get()s with a Result or ErrorReport for one run ("*": the base station's queryable)."""
    return f"{PREFIX}/runs/{check_id('run_id', run_id)}/result/{_agent_chunk(agent_id)}"


def any_run_work(agent_id: str) -> str:
    """An agent's discovery key: its work key in every run (the reply's key names the live run)."""
    return f"{PREFIX}/runs/*/work/{check_id('agent_id', agent_id)}"


def _agent_chunk(agent_id: str) -> str:
    return "*" if agent_id == "*" else check_id("agent_id", agent_id)


def event_key(run_id: str, kind: str) -> str:
    """Where the base station puts every dispatched Candidate ("candidate"), recorded Result ("result") or
    recorded ErrorReport ("error")."""
    if kind not in EVENT_KINDS:
        raise ProtocolError(f"event kind must be one of {', '.join(EVENT_KINDS)}, got {show(kind)}")
    return f"{PREFIX}/runs/{check_id('run_id', run_id)}/events/{kind}"


def agent_token_key(agent_id: str) -> str:
    """The key of an agent's liveliness token."""
    return f"{PREFIX}/agents/{check_id('agent_id', agent_id)}"


def announce_key(agent_id: str) -> str:
    """Where an agent puts its Announce when it starts."""
    return f"{agent_token_key(agent_id)}/announce"


def run_id_from_key(key: object) -> str:
    """The run id in one of the run's concrete keys (work, result, events/...), e.g. a work reply's key."""
    return _run_key(key).group(1)


def agent_id_from_run_key(key: object) -> str:
    """The agent id that ends a concrete work or result key (what a base-station query was asked on)."""
    agent = _run_key(key).group(2)
    if agent is None:
        raise ProtocolError(f"not a work or result key: {show(str(key))}")
    return agent


def _run_key(key: object) -> re.Match[str]:
    match = _RUN_KEY_RE.fullmatch(str(key))
    if not match:
        raise ProtocolError(
            f"not a gaitevo run key: {show(str(key))}; expected {PREFIX}/runs/<run_id>/work/<agent_id> etc."
        )
    return match


def agent_id_from_token_key(key: object) -> str:
    """The agent id in a liveliness token's key."""
    match = _AGENT_TOKEN_RE.fullmatch(str(key))
    if not match:
        raise ProtocolError(
            f"not a gaitevo agent token key: {show(str(key))}; expected {PREFIX}/agents/<agent_id>"
        )
    return match.group(1)


def robot_key(robot: str) -> str:
    """Where a base station get()s the RobotSpec of a robot from the agents that walk it."""
    return f"{PREFIX}/robots/{check_id('robot', robot)}"


def robot_from_key(key: object) -> str:
    """The robot name in a robot key (what an agent's queryable on ANY_ROBOT was asked about)."""
    match = _ROBOT_KEY_RE.fullmatch(str(key))
    if not match:
        raise ProtocolError(f"not a gaitevo robot key: {show(str(key))}; expected {PREFIX}/robots/<robot>")
    return match.group(1)
