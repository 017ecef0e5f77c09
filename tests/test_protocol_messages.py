"""Messages and codec: every message round-trips; every malformed one raises ProtocolError saying what."""

from __future__ import annotations

import dataclasses
import math

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import protocol.codec
from protocol import (
    ACK_STATUSES,
    COURSES,
    CUT_REASONS,
    FITNESS_KINDS,
    LOCUS,
    MAX_MESSAGE_BYTES,
    MESSAGE_TYPES,
    PROTOCOL_VERSION,
    Ack,
    Announce,
    Candidate,
    ErrorReport,
    GaitSpace,
    Idle,
    ProtocolError,
    Result,
    RobotSpec,
    TrialSettings,
    WorkRequest,
    decode,
    encode,
)

# ----- valid values, drawn independently of the validator so that its bounds are checked too

ids = st.from_regex(r"[A-Za-z0-9_.-]{1,64}", fullmatch=True)
texts = st.text(max_size=128)
speeds = st.floats(-10, 10)
durations = st.floats(0, 3600)
names = st.lists(ids, min_size=1, max_size=32)
announces = st.builds(
    Announce,
    agent_id=ids,
    gait_kinds=names,
    robots=names,
    host=texts,
    pid=st.integers(0, 2**31 - 1),
    software_version=texts,
)


@st.composite
def trials(draw: st.DrawFn) -> TrialSettings:
    fitness = draw(st.sampled_from(FITNESS_KINDS))
    return TrialSettings(
        robot=draw(ids),
        course_m=draw(st.floats(0, 10, exclude_min=True)),
        time_limit_s=draw(st.floats(0, 600, exclude_min=True)),
        ramp_s=draw(st.floats(0, 60)),
        seed=draw(st.integers(0, 2**63 - 1)),
        camera_hz=draw(st.floats(0, 60, exclude_min=fitness == "vision")),
        fitness=fitness,
        must_beat_m_s=draw(st.none() | speeds),
    )


@st.composite
def parameters(draw: st.DrawFn) -> dict:
    # + 0.0 turns -0.0 into 0.0: sorted() keeps [0.0, -0.0] as drawn (equal), and floats(0.0, -0.0) is invalid
    low, high = sorted(x + 0.0 for x in draw(st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=2)))
    return {
        "name": draw(ids),
        "unit": draw(st.text(max_size=32)),
        "low": low,
        "high": high,
        "default": draw(st.floats(low, high)),
        "doc": draw(st.text(max_size=40)),
    }


gait_spaces = st.builds(
    lambda kind, params: GaitSpace.from_dict({"kind": kind, "parameters": params}),
    ids,
    st.lists(parameters(), min_size=1, max_size=8, unique_by=lambda p: p["name"]),
)


@st.composite
def robot_specs(draw: st.DrawFn) -> RobotSpec:
    time_limit = draw(st.floats(0, 600, exclude_min=True))
    return RobotSpec(
        name=draw(ids),
        gait_spaces=draw(st.lists(gait_spaces, min_size=1, max_size=3, unique_by=lambda s: s.kind)),
        fitnesses=draw(
            st.permutations(FITNESS_KINDS).flatmap(lambda f: st.integers(1, 2).map(lambda n: f[:n]))
        ),
        course=draw(st.sampled_from(COURSES)),
        course_m=draw(st.floats(0, 10, exclude_min=True)),
        vision_course_m=draw(st.floats(0, 10, exclude_min=True)),
        time_limit_s=time_limit,
        ramp_s=draw(st.floats(0, min(60.0, time_limit), exclude_max=True)),
        doc=draw(st.text(max_size=1000)),
    )


MESSAGES = {
    RobotSpec: robot_specs(),
    Announce: announces,
    WorkRequest: announces.map(lambda a: WorkRequest(agent_id=a.agent_id, announce=a)),
    Candidate: st.builds(
        Candidate,
        run_id=ids,
        generation=st.integers(0, 2**31 - 1),
        candidate_id=ids,
        gait_kind=ids,
        params=st.dictionaries(
            ids, st.floats(allow_nan=False, allow_infinity=False) | st.integers(-9, 9), max_size=64
        ),
        trial=trials(),
        attempt=st.integers(1, 2**31 - 1),
        lease_s=st.floats(0, 86400, exclude_min=True),
    ),
    Idle: st.builds(Idle, retry_after_s=durations, done=st.booleans()),
    Result: st.builds(
        Result,
        run_id=ids,
        candidate_id=ids,
        attempt=st.integers(1, 2**31 - 1),
        agent_id=ids,
        speed_m_s=speeds,
        true_speed_m_s=speeds,
        fell=st.booleans(),
        cut_reason=st.none() | st.sampled_from(CUT_REASONS),
        duration_s=durations,
        wall_s=durations,
    ),
    ErrorReport: st.builds(
        ErrorReport,
        run_id=ids,
        candidate_id=st.none() | ids,
        agent_id=ids,
        code=ids,
        message=st.text(max_size=1000),
    ),
    Ack: st.builds(
        Ack, candidate_id=st.none() | ids, status=st.sampled_from(ACK_STATUSES), reason=st.text(max_size=1000)
    ),
}
any_message = st.one_of(list(MESSAGES.values()))


def test_every_message_type_has_a_strategy() -> None:
    assert set(MESSAGES) == set(MESSAGE_TYPES.values())


@pytest.mark.parametrize("cls", list(MESSAGES), ids=lambda c: c.__name__)
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_round_trip(cls: type, data: st.DataObject) -> None:
    message = data.draw(MESSAGES[cls])
    packed = encode(message)
    assert len(packed) <= MAX_MESSAGE_BYTES
    raw = msgpack.unpackb(packed)
    assert (raw["v"], raw["type"]) == (PROTOCOL_VERSION, cls.TYPE)
    assert decode(packed, cls) == message
    assert decode(packed, (Idle, cls)) == message


# ----- a known-good message of each kind, and helpers to break one field of it

TRIAL = TrialSettings(seed=7, must_beat_m_s=0.25)
CANDIDATE = Candidate("run-1", 0, "g0-c3", "locus", LOCUS.defaults, TRIAL, attempt=1, lease_s=60.0)
RESULT = Result("run-1", "g0-c3", 1, "agent.1", 0.31, 0.33, False, "course", 4.2, 0.15)
ANNOUNCE = Announce("agent.1", ["locus"], ["ers7"], "lab-pc", 4242, "0.1.0")


def raw_of(message: object) -> dict:
    return msgpack.unpackb(encode(message))


def packed(raw: dict) -> bytes:
    return msgpack.packb(raw, use_bin_type=True)


def with_field(message: object, **changes: object) -> bytes:
    return packed({**raw_of(message), **changes})


def rejects(data: bytes, match: str, expected: object = None) -> None:
    with pytest.raises(ProtocolError, match=match):
        decode(data, expected)


def test_defaults_are_the_documented_ones() -> None:
    assert TrialSettings() == TrialSettings("ers7", 1.0, 12.0, 1.0, 0, 30.0, "vision", None)


def test_numbers_are_normalised() -> None:
    result = Result("r", "c", np.int64(2), "a", 1, np.float32(0.5), np.bool_(True), None, 3, 0)
    assert (type(result.attempt), type(result.speed_m_s), type(result.fell)) == (int, float, bool)
    assert decode(with_field(RESULT, speed_m_s=1)).speed_m_s == 1.0
    assert decode(encode(result)) == result


def test_lists_become_tuples() -> None:
    assert ANNOUNCE.gait_kinds == ("locus",)
    assert decode(encode(ANNOUNCE)) == ANNOUNCE


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"\xc1", "not valid msgpack"),
        (encode(RESULT)[:-1], "not valid msgpack"),
        (encode(RESULT) + b"\x00", "not valid msgpack.*ExtraData"),
        (b"\x91" * 5000 + b"\xc0", "not valid msgpack"),
        (packed({"v": PROTOCOL_VERSION, "type": "ack", "reason": b"\xff"}), "not valid msgpack"),
        (b"\xa2\xff\xfe", "not valid msgpack"),
        (packed([1, 2]), "must be a msgpack map, got list"),
        (packed({"type": "result"}), 'no "v"'),
        (
            with_field(RESULT, v=PROTOCOL_VERSION + 1),
            f"protocol version {PROTOCOL_VERSION + 1}; this side supports version {PROTOCOL_VERSION}",
        ),
        (with_field(RESULT, v=True), "protocol version True"),
        (with_field(RESULT, type="bogus"), "type must be one of announce, .*got 'bogus'"),
        (with_field(RESULT, type=["result"]), "type must be one of"),
        (
            b"\x00" * (MAX_MESSAGE_BYTES + 1),
            f"{MAX_MESSAGE_BYTES + 1} bytes; the limit is {MAX_MESSAGE_BYTES}",
        ),
    ],
)
def test_rejects_bad_envelopes(data: bytes, match: str) -> None:
    rejects(data, match)


def test_rejects_non_bytes() -> None:
    rejects("text", "must be bytes, got str")  # type: ignore[arg-type]
    rejects(None, "must be bytes, got NoneType")  # type: ignore[arg-type]
    assert decode(memoryview(encode(RESULT))) == RESULT


def test_rejects_unexpected_type() -> None:
    rejects(encode(RESULT), "expected Candidate here, got Result", Candidate)
    rejects(encode(RESULT), "expected Candidate or Idle here, got Result", (Candidate, Idle))


def test_rejects_missing_and_unknown_fields() -> None:
    raw = raw_of(RESULT)
    del raw["speed_m_s"]
    rejects(packed(raw), r"Result is missing field 'speed_m_s' \(finite and in \[-10, 10\] m/s\)")
    rejects(with_field(RESULT, colour="red"), "Result has unknown field 'colour'; its fields are run_id, ")
    rejects(packed({**raw_of(RESULT), b"": 1}), "Result has unknown field b''")
    trial = {**raw_of(CANDIDATE)["trial"], "gravity": 9.8}
    rejects(with_field(CANDIDATE, trial=trial), "Candidate.trial has unknown field 'gravity'")


@pytest.mark.parametrize(
    ("message", "changes", "match"),
    [
        (RESULT, {"speed_m_s": "fast"}, r"Result.speed_m_s must be a number, finite .*got 'fast' \(str\)"),
        (RESULT, {"attempt": True}, r"Result.attempt must be an integer in \[1, .*got True \(bool\)"),
        (RESULT, {"attempt": 1.0}, r"Result.attempt must be an integer .*got 1.0 \(float\)"),
        (RESULT, {"fell": 0}, r"Result.fell must be true or false, got 0 \(int\)"),
        (RESULT, {"speed_m_s": math.nan}, r"Result.speed_m_s must be finite and in \[-10, 10\] m/s, got nan"),
        (RESULT, {"true_speed_m_s": math.inf}, "Result.true_speed_m_s must be finite .*got inf"),
        (RESULT, {"speed_m_s": 10.5}, r"Result.speed_m_s must be finite and in \[-10, 10\] m/s, got 10.5"),
        (RESULT, {"duration_s": -0.1}, r"Result.duration_s must be finite and in \[0, 3600\] s, got -0.1"),
        (RESULT, {"wall_s": 2**64 - 1}, "Result.wall_s must be finite and in"),
        (RESULT, {"cut_reason": "bored"}, "Result.cut_reason must be None or one of 'fall', .*got 'bored'"),
        (
            RESULT,
            {"run_id": "a/b"},
            "Result.run_id must be 1-64 characters from A-Z a-z 0-9 _ . -, got 'a/b'",
        ),
        (RESULT, {"agent_id": ""}, "Result.agent_id must be 1-64 characters"),
        (RESULT, {"agent_id": "*"}, "Result.agent_id must be 1-64 characters"),
        (RESULT, {"candidate_id": "x" * 65}, "Result.candidate_id must be 1-64 characters"),
        (RESULT, {"candidate_id": None}, "Result.candidate_id must be 1-64 characters .*got None"),
        (CANDIDATE, {"generation": -1}, r"Candidate.generation must be an integer in \[0, .*got -1"),
        (CANDIDATE, {"lease_s": 0}, r"Candidate.lease_s must be finite and in \(0, 86400\] s, got 0"),
        (
            CANDIDATE,
            {"params": {"period_s": math.nan}},
            r"Candidate.params\['period_s'\] must be a finite number",
        ),
        (CANDIDATE, {"params": {"a b": 1.0}}, "Candidate.params key must be 1-64 characters"),
        (
            CANDIDATE,
            {"params": {f"p{i}": 0.0 for i in range(65)}},
            "Candidate.params must be a map of at most 64",
        ),
        (CANDIDATE, {"params": [1.0]}, r"Candidate.params must be a map .*\(list\)"),
        (CANDIDATE, {"trial": 5}, r"Candidate.trial must be a TrialSettings map, got 5 \(int\)"),
        (ANNOUNCE, {"gait_kinds": []}, "Announce.gait_kinds must be a list of 1-32 names"),
        (ANNOUNCE, {"robots": ["ers7", "a/b"]}, r"Announce.robots\[1\] must be 1-64 characters"),
        (ANNOUNCE, {"host": "h" * 129}, "Announce.host must be a string of at most 128 characters"),
        (Ack(None, "late", ""), {"status": "maybe"}, "Ack.status must be one of 'accepted', "),
        (
            Ack(None, "late", ""),
            {"reason": "r" * 1001},
            "Ack.reason must be a string of at most 1000 characters",
        ),
    ],
)
def test_rejects_bad_fields(message: object, changes: dict, match: str) -> None:
    rejects(with_field(message, **changes), match)
    with pytest.raises(ProtocolError, match=match):
        dataclasses.replace(message, **changes)
    with pytest.raises(ProtocolError, match=match):
        message.replace(**changes)


def test_replace_validates_only_the_changed_fields_and_their_constraints() -> None:
    trial = TrialSettings(seed=3, fitness="true", camera_hz=0)
    assert trial.replace(seed=4, must_beat_m_s=0.25) == dataclasses.replace(trial, seed=4, must_beat_m_s=0.25)
    assert trial.replace(course_m=2) == TrialSettings(seed=3, fitness="true", camera_hz=0, course_m=2.0)
    with pytest.raises(ProtocolError, match="TrialSettings has no field 'speed'; its fields are robot, "):
        trial.replace(speed=1.0)
    with pytest.raises(ProtocolError, match=r"camera_hz must be > 0 Hz when fitness is 'vision'"):
        trial.replace(fitness="vision")


def test_rejects_bad_nested_fields_with_their_path() -> None:
    trial = {**raw_of(CANDIDATE)["trial"], "course_m": 0}
    rejects(
        with_field(CANDIDATE, trial=trial),
        r"Candidate.trial.course_m must be finite and in \(0, 10\] m, got 0",
    )
    trial = {**raw_of(CANDIDATE)["trial"], "seed": -1}
    rejects(with_field(CANDIDATE, trial=trial), r"Candidate.trial.seed must be an integer in \[0, 922")


def test_rejects_inconsistent_fields() -> None:
    with pytest.raises(
        ProtocolError, match=r"TrialSettings\.camera_hz must be > 0 Hz when fitness is 'vision'"
    ):
        TrialSettings(camera_hz=0)
    assert TrialSettings(camera_hz=0, fitness="true").camera_hz == 0.0
    with pytest.raises(
        ProtocolError, match=r"WorkRequest\.announce\.agent_id must equal WorkRequest\.agent_id"
    ):
        WorkRequest("agent.2", ANNOUNCE)


def test_sender_cannot_build_or_send_invalid_messages(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ProtocolError, match="must be valid Unicode"):
        Announce("a", ["locus"], ["ers7"], "\ud800", 1, "0")
    with pytest.raises(ProtocolError, match=r"Idle\.retry_after_s must be finite"):
        Idle(10**400, False)
    with pytest.raises(ProtocolError, match="can only encode protocol messages, got TrialSettings"):
        encode(TRIAL)  # type: ignore[arg-type]
    monkeypatch.setattr(protocol.codec, "MAX_MESSAGE_BYTES", 100)
    with pytest.raises(ProtocolError, match=r"Candidate is \d+ bytes encoded; the limit is 100 bytes"):
        encode(dataclasses.replace(CANDIDATE))  # a new message: CANDIDATE itself has its bytes already


# ----- nothing but ProtocolError escapes decode, whatever arrives

scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**64 - 1)
    | st.floats()
    | st.text(max_size=20)
    | st.binary(max_size=8)
)
structures = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)


def decodes_or_rejects(data: bytes) -> None:
    try:
        message = decode(data)
    except ProtocolError:
        return
    assert decode(encode(message)) == message


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_raise_only_protocol_error(data: bytes) -> None:
    decodes_or_rejects(data)


@settings(max_examples=150, deadline=None)
@given(structures)
def test_arbitrary_structures_raise_only_protocol_error(value: object) -> None:
    decodes_or_rejects(packed(value))


@settings(max_examples=200, deadline=None)
@given(any_message, st.data())
def test_messages_with_one_field_broken_raise_only_protocol_error(
    message: object, data: st.DataObject
) -> None:
    raw = raw_of(message)
    nested = [k for k, v in raw.items() if isinstance(v, dict) and k != "params"]
    target = raw[data.draw(st.sampled_from(nested))] if nested and data.draw(st.booleans()) else raw
    key = data.draw(st.sampled_from([*target, "extra"]))
    if data.draw(st.booleans()):
        target.pop(key, None)
    else:
        target[key] = data.draw(structures)
    decodes_or_rejects(packed(raw))


def test_a_message_is_packed_once_and_a_decoded_one_keeps_the_bytes_it_came_in() -> None:
    fresh = dataclasses.replace(CANDIDATE)
    first = encode(fresh)
    assert encode(fresh) is first
    received = first + b""  # other bytes object, same content
    decoded = decode(received, Candidate)
    assert decoded == fresh
    assert encode(decoded) is received
