"""The follow camera's look (a white, rounded robot, a sky, a soft shadow) is its own: the model, the physics
and the head camera's calibrated frames are what they were."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from protocol import LOCUS
from robot_agent.locus_gait import LocusGait
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import build_world
from sim_field.camera import FollowCamera, HeadCamera


@pytest.fixture(scope="module")
def world():
    world = build_world()
    gait = LocusGait(LOCUS.defaults, robot("ers7"))
    world.place(gait.standing_joints(), np.zeros(3), 0.0, 0.0, 0.115, 0.4)
    world.step(25)
    return world


def model_look(model: mujoco.MjModel) -> list[np.ndarray]:
    """What the model says about how geoms and lights look, copied."""
    return [a.copy() for a in (model.geom_rgba, model.geom_type, model.geom_size, model.light_castshadow)]


def test_the_follow_camera_leaves_the_model_and_the_head_cameras_frames_alone(world):
    before = model_look(world.model)
    with HeadCamera(world, noise_sd=0.0, gain_sd=0.0) as early:
        head = early.frame()
        with FollowCamera(world) as follow:
            follow.frame()
        assert np.array_equal(early.frame(), head)  # the same context, after a dressed follow frame
    with HeadCamera(world, noise_sd=0.0, gain_sd=0.0) as late:  # a context made after the follow camera's
        assert np.array_equal(late.frame(), head)
    assert all(np.array_equal(a, b) for a, b in zip(before, model_look(world.model), strict=True))
    assert world.model.vis.quality.shadowsize == 0  # the follow camera's shadow map was its context's only


def segmentation(world, camera: mujoco.MjvCamera, width: int, height: int) -> np.ndarray:
    """(height, width, 2) object id and type of every pixel of the follow camera's view (id -1: nothing)."""
    with mujoco.Renderer(world.model, height=height, width=width) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(world.data, camera=camera)
        return renderer.render()


class Shadowless(FollowCamera):
    flags_on = (mujoco.mjtRndFlag.mjRND_SKYBOX,)


def test_the_follow_camera_shows_a_white_robot_a_sky_and_its_shadow(world):
    with FollowCamera(world, 480, 360, elevation_deg=-12.0) as follow:
        picture = follow.frame().astype(int)
        ids = segmentation(world, follow.camera, 480, 360)
    with Shadowless(world, 480, 360, elevation_deg=-12.0) as plain:
        unshadowed = plain.frame().astype(int)
    model = world.model
    root = model.body_rootid[world.root_body]
    is_geom = ids[..., 1] == mujoco.mjtObj.mjOBJ_GEOM
    robot_pixels = is_geom & (model.body_rootid[model.geom_bodyid[np.maximum(ids[..., 0], 0)]] == root)
    assert robot_pixels.sum() > 500
    shell = picture[robot_pixels]
    assert np.median(shell.mean(axis=1)) > 170  # white, not the model's dark grey (0.28)
    sky = ids[..., 0] == -1
    assert sky.sum() > 1000
    r, b = np.median(picture[sky][:, 0]), np.median(picture[sky][:, 2])
    assert b > 150 and b > r + 20  # blue above the horizon, not black
    ground = is_geom & ~robot_pixels  # carpet and lines
    darker = picture[ground].sum(axis=1) < 0.85 * unshadowed[ground].sum(axis=1)
    assert darker.sum() > 300  # the robot's shadow on the field


def test_rendering_the_follow_camera_changes_no_walk():
    ers7 = robot("ers7")
    settings = ers7.settings("true", time_limit_s=2.5, seed=4)
    seen = []

    def film(world, t):
        if len(seen) < 3 and t > 0.5 * (len(seen) + 1):
            with FollowCamera(world, 160, 120) as camera:
                seen.append(camera.frame())

    filmed = Trial(ers7).walk("locus", LOCUS.defaults, settings, on_control_step=film)
    plain = Trial(ers7).walk("locus", LOCUS.defaults, settings, on_control_step=lambda world, t: None)
    assert len(seen) == 3
    assert (filmed.speed_m_s, filmed.true_speed_m_s, filmed.duration_s, filmed.cut_reason) == (
        plain.speed_m_s,
        plain.true_speed_m_s,
        plain.duration_s,
        plain.cut_reason,
    )
