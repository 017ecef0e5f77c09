"""Robot profiles: a TOML file that tells gaitevo how to walk a quadruped described in MJCF.

docs/robot_profiles.md documents every key. ``load_profile(robot)`` resolves ``robot`` through one registry:
a name is looked up as ``NAME.toml`` in the built-in directory (sim_field/robots), then in every directory
of ``$GAITEVO_ROBOTS`` (os.pathsep-separated) and of ``search`` in order; anything else (ending in .toml
or containing a path separator) is read as a profile path. The profile is checked here for its own
consistency (keys, types, units); whether the MJCF has the joints, sites and bodies it names is checked
when the world is built (sim_field.world), where the model is at hand.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sim_field.errors import ProfileError

BUILTIN_DIR = Path(__file__).parent / "robots"
SEARCH_ENV = "GAITEVO_ROBOTS"
LEGS = ("lf", "rf", "lh", "rh")  # left/right, fore/hind: the order of every (4, ...) leg array
ACTUATORS = ("position", "motor")
MOTOR_KEYS = ("kp", "kd", "no_load_speed_rad_s", "peak_torque_nm")
FOOT_KEYS = ("joints", "foot_geom", "foot_site", "foot_body", "foot_offset_m", "foot_radius_m")
FOOT_KINDS = ("foot_geom", "foot_site", "foot_body")
# [physics]: what may replace the model's own; MuJoCo's <option> names, and the contact with the field
PHYSICS_KEYS = ("timestep_s", "integrator", "cone", "impratio", "contact_solref", "field_contact")
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
CONES = ("pyramidal", "elliptic")
FIELD_CONTACTS = ("robot", "mixed")  # the robot's contact parameters govern its contacts, or MuJoCo mixes
STANDING = ("front_x_m", "rear_x_m", "front_y_m", "rear_y_m", "front_height_m", "rear_height_m")
NAME_PATTERN = re.compile(r"[A-Za-z0-9_.-]{1,64}")  # protocol's ID: a profile's name travels in messages
_KEYS = {
    "mjcf",
    "control_period_s",
    "physics",
    "imu_body",
    "camera",
    "head_joints",
    "actuator",
    "motor",
    "legs",
    "standing",
    "limits_deg",
    "gait",
}


@dataclass(frozen=True)
class LegSpec:
    """One leg: its three hinge joints from the body outwards, and its foot: a named geom, a named site, or
    a body (with an offset in its frame, m, or else the body's one sphere geom)."""

    joints: tuple[str, str, str]
    foot_geom: str | None = None  # the contact geom: its centre is the foot point, its radius the sole's
    foot_site: str | None = None  # or a site at the foot point (then foot_radius_m says how far the sole is)
    foot_radius_m: float | None = None
    foot_body: str | None = None  # or the body the foot is on
    foot_offset_m: tuple[float, float, float] | None = None  # the foot point in foot_body's frame

    def foot(self) -> str:
        """How errors name the foot."""
        if self.foot_body is not None:
            at = "" if self.foot_offset_m is None else f" at {list(self.foot_offset_m)}"
            return f"body {self.foot_body!r}{at}"
        return f"geom {self.foot_geom!r}" if self.foot_geom is not None else f"site {self.foot_site!r}"


@dataclass(frozen=True)
class Motor:
    """Torque motors under the agent's PD loop: gains (None: derived from the model, sim_field.gains) and
    the speed-torque limit, per joint of a leg from the body outwards (no-load speed rad/s: None, no speed
    limit; peak torque N m: None, the actuator's own torque limit)."""

    kp: float | None = None  # N m/rad
    kd: float | None = None  # N m s/rad
    no_load_speed_rad_s: tuple[float, float, float] | None = None
    peak_torque_nm: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class RobotProfile:
    """A validated profile. Paths absolute; angles in rad, lengths in m, gains in N m/rad and N m s/rad."""

    name: str  # the file's stem: what TrialSettings.robot carries and agents look up as NAME.toml
    path: Path
    mjcf: Path
    legs: dict[str, LegSpec]  # in LEGS order
    imu_body: str  # the free-floating body that carries the IMU (the robot's root)
    standing: dict[str, float]  # the neutral stance: STANDING keys, feet relative to their leg roots
    camera: str | None = None
    head_joints: tuple[str, ...] = ()
    actuator: str = "position"
    motor: Motor = field(default_factory=Motor)  # the torque motors' loop and limits (actuator = "motor")
    control_period_s: float | None = None  # joint commands every this many s (None: the model's, else 8 ms)
    physics: dict[str, Any] = field(default_factory=dict)  # [physics]: what replaces the model's own
    limits_rad: dict[str, tuple[float, float]] = field(default_factory=dict)  # servo limits by joint
    gait_scale: float | None = None  # length scale relative to the ERS-7 (None: from the leg length)
    gait_bounds: dict[str, dict[str, tuple[float, ...]]] = field(default_factory=dict)  # kind: name: bounds

    def where(self) -> str:
        """How errors name the profile."""
        return f"robot profile {str(self.path)!r}"


def search_dirs(search: Sequence[Path | str] = ()) -> list[Path]:
    """Where profile names are looked up, in order: built-in, $GAITEVO_ROBOTS, then ``search``."""
    env = [Path(p) for p in os.environ.get(SEARCH_ENV, "").split(os.pathsep) if p]
    return [BUILTIN_DIR, *env, *(Path(p) for p in search)]


def robot_names(search: Sequence[Path | str] = ()) -> tuple[str, ...]:
    """Names of the profiles on the search path (each once; a name two files have is refused when it is
    resolved, profile_path), at most 32."""
    names: dict[str, None] = {}
    for directory in search_dirs(search):
        if directory.is_dir():
            for path in sorted(directory.glob("*.toml")):
                if NAME_PATTERN.fullmatch(path.stem):
                    names.setdefault(path.stem)
    return tuple(names)[:32]


def profile_path(robot: str, search: Sequence[Path | str] = (), builtin: Sequence[str] = ()) -> Path:
    """The profile file of a robot name or path; ProfileError if there is none (naming the known robots:
    ``builtin``, the built-in robots that are not profiles, and the profiles on the search path)."""
    if robot.endswith(".toml") or os.sep in robot or (os.altsep and os.altsep in robot):
        path = Path(robot)
        if not path.is_file():
            raise ProfileError(f"robot profile {robot!r} does not exist")
        return path.resolve()
    dirs = search_dirs(search)
    found = list(
        dict.fromkeys(d.joinpath(f"{robot}.toml").resolve() for d in dirs if (d / f"{robot}.toml").is_file())
    )
    if len(found) > 1:  # a name travels alone in messages: every agent must resolve it to one robot
        raise ProfileError(
            f"robot name {robot!r} is ambiguous: {' and '.join(map(str, found))} both have it; rename one "
            "(a profile's name is its file's stem)"
        )
    if found:
        return found[0]
    known = ", ".join([*builtin, *robot_names(search)]) or "none"
    raise ProfileError(
        f"unknown robot {robot!r}: no {robot}.toml in {', '.join(map(str, dirs))} (known: {known}); "
        f"give a profile path, or add its directory to ${SEARCH_ENV}"
    )


def load_profile(
    robot: str | RobotProfile, search: Sequence[Path | str] = (), builtin: Sequence[str] = ()
) -> RobotProfile:
    """The validated profile of a robot name or profile path (a RobotProfile is returned as is); ``builtin``
    names the other known robots in the error for an unknown name."""
    if isinstance(robot, RobotProfile):
        return robot
    path = profile_path(robot, search, builtin)
    where = f"robot profile {str(path)!r}"
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ProfileError(f"cannot read {where}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ProfileError(f"{where} is not valid TOML: {exc}") from None
    return _parse(data, path, where)


def _parse(data: dict[str, Any], path: Path, where: str) -> RobotProfile:
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ProfileError(f"{where}: unknown key {unknown[0]!r}; known: {', '.join(sorted(_KEYS))}")
    name = path.stem  # the name agents look it up by: NAME.toml
    if not NAME_PATTERN.fullmatch(name):
        raise ProfileError(
            f"{where}: its file name (the robot's name) must be 1-64 characters of A-Z a-z 0-9 _ . -"
        )
    mjcf = (path.parent / _text(data, "mjcf", where)).resolve()
    if not mjcf.is_file():
        raise ProfileError(f"{where}: its MJCF file {str(mjcf)!r} does not exist")
    actuator = data.get("actuator", "position")
    if actuator not in ACTUATORS:
        raise ProfileError(f"{where}: actuator must be one of {', '.join(ACTUATORS)}, got {actuator!r}")
    motor = _motor(_table(data, "motor", where), actuator, where)
    period = data.get("control_period_s")
    head = data.get("head_joints", [])
    if not (isinstance(head, list) and len(head) in (0, 3) and all(isinstance(j, str) for j in head)):
        raise ProfileError(f"{where}: head_joints must list 3 joint names (neck tilt, pan, tilt) or none")
    camera = data.get("camera")
    if camera is not None and not isinstance(camera, str):
        raise ProfileError(f"{where}: camera must be a camera name, got {camera!r}")
    gait = _table(data, "gait", where)
    scale = gait.get("scale")
    return RobotProfile(
        name=name,
        path=path,
        mjcf=mjcf,
        legs=_legs(_table(data, "legs", where), where),
        imu_body=_text(data, "imu_body", where),
        standing=_standing(_table(data, "standing", where), where),
        camera=camera,
        head_joints=tuple(head),
        actuator=actuator,
        motor=motor,
        control_period_s=None if period is None else _number(period, "control_period_s", where, low=1e-4),
        physics=_physics(_table(data, "physics", where), where),
        limits_rad={
            joint: _range_deg(value, f"limits_deg.{joint}", where)
            for joint, value in _table(data, "limits_deg", where).items()
        },
        gait_scale=None if scale is None else _number(scale, "gait.scale", where, low=1e-3),
        gait_bounds=_gait_bounds(gait, where),
    )


def _unknown(table: Mapping[str, Any], known: Sequence[str], name: str, where: str) -> None:
    """ProfileError for the first key of a table that is not one of ``known``, listing them."""
    extra = sorted(set(table) - set(known))
    if extra:
        raise ProfileError(f"{where}: unknown key {extra[0]!r} in {name}; known: {', '.join(known)}")


def _motor(table: dict[str, Any], actuator: str, where: str) -> Motor:
    if table and actuator != "motor":
        raise ProfileError(f"{where}: [motor] is for actuator = 'motor', but actuator is {actuator!r}")
    _unknown(table, MOTOR_KEYS, "[motor]", where)
    if ("kp" in table) != ("kd" in table):
        raise ProfileError(
            f"{where}: [motor] needs both kp and kd (PD gains), or neither (then both are derived from the "
            f"model: docs/robot_profiles.md, Choosing gains); got only {'kp' if 'kp' in table else 'kd'}"
        )
    values: dict[str, Any] = {
        k: _number(table[k], f"motor.{k}", where, low=0.0) for k in ("kp", "kd") if k in table
    }
    for key in ("no_load_speed_rad_s", "peak_torque_nm"):  # one for every joint, or per joint of a leg
        if key in table:
            value = table[key]
            numbers = value if isinstance(value, list) else [value] * 3
            if len(numbers) != 3:
                raise ProfileError(
                    f"{where}: motor.{key} must be a number or three (the leg's joints from the body "
                    f"outwards), got {value!r}"
                )
            values[key] = tuple(_number(v, f"motor.{key}", where, low=1e-6) for v in numbers)
    return Motor(**values)


def _physics(table: dict[str, Any], where: str) -> dict[str, Any]:
    """[physics]: timestep_s, integrator, cone, impratio, contact_solref [timeconst s, dampratio],
    field_contact; each replaces the model's own."""
    _unknown(table, PHYSICS_KEYS, "[physics]", where)
    out: dict[str, Any] = {}
    for key, choices in (("integrator", INTEGRATORS), ("cone", CONES), ("field_contact", FIELD_CONTACTS)):
        if key in table:
            if table[key] not in choices:
                raise ProfileError(
                    f"{where}: physics.{key} must be one of {', '.join(choices)}, got {table[key]!r}"
                )
            out[key] = table[key]
    if "timestep_s" in table:
        out["timestep_s"] = _number(table["timestep_s"], "physics.timestep_s", where, low=1e-5)
        if not 0.0005 <= out["timestep_s"] <= 0.005:
            raise ProfileError(f"{where}: physics.timestep_s must be in [0.0005, 0.005] s")
    if "impratio" in table:
        out["impratio"] = _number(table["impratio"], "physics.impratio", where, low=1e-6)
    if "contact_solref" in table:
        value = table["contact_solref"]
        if not (isinstance(value, list) and len(value) == 2):
            raise ProfileError(
                f"{where}: physics.contact_solref must be [timeconst_s, dampratio], got {value!r}"
            )
        out["contact_solref"] = tuple(_number(v, "physics.contact_solref", where, low=1e-6) for v in value)
    return out


def _table(data: Mapping[str, Any], key: str, where: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ProfileError(f"{where}: {key} must be a table, got {value!r}")
    return value


def _text(data: Mapping[str, Any], key: str, where: str) -> str:
    value = data.get(key)
    if not isinstance(value, str) or not value:
        raise ProfileError(f"{where}: {key} must be given as a name, got {value!r}")
    return value


def _number(value: object, key: str, where: str, low: float = -math.inf) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value < low
    ):
        bound = "" if math.isinf(low) else f" >= {low}"
        raise ProfileError(f"{where}: {key} must be a finite number{bound}, got {value!r}")
    return float(value)


def _range_deg(value: object, key: str, where: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2):
        raise ProfileError(f"{where}: {key} must be [low, high] in degrees, got {value!r}")
    low, high = (_number(v, key, where) for v in value)
    if not low < high:
        raise ProfileError(f"{where}: {key} must have low < high, got {value!r}")
    return math.radians(low), math.radians(high)


def _legs(table: dict[str, Any], where: str) -> dict[str, LegSpec]:
    if set(table) != set(LEGS):
        raise ProfileError(f"{where}: [legs] must have exactly {', '.join(LEGS)}, got {', '.join(table)}")
    legs = {}
    for leg in LEGS:
        spec = table[leg]
        if not isinstance(spec, dict):
            raise ProfileError(f"{where}: legs.{leg} must be a table")
        _unknown(spec, FOOT_KEYS, f"[legs.{leg}]", where)
        joints = spec.get("joints")
        if not (isinstance(joints, list) and len(joints) == 3 and all(isinstance(j, str) for j in joints)):
            raise ProfileError(f"{where}: legs.{leg}.joints must list three joint names, got {joints!r}")
        if sum(kind in spec for kind in FOOT_KINDS) != 1:
            raise ProfileError(
                f"{where}: legs.{leg} needs exactly one of foot_geom, foot_site or foot_body "
                "(a body's sphere geom, or with foot_offset_m a point in its frame)"
            )
        if "foot_offset_m" in spec and "foot_body" not in spec:
            raise ProfileError(f"{where}: legs.{leg}.foot_offset_m is a point in foot_body's frame")
        offset = spec.get("foot_offset_m")
        if offset is not None and not (isinstance(offset, list) and len(offset) == 3):
            raise ProfileError(f"{where}: legs.{leg}.foot_offset_m must be [x, y, z] in m, got {offset!r}")
        radius = spec.get("foot_radius_m")
        legs[leg] = LegSpec(
            joints=tuple(joints),
            foot_geom=spec.get("foot_geom"),
            foot_site=spec.get("foot_site"),
            foot_radius_m=None
            if radius is None
            else _number(radius, f"legs.{leg}.foot_radius_m", where, 0.0),
            foot_body=spec.get("foot_body"),
            foot_offset_m=None
            if offset is None
            else tuple(_number(v, f"legs.{leg}.foot_offset_m", where) for v in offset),
        )
    seen: dict[str, str] = {}
    for leg, spec_leg in legs.items():
        for joint in spec_leg.joints:
            if joint in seen:
                raise ProfileError(f"{where}: joint {joint!r} is in both legs.{seen[joint]} and legs.{leg}")
            seen[joint] = leg
    return legs


def _standing(table: dict[str, Any], where: str) -> dict[str, float]:
    if set(table) != set(STANDING):
        missing = sorted(set(STANDING) - set(table)) or sorted(set(table) - set(STANDING))
        raise ProfileError(f"{where}: [standing] needs exactly {', '.join(STANDING)}; check {missing[0]!r}")
    standing = {key: _number(table[key], f"standing.{key}", where) for key in STANDING}
    for key in ("front_y_m", "rear_y_m"):
        if standing[key] < 0:
            raise ProfileError(
                f"{where}: standing.{key} is {standing[key]!r}, but it is outward from each hip on "
                "both sides (right legs are mirrored): give it >= 0"
            )
    return standing


def _gait_bounds(gait: dict[str, Any], where: str) -> dict[str, dict[str, tuple[float, ...]]]:
    """[gait.KIND] tables: parameter = [low, high] or [low, high, default], in the parameter's unit."""
    bounds: dict[str, dict[str, tuple[float, ...]]] = {}
    for kind, table in gait.items():
        if kind == "scale":
            continue
        if not isinstance(table, dict):
            raise ProfileError(f"{where}: gait.{kind} must be a table of parameter = [low, high(, default)]")
        bounds[kind] = {}
        for name, value in table.items():
            key = f"gait.{kind}.{name}"
            if not (isinstance(value, list) and len(value) in (2, 3)):
                raise ProfileError(f"{where}: {key} must be [low, high] or [low, high, default]: {value!r}")
            numbers = tuple(_number(v, key, where) for v in value)
            if not (numbers[0] <= numbers[1] and numbers[0] <= numbers[-1] <= numbers[1]):
                raise ProfileError(f"{where}: {key} must have low <= default <= high, got {value!r}")
            bounds[kind][name] = numbers
    return bounds
