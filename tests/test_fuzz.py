"""Fuzzing every door that network input comes through, and a flood of garbage during a real run.

test_protocol_messages.py already feeds arbitrary bytes, arbitrary msgpack structures and messages with one
field broken to decode() without an expected type. Here: decode() with every expected type the two sides
use, byte-level mutations of valid messages, message-shaped maps of the wrong fields, msgpack's bin and ext
types; the key, endpoint, gait-space and gait-file parsers; the dispatcher's two handlers; and 20,000
malformed requests on a live base station's work and result queryables.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import re
import tempfile
import threading
from collections import Counter
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zenoh
from conftest import SMALL_REMOTE_RUN, read_records, wait_until
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_protocol_messages import any_message, structures

from basestation.flow_control import Dispatcher, Pending, Rejected
from protocol import (
    LOCUS,
    MESSAGE_TYPES,
    PROTOCOL_VERSION,
    Ack,
    Announce,
    Candidate,
    ErrorReport,
    GaitFile,
    Idle,
    ProtocolError,
    Result,
    TrialSettings,
    WorkRequest,
    agent_id_from_token_key,
    check_id,
    decode,
    encode,
    gait_space,
    result_key,
    run_id_from_key,
    work_key,
)
from protocol.transport import agent_settings, check_endpoints, local_connect_endpoint
from robot_agent.agent import zenoh_config

# what each side passes as `expected`: the agent (work replies, acks), the base station (requests, outcomes)
EXPECTED = [None, *MESSAGE_TYPES.values(), (Candidate, Idle), (Result, ErrorReport)]
FIELDS = {cls: [f.name for f in dataclasses.fields(cls)] for cls in MESSAGE_TYPES.values()}
ALL_FIELDS = sorted({name for names in FIELDS.values() for name in names})
exotic = (
    st.builds(msgpack.ExtType, st.integers(0, 127), st.binary(max_size=8))
    | st.builds(msgpack.Timestamp, st.integers(0, 2**32 - 1), st.integers(0, 999_999_999))
    | st.binary(max_size=8)
)
values = structures | exotic | st.lists(exotic, max_size=3)


def only_protocol_error(data: bytes, expected) -> None:
    """decode() returns a message of an expected type or raises ProtocolError; nothing else."""
    try:
        message = decode(data, expected)
    except ProtocolError as exc:
        assert str(exc)  # always says what was wrong
        return
    wanted = expected if isinstance(expected, tuple) else (expected,)
    assert expected is None or isinstance(message, wanted)
    assert decode(encode(message), expected) == message


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300), st.sampled_from(EXPECTED))
def test_arbitrary_bytes_for_every_expected_type(data, expected):
    only_protocol_error(data, expected)


@st.composite
def message_shaped(draw: st.DrawFn) -> bytes:
    """A map with this version's "v", a real tag and fields taken from any message (often the wrong ones)."""
    tag = draw(st.sampled_from(sorted(MESSAGE_TYPES)))
    own = FIELDS[MESSAGE_TYPES[tag]]
    names = draw(st.lists(st.sampled_from(ALL_FIELDS + own * 3), max_size=12, unique=True))
    body = {"v": PROTOCOL_VERSION, "type": tag, **{name: draw(values) for name in names}}
    return msgpack.packb(body, use_bin_type=True)


@settings(max_examples=300, deadline=None)
@given(message_shaped(), st.sampled_from(EXPECTED))
def test_message_shaped_maps_for_every_expected_type(data, expected):
    only_protocol_error(data, expected)


@st.composite
def mutated(draw: st.DrawFn) -> bytes:
    """A valid encoded message with a few bytes flipped, inserted, deleted or the tail cut."""
    data = bytearray(encode(draw(any_message)))
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, max(0, len(data) - 1)))
        op = draw(st.sampled_from(["flip", "insert", "delete", "cut"]))
        if op == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif op == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=4))
        elif op == "delete":
            del data[at : at + draw(st.integers(1, 4))]
        else:
            del data[at:]
    return bytes(data)


@settings(max_examples=300, deadline=None)
@given(mutated(), st.sampled_from(EXPECTED))
def test_mutated_messages_for_every_expected_type(data, expected):
    only_protocol_error(data, expected)


@settings(max_examples=100, deadline=None)
@given(any_message, st.sampled_from(sorted(MESSAGE_TYPES)))
def test_a_message_under_another_messages_tag(message, tag):
    raw = msgpack.unpackb(encode(message))
    only_protocol_error(msgpack.packb({**raw, "type": tag}), None)


texts = st.text(max_size=80) | st.from_regex(
    r"gaitevo/(runs|agents)/[^ ]{0,70}(/work|/result)?", fullmatch=True
)


@settings(max_examples=200, deadline=None)
@given(texts | structures)
def test_key_and_id_parsers_raise_only_protocol_error(value):
    for parse in (run_id_from_key, agent_id_from_token_key, lambda v: check_id("id", v)):
        with contextlib.suppress(ProtocolError):
            parse(value)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=60))
def test_endpoint_parsers_raise_only_protocol_error(value):
    for parse in (lambda v: check_endpoints("--listen", [v]), local_connect_endpoint):
        with contextlib.suppress(ProtocolError):
            parse(value)


@settings(max_examples=200, deadline=None)
@given(
    st.dictionaries(st.sampled_from([*LOCUS.names, "extra"]) | st.text(max_size=10), values, max_size=14)
    | structures
)
def test_gait_space_validation_raises_only_protocol_error(params):
    try:
        valid = gait_space("locus").validate(params)
    except ProtocolError:
        return
    assert set(valid) == set(LOCUS.names)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.binary(max_size=200)
    | st.builds(lambda v: json.dumps(v, default=repr).encode(), structures)
    | st.builds(
        lambda p: json.dumps({"params": p}).encode(), st.dictionaries(st.text(max_size=12), st.floats())
    )
)
def test_gait_files_raise_only_protocol_error(content):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gait.json"
        path.write_bytes(content)
        with contextlib.suppress(ProtocolError):
            GaitFile.read(path, "locus")


def test_a_gait_file_nested_deeper_than_python_parses_is_a_protocol_error(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ProtocolError, match="nested too deeply to be a gait file"):
        GaitFile.read(path, "locus")


# ----- the dispatcher's handlers: whatever arrives, only the documented answers come out

PROBE_ANNOUNCE = Announce("a1", ["locus"], ["ers7"], "", 0, "")
ITEMS = [
    Pending(f"g000-c0{k}", 0, "locus", LOCUS.defaults, TrialSettings(camera_hz=0, fitness="true", seed=k))
    for k in range(3)
]


def fresh_dispatcher(records: list) -> Dispatcher:
    dispatcher = Dispatcher("run", records.append, lease_s=30.0)
    dispatcher.add(ITEMS)
    return dispatcher


payloads = st.binary(max_size=200) | message_shaped() | mutated()


@settings(max_examples=150, deadline=None)
@given(st.lists(payloads, min_size=1, max_size=8))
def test_the_dispatcher_answers_garbage_only_as_documented(batch):
    records: list = []
    dispatcher = fresh_dispatcher(records)
    dispatcher.handle_work(encode(WorkRequest("a1", PROBE_ANNOUNCE)))  # g000-c00 is leased to a1
    rejected = 0
    for payload in batch:
        try:
            reply = dispatcher.handle_work(payload)
            assert isinstance(reply, Candidate | Idle)
        except Rejected as exc:
            assert str(exc)
            rejected += 1
        ack = dispatcher.handle_submission(payload)
        assert isinstance(ack, Ack)
        rejected += ack.status == "rejected"
        assert dispatcher.rejected == rejected
    assert all(r.candidate_id in {i.candidate_id for i in ITEMS} for r in records)
    assert dispatcher.accepted == len(records) == len({r.candidate_id for r in records})


# ----- a flood of malformed requests on a live base station, while an agent works

RUN_ID = "flood"
FLOOD_RESULT, FLOOD_WORK, THREADS = 10_000, 10_000, 6


INTRUDER = Result(RUN_ID, "g000-c00", 1, "intruder", 0.5, 0.5, False, None, 3.0, 0.1)


def garbage(k: int, rng: np.random.Generator, key: str) -> bytes:
    """The k-th malformed payload: a rotation of kinds, each one rejected for a different reason."""
    result = msgpack.unpackb(encode(INTRUDER))
    kinds = [
        lambda: rng.bytes(int(rng.integers(0, 300))),
        lambda: encode(INTRUDER)[: int(rng.integers(1, 60))],
        lambda: msgpack.packb([1, 2, "three"]),
        lambda: msgpack.packb({**result, "v": int(rng.integers(2, 99))}),
        lambda: msgpack.packb({**result, "type": "teapot"}),
        lambda: msgpack.packb({**result, "speed_m_s": float("nan")}),
        lambda: msgpack.packb({**result, "agent_id": "a/b"}),
        lambda: msgpack.packb({**result, "extra": 1}),
        lambda: msgpack.packb({**result, "attempt": msgpack.ExtType(1, b"x")}),
        lambda: encode(Idle(1.0, False)),  # a valid message of the wrong type for either key
        lambda: b"\x91" * 3000 + b"\xc0",  # too deep
    ]
    if key == "result":  # well-formed, but for no candidate of this run, or from another run
        kinds += [
            lambda: msgpack.packb({**result, "candidate_id": f"g{int(rng.integers(100, 999))}-c00"}),
            lambda: msgpack.packb({**result, "run_id": "another-run"}),
        ]
    if k % 2000 == 0:
        return b"\x00" * 70_000  # oversize, now and then
    return kinds[k % len(kinds)]()


def flood(session: zenoh.Session, key: str, count: int, seed: int, tally: Counter, lock: threading.Lock):
    rng = np.random.default_rng(seed)
    zkey = result_key(RUN_ID, "intruder") if key == "result" else work_key(RUN_ID, "intruder")
    for k in range(count):
        replies = list(session.get(zkey, payload=garbage(k, rng, key), timeout=5.0))
        if len(replies) != 1:
            outcome = f"{len(replies)} replies"
        elif replies[0].ok is not None:
            ack = decode(replies[0].ok.payload.to_bytes(), Ack)
            outcome = f"ack {ack.status}"
        else:
            outcome = "error reply"
        with lock:
            tally[(key, outcome)] += 1


def ask(session: zenoh.Session, key: str, message) -> bytes:
    replies = [r for r in session.get(key, payload=encode(message), timeout=5.0) if r.ok is not None]
    assert len(replies) == 1, f"expected one reply on {key}"
    return replies[0].ok.payload.to_bytes()


def test_a_flood_of_malformed_requests_during_a_run_is_rejected_counted_and_harmless(tmp_path, procs):
    run_dir = tmp_path / RUN_ID
    args = [*SMALL_REMOTE_RUN, "--lease-s", "300"]
    station = procs.basestation("evolve", *args, "--run-dir", str(run_dir), "--listen", procs.endpoint)
    procs.robot_specs()  # describes the robot, so that the run starts before the worker comes
    settings_ = agent_settings([procs.endpoint])
    settings_.inserts["connect/timeout_ms"] = 10_000
    with zenoh.open(zenoh_config(settings_)) as session:
        probe = encode(WorkRequest("probe", Announce("probe", ["none"], ["none"], "", 0, "")))
        wait_until(
            lambda: list(session.get(work_key(RUN_ID, "probe"), payload=probe, timeout=1.0)),
            15,
            "the station",
        )
        # The test holds one candidate until the flood is over, so the run is certainly live throughout.
        holder = Announce("holder", ["locus"], ["ers7"], "", 0, "")
        request = WorkRequest("holder", holder)

        def take() -> Candidate | None:  # Idle until the first generation is queued
            reply = decode(ask(session, work_key(RUN_ID, "holder"), request), (Candidate, Idle))
            return reply if isinstance(reply, Candidate) else None

        held = wait_until(take, 15, "a candidate to hold")
        procs.agent("worker")  # walks the other candidates while the flood goes on
        tally, lock = Counter(), threading.Lock()
        jobs = [("result", FLOOD_RESULT // THREADS + (t < FLOOD_RESULT % THREADS)) for t in range(THREADS)]
        jobs += [("work", FLOOD_WORK // THREADS + (t < FLOOD_WORK % THREADS)) for t in range(THREADS)]
        threads = [
            threading.Thread(target=flood, args=(session, key, n, seed, tally, lock))
            for seed, (key, n) in enumerate(jobs)
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(120)
        assert station.poll() is None
        assert tally == {("result", "ack rejected"): FLOOD_RESULT, ("work", "error reply"): FLOOD_WORK}
        # hand the held candidate back: an agent-dependent refusal sends it to another agent
        give_back = ErrorReport(
            RUN_ID, held.candidate_id, "holder", "unknown_robot", "back", lease=held.lease
        )
        ack = decode(ask(session, result_key(RUN_ID, "holder"), give_back), Ack)
        assert ack.status == "accepted"
    assert procs.wait(station, 40) == 0, procs.log("basestation")

    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["evaluations"] == 6
    assert summary["rejected_messages"] == FLOOD_RESULT + FLOOD_WORK
    records = read_records(run_dir)
    ids = [r["candidate_id"] for r in records]
    assert len(ids) == 6 == len(set(ids)) and {r["agent_id"] for r in records} == {"worker"}
    lines = [line.split(" ", 1)[1] for line in (run_dir / "events.log").read_text().splitlines()]
    # every rejection is counted; events.log names at most REJECTIONS_LOGGED_PER_S a second, sums up the rest
    summed = [re.fullmatch(r"rejected (\d+) more messages in .*", line) for line in lines]
    named = [line for line, m in zip(lines, summed, strict=True) if line.startswith("rejected ") and not m]
    assert len(named) + sum(int(m.group(1)) for m in summed if m) == FLOOD_RESULT + FLOOD_WORK
    assert len(named) < (FLOOD_RESULT + FLOOD_WORK) / 10 and all(len(line) <= 310 for line in named)
