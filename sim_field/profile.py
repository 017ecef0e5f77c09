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
STANDING = ("front_x_m", "rear_x_m", "front_y_m", "rear_y_m", "front_height_m", "rear_height_m")
NAME_PATTERN = re.compile(r"[A-Za-z0-9_.-]{1,64}")  # protocol's ID: a profile's name travels in messages
_KEYS = {
    "mjcf",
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
    """One leg: its three hinge joints from the body outwards, and its foot (a geom or a site)."""

    joints: tuple[str, str, str]
    foot_geom: str | None = None  # the contact geom: its centre is the foot point, its radius the sole's
    foot_site: str | None = None  # or a site at the foot point (then foot_radius_m says how far the sole is)
    foot_radius_m: float | None = None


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
    kp: float = 0.0  # PD gains of the agent's loop on torque motors (actuator = "motor")
    kd: float = 0.0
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
    motor = _table(data, "motor", where)
    if actuator == "motor":
        if set(motor) != {"kp", "kd"}:
            raise ProfileError(f"{where}: actuator 'motor' needs [motor] kp and kd (PD gains), got {motor}")
        gains = {k: _number(motor[k], f"motor.{k}", where, low=0.0) for k in ("kp", "kd")}
    elif motor:
        raise ProfileError(f"{where}: [motor] gains are for actuator = 'motor', but actuator is {actuator!r}")
    else:
        gains = {"kp": 0.0, "kd": 0.0}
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
        kp=gains["kp"],
        kd=gains["kd"],
        limits_rad={
            joint: _range_deg(value, f"limits_deg.{joint}", where)
            for joint, value in _table(data, "limits_deg", where).items()
        },
        gait_scale=None if scale is None else _number(scale, "gait.scale", where, low=1e-3),
        gait_bounds=_gait_bounds(gait, where),
    )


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
        extra = sorted(set(spec) - {"joints", "foot_geom", "foot_site", "foot_radius_m"})
        if extra:
            raise ProfileError(f"{where}: legs.{leg} has an unknown key {extra[0]!r}")
        joints = spec.get("joints")
        if not (isinstance(joints, list) and len(joints) == 3 and all(isinstance(j, str) for j in joints)):
            raise ProfileError(f"{where}: legs.{leg}.joints must list three joint names, got {joints!r}")
        if ("foot_geom" in spec) == ("foot_site" in spec):
            raise ProfileError(f"{where}: legs.{leg} needs one of foot_geom or foot_site")
        radius = spec.get("foot_radius_m")
        legs[leg] = LegSpec(
            joints=tuple(joints),
            foot_geom=spec.get("foot_geom"),
            foot_site=spec.get("foot_site"),
            foot_radius_m=None
            if radius is None
            else _number(radius, f"legs.{leg}.foot_radius_m", where, 0.0),
        )
    return legs


def _standing(table: dict[str, Any], where: str) -> dict[str, float]:
    if set(table) != set(STANDING):
        missing = sorted(set(STANDING) - set(table)) or sorted(set(table) - set(STANDING))
        raise ProfileError(f"{where}: [standing] needs exactly {', '.join(STANDING)}; check {missing[0]!r}")
    return {key: _number(table[key], f"standing.{key}", where) for key in STANDING}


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
