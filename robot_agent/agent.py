"""The Zenoh robot agent: pulls candidate gaits from a base station, walks them, returns what it measured.

The only module of robot_agent that imports zenoh. The life cycle is PROTOCOL.md's: a client session that
connects with retry, a liveliness token, an Announce, then ask for work -> walk -> submit, for ever (a
thread submits each outcome while the agent walks the next one). The agent validates every candidate
before it moves a joint and answers what it cannot run with an ErrorReport, never by crashing. A missing or
restarting base station (no reply, error replies) means: back off, ask again. SIGTERM (or the parent's
death, with parent_pid) lets the current trial finish and submit, or abandons it while pacing, then
undeclares the token and closes the session.

Robot safety: before walking, the agent plans the walk engine's joint targets for every control step of the
trial and refuses ("unsafe_gait") a candidate any of whose targets would leave the robot's joint limits. The
engines keep their targets within the limits themselves; this is the net under them, as a real robot's
servos would break before a simulated one complains.

Robots: the candidate's ``trial.robot`` picks the robot's kit (robot_agent.robots: the built-in "biped", or
a robot profile such as "ers7"), whose trial runner is made on first use and kept.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import socket
import threading
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import zenoh

import sim_field
from protocol import (
    ANY_RUN_WORK,
    Ack,
    Announce,
    Candidate,
    ErrorReport,
    Idle,
    ProtocolError,
    Result,
    TrialSettings,
    WorkRequest,
    agent_token_key,
    announce_key,
    check_id,
    decode,
    encode,
    result_key,
    run_id_from_key,
    work_key,
)
from protocol.transport import ZenohSettings
from robot_agent.robots import GAIT_KINDS, Kit, kit
from robot_agent.trial import Trial
from sim_field import WorldError

GET_TIMEOUT_S = 5.0
BACKOFF_S = (0.2, 2.0)  # first and longest pause when no base station answers
SUBMIT_GRACE_S = 60.0  # keep trying to submit this long after the lease ends
MAX_IDLE_S = 60.0  # never sleep longer than this on an Idle's advice
LIMIT_TOLERANCE_RAD = 1e-6  # a target this far past a limit is rounding, not danger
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


def unsafe_targets(
    kind: str, params: dict[str, float], settings: TrialSettings, robot: Kit | None = None
) -> str | None:
    """Why the walk engine's joint targets for this trial would leave the robot's joint limits, or None.
    ``robot`` is the robot's kit (robot_agent.robots), default the one ``settings.robot`` names.

    The engine plans every control step of the trial (the time limit, with the trial's ramp-in) and is asked
    for each step's targets with the sensors of a robot standing still; the standing pose is checked too.
    """
    robot = robot or kit(settings.robot)
    low, high = robot.low, robot.high
    engine = robot.engine(kind, params)
    standing = np.asarray(engine.standing_joints(), dtype=float)
    period = robot.control_period_s
    times = np.arange(1, round(settings.time_limit_s / period) + 1) * period
    ramp = np.clip(times / settings.ramp_s, 0.0, 1.0) if settings.ramp_s > 0 else np.ones_like(times)
    engine.start(times, ramp)
    sensors = sim_field.Sensors(
        time_s=0.0,
        leg_joints_rad=standing,
        head_joints_rad=np.zeros(robot.head_joints),
        accelerometer_m_s2=np.array([0.0, 0.0, 9.81]),
        gyro_rad_s=np.zeros(3),
        foot_contact=np.ones(robot.feet, dtype=bool),
    )
    # copies: an engine may hand out one buffer it refills every step
    planned = [standing] + [np.array(engine.targets(k, sensors), dtype=float) for k in range(times.size)]
    odd = next((p.shape for p in planned if p.shape != low.shape), None)
    if odd is not None:
        return f"the engine planned joint targets of shape {odd}, not {low.shape}"
    targets = np.stack(planned)  # (1 + steps, legs, joints): standing first, then every control step
    outside = (targets < low - LIMIT_TOLERANCE_RAD) | (targets > high + LIMIT_TOLERANCE_RAD)
    bad = ~np.isfinite(targets) | outside
    if not bad.any():
        return None
    step, leg, joint = (int(i) for i in np.argwhere(bad)[0])
    name = robot.joint_names[leg][joint]
    when = "standing" if step == 0 else f"at t = {times[step - 1]:.3f} s"
    return (
        f"joint target {name} = {targets[step, leg, joint]:.4f} rad {when} is outside its limits "
        f"[{low[leg, joint]:.4f}, {high[leg, joint]:.4f}] rad"
    )


class Agent:
    """Serves trials on an open session until ``stop`` is set; ``pace`` > 0 stretches each trial to at
    least duration_s / pace seconds of wall time. It walks the biped and every robot whose profile it can
    resolve (sim_field.profile: built-in, $GAITEVO_ROBOTS, then ``robots_dirs``), one trial runner (world)
    per robot, made on first use (``trial``: one made already)."""

    def __init__(
        self,
        session: zenoh.Session,
        agent_id: str,
        stop: threading.Event,
        *,
        trial: Trial | None = None,
        pace: float = 0.0,
        robots_dirs: tuple[Path, ...] = (),
    ) -> None:
        self.session, self.agent_id = session, check_id("agent id", agent_id)
        self.stop, self.pace, self.robots_dirs = stop, pace, robots_dirs
        self.trials: dict[str, object] = {} if trial is None else {trial.world.name: trial}
        self.kits: dict[str, Kit] = {}  # by robot name, resolved once
        self.robots = sim_field.known_robots(robots_dirs)
        self.announce = Announce(
            agent_id=agent_id,
            gait_kinds=GAIT_KINDS,
            robots=self.robots,
            host=socket.gethostname()[:128],
            pid=os.getpid(),
            software_version=_software_version(),
        )
        self._backoff = BACKOFF_S[0]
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
        run_id: str | None = None
        while not self.stop.is_set():
            reply = self._get(work_key(run_id) if run_id else ANY_RUN_WORK, self._work_request())
            if reply is None:
                run_id = None
                self._pause()
                continue
            key, payload = reply
            try:
                run_id = run_id_from_key(key)
            except ProtocolError as exc:
                log.warning("work reply on a foreign key: %s", exc)
                run_id = None
                self._pause()
                continue
            try:
                message = decode(payload, (Candidate, Idle))
            except ProtocolError as exc:
                log.warning("unreadable work reply on %s: %s", key, exc)
                self._send(run_id, self._error(run_id, None, "bad_message", str(exc)), GET_TIMEOUT_S)
                self._pause()
                continue
            self._backoff = BACKOFF_S[0]
            if isinstance(message, Idle):
                if message.done:
                    run_id = None
                self.stop.wait(min(message.retry_after_s, MAX_IDLE_S))
                continue
            assert isinstance(message, Candidate)
            log.info("walking %s attempt %d", message.candidate_id, message.attempt)
            outcome = self._walk(run_id, message)
            if outcome is not None:
                self._send(run_id, outcome, message.lease_s)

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
        """Walk the candidate; an ErrorReport if it cannot be run; None if stopped while pacing."""
        cid, settings = candidate.candidate_id, candidate.trial
        if candidate.run_id != run_id:
            return self._error(run_id, cid, "bad_message", f"candidate is for run {candidate.run_id!r}")
        if settings.robot not in self.robots:
            return self._error(run_id, cid, "unknown_robot", f"this agent walks {', '.join(self.robots)}")
        try:
            robot = self.kits.get(settings.robot) or kit(settings.robot, self.robots_dirs)
        except WorldError as exc:
            return self._error(run_id, cid, "unknown_robot", str(exc))
        self.kits[settings.robot] = robot
        if candidate.gait_kind not in robot.spaces:
            return self._error(
                run_id,
                cid,
                "unknown_gait_kind",
                f"this agent runs {', '.join(robot.spaces)} on robot {robot.name!r}",
            )
        try:
            params = robot.spaces[candidate.gait_kind].validate(candidate.params)
        except ProtocolError as exc:
            return self._error(run_id, cid, "bad_gait", str(exc))
        try:
            unsafe = unsafe_targets(candidate.gait_kind, params, settings, robot)
        except Exception as exc:  # an engine that cannot even plan the walk fails the trial, not the agent
            log.exception("planning %s failed", cid)
            return self._error(run_id, cid, "trial_failed", f"planning the walk: {type(exc).__name__}: {exc}")
        if unsafe is not None:
            log.warning("refusing %s: %s", cid, unsafe)
            return self._error(run_id, cid, "unsafe_gait", unsafe)
        started = time.monotonic()
        try:
            config = robot.config(
                course_m=settings.course_m,
                ramp_s=settings.ramp_s,
                time_limit_s=settings.time_limit_s,
                camera_hz=settings.camera_hz,
                measure=settings.fitness,
            )
            runner = self.trials.get(robot.name)
            if runner is None:
                runner = self.trials[robot.name] = robot.trial(config)
            elif config != runner.config:
                runner.config = config  # same world, new course and limits
            trial = runner.run(
                params, seed=settings.seed, must_beat_m_s=settings.must_beat_m_s, kind=candidate.gait_kind
            )
        except Exception as exc:  # whatever the simulation raises, the agent reports it and goes on
            log.exception("trial of %s failed", cid)
            return self._error(run_id, cid, "trial_failed", f"{type(exc).__name__}: {exc}")
        if self.pace > 0 and self.stop.wait(max(0.0, trial.duration_s / self.pace - trial.wall_s)):
            log.info("stopped while pacing %s; abandoning it", cid)
            return None
        speed = trial.speed_m_s  # measured as settings.fitness says (TrialConfig.measure)
        try:
            result = Result(
                run_id=run_id,
                candidate_id=cid,
                attempt=candidate.attempt,
                agent_id=self.agent_id,
                speed_m_s=speed,
                true_speed_m_s=trial.true_speed_m_s,
                fell=trial.fell,
                cut_reason=trial.cut_reason,
                duration_s=trial.duration_s,
                wall_s=min(time.monotonic() - started, 3600.0),
            )
        except ProtocolError as exc:
            return self._error(
                run_id, cid, "trial_failed", f"the trial's outcome is not a valid Result: {exc}"
            )
        log.info(
            "%s attempt %d: %.1f cm/s%s", cid, candidate.attempt, 100 * speed, " (fell)" if trial.fell else ""
        )
        return result

    def _submit(self, run_id: str, outcome: Result | ErrorReport, lease_s: float) -> None:
        """Send the outcome until an Ack arrives, backing off, while the lease (plus a grace) lasts."""
        payload, key = encode(outcome), result_key(run_id)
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
                log.warning(
                    "error reply on %s: %s", key, reply.err.payload.to_bytes()[:200].decode(errors="replace")
                )
        except zenoh.ZError as exc:
            log.warning("get on %s failed: %s", key, exc)
        return None

    def _pause(self) -> None:
        """Sleep after a failed get, longer each time in a row (BACKOFF_S)."""
        self.stop.wait(self._backoff)
        self._backoff = min(2 * self._backoff, BACKOFF_S[1])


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
    *,
    pace: float = 0.0,
    robots_dirs: tuple[Path, ...] = (),
) -> None:
    """Open the session (in a thread: with connect retry, open blocks until the base station is up, and
    only a thread keeps SIGTERM answerable), serve until stop, close everything."""
    config = zenoh_config(settings)
    box: list[zenoh.Session | zenoh.ZError] = []

    def opener() -> None:
        try:
            box.append(zenoh.open(config))
        except zenoh.ZError as exc:
            box.append(exc)

    thread = threading.Thread(target=opener, name="zenoh-open", daemon=True)
    thread.start()
    trial = Trial()  # build the world while the session connects
    while thread.is_alive() and not stop.wait(0.05):
        pass
    if not box:
        log.info("stopped before the session opened")
        return
    if isinstance(box[0], zenoh.ZError):
        raise AgentError(f"cannot open the Zenoh session: {box[0]}")
    session = box[0]
    try:
        with session.liveliness().declare_token(agent_token_key(agent_id)):
            log.info("agent %s connected", agent_id)
            Agent(session, agent_id, stop, trial=trial, pace=pace, robots_dirs=robots_dirs).serve()
    finally:
        session.close()
        log.info("agent %s stopped", agent_id)
