"""Putting a robot on the field: the field's MJCF, the robot's model from its profile (checked against
it), the sensors gaitevo adds, attached and compiled with MjSpec; or a built-in robot's MJCF, which its
module writes (compose_module: the biped).

The robot keeps the names its MJCF gives (attached with an empty prefix), so they must not clash with the
field's. Its geoms all get the field's contact softness, chosen once for every contact.
"""

from __future__ import annotations

import math
import warnings
from contextlib import contextmanager
from types import ModuleType

import mujoco

from sim_field import field as field_mjcf
from sim_field.errors import ProfileError
from sim_field.profile import RobotProfile

# Contact: one softness for every contact, chosen once (time constant 10 ms, critically damped). It changes
# the speed of a gait by several cm/s (docs/facts.md, "Simulating the robot in MuJoCo"), so it is fixed here,
# set on every geom of every robot, and covered by the calibration test.
CONTACT_SOLREF = (0.01, 1.0)
TOUCH_SITE_SCALE = 1.25  # a foot geom's touch site is this much larger than the geom
BUILD_HEIGHT_M = 0.15  # torso height at build time (World.place puts the robot where it belongs)


def _field_mjcf(timestep: float, with_field: bool, ball: bool, robot: dict[str, str] | None = None) -> str:
    """The world: options, rendering settings, the field (or a bare carpet), and a robot's MJCF fragments
    (``defaults``, ``body``, ``actuators``, ``sensors``) if given."""
    robot = robot or dict.fromkeys(("defaults", "body", "actuators", "sensors"), "")
    world = (
        field_mjcf.field_body(ball=ball)
        if with_field
        else ('<geom name="carpet" type="plane" size="3 2 0.05" material="carpet" condim="3"/>')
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
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.45 0.62 0.86" rgb2="0.93 0.95 0.98"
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
        else:
            wanted.append(("site", f"legs.{leg}.foot_site", spec_leg.foot_site, spec.site, spec.sites))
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


def _robot_spec(profile: RobotProfile) -> mujoco.MjSpec:
    """The robot's MJCF with a touch site per foot and an IMU site, checked against its profile."""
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
    for geom in spec.geoms:
        geom.solref = CONTACT_SOLREF
    root.add_site(name="imu", size=[0.005] * 3, rgba=[0, 0, 0, 0])
    for leg, spec_leg in profile.legs.items():
        if spec_leg.foot_geom is not None:
            geom = spec.geom(spec_leg.foot_geom)
            if geom.type != mujoco.mjtGeom.mjGEOM_SPHERE:
                raise ProfileError(
                    f"{profile.where()}: legs.{leg}.foot_geom {geom.name!r} is not a sphere; "
                    "name a foot_site (with foot_radius_m) instead"
                )
            size = [TOUCH_SITE_SCALE * geom.size[0]] * 3
            geom.parent.add_site(name=f"{leg}_touch", pos=geom.pos, size=size, rgba=[0, 0, 0, 0])
    return spec


def compose(profile: RobotProfile, timestep: float, with_field: bool, ball: bool, pose) -> mujoco.MjModel:
    """The field with the robot attached at pose (x m, y m, yaw rad), sensors added, compiled."""
    world = mujoco.MjSpec.from_string(_field_mjcf(timestep, with_field, ball))
    robot = _robot_spec(profile)
    x, y, yaw = pose
    frame = world.worldbody.add_frame(
        pos=[x, y, BUILD_HEIGHT_M], quat=[math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    )
    with _quiet_mujoco():  # an empty prefix keeps the profile's names (MuJoCo warns it cannot save them)
        frame.attach_body(robot.body(profile.imu_body), "", "")
        for name in ("accelerometer", "gyro"):
            world.add_sensor(
                name=name,
                type=getattr(mujoco.mjtSensor, f"mjSENS_{name.upper()}"),
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname="imu",
            )
        for leg, spec_leg in profile.legs.items():
            site = f"{leg}_touch" if spec_leg.foot_geom is not None else spec_leg.foot_site
            world.add_sensor(
                name=f"{leg}_touch",
                type=mujoco.mjtSensor.mjSENS_TOUCH,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=site,
            )
        try:
            return world.compile()
        except ValueError as exc:
            raise ProfileError(f"{profile.where()}: the robot does not compile on the field: {exc}") from None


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
