"""The Zenoh configuration of both sides, built from the CLI's --listen / --connect / --zenoh-config options.

This module never imports zenoh: it returns plain data that the side's Zenoh adapter applies, so the mapping
from options to configuration lives in one place and is testable without a network.

- The base station is a peer that LISTENS on its endpoints (default ``tcp/127.0.0.1:7447``).
- An agent is a client that CONNECTS to the base station and retries forever (``connect/timeout_ms: -1``),
  so it may start first and survives a base-station restart.
- Multicast scouting and gossip are off on both sides: who talks to whom is explicit.

With ``--zenoh-config FILE`` the file is the whole configuration (TLS, authentication, access control, ...)
and only explicitly given endpoints are inserted into it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from protocol.errors import ProtocolError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
ENDPOINT_RE = re.compile(r"[a-z][a-z0-9+-]*/\S+")
ENDPOINT_ALLOWED = "<protocol>/<address>, e.g. tcp/127.0.0.1:7447 or tcp/[::1]:7447"
CONNECT_RETRY = {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}
_NO_SCOUTING = {"scouting/multicast/enabled": False, "scouting/gossip/enabled": False}


@dataclass(frozen=True)
class ZenohSettings:
    """A Zenoh configuration as data: optional JSON5 text to start from, then values to insert.

    Apply with ``Config.from_json5(base_json5)`` (or ``Config()`` when None), then for each entry of
    ``inserts`` ``config.insert_json5(path, json.dumps(value))`` (insert_json5 takes JSON text).
    """

    base_json5: str | None = None
    inserts: dict[str, Any] = field(default_factory=dict)


def check_endpoints(option: str, endpoints: list[str]) -> list[str]:
    """The endpoints if each looks like a Zenoh locator, else ProtocolError naming the option and value."""
    for endpoint in endpoints:
        if not isinstance(endpoint, str) or not ENDPOINT_RE.fullmatch(endpoint):
            raise ProtocolError(f"{option} must be {ENDPOINT_ALLOWED}, got {endpoint!r}")
    return list(endpoints)


def _read_config(path: Path) -> str:
    try:
        return Path(path).read_text()
    except OSError as exc:
        raise ProtocolError(f"cannot read Zenoh configuration {str(path)!r}: {exc.strerror}") from None


def basestation_settings(listen: list[str] | None = None, config_file: Path | None = None) -> ZenohSettings:
    """The base station's session: a listening peer (DEFAULT_ENDPOINT unless told otherwise)."""
    if config_file is not None:
        inserts = {"listen/endpoints": check_endpoints("--listen", listen)} if listen else {}
        return ZenohSettings(_read_config(config_file), inserts)
    endpoints = check_endpoints("--listen", listen or [DEFAULT_ENDPOINT])
    return ZenohSettings(None, {"mode": "peer", "listen/endpoints": endpoints, **_NO_SCOUTING})


def agent_settings(connect: list[str] | None = None, config_file: Path | None = None) -> ZenohSettings:
    """An agent's session: a client connecting to the base station, retrying for ever."""
    if config_file is not None:
        inserts = {"connect/endpoints": check_endpoints("--connect", connect)} if connect else {}
        return ZenohSettings(_read_config(config_file), inserts)
    endpoints = check_endpoints("--connect", connect or [DEFAULT_ENDPOINT])
    return ZenohSettings(
        None,
        {
            "mode": "client",
            "connect/endpoints": endpoints,
            "connect/timeout_ms": -1,
            "connect/exit_on_failure": False,
            "connect/retry": dict(CONNECT_RETRY),
            **_NO_SCOUTING,
        },
    )


def local_connect_endpoint(listen: str) -> str:
    """Where a process on the same machine connects to reach a listener: wildcard hosts become loopback.

    ProtocolError for port 0 (the port is only known after binding) or a malformed endpoint.
    """
    check_endpoints("--listen", [listen])
    proto, _, address = listen.partition("/")
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit() or int(port) == 0:
        raise ProtocolError(f"local agents need a listen endpoint with a fixed port, got {listen!r}")
    host = {"0.0.0.0": "127.0.0.1", "[::]": "[::1]", "": "127.0.0.1"}.get(host, host)
    return f"{proto}/{host}:{port}"
