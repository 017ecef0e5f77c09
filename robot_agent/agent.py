"""The Zenoh robot agent: pulls candidate gaits from a base station, has them evaluated, returns the outcome.

The only module of robot_agent that imports zenoh, and only the network: what a candidate becomes is
robot_agent.evaluation's ``evaluate`` with the agent's Evaluator (the simulator's, robot_agent.simulation,
or a user's for a real robot). The life cycle is PROTOCOL.md's: a client session that connects with retry,
a liveliness token, a queryable that describes the robots it walks (RobotSpec on gaitevo/robots/{robot}),
an Announce, then ask for work -> evaluate -> submit, for ever (a thread submits each outcome while the
agent walks the next one). What cannot be run is answered with an ErrorReport, never by crashing. A
missing or restarting base station (no reply, error replies) means: back off, ask again. SIGTERM (or the
parent's death, with parent_pid) lets the current trial finish and submit, or abandons it while pacing,
then undeclares the token and closes the session.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import socket
import threading
import time
from collections.abc import Callable
from importlib.metadata import PackageNotFoundError, version

import zenoh

from protocol import (
    ANY_ROBOT,
    Ack,
    Announce,
    Candidate,
    ErrorReport,
    Idle,
    ProtocolError,
    Result,
    WorkRequest,
    agent_token_key,
    announce_key,
    any_run_work,
    check_id,
    decode,
    encode,
    result_key,
    robot_from_key,
    run_id_from_key,
)
from protocol.transport import ZenohSettings
from robot_agent.evaluation import Evaluator, Refused, evaluate

GET_TIMEOUT_S = 5.0
# First and longest pause when no base station answers: a robot asks again within half a second of its base
# station coming (back) up; an unanswered get is one small message, so even fifty agents asking twice a
# second while it is down cost a router nothing.
BACKOFF_S = (0.2, 0.5)
# The same for a local agent, started by its base station on this machine (--parent-pid): the base station
# serves its run within seconds (once it has the robot's spec and the run directory), and every pause that
# outlasts that wait is both cores' time lost at the run's start; an unanswered get on loopback costs ~1 ms.
LOCAL_BACKOFF_S = (0.02, 0.05)
SUBMIT_GRACE_S = 60.0  # keep trying to submit this long after the lease ends
MAX_IDLE_S = 2.0  # never sleep longer than this on an Idle's advice (a base station's is at most 1 s)
OUTBOX = 1  # outcomes waiting for the submitter beside the one it sends: then walking waits

log = logging.getLogger("robot_agent")


class AgentError(RuntimeError):
    """The agent cannot start: a bad Zenoh configuration, or a session that cannot be opened."""


def default_agent_id() -> str:
    """hostname-pid, with characters outside the id pattern replaced by '-' (at most 64)."""
    raw = f"{socket.gethostname()}-{os.getpid()}"
    return "".join(c if c.isascii() and (c.isalnum() or c in "_.-") else "-" for c in raw)[-64:]


def _software_version() -> str:
    try:
        return version("gaitevo")
    except PackageNotFoundError:
        return "unknown"


def zenoh_config(settings: ZenohSettings) -> zenoh.Config:
    """The zenoh.Config for settings (insert_json5 takes JSON text); AgentError if Zenoh refuses it."""
    try:
        config = zenoh.Config.from_json5(settings.base_json5) if settings.base_json5 else zenoh.Config()
        for path, value in settings.inserts.items():
            config.insert_json5(path, json.dumps(value))
    except zenoh.ZError as exc:
        raise AgentError(f"invalid Zenoh configuration: {exc}") from None
    return config


class Agent:
    """Serves an Evaluator's trials on an open session until ``stop`` is set; ``pace`` > 0 stretches each
    trial to at least duration_s / pace seconds of wall time; ``backoff_s``: the first and longest pause
    after a get that no base station answered (BACKOFF_S, or LOCAL_BACKOFF_S for a local agent)."""

    def __init__(
        self,
        session: zenoh.Session,
        agent_id: str,
        stop: threading.Event,
        evaluator: Evaluator,
        *,
        pace: float = 0.0,
        backoff_s: tuple[float, float] = BACKOFF_S,
    ) -> None:
        self.session, self.agent_id = session, check_id("agent id", agent_id)
        self.stop, self.pace, self.evaluator = stop, pace, evaluator
        self.announce = Announce(
            agent_id=agent_id,
            gait_kinds=evaluator.gait_kinds(),
            robots=evaluator.robots(),
            host=socket.gethostname()[:128],
            pid=os.getpid(),
            software_version=_software_version(),
        )
        self._backoff_s = backoff_s
        self._backoff = backoff_s[0]
        self._outbox: queue.Queue[tuple[str, Result | ErrorReport, float] | None] = queue.Queue(OUTBOX)
        self._holding: dict[str, None] = {}  # candidates whose outcomes are being submitted, in order
        self._holding_lock = threading.Lock()

    def serve(self) -> None:
        """Announce, then ask for work, walk and submit until stopped.

        Outcomes are submitted by a thread of their own while the agent asks for and walks the next
        candidate (its work requests name them as ``holding``), so the base station's write of a result
        to disk is not in the way of the next walk.
        """
        self.session.put(
            announce_key(self.agent_id),
            encode(self.announce),
            congestion_control=zenoh.CongestionControl.BLOCK,
        )
        submitter = threading.Thread(target=self._submit_outbox, name="submitter")
        submitter.start()
        try:
            self._serve()
        finally:
            self._outbox.put(None)
            submitter.join()

    def _serve(self) -> None:
        """Ask every live run (the agent's work key in each: a run it knew may have been an impostor's
        that answers only Idle), walk the Candidate that comes back, submit it to its run."""
        while not self.stop.is_set():
            reply = self._get_work(any_run_work(self.agent_id))
            if reply is None:
                self._pause()
                continue
            run_id, message = reply
            if isinstance(message, ProtocolError):
                self._send(run_id, self._error(run_id, None, "bad_message", str(message)), GET_TIMEOUT_S)
                self._pause()
                continue
            self._backoff = self._backoff_s[0]
            if isinstance(message, Idle):  # done or not: ask every run again after a while
                self.stop.wait(min(message.retry_after_s, MAX_IDLE_S))
                continue
            assert isinstance(message, Candidate)
            log.info("walking %s attempt %d", message.candidate_id, message.attempt)
            outcome = self._walk(run_id, message)
            if outcome is not None:
                self._send(run_id, outcome, message.lease_s)

    def _get_work(self, key: str) -> tuple[str, Candidate | Idle | ProtocolError] | None:
        """The best work reply to a get() on key: the first Candidate, else the first Idle once every
        replier has answered (so a stray queryable's Idle cannot hide the base station's work), else the
        first unreadable reply's error; with the run id of its key. None if nothing usable came back."""
        fallback: tuple[str, Idle | ProtocolError] | None = None
        try:
            replies = self.session.get(  # no consolidation: an impostor's Idle on the run's own key must not
                key,  # replace the base station's Candidate (Zenoh keeps one reply per key by default)
                payload=self._work_request(),
                timeout=GET_TIMEOUT_S,
                consolidation=zenoh.ConsolidationMode.NONE,
            )
            for reply in replies:
                if reply.ok is None:
                    log.warning("error reply on %s: %s", key, _text(reply.err.payload.to_bytes()))
                    continue
                try:
                    run_id = run_id_from_key(reply.ok.key_expr)
                except ProtocolError as exc:
                    log.warning("work reply on a foreign key: %s", exc)
                    continue
                try:
                    message = decode(reply.ok.payload.to_bytes(), (Candidate, Idle))
                except ProtocolError as exc:
                    log.warning("unreadable work reply on %s: %s", reply.ok.key_expr, exc)
                    message = exc
                if isinstance(message, Candidate):
                    return run_id, message
                if fallback is None or (isinstance(fallback[1], ProtocolError) and isinstance(message, Idle)):
                    fallback = (run_id, message)
        except zenoh.ZError as exc:
            log.warning("get on %s failed: %s", key, exc)
        return fallback

    def _work_request(self) -> bytes:
        """The WorkRequest naming the outcomes still being submitted."""
        with self._holding_lock:
            holding = tuple(self._holding)
        return encode(WorkRequest(agent_id=self.agent_id, announce=self.announce, holding=holding))

    def _send(self, run_id: str, outcome: Result | ErrorReport, lease_s: float) -> None:
        """Hand an outcome to the submitter (waiting while OUTBOX others wait for it)."""
        if outcome.candidate_id is not None:
            with self._holding_lock:
                self._holding[outcome.candidate_id] = None
        self._outbox.put((run_id, outcome, lease_s))

    def _submit_outbox(self) -> None:
        """The submitter thread: submit outcomes in the order they were walked, until the None at the end."""
        while (item := self._outbox.get()) is not None:
            run_id, outcome, lease_s = item
            try:
                self._submit(run_id, outcome, lease_s)
            finally:
                with self._holding_lock:
                    self._holding.pop(outcome.candidate_id, None)

    # ----- one candidate

    def _error(self, run_id: str, candidate_id: str | None, code: str, message: str) -> ErrorReport:
        return ErrorReport(
            run_id=run_id,
            candidate_id=candidate_id,
            agent_id=self.agent_id,
            code=code,
            message=message[:1000],
        )

    def _walk(self, run_id: str, candidate: Candidate) -> Result | ErrorReport | None:
        """The candidate's outcome (robot_agent.evaluation.evaluate); None if stopped while pacing."""
        if candidate.run_id != run_id:
            return self._error(
                run_id, candidate.candidate_id, "bad_message", f"candidate is for run {candidate.run_id!r}"
            )
        started = time.monotonic()
        outcome = evaluate(self.evaluator, candidate, self.agent_id)
        if isinstance(outcome, Result):
            if self.pace > 0 and self.stop.wait(
                max(0.0, outcome.duration_s / self.pace - (time.monotonic() - started))
            ):
                log.info("stopped while pacing %s; abandoning it", candidate.candidate_id)
                return None
            fell = " (fell)" if outcome.fell else ""
            log.info(
                "%s attempt %d: %.1f cm/s%s",
                outcome.candidate_id,
                outcome.attempt,
                100 * outcome.speed_m_s,
                fell,
            )
        return outcome

    def describe(self, query: zenoh.Query) -> None:
        """Answer a get() on a robot key with the RobotSpec of a robot this agent walks (else nothing)."""
        with query:
            try:
                name = robot_from_key(query.key_expr)
                if name in self.evaluator.robots():
                    query.reply(str(query.key_expr), encode(self.evaluator.describe(name)))
            except Refused as exc:  # a robot it knows by name but cannot walk (a broken or ambiguous profile)
                log.warning("cannot describe robot for %s: %s", query.key_expr, exc.message)
                query.reply_err(exc.message[:1000].encode())
            except ProtocolError as exc:
                log.warning("cannot describe robot for %s: %s", query.key_expr, exc)
            except Exception:  # a callback must never raise into Zenoh
                log.exception("describing a robot for %s failed", query.key_expr)

    def _submit(self, run_id: str, outcome: Result | ErrorReport, lease_s: float) -> None:
        """Send the outcome until an Ack arrives, backing off, while the lease (plus a grace) lasts."""
        payload, key = encode(outcome), result_key(run_id, self.agent_id)
        deadline = time.monotonic() + lease_s + SUBMIT_GRACE_S
        delay = BACKOFF_S[0]
        while True:
            reply = self._get(key, payload)
            if reply is not None:
                try:
                    ack = decode(reply[1], Ack)
                except ProtocolError as exc:
                    log.warning("unreadable ack for %s: %s", outcome.candidate_id, exc)
                    return
                assert isinstance(ack, Ack)
                if ack.status in ("accepted", "duplicate"):
                    log.info("%s: %s%s", _what(outcome), ack.status, f" ({ack.reason})" if ack.reason else "")
                else:
                    log.warning("%s of %s: %s", ack.status, outcome.candidate_id, ack.reason)
                return
            if self.stop.is_set() or time.monotonic() + delay > deadline:
                log.warning("giving up submitting %s; its lease will expire", outcome.candidate_id)
                return
            self.stop.wait(delay)
            delay = min(2 * delay, 4.0)

    # ----- the network

    def _get(self, key: str, payload: bytes) -> tuple[str, bytes] | None:
        """The first ok reply (key, payload) of a get(), or None after a timeout or only error replies."""
        try:
            for reply in self.session.get(key, payload=payload, timeout=GET_TIMEOUT_S):
                if reply.ok is not None:
                    return str(reply.ok.key_expr), reply.ok.payload.to_bytes()
                log.warning("error reply on %s: %s", key, _text(reply.err.payload.to_bytes()))
        except zenoh.ZError as exc:
            log.warning("get on %s failed: %s", key, exc)
        return None

    def _pause(self) -> None:
        """Sleep after a failed get, longer each time in a row (up to the longest of backoff_s)."""
        self.stop.wait(self._backoff)
        self._backoff = min(2 * self._backoff, self._backoff_s[1])


def _text(payload: bytes) -> str:
    """An error reply's payload as text for the log (at most 200 bytes of it)."""
    return payload[:200].decode(errors="replace")


def _what(outcome: Result | ErrorReport) -> str:
    """How an outcome is named in the log: "g001-c02 attempt 1" for a Result, "g001-c02 (bad_gait)"."""
    if isinstance(outcome, Result):
        return f"{outcome.candidate_id} attempt {outcome.attempt}"
    return f"{outcome.candidate_id} ({outcome.code})"


def watch_parent(parent_pid: int, stop: threading.Event) -> None:
    """Set stop when the process parent_pid is no longer this process's parent (it died)."""

    def loop() -> None:
        while not stop.wait(0.5):
            if os.getppid() != parent_pid:
                log.info("parent %d is gone; stopping", parent_pid)
                stop.set()

    threading.Thread(target=loop, name="watch-parent", daemon=True).start()


def run_agent(
    settings: ZenohSettings,
    agent_id: str,
    stop: threading.Event,
    make_evaluator: Callable[[], Evaluator],
    *,
    pace: float = 0.0,
    backoff_s: tuple[float, float] = BACKOFF_S,
) -> None:
    """Open the session (in a thread: with connect retry, open blocks until the base station is up, and
    only a thread keeps SIGTERM answerable), make the evaluator meanwhile, serve until stop (pace and
    backoff_s: the Agent's), close everything."""
    config = zenoh_config(settings)
    box: list[zenoh.Session | zenoh.ZError] = []

    def opener() -> None:
        try:
            box.append(zenoh.open(config))
        except zenoh.ZError as exc:
            box.append(exc)

    thread = threading.Thread(target=opener, name="zenoh-open", daemon=True)
    thread.start()
    evaluator = make_evaluator()  # load robots while the session connects
    try:
        while thread.is_alive() and not stop.wait(0.05):
            pass
        if not box:  # the opener may still open a session: it is a daemon, gone with the process
            log.info("stopped before the session opened")
            return
        if isinstance(box[0], zenoh.ZError):
            raise AgentError(f"cannot open the Zenoh session: {box[0]}")
        session = box[0]
        try:
            agent = Agent(session, agent_id, stop, evaluator, pace=pace, backoff_s=backoff_s)
            describer = session.declare_queryable(ANY_ROBOT, agent.describe)
            try:
                with session.liveliness().declare_token(agent_token_key(agent_id)):
                    log.info("agent %s connected", agent_id)
                    agent.serve()
            finally:
                describer.undeclare()
        finally:
            session.close()
    finally:
        evaluator.close()
        log.info("agent %s stopped", agent_id)
