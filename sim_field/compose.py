"""Putting a robot on the field: the field's MJCF, the robot's model from its profile (checked against
it), the sensors gaitevo adds, attached and compiled with MjSpec; or a built-in robot's MJCF, which its
module writes (compose_module: the biped).

A profile's robot is attached as its maker wrote it: it keeps its names (an empty prefix), its own sites
and sensors, and its physics (its <option> and its geoms' contact parameters) unless the profile's
[physics] replaces them. What gaitevo adds to it (an IMU site, touch sites, sensors) is named PREFIX...,
and the field's materials too; a robot name that still clashes with the field's (its geoms carpet,
line_..., goal_..., beacon_..., ball) is a ProfileError. ``Composed.changes`` lists, in words, every value
the robot is simulated with that is not its model's own.
"""

from __future__ import annotations

import math
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from types import ModuleType

import mujoco
import numpy as np

from sim_field import field as field_mjcf
from sim_field.errors import ProfileError
from sim_field.profile import LEGS, RobotProfile

# Contact: the field's softness, and the robots' where the profile does not keep the model's own (the
# built-in robots, the ERS-7 and bigdog say so in [physics]): time constant 10 ms, critically damped. It
# changes the speed of a gait by several cm/s (docs/facts.md, "Simulating the robot in MuJoCo"), and is
# covered by the calibration test.
CONTACT_SOLREF = (0.01, 1.0)
CARPET_FRICTION = 1.0  # the field's sliding friction (sim_field.field)
TOUCH_SITE_SCALE = 1.25  # a foot's touch site is this much larger than the foot
BUILD_HEIGHT_M = 0.15  # torso height at build time (World.place puts the robot where it belongs)
PREFIX = "gaitevo_"  # what gaitevo adds to a robot's model is named so
CONTROL_PERIOD_S = 0.008  # joint commands every 8 ms (the ERS-7's) unless the profile or model says
OPTION = ("timestep", "integrator", "cone", "impratio")  # what [physics] may replace of the model's <option>
# every <option> attribute the robot's model sets is kept: copied onto the world's
_COPIED = (
    "timestep", "integrator", "cone", "impratio", "solver", "iterations", "ls_iterations", "tolerance",
    "ls_tolerance", "noslip_iterations", "noslip_tolerance", "ccd_iterations", "ccd_tolerance", "jacobian",
    "gravity", "wind", "magnetic", "density", "viscosity", "disableflags", "enableflags", "o_margin",
    "o_solref", "o_solimp", "o_friction",
)  # fmt: skip


def sensor(name: str) -> str:
    """The name of a sensor gaitevo adds to a profile's robot (accelerometer, gyro, <leg>_touch)."""
    return PREFIX + name


@dataclass(frozen=True)
class Composed:
    """A compiled world with a profile's robot: the model, each leg's foot (LEGS order: the site gaitevo
    put at its point and the sole's radius, m), the control period (s) and what is not the model's own."""

    model: mujoco.MjModel
    foot_sites: tuple[str, ...]
    foot_radius_m: tuple[float, ...]
    control_period_s: float
    changes: tuple[str, ...]


def _field_mjcf(timestep: float, with_field: bool, ball: bool, robot: dict[str, str] | None = None) -> str:
    """The world: options, rendering settings, the field (or a bare carpet), and a robot's MJCF fragments
    (``defaults``, ``body``, ``actuators``, ``sensors``) if given."""
    robot = robot or dict.fromkeys(("defaults", "body", "actuators", "sensors"), "")
    world = (
        field_mjcf.field_body(ball=ball)
        if with_field
        else ('<geom name="carpet" type="plane" size="3 2 0.05" material="gaitevo_carpet" condim="3"/>')
    )
    return f"""
<mujoco model="gaitevo">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.55 0.55 0.55" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <global offwidth="640" offheight="480"/>
    <map znear="0.01" zfar="40"/>
  </visual>
  <asset>
    {field_mjcf.field_assets()}
    <!-- drawn by the follow camera only: the head camera renders with the skybox off (sim_field.camera) -->
    <texture name="{PREFIX}sky" type="skybox" builtin="gradient" rgb1="0.45 0.62 0.86" rgb2="0.93 0.95 0.98"
             width="256" height="256"/>
  </asset>
  <default>
    <geom solref="{CONTACT_SOLREF[0]} {CONTACT_SOLREF[1]}"/>
    {robot["defaults"]}
  </default>
  <worldbody>
    {world}
    {robot["body"]}
  </worldbody>
  <actuator>{robot["actuators"]}</actuator>
  <sensor>{robot["sensors"]}</sensor>
</mujoco>"""


def _names(elements) -> str:
    named = sorted(e.name for e in elements if e.name and e.name != "world")
    return ", ".join(named) if named else "none"


def _check_names(spec: mujoco.MjSpec, profile: RobotProfile) -> None:
    """ProfileError naming the first joint, site, geom, body or camera the profile names and the MJCF lacks,
    with the names of that kind the MJCF has."""
    wanted = [("body", "imu_body", profile.imu_body, spec.body, spec.bodies)]
    for leg, spec_leg in profile.legs.items():
        wanted += [("joint", f"legs.{leg}.joints", j, spec.joint, spec.joints) for j in spec_leg.joints]
        if spec_leg.foot_geom is not None:
            wanted.append(("geom", f"legs.{leg}.foot_geom", spec_leg.foot_geom, spec.geom, spec.geoms))
        elif spec_leg.foot_site is not None:
            wanted.append(("site", f"legs.{leg}.foot_site", spec_leg.foot_site, spec.site, spec.sites))
        else:
            wanted.append(("body", f"legs.{leg}.foot_body", spec_leg.foot_body, spec.body, spec.bodies))
    wanted += [("joint", "head_joints", j, spec.joint, spec.joints) for j in profile.head_joints]
    wanted += [("joint", "limits_deg", j, spec.joint, spec.joints) for j in profile.limits_rad]
    if profile.camera is not None:
        wanted.append(("camera", "camera", profile.camera, spec.camera, spec.cameras))
    for kind, key, name, find, every in wanted:
        if find(name) is None:
            raise ProfileError(
                f"{profile.where()}: {key} names {kind} {name!r}, which {str(profile.mjcf)!r} does not have; "
                f"its {'bodies' if kind == 'body' else kind + 's'}: {_names(every)}"
            )


_KINDS = ("bodies", "geoms", "sites", "joints", "cameras", "lights", "materials", "textures", "meshes")


def _check_clashes(world: mujoco.MjSpec, robot: mujoco.MjSpec, profile: RobotProfile) -> None:
    """ProfileError for an element name the robot's model and the field both have."""
    for kind in _KINDS:
        field_names = {e.name for e in getattr(world, kind) if e.name and e.name != "world"}
        for element in getattr(robot, kind):
            if element.name in field_names:
                raise ProfileError(
                    f"{profile.where()}: {str(profile.mjcf)!r} names one of its {kind} {element.name!r}, "
                    f"which the field uses (sim_field.field: carpet, surround, line_..., circle_inside, "
                    f"goal_..., beacon_..., ball); rename it in the MJCF (and in the profile if it names it)"
                )


def _foot(spec: mujoco.MjSpec, profile: RobotProfile, leg: str) -> tuple[mujoco.MjsBody, np.ndarray, float]:
    """A leg's foot: its body, its point in that body's frame (m) and the sole's radius (m)."""
    spec_leg, where = profile.legs[leg], profile.where()
    if spec_leg.foot_site is not None:
        site = spec.site(spec_leg.foot_site)
        return site.parent, np.array(site.pos), spec_leg.foot_radius_m or 0.0
    if spec_leg.foot_geom is not None:
        geom = spec.geom(spec_leg.foot_geom)
        if geom.type != mujoco.mjtGeom.mjGEOM_SPHERE:
            raise ProfileError(
                f"{where}: legs.{leg}.foot_geom {geom.name!r} is not a sphere; "
                "name a foot_site (with foot_radius_m) instead, or give foot_body and foot_offset_m"
            )
        return geom.parent, np.array(geom.pos), float(geom.size[0])
    body = spec.body(spec_leg.foot_body)
    spheres = [g for g in body.geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
    if spec_leg.foot_offset_m is not None:
        point = np.array(spec_leg.foot_offset_m)
        at = [g for g in spheres if np.linalg.norm(np.array(g.pos) - point) < 1e-3]
        if spec_leg.foot_radius_m is None and not at:
            raise ProfileError(
                f"{where}: legs.{leg}: body {body.name!r} has no sphere geom at foot_offset_m "
                f"{list(spec_leg.foot_offset_m)}: give foot_radius_m (how far the sole is from that point)"
            )
        radius = spec_leg.foot_radius_m if spec_leg.foot_radius_m is not None else float(at[0].size[0])
        return body, point, radius
    if len(spheres) != 1:
        raise ProfileError(
            f"{where}: legs.{leg}: body {body.name!r} has {len(spheres)} sphere geoms, so which is the foot "
            "is not clear: give foot_offset_m (the foot point in the body's frame, m)"
        )
    radius = spec_leg.foot_radius_m if spec_leg.foot_radius_m is not None else float(spheres[0].size[0])
    return body, np.array(spheres[0].pos), radius


def _robot_spec(profile: RobotProfile) -> tuple[mujoco.MjSpec, tuple[float, ...]]:
    """The robot's MJCF with gaitevo's IMU site and a touch site at each foot point (PREFIX...), checked
    against its profile; and the feet's sole radii (m, LEGS order)."""
    try:
        spec = mujoco.MjSpec.from_file(str(profile.mjcf))
    except ValueError as exc:
        raise ProfileError(f"{profile.where()}: cannot read its MJCF {str(profile.mjcf)!r}: {exc}") from None
    _check_names(spec, profile)
    root = spec.body(profile.imu_body)
    if root.parent.name != "world" or [j.type for j in root.joints] != [mujoco.mjtJoint.mjJNT_FREE]:
        raise ProfileError(
            f"{profile.where()}: imu_body {profile.imu_body!r} must be the robot's free-floating root body "
            "(a child of the worldbody with a <freejoint/>)"
        )
    solref = profile.physics.get("contact_solref")
    if solref is not None:
        for geom in spec.geoms:
            geom.solref = solref
    root.add_site(name=sensor("imu"), size=[0.005] * 3, rgba=[0, 0, 0, 0])
    radii = []
    for leg in LEGS:
        body, point, radius = _foot(spec, profile, leg)
        if profile.legs[leg].foot_site is None:
            size = [TOUCH_SITE_SCALE * max(radius, 0.002)] * 3
            body.add_site(name=sensor(f"{leg}_touch"), pos=point, size=size, rgba=[0, 0, 0, 0])
        radii.append(radius)
    return spec, tuple(radii)


def _enum(enum, prefix: str, name: str | None):
    """MuJoCo's value of an <option> keyword (e.g. "implicitfast"), None for None."""
    return None if name is None else getattr(enum, prefix + name.upper())


def _option_name(key: str, value) -> str:
    if key == "integrator":
        return mujoco.mjtIntegrator(value).name.removeprefix("mjINT_").lower()
    if key == "cone":
        return mujoco.mjtCone(value).name.removeprefix("mjCONE_").lower()
    return f"{value:g} s" if key == "timestep" else f"{value:g}"


def _physics(world: mujoco.MjSpec, robot: mujoco.MjSpec, profile: RobotProfile) -> list[str]:
    """Put the robot model's <option> on the world, then the profile's [physics]; the changes in words."""
    own = robot.option
    for key in _COPIED:
        setattr(world.option, key, getattr(own, key))
    physics, changes = profile.physics, []
    values = {
        "timestep": physics.get("timestep_s"),
        "integrator": _enum(mujoco.mjtIntegrator, "mjINT_", physics.get("integrator")),
        "cone": _enum(mujoco.mjtCone, "mjCONE_", physics.get("cone")),
        "impratio": physics.get("impratio"),
    }
    for key, value in values.items():
        if value is not None and value != getattr(own, key):
            setattr(world.option, key, value)
            changes.append(
                f"{key} {_option_name(key, value)} (the model's {_option_name(key, getattr(own, key))}; "
                "the profile's [physics])"
            )
    if "contact_solref" in physics:
        a, b = physics["contact_solref"]
        changes.append(f"contact softness solref {a:g} {b:g} on every robot geom (the profile's [physics])")
    if physics.get("field_contact", "robot") == "robot":
        for geom in world.geoms:  # the field's: lower priority, so the robot's own parameters govern
            geom.priority = -1
    else:
        changes.append(
            f"contacts with the field mix the robot's parameters with the field's (MuJoCo's rule: the larger "
            f"friction, at least the carpet's {CARPET_FRICTION:g}, and the mean softness with the field's "
            f"solref {CONTACT_SOLREF[0]:g} {CONTACT_SOLREF[1]:g}; the profile's field_contact = 'mixed')"
        )
    return changes


def _control_period(robot: mujoco.MjSpec, profile: RobotProfile, timestep: float) -> tuple[float, str]:
    """The control period (s): the profile's, else the model's <numeric name="control_period_s">, else 8 ms;
    and, if it is not the model's own, how it was chosen."""
    own = next((n.data[0] for n in robot.numerics if n.name == "control_period_s" and len(n.data)), None)
    if profile.control_period_s is not None:
        period, change = profile.control_period_s, "" if own == profile.control_period_s else "the profile's"
    elif own is not None:
        period, change = float(own), ""
    else:
        period, change = CONTROL_PERIOD_S, "gaitevo's default: the model gives none"
    steps = period / timestep
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        raise ProfileError(
            f"{profile.where()}: the control period {period:g} s is not a whole number of timesteps "
            f"({timestep:g} s): set control_period_s to a multiple of it"
        )
    return period, (f"control period {1000 * period:g} ms ({change})" if change else "")


def _scale_field(world: mujoco.MjSpec, scale: float) -> None:
    """The field's geoms and bodies (everything in the world before the robot), ``scale`` times as big."""
    for geom in world.worldbody.geoms:
        geom.pos = np.array(geom.pos) * scale
        size = np.array(geom.size)
        if geom.type == mujoco.mjtGeom.mjGEOM_PLANE:
            size[:2] *= scale
        else:
            size *= scale
        geom.size = size
    for body in world.worldbody.bodies:
        body.pos = np.array(body.pos) * scale


def compose(profile: RobotProfile, with_field: bool, ball: bool, pose, field_scale: float = 1.0) -> Composed:
    """The field (``field_scale`` times the RoboCup field) with the robot attached at pose (x m, y m,
    yaw rad), sensors added, compiled with the robot's physics (see the module docstring)."""
    world = mujoco.MjSpec.from_string(_field_mjcf(0.004, with_field, ball))
    if field_scale != 1.0:
        _scale_field(world, field_scale)
    robot, radii = _robot_spec(profile)
    _check_clashes(world, robot, profile)
    changes = _physics(world, robot, profile)
    period, change = _control_period(robot, profile, world.option.timestep)
    changes += [change] if change else []
    x, y, yaw = pose
    frame = world.worldbody.add_frame(
        pos=[x, y, BUILD_HEIGHT_M], quat=[math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    )
    with _quiet_mujoco():  # an empty prefix keeps the profile's names (MuJoCo warns it cannot save them)
        frame.attach_body(robot.body(profile.imu_body), "", "")
        for name in ("accelerometer", "gyro"):
            world.add_sensor(
                name=sensor(name),
                type=getattr(mujoco.mjtSensor, f"mjSENS_{name.upper()}"),
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=sensor("imu"),
            )
        sites = []
        for leg in LEGS:
            spec_leg = profile.legs[leg]
            site = sensor(f"{leg}_touch") if spec_leg.foot_site is None else spec_leg.foot_site
            sites.append(site)
            world.add_sensor(
                name=sensor(f"{leg}_touch"),
                type=mujoco.mjtSensor.mjSENS_TOUCH,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=site,
            )
        for joint in (j for leg in LEGS for j in profile.legs[leg].joints):
            world.add_sensor(  # the torque its actuators apply, N m: how often a motor is at its limit
                name=sensor(f"{joint}_torque"),
                type=mujoco.mjtSensor.mjSENS_JOINTACTFRC,
                objtype=mujoco.mjtObj.mjOBJ_JOINT,
                objname=joint,
            )
        try:
            model = world.compile()
        except ValueError as exc:
            raise ProfileError(f"{profile.where()}: the robot does not compile on the field: {exc}") from None
    return Composed(model, tuple(sites), radii, period, tuple(changes))


def compose_module(module: ModuleType, timestep: float, with_field: bool, ball: bool, pose) -> mujoco.MjModel:
    """The field with a built-in robot at pose (x m, y m, yaw rad): its module (sim_field.biped) writes
    its MJCF (robot_defaults, robot_body, robot_actuators, robot_sensors), its torso BUILD_HEIGHT_M up."""
    x, y, yaw = pose
    robot = {
        "defaults": module.robot_defaults(),
        "body": module.robot_body((x, y, module.BUILD_HEIGHT_M), yaw),
        "actuators": module.robot_actuators(),
        "sensors": module.robot_sensors(),
    }
    return mujoco.MjModel.from_xml_string(_field_mjcf(timestep, with_field, ball, robot))


@contextmanager
def _quiet_mujoco():
    """Silence MuJoCo's warnings (C and Python) for the duration."""
    previous = mujoco.get_mju_user_warning()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mujoco.set_mju_user_warning(lambda _message: None)
        try:
            yield
        finally:
            mujoco.set_mju_user_warning(previous)
