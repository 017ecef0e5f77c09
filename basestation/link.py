"""The base station on the network: its Zenoh session, the agents' robot specs, and a run's dispatcher served
on the run's two queryables, the agents' liveliness and the event publishers.

The only module of the base station that imports zenoh. ``StationSession`` is the session of one
`basestation evolve` or `resume`: opened before local agents start, it asks agents about a robot
(``robot_answers``) before the run directory exists, then serves the run (``serve``: a StationLink).
``MonitorSession`` is a monitor's (`basestation dashboard`): it only subscribes.

Work callbacks decode, ask the Dispatcher and reply at once when there is work (queries are always
dropped, via ``with query``); a request with nothing to hand out yet is parked on one of PARK_THREADS
threads, where it waits up to PARK_S for work (Dispatcher's long poll), well inside the agents' get()
timeout. Events are published from the main loop with congestion
control "block", so no callback ever waits on the network.

Submissions are judged in their callback and, once accepted, answered later by the dispatcher's committer
thread after their group write (the query is kept until then): Zenoh runs the callbacks of one link one
after the other, so a callback that waited for the disk would hold up every agent behind that link. The
committer answers every agent, so an Ack to an agent whose link is congested is dropped rather than
waited for; that agent's get() times out and it submits again, and the second answer is "duplicate".
"""

from __future__ import annotations

import ipaddress
import json
import re
import socket
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Protocol

import zenoh

from basestation.flow_control import Dispatcher, Rejected
from protocol import (
    ANY_AGENT_ANNOUNCE,
    ANY_AGENT_TOKEN,
    ANY_RUN_EVENTS,
    EVENT_KINDS,
    Ack,
    Announce,
    Candidate,
    ErrorReport,
    Idle,
    ProtocolError,
    Result,
    RobotSpec,
    agent_id_from_token_key,
    check_id,
    decode,
    encode,
    event_key,
    result_key,
    robot_key,
    work_key,
)
from protocol.transport import ZenohSettings

PARK_THREADS = 64  # work requests waiting for work at once (more queue for a thread)
PARK_S = 1.0  # how long a work request waits for work, s (robot agents' get() timeout: 5 s)
ZENOH_TIMEOUT = "Timeout"  # the error reply Zenoh gives a get() for a queryable that did not answer in time


class LinkError(RuntimeError):
    """The Zenoh session could not be opened as configured (bad configuration, endpoint in use, ...)."""


class OpenError(LinkError):
    """Zenoh refused to open the session (a start-up error: nothing was created)."""


ENCRYPTED = ("tls", "quic")  # endpoint protocols whose links are encrypted and authenticate the server
_SOURCE_PATH = re.compile(r"\s*\bat /\S+?\.rs:\d+\.?")


def _plain(exc: Exception) -> str:
    """A Zenoh error's text without the library's Rust source paths (" at /root/.cargo/...rs:62")."""
    return _SOURCE_PATH.sub("", str(exc)).strip()


def zenoh_config(settings: ZenohSettings) -> zenoh.Config:
    """The zenoh.Config for settings; LinkError if the JSON5 or a value is refused."""
    try:
        config = zenoh.Config.from_json5(settings.base_json5) if settings.base_json5 else zenoh.Config()
        for path, value in settings.inserts.items():
            config.insert_json5(path, json.dumps(value))
    except zenoh.ZError as exc:
        raise LinkError(f"invalid Zenoh configuration: {_plain(exc)}") from None
    return config


def listen_endpoints(settings: ZenohSettings) -> list[str]:
    """The endpoints a session of these settings listens on (from --listen or the configuration file)."""
    endpoints = json.loads(zenoh_config(settings).get_json("listen/endpoints"))
    if isinstance(endpoints, dict):  # per-mode endpoints: the base station is a peer
        endpoints = endpoints.get("peer", [])
    return [str(e) for e in endpoints or []]


def check_listen(endpoints: list[str]) -> list[str]:
    """Check each endpoint before anything is created: a port in 1-65535 (0: any free one), a host that
    resolves, a port that is free on it. LinkError saying which endpoint and what is wrong. Returns those
    that other machines can reach without encryption (a non-loopback address, not tls or quic)."""
    exposed = []
    for endpoint in endpoints:
        proto, _, address = endpoint.partition("/")
        address = address.split("#", 1)[0].split("?", 1)[0]  # Zenoh's endpoint metadata and config
        host, sep, port_text = address.rpartition(":")
        if proto not in ("tcp", "tls", "udp", "quic"):
            continue  # other transports (unix sockets, serial, ...) are Zenoh's to check
        if not sep or not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
            raise LinkError(f"--listen {endpoint}: the port must be a number in 0-65535, got {port_text!r}")
        host, port = host.strip("[]"), int(port_text)
        kind = socket.SOCK_DGRAM if proto in ("udp", "quic") else socket.SOCK_STREAM
        try:
            addresses = socket.getaddrinfo(host, port, type=kind)
        except (socket.gaierror, UnicodeError) as exc:
            reason = exc.strerror if isinstance(exc, socket.gaierror) else str(exc)
            raise LinkError(f"--listen {endpoint}: cannot resolve host {host!r}: {reason}") from None
        for family, _, _, _, sockaddr in addresses:
            with socket.socket(family, kind) as probe:
                probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                try:
                    probe.bind(sockaddr)
                except OSError as exc:
                    raise LinkError(
                        f"--listen {endpoint}: cannot listen on {sockaddr[0]} port {port}: {exc.strerror}"
                    ) from None
        loopback = all(ipaddress.ip_address(a[4][0].split("%")[0]).is_loopback for a in addresses)
        if not loopback and proto not in ENCRYPTED:
            exposed.append(endpoint)
    return exposed


def _payload(query: zenoh.Query) -> bytes:
    return query.payload.to_bytes() if query.payload is not None else b""


def _asker(query: zenoh.Query) -> str:
    """The agent id that ends a work or result query's key (Rejected if it is no id, e.g. a wildcard)."""
    chunk = str(query.key_expr).rpartition("/")[2]
    try:
        return check_id("the agent id in the query's key", chunk)
    except ProtocolError as exc:
        raise Rejected(str(exc)) from None


RobotAnswer = tuple[str, RobotSpec | str]  # (who answered, their spec or why it is not one)


class StationSession:
    """The base station's Zenoh session (LinkError if it cannot be opened), which also notes the agents'
    announcements from then on; close() when done."""

    def __init__(self, settings: ZenohSettings) -> None:
        try:
            self.session = zenoh.open(zenoh_config(settings))
        except zenoh.ZError as exc:
            raise OpenError(f"cannot open the Zenoh session: {_plain(exc)}") from None
        self._announced: dict[str, Announce] = {}
        self._lock = threading.Lock()
        try:
            self._announces = self.session.declare_subscriber(ANY_AGENT_ANNOUNCE, self._on_announce)
        except zenoh.ZError as exc:
            self.session.close()
            raise LinkError(f"cannot subscribe to the agents' announcements: {_plain(exc)}") from None

    def _on_announce(self, sample: zenoh.Sample) -> None:
        try:
            announce = decode(sample.payload.to_bytes(), Announce)
        except ProtocolError:  # not ours to judge here: the dispatcher rejects what agents send it
            return
        assert isinstance(announce, Announce)
        with self._lock:
            self._announced[announce.agent_id] = announce

    def announced(self) -> dict[str, Announce]:
        """The Announce of every agent that announced itself since the session opened, by agent id."""
        with self._lock:
            return dict(self._announced)

    def robot_answers(self, robot: str, timeout_s: float) -> list[RobotAnswer]:
        """The agents' answers to a get() on robot_key(robot) within timeout_s, in arrival order: each
        replier's id with its RobotSpec, or the reason its reply is none (an error reply, a bad message).
        Every agent's reply counts (no consolidation: Zenoh would keep only one reply per key), so that
        agents that disagree are seen. LinkError if the get() itself fails."""
        answers: list[RobotAnswer] = []
        try:
            replies = list(
                self.session.get(
                    robot_key(robot), timeout=timeout_s, consolidation=zenoh.ConsolidationMode.NONE
                )
            )
        except zenoh.ZError as exc:
            raise LinkError(f"cannot ask agents for robot {robot!r}: {_plain(exc)}") from None
        for reply in replies:
            replier = reply.replier_id
            who = f"the agent of session {replier.zid}" if replier is not None else "an agent"
            if reply.ok is None:
                reason = reply.err.payload.to_bytes()[:200].decode(errors="replace")
                if reason != ZENOH_TIMEOUT:  # an agent still building its robot: it answers next round
                    answers.append((who, f"error reply: {reason}"))
                continue
            try:
                spec = decode(reply.ok.payload.to_bytes(), RobotSpec)
            except ProtocolError as exc:
                answers.append((who, str(exc)))
                continue
            assert isinstance(spec, RobotSpec)
            answers.append((who, spec))
        return answers

    def serve(self, dispatcher: Dispatcher) -> StationLink:
        """The dispatcher on its run's keys (LinkError if they cannot be declared)."""
        return StationLink(dispatcher, self.session)

    def close(self) -> None:
        self._announces.undeclare()
        self.session.close()


class StationLink:
    """Serves one Dispatcher on its run's keys of an open session; close() when done (the session stays)."""

    def __init__(self, dispatcher: Dispatcher, session: zenoh.Session) -> None:
        self.dispatcher, self.session = dispatcher, session
        run_id = dispatcher.run_id
        self._work_key, self._result_key = work_key(run_id), result_key(run_id)
        self._event_keys = {kind: event_key(run_id, kind) for kind in EVENT_KINDS}
        self._parked = ThreadPoolExecutor(PARK_THREADS, thread_name_prefix="park")
        try:
            self._declared = [  # results before work: an agent that can be given work can hand its result in
                self.session.declare_queryable(self._result_key, self._on_result),
                self.session.declare_queryable(self._work_key, self._on_work),
                self.session.liveliness().declare_subscriber(ANY_AGENT_TOKEN, self._on_token, history=True),
            ]
            self._publishers = {
                kind: self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
                for kind, key in self._event_keys.items()
            }
        except zenoh.ZError as exc:
            self._parked.shutdown()
            raise LinkError(f"cannot declare the base station's keys: {_plain(exc)}") from None

    def _on_work(self, query: zenoh.Query) -> None:
        reply = self._work_reply(query, 0.0)
        if isinstance(reply, Idle) and not reply.done:  # no work yet: wait for some on a thread
            try:
                self._parked.submit(self._answer_parked, query, time.monotonic())
                return
            except RuntimeError:  # the link is closing: its pool takes nothing more, so answer Idle now
                pass
        self._finish_work(query, reply)

    def _answer_parked(self, query: zenoh.Query, since: float) -> None:
        self._finish_work(query, self._work_reply(query, PARK_S - (time.monotonic() - since)))

    def _finish_work(self, query: zenoh.Query, reply: Candidate | Idle | None) -> None:
        """Send the reply on the asker's work key (None: an error reply went already, or nothing can be
        said) and finalise."""
        with query:
            if reply is not None:
                query.reply(work_key(self.dispatcher.run_id, _asker(query)), encode(reply))

    def _work_reply(self, query: zenoh.Query, wait_s: float) -> Candidate | Idle | None:
        """The dispatcher's reply to a work query, or None once an error reply is sent or a failure logged."""
        try:
            return self.dispatcher.handle_work(_payload(query), wait_s, _asker(query))
        except Rejected as exc:
            query.reply_err(str(exc).encode())
        except Exception as exc:  # a callback must never raise into Zenoh: log and carry on
            self.dispatcher.note(f"work query failed: {type(exc).__name__}: {exc}")
        return None

    def _on_result(self, query: zenoh.Query) -> None:
        try:
            asker = _asker(query)
        except Rejected as exc:
            with query:
                query.reply_err(str(exc).encode())
            return
        try:
            self.dispatcher.submit(
                _payload(query), lambda answer: self._answer_result(query, answer, asker), asker
            )
        except Exception as exc:  # a callback must never raise into Zenoh: log, and the agent submits again
            query.drop()
            self.dispatcher.note(f"result query failed: {type(exc).__name__}: {exc}")

    def _answer_result(self, query: zenoh.Query, answer: Ack | Rejected, asker: str) -> None:
        """Reply to a submission with its Ack on the asker's result key, or an error reply for Rejected,
        and finalise the query."""
        with query:
            if isinstance(answer, Rejected):
                query.reply_err(str(answer).encode())
            else:  # dropped, not waited for, if the agent's link is congested: it submits again (duplicate)
                key = result_key(self.dispatcher.run_id, asker)
                query.reply(key, encode(answer), congestion_control=zenoh.CongestionControl.DROP)

    def _on_token(self, sample: zenoh.Sample) -> None:
        try:
            agent_id = agent_id_from_token_key(str(sample.key_expr))
        except ProtocolError as exc:
            self.dispatcher.note(f"ignored liveliness token: {exc}")
            return
        if sample.kind == zenoh.SampleKind.PUT:
            self.dispatcher.agent_up(agent_id)
        else:
            self.dispatcher.agent_down(agent_id)

    def publish(self, kind: str, message: object, agent_id: str | None = None) -> None:
        """Put a dispatched Candidate ("candidate"), recorded Result ("result") or recorded ErrorReport
        ("error") on its event key; a Candidate's put carries the id of the agent it was leased to as its
        attachment (PROTOCOL.md)."""
        attachment = None if agent_id is None else agent_id.encode()
        self._publishers[kind].put(encode(message), attachment=attachment)

    def close(self) -> None:
        """Undeclare everything (an open session with callbacks hangs the exit; the session's owner closes
        it)."""
        for publisher in self._publishers.values():
            publisher.undeclare()
        self.dispatcher.stop_waiting()
        for entity in self._declared:
            entity.undeclare()
        self._parked.shutdown(wait=True)  # answer the parked work requests (Idle, or done)
        self.dispatcher.close()  # write and answer the submissions already taken


class Watcher(Protocol):
    """What a MonitorSession tells (from Zenoh's threads: return quickly)."""

    def candidate(self, candidate: Candidate, agent_id: str | None) -> None: ...
    def result(self, result: Result) -> None: ...
    def error(self, report: ErrorReport) -> None: ...
    def agent_up(self, agent_id: str) -> None: ...
    def agent_down(self, agent_id: str) -> None: ...
    def announce(self, announce: Announce) -> None: ...


MONITORED_EVENTS = {"candidate": Candidate, "result": Result, "error": ErrorReport}


class MonitorSession:
    """A monitor (PROTOCOL.md, Roles): subscribes to every run's event keys, the agents' liveliness tokens
    (with history: the agents already up) and their announcements, and tells a Watcher; it publishes and
    queries nothing, so under deploy/zenoh/basestation-acl.json5 the monitor's rights are enough. Every
    payload is decoded and checked first; what does not decode is counted (``dropped``) and dropped. Of
    the event kinds, "candidate" (its attachment: the agent it was leased to), "result" and "error"
    (accepted ErrorReports, where a base station publishes them) are told; others are ignored.
    LinkError if the session cannot be opened; close() when done."""

    def __init__(self, settings: ZenohSettings, watcher: Watcher) -> None:
        self.watcher = watcher
        self.dropped = 0
        try:
            self.session = zenoh.open(zenoh_config(settings))
        except zenoh.ZError as exc:
            raise LinkError(f"cannot open the Zenoh session: {exc}") from None
        try:
            self._declared = [
                self.session.declare_subscriber(ANY_AGENT_ANNOUNCE, self._on_announce),
                self.session.liveliness().declare_subscriber(ANY_AGENT_TOKEN, self._on_token, history=True),
                self.session.declare_subscriber(ANY_RUN_EVENTS, self._on_event),
            ]
        except zenoh.ZError as exc:
            self.session.close()
            raise LinkError(f"cannot subscribe to the runs' events: {exc}") from None

    def _on_event(self, sample: zenoh.Sample) -> None:
        expected = MONITORED_EVENTS.get(str(sample.key_expr).rsplit("/", 1)[-1])
        if expected is None:
            return
        try:
            message = decode(sample.payload.to_bytes(), expected)
            holder = sample.attachment
            if holder is not None:
                holder = check_id("agent_id", holder.to_bytes().decode(errors="replace"))
        except ProtocolError:
            self.dropped += 1
            return
        if isinstance(message, Candidate):
            self.watcher.candidate(message, holder)
        elif isinstance(message, Result):
            self.watcher.result(message)
        elif isinstance(message, ErrorReport):
            self.watcher.error(message)

    def _on_token(self, sample: zenoh.Sample) -> None:
        try:
            agent_id = agent_id_from_token_key(str(sample.key_expr))
        except ProtocolError:
            self.dropped += 1
            return
        if sample.kind == zenoh.SampleKind.PUT:
            self.watcher.agent_up(agent_id)
        else:
            self.watcher.agent_down(agent_id)

    def _on_announce(self, sample: zenoh.Sample) -> None:
        try:
            announce = decode(sample.payload.to_bytes(), Announce)
        except ProtocolError:
            self.dropped += 1
            return
        assert isinstance(announce, Announce)
        self.watcher.announce(announce)

    def close(self) -> None:
        for entity in self._declared:
            entity.undeclare()
        self.session.close()
