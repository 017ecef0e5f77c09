"""The messages that cross the network, as frozen dataclasses validated on construction.

Each field carries its check in its metadata, so one small loop validates (and normalises) every message,
whether a sender builds it or the codec decodes it: a bad value raises ProtocolError naming the field, the
value received and what is allowed. Floats accept ints and are stored as float; lists are stored as tuples.
PROTOCOL.md documents every field; keep the two in step.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from reprlib import repr as show
from typing import Any, ClassVar

import numpy as np

from protocol.errors import ProtocolError
from protocol.gait_space import GaitSpace
from protocol.keys import ID_ALLOWED, check_id

PROTOCOL_VERSION = 7
MAX_MESSAGE_BYTES = 64 * 1024
MAX_PARAMS = 64
MAX_NAMES = 32
LEASE_BYTES = 16  # a lease secret: this many random bytes, as 32 hex digits
MAX_HOLDING = 8  # outcomes an agent may still be submitting when it asks for more work
INT_MAX = 2**63 - 1
CUT_REASONS = ("fall", "course", "time", "hopeless", "lost", "diverged")
ACK_STATUSES = ("accepted", "duplicate", "late", "rejected")
FITNESS_KINDS = ("vision", "true")
COURSES = ("distance", "fixed_time")  # RobotSpec.course: what a robot's trial measures its speed over
MAX_GAIT_SPACES = 8
DEFAULT_ROBOT = "ers7"  # the robot a run or a trial walks when none is named
VISION_CAMERA_HZ = 30.0  # the head camera's rate when the robot measures by vision (the ERS-7's 30 fps)


def _got(value: object) -> str:
    return f"{show(value)} ({type(value).__name__})"


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


# ----- checks: callables (where, value) -> normalised value or ProtocolError; `allowed` says what passes


@dataclass(frozen=True)
class _Number:
    low: float = -math.inf
    high: float = math.inf
    unit: str = ""
    integer: bool = False
    open_low: bool = False

    @property
    def allowed(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        if self.integer:
            return f"an integer in [{_fmt(self.low)}, {_fmt(self.high)}]{unit}"
        if math.isinf(self.low) and math.isinf(self.high):
            return "a finite number"
        return f"finite and in {'(' if self.open_low else '['}{_fmt(self.low)}, {_fmt(self.high)}]{unit}"

    def __call__(self, where: str, value: object) -> Any:
        if type(value) is (int if self.integer else float) and self._inside(value):  # the common case, fast
            return value
        kind = numbers.Integral if self.integer else numbers.Real
        if isinstance(value, bool) or not isinstance(value, kind):
            noun = "" if self.integer else "a number, "
            raise ProtocolError(f"{where} must be {noun}{self.allowed}, got {_got(value)}")
        finite = isinstance(value, numbers.Integral) or math.isfinite(value)  # huge ints do not fit a float
        above = value > self.low if self.open_low else value >= self.low
        if not (finite and above and value <= self.high):
            raise ProtocolError(f"{where} must be {self.allowed}, got {show(value)}")
        return int(value) if self.integer else float(value)

    def _inside(self, value: float) -> bool:
        above = value > self.low if self.open_low else value >= self.low
        return above and value <= self.high and (self.integer or math.isfinite(value))


@dataclass(frozen=True)
class _Text:
    max_len: int = 128
    choices: tuple[str, ...] | None = None

    @property
    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(map(repr, self.choices))
        return f"a string of at most {self.max_len} characters"

    def __call__(self, where: str, value: object) -> str:
        if (
            not isinstance(value, str)
            or len(value) > self.max_len
            or (self.choices and value not in self.choices)
        ):
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        try:
            value.encode()
        except UnicodeEncodeError:
            raise ProtocolError(
                f"{where} must be valid Unicode (no lone surrogates), got {show(value)}"
            ) from None
        return value


class _Bool:
    allowed = "true or false"

    def __call__(self, where: str, value: object) -> bool:
        if not isinstance(value, bool | np.bool_):  # numpy comparisons give np.bool_; bool is all that's sent
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        return bool(value)


class _Id:
    allowed = ID_ALLOWED

    def __call__(self, where: str, value: object) -> str:
        return check_id(where, value)


@dataclass(frozen=True)
class _Optional:
    inner: Any

    @property
    def allowed(self) -> str:
        return f"None or {self.inner.allowed}"

    def __call__(self, where: str, value: object) -> Any:
        if value is None:
            return None
        try:
            return self.inner(where, value)
        except ProtocolError:
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}") from None


@dataclass(frozen=True)
class _Names:
    low: int = 1
    high: int = MAX_NAMES

    @property
    def allowed(self) -> str:
        return f"a list of {self.low}-{self.high} names, each {_Id.allowed}"

    def __call__(self, where: str, value: object) -> tuple[str, ...]:
        if not isinstance(value, list | tuple) or not self.low <= len(value) <= self.high:
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        return tuple(check_id(f"{where}[{i}]", name) for i, name in enumerate(value))


@dataclass(frozen=True)
class _Lines:
    """A list of at most ``high`` texts, each a LONG_TEXT."""

    high: int = 16

    @property
    def allowed(self) -> str:
        return f"a list of 0-{self.high} strings of at most 1000 characters"

    def __call__(self, where: str, value: object) -> tuple[str, ...]:
        if not isinstance(value, list | tuple) or len(value) > self.high:
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        return tuple(LONG_TEXT(f"{where}[{i}]", line) for i, line in enumerate(value))


@dataclass(frozen=True)
class _Choices:
    """A list of distinct names, each one of ``choices``."""

    choices: tuple[str, ...]

    @property
    def allowed(self) -> str:
        names = ", ".join(map(repr, self.choices))
        return f"a list of 1-{len(self.choices)} distinct names, each one of {names}"

    def __call__(self, where: str, value: object) -> tuple[str, ...]:
        if (
            not isinstance(value, list | tuple)
            or not 1 <= len(value) <= len(self.choices)
            or any(v not in self.choices for v in value)
            or len(set(value)) != len(value)
        ):
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        return tuple(value)


class _Spaces:
    """Gait spaces (GaitSpace.to_dict maps on the wire), distinct kinds, at most MAX_GAIT_SPACES."""

    allowed = f"a list of 1-{MAX_GAIT_SPACES} gait spaces of distinct kinds ({{kind, parameters}} maps)"

    def __call__(self, where: str, value: object) -> tuple[GaitSpace, ...]:
        if not isinstance(value, list | tuple) or not 1 <= len(value) <= MAX_GAIT_SPACES:
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        spaces = []
        for i, item in enumerate(value):
            space = item if isinstance(item, GaitSpace) else space_from_map(f"{where}[{i}]", item)
            spaces.append(space)
        kinds = [s.kind for s in spaces]
        if len(set(kinds)) != len(kinds):
            raise ProtocolError(f"{where} must be {self.allowed}, got kinds {kinds}")
        return tuple(spaces)


def space_from_map(where: str, value: object) -> GaitSpace:
    """A GaitSpace from its map (GaitSpace.to_dict's), checked: an id kind, 1-MAX_PARAMS parameters with
    id names and text; ProtocolError naming where."""
    if not isinstance(value, Mapping) or set(value) != {"kind", "parameters"}:
        raise ProtocolError(f"{where} must be a {{kind, parameters}} map, got {_got(value)}")
    check_id(f"{where}.kind", value["kind"])
    params = value["parameters"]
    if not isinstance(params, list | tuple) or not 1 <= len(params) <= MAX_PARAMS:
        raise ProtocolError(
            f"{where}.parameters must be a list of 1-{MAX_PARAMS} parameters, got {_got(params)}"
        )
    for k, p in enumerate(params):
        if not isinstance(p, Mapping):
            raise ProtocolError(f"{where}.parameters[{k}] must be a map, got {_got(p)}")
        check_id(f"{where}.parameters[{k}].name", p.get("name"))
        for key, check in (("unit", _Text(32)), ("doc", LONG_TEXT)):
            check(f"{where}.parameters[{k}].{key}", p.get(key))
        for key in ("low", "high", "default"):
            _Number()(f"{where}.parameters[{k}].{key}", p.get(key))
    space = GaitSpace.from_dict(value)  # ProtocolError for bad bounds or unknown keys
    if len(set(space.names)) != len(space.names):
        raise ProtocolError(f"{where} names a parameter twice: {list(space.names)}")
    return space


class _Params:
    allowed = f"a map of at most {MAX_PARAMS} parameter names ({_Id.allowed}) to finite numbers"
    _value = _Number()

    def __call__(self, where: str, value: object) -> dict[str, float]:
        if not isinstance(value, Mapping) or len(value) > MAX_PARAMS:
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        return {check_id(f"{where} key", k): self._value(f"{where}[{k!r}]", v) for k, v in value.items()}


@dataclass(frozen=True)
class _Nested:
    """A record inside a message; on the wire a plain map of its fields (no "v" or "type")."""

    record: type[_Record]

    @property
    def allowed(self) -> str:
        return f"a {self.record.__name__} map"

    def __call__(self, where: str, value: object) -> Any:
        if isinstance(value, self.record):
            return value
        if not isinstance(value, Mapping):
            raise ProtocolError(f"{where} must be {self.allowed}, got {_got(value)}")
        return self.record.from_map(value, where)


BOOL, ID, OPT_ID = _Bool(), _Id(), _Optional(_Id())
TEXT, LONG_TEXT = _Text(128), _Text(1000)
SPEED = _Number(-10.0, 10.0, "m/s")
DURATION = _Number(0.0, 3600.0, "s")
COUNT = _Number(0, 2**31 - 1, integer=True)
ATTEMPT = _Number(1, 2**31 - 1, integer=True)
LEASE = _Text(2 * LEASE_BYTES)  # a lease secret, or "" where it is withheld (event keys, no lease)


def _meta(check: Any) -> dict[str, Any]:
    """A field's metadata: the check that validates and normalises its value."""
    return {"check": check}


def _checks(cls: type[_Record]) -> tuple[tuple[str, Any], ...]:
    """(field name, check) of each field of a record class, in order; looked up once per class."""
    checks = _CHECKS.get(cls)
    if checks is None:
        checks = _CHECKS[cls] = tuple((f.name, f.metadata["check"]) for f in fields(cls))
    return checks


_CHECKS: dict[type, tuple[tuple[str, Any], ...]] = {}


def from_fields(cls: type[_Record], data: Mapping[Any, Any], where: str) -> dict[str, Any]:
    """Check that data has exactly the fields of cls and return them validated and normalised."""
    checks = _checks(cls)
    if len(data) != len(checks) or any(key not in data for key, _ in checks):
        names = [name for name, _ in checks]
        for key in data:
            if key not in names:
                known = ", ".join(names)
                raise ProtocolError(f"{where} has unknown field {show(key)}; its fields are {known}")
        for name, check in checks:
            if name not in data:
                raise ProtocolError(f"{where} is missing field {name!r} ({check.allowed})")
    out = {name: check(f"{where}.{name}", data[name]) for name, check in checks}
    cls._check_together(out, where)
    return out


def _plain(value: Any) -> Any:
    """A field's value as msgpack packs it: nested records as maps, tuples as lists."""
    if isinstance(value, _Record):
        return value.to_map()
    if isinstance(value, GaitSpace):
        return value.to_dict()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


class _Record:
    """Validates and normalises every field on construction, so an invalid instance cannot exist."""

    def __post_init__(self) -> None:
        values = {name: getattr(self, name) for name, _ in _checks(type(self))}
        for name, value in from_fields(type(self), values, type(self).__name__).items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_map(cls, data: Mapping[Any, Any], where: str | None = None) -> Any:
        """The record whose fields are data's, validated once (ProtocolError naming ``where`` if not)."""
        return cls._of_valid(from_fields(cls, data, where or cls.__name__))

    def replace(self, **changes: Any) -> Any:
        """A copy with some fields changed: only those are validated (and the constraints between fields),
        the others already are. ProtocolError for a bad value or an unknown field."""
        cls = type(self)
        checks = dict(_checks(cls))
        values = {name: getattr(self, name) for name in checks}
        for name, value in changes.items():
            if name not in checks:
                raise ProtocolError(
                    f"{cls.__name__} has no field {name!r}; its fields are {', '.join(checks)}"
                )
            values[name] = checks[name](f"{cls.__name__}.{name}", value)
        cls._check_together(values, cls.__name__)
        return cls._of_valid(values)

    @classmethod
    def check_field(cls, name: str, value: Any, where: str) -> Any:
        """One field's value validated and normalised by the field's own check, a ProtocolError naming
        ``where`` (e.g. the command-line option the value came from) if it is out of bounds."""
        return dict(_checks(cls))[name](where, value)

    @classmethod
    def _of_valid(cls, values: Mapping[str, Any]) -> Any:
        """The record of already validated field values (skipping __post_init__'s second pass)."""
        record = object.__new__(cls)
        for name, value in values.items():
            object.__setattr__(record, name, value)
        return record

    def to_map(self) -> dict[str, Any]:
        """The fields as a plain map (nested records as maps, tuples as lists): what goes on the wire."""
        return {name: _plain(getattr(self, name)) for name, _ in _checks(type(self))}

    @classmethod
    def _check_together(cls, values: dict[str, Any], where: str) -> None:
        """Constraints between fields; none by default."""


class Message(_Record):
    """A top-level message: encoded as a map with "v" (PROTOCOL_VERSION), "type" (TYPE) and its fields."""

    TYPE: ClassVar[str]


# ----- the messages


@dataclass(frozen=True)
class Announce(Message):
    """Who an agent is and what it can run: put on its announce key, and carried by every WorkRequest."""

    TYPE: ClassVar[str] = "announce"
    agent_id: str = field(metadata=_meta(ID))
    gait_kinds: tuple[str, ...] = field(metadata=_meta(_Names()))
    robots: tuple[str, ...] = field(metadata=_meta(_Names()))
    host: str = field(metadata=_meta(TEXT))
    pid: int = field(metadata=_meta(COUNT))
    software_version: str = field(metadata=_meta(TEXT))


@dataclass(frozen=True)
class WorkRequest(Message):
    """An agent asking for work (the payload of its get() on the work key); announce.agent_id == agent_id.

    holding names the candidates whose outcomes the agent is still submitting: their leases stand. A lease
    the agent holds but does not name is one it gave up.
    """

    TYPE: ClassVar[str] = "work_request"
    agent_id: str = field(metadata=_meta(ID))
    announce: Announce = field(metadata=_meta(_Nested(Announce)))
    holding: tuple[str, ...] = field(default=(), metadata=_meta(_Names(0, MAX_HOLDING)))

    @classmethod
    def _check_together(cls, values: dict[str, Any], where: str) -> None:
        if values["announce"].agent_id != values["agent_id"]:
            raise ProtocolError(
                f"{where}.announce.agent_id must equal {where}.agent_id {values['agent_id']!r}, "
                f"got {values['announce'].agent_id!r}"
            )


# Field conditions' bounds (FieldConditions; PROTOCOL.md says why these): factors on the nominal contact
FRICTION_FACTOR = _Number(0.25, 2.0, "x the nominal friction")
SOFTNESS_FACTOR = _Number(1.0, 5.0, "x the nominal contact time constant")
SLOPE_DEG = _Number(-10.0, 10.0, "degrees")
PAYLOAD_KG = _Number(0.0, 1.0, "kg")


@dataclass(frozen=True)
class FieldConditions(_Record):
    """The field a trial walks on, relative to the nominal field (the defaults are today's field exactly).

    carpet_friction multiplies the sliding friction of the robot's contacts with the carpet (1: the
    nominal carpet; 0.5: half as grippy); carpet_softness multiplies their contact time constant (1:
    nominal, 10 ms on the ERS-7; 3: a spring nine times weaker, the feet sink deeper); slope_deg tilts
    the field along the robot's walking direction (positive: uphill, degrees); payload_kg is a mass
    fastened at the torso's centre of mass (kg); randomise draws each trial's friction, softness, masses,
    motor strength and sensor latency from the trial's seed around these (domain randomisation; the ranges
    are the agent's, sim_field.conditions.RANDOMISE and SENSOR_LATENCY_S).
    """

    carpet_friction: float = field(default=1.0, metadata=_meta(FRICTION_FACTOR))
    carpet_softness: float = field(default=1.0, metadata=_meta(SOFTNESS_FACTOR))
    slope_deg: float = field(default=0.0, metadata=_meta(SLOPE_DEG))
    payload_kg: float = field(default=0.0, metadata=_meta(PAYLOAD_KG))
    randomise: bool = field(default=False, metadata=_meta(BOOL))

    @property
    def nominal(self) -> bool:
        """Whether these are the nominal field's conditions."""
        return self == NOMINAL_FIELD

    def describe(self) -> str:
        """The conditions in words, those that differ from the nominal field ("nominal field" if none)."""
        parts = []
        if self.carpet_friction != 1.0:
            parts.append(f"carpet friction x{self.carpet_friction:g}")
        if self.carpet_softness != 1.0:
            parts.append(f"carpet softness x{self.carpet_softness:g}")
        if self.slope_deg != 0.0:
            parts.append(f"slope {self.slope_deg:+g} deg ({'uphill' if self.slope_deg > 0 else 'downhill'})")
        if self.payload_kg != 0.0:
            parts.append(f"payload {self.payload_kg:g} kg")
        if self.randomise:
            parts.append("physics randomised per trial")
        return ", ".join(parts) or "nominal field"


NOMINAL_FIELD = FieldConditions()


@dataclass(frozen=True)
class TrialSettings(_Record):
    """How to run one speed trial (SI units; see PROTOCOL.md).

    The robot walks course_m metres within time_limit_s seconds after a ramp_s start-up. camera_hz = 0 means
    no camera, so fitness "vision" (speed from the robot's own vision) needs camera_hz > 0; "true" uses
    ground truth.
    must_beat_m_s is the speed a candidate must beat to survive selection (None: no "hopeless" cut).
    conditions is the field walked on (FieldConditions; default: the nominal field).
    """

    robot: str = field(default=DEFAULT_ROBOT, metadata=_meta(ID))
    course_m: float = field(default=1.0, metadata=_meta(_Number(0.0, 10.0, "m", open_low=True)))
    time_limit_s: float = field(default=12.0, metadata=_meta(_Number(0.0, 600.0, "s", open_low=True)))
    ramp_s: float = field(default=1.0, metadata=_meta(_Number(0.0, 60.0, "s")))
    seed: int = field(default=0, metadata=_meta(_Number(0, INT_MAX, integer=True)))
    camera_hz: float = field(default=30.0, metadata=_meta(_Number(0.0, 60.0, "Hz")))
    fitness: str = field(default="vision", metadata=_meta(_Text(choices=FITNESS_KINDS)))
    must_beat_m_s: float | None = field(default=None, metadata=_meta(_Optional(SPEED)))
    conditions: FieldConditions = field(default=NOMINAL_FIELD, metadata=_meta(_Nested(FieldConditions)))

    @classmethod
    def _check_together(cls, values: dict[str, Any], where: str) -> None:
        if values["fitness"] == "vision" and values["camera_hz"] == 0:
            raise ProtocolError(f"{where}.camera_hz must be > 0 Hz when fitness is 'vision', got 0.0")


@dataclass(frozen=True)
class Candidate(Message):
    """One gait to evaluate, handed to exactly one agent under a lease of lease_s seconds.

    params are the gait kind's parameters in SI units (the agent validates them against its gait space);
    attempt counts dispatches of this candidate, from 1, and is echoed in the Result. lease is the secret
    of this dispatch, sent only to the agent it is leased to (empty on the event keys); its outcome must
    carry it back.
    """

    TYPE: ClassVar[str] = "candidate"
    run_id: str = field(metadata=_meta(ID))
    generation: int = field(metadata=_meta(COUNT))
    candidate_id: str = field(metadata=_meta(ID))
    gait_kind: str = field(metadata=_meta(ID))
    params: dict[str, float] = field(metadata=_meta(_Params()))
    trial: TrialSettings = field(metadata=_meta(_Nested(TrialSettings)))
    attempt: int = field(metadata=_meta(ATTEMPT))
    lease_s: float = field(metadata=_meta(_Number(0.0, 86400.0, "s", open_low=True)))
    lease: str = field(default="", metadata=_meta(LEASE))


@dataclass(frozen=True)
class Idle(Message):
    """The reply to a WorkRequest when there is no work now: ask again in retry_after_s seconds.

    done means the run is finished and will hand out nothing more: look for another run.
    """

    TYPE: ClassVar[str] = "idle"
    retry_after_s: float = field(metadata=_meta(DURATION))
    done: bool = field(metadata=_meta(BOOL))


@dataclass(frozen=True)
class Result(Message):
    """The outcome of one trial of one candidate attempt.

    speed_m_s is the measured fitness speed and true_speed_m_s the simulator's ground truth (both m/s);
    duration_s is the simulated walking time and wall_s the wall-clock time the trial took (both s); cpu_s
    the CPU time the agent's evaluating thread spent on it (s; 0: not measured), what a run's efficiency
    (summary.json's trial_cpu_s over wall time and agent cores) is made of; lease is the Candidate's
    (empty on the event keys).
    """

    TYPE: ClassVar[str] = "result"
    run_id: str = field(metadata=_meta(ID))
    candidate_id: str = field(metadata=_meta(ID))
    attempt: int = field(metadata=_meta(ATTEMPT))
    agent_id: str = field(metadata=_meta(ID))
    speed_m_s: float = field(metadata=_meta(SPEED))
    true_speed_m_s: float = field(metadata=_meta(SPEED))
    fell: bool = field(metadata=_meta(BOOL))
    cut_reason: str | None = field(metadata=_meta(_Optional(_Text(choices=CUT_REASONS))))
    duration_s: float = field(metadata=_meta(DURATION))
    wall_s: float = field(metadata=_meta(DURATION))
    cpu_s: float = field(default=0.0, metadata=_meta(DURATION))
    lease: str = field(default="", metadata=_meta(LEASE))


@dataclass(frozen=True)
class ErrorReport(Message):
    """Sent instead of a Result when an agent refuses or fails a candidate; code is a short machine tag, lease
    the Candidate's ("" when it could not be read)."""

    TYPE: ClassVar[str] = "error"
    run_id: str = field(metadata=_meta(ID))
    candidate_id: str | None = field(metadata=_meta(OPT_ID))
    agent_id: str = field(metadata=_meta(ID))
    code: str = field(metadata=_meta(ID))
    message: str = field(metadata=_meta(LONG_TEXT))
    lease: str = field(default="", metadata=_meta(LEASE))


@dataclass(frozen=True)
class Ack(Message):
    """The base station's answer to a submitted Result or ErrorReport."""

    TYPE: ClassVar[str] = "ack"
    candidate_id: str | None = field(metadata=_meta(OPT_ID))
    status: str = field(metadata=_meta(_Text(choices=ACK_STATUSES)))
    reason: str = field(metadata=_meta(LONG_TEXT))


@dataclass(frozen=True)
class RobotSpec(Message):
    """What a robot walks and measures, as the agents that walk it describe it: the reply to a get() on
    robot_key(name). The base station knows no robot of its own; a run's config.json keeps its robot's spec.

    gait_spaces are the robot's spaces (the default kind first; a profile robot's bounds are scaled to it),
    fitnesses what it can measure its speed by (the default first: its own vision where it has a camera).
    course is "distance" (the speed over course_m, or vision_course_m when measuring by vision) or
    "fixed_time" (the progress over time_limit_s - ramp_s; course_m unused). time_limit_s and ramp_s are
    the trial's defaults. Lengths in m, times in s. model_changes says, a line each, what the robot is
    simulated with that is not its model's own (timestep, contacts, control period...; none for a real
    robot): a base station shows them when a run starts and keeps them in config.json.
    """

    TYPE: ClassVar[str] = "robot"
    name: str = field(metadata=_meta(ID))
    gait_spaces: tuple[GaitSpace, ...] = field(metadata=_meta(_Spaces()))
    fitnesses: tuple[str, ...] = field(metadata=_meta(_Choices(FITNESS_KINDS)))
    course: str = field(metadata=_meta(_Text(choices=COURSES)))
    course_m: float = field(metadata=_meta(_Number(0.0, 10.0, "m", open_low=True)))
    vision_course_m: float = field(metadata=_meta(_Number(0.0, 10.0, "m", open_low=True)))
    time_limit_s: float = field(metadata=_meta(_Number(0.0, 600.0, "s", open_low=True)))
    ramp_s: float = field(metadata=_meta(_Number(0.0, 60.0, "s")))
    doc: str = field(metadata=_meta(LONG_TEXT))
    model_changes: tuple[str, ...] = field(default=(), metadata=_meta(_Lines()))

    @classmethod
    def _check_together(cls, values: dict[str, Any], where: str) -> None:
        if values["ramp_s"] >= values["time_limit_s"]:
            raise ProtocolError(
                f"{where}.ramp_s must be below time_limit_s {values['time_limit_s']!r}, "
                f"got {values['ramp_s']!r}"
            )

    @property
    def gait_kinds(self) -> tuple[str, ...]:
        return tuple(s.kind for s in self.gait_spaces)

    def gait_space(self, kind: str | None = None) -> GaitSpace:
        """The robot's space of a gait kind (default: its first); ProtocolError for a kind it cannot walk."""
        for space in self.gait_spaces:
            if kind is None or space.kind == kind:
                return space
        walks = ", ".join(self.gait_kinds)
        raise ProtocolError(f"robot {self.name!r} walks gait kinds {walks}, got {kind!r}")

    def course_for(self, fitness: str) -> float:
        """The default course, m, when measuring by that fitness."""
        return self.vision_course_m if fitness == "vision" else self.course_m

    def trial_settings(
        self,
        fitness: str | None = None,
        *,
        course_m: float | None = None,
        time_limit_s: float | None = None,
        seed: int = 0,
        must_beat_m_s: float | None = None,
        conditions: FieldConditions | None = None,
    ) -> TrialSettings:
        """The TrialSettings of a trial of this robot: its defaults, with the fitness (default its first;
        the camera runs only for "vision"), course and time limit given. ProtocolError for a fitness it
        cannot measure or a value out of bounds."""
        fitness = self.fitnesses[0] if fitness is None else fitness
        if fitness not in self.fitnesses:
            measures = ", ".join(self.fitnesses)
            raise ProtocolError(f"robot {self.name!r} measures fitness {measures}, got {fitness!r}")
        return TrialSettings(
            robot=self.name,
            course_m=self.course_for(fitness) if course_m is None else course_m,
            time_limit_s=self.time_limit_s if time_limit_s is None else time_limit_s,
            ramp_s=self.ramp_s,
            seed=seed,
            camera_hz=VISION_CAMERA_HZ if fitness == "vision" else 0.0,
            fitness=fitness,
            must_beat_m_s=must_beat_m_s,
            conditions=conditions or NOMINAL_FIELD,
        )


MESSAGE_TYPES: dict[str, type[Message]] = {
    cls.TYPE: cls for cls in (Announce, WorkRequest, Candidate, Idle, Result, ErrorReport, Ack, RobotSpec)
}
