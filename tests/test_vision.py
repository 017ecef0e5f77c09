"""Vision on rendered frames at known poses: the colour table, landmark identity, bearing and distance."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage

from protocol import LOCUS
from robot_agent import vision
from robot_agent.locus_gait import LocusGait
from robot_agent.robots import robot
from sim_field import build_world, field
from sim_field.camera import HeadCamera


@pytest.fixture(scope="module")
def scene():
    world = build_world()
    with HeadCamera(world) as camera:
        yield world, camera


def _view(scene, x, y, yaw, head=(0.0, 0.0, 0.0)):
    world, camera = scene
    world.place(LocusGait(LOCUS.defaults, robot("ers7")).standing_joints(), np.array(head), x, y, 0.115, yaw)
    world.step(40)
    return camera.frame(), world.sensors().head_joints_rad, world.true_pose()


def _truth(pose, lx, ly):
    bearing = math.atan2(ly - pose.y_m, lx - pose.x_m) - pose.yaw_rad
    return (bearing + math.pi) % (2 * math.pi) - math.pi, math.hypot(lx - pose.x_m, ly - pose.y_m)


def test_colour_table_names_the_field_colours():
    for name, cls in (
        ("carpet", vision.CARPET),
        ("yellow", vision.YELLOW),
        ("skyblue", vision.SKYBLUE),
        ("pink", vision.PINK),
        ("ball", vision.ORANGE),
    ):
        rgb = np.array(field.COLOURS[name])
        for shade in (0.55, 0.8, 1.0):  # headlight shading dims a colour without changing its hue
            pixel = np.clip(rgb * shade * 255, 0, 255).astype(np.uint8).reshape(1, 1, 3)
            assert vision.segment(pixel)[0, 0] == cls, (name, shade)
    assert vision.segment(np.full((1, 1, 3), 240, np.uint8))[0, 0] == vision.WHITE
    assert vision.segment(np.zeros((1, 1, 3), np.uint8))[0, 0] == vision.UNKNOWN


def _regions_by_scipy(classes):
    """landmark_regions as scipy labels it: the reference the compiled labelling must match."""
    landmark = (classes >= vision.YELLOW) & (classes <= vision.PINK)
    labels, _ = ndimage.label(landmark, structure=np.ones((3, 3)))
    regions = []
    for i, found in enumerate(ndimage.find_objects(labels), start=1):
        rows, cols = np.nonzero(labels[found] == i)
        if rows.size < vision.MIN_BLOB_PIXELS:
            continue
        rows, cols = rows + found[0].start, cols + found[1].start
        colours, region = classes[rows, cols], {}
        for colour in (vision.YELLOW, vision.SKYBLUE, vision.PINK):
            r, c = rows[colours == colour], cols[colours == colour]
            if r.size >= vision.MIN_BLOB_PIXELS:
                region[colour] = vision.Blob(colour, r.min(), r.max(), c.min(), c.max(), r.size)
        if region:
            regions.append(region)
    return regions


@settings(max_examples=150, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 24), st.integers(1, 24)), elements=st.integers(0, 6)))
def test_landmark_regions_are_scipys_8_connected_regions_in_raster_order(classes):
    assert vision.landmark_regions(classes) == _regions_by_scipy(classes)


def test_landmark_regions_hold_past_a_hundred_regions_and_combs_joined_at_their_foot():
    """More provisional labels than the labelling's first allocation (64), and regions whose pixels
    carry many labels until a last row joins them (combs of teeth joined at the bottom, in two colours)."""
    classes = np.zeros((60, 80), np.uint8)
    rows, columns = np.indices((30, 80))
    blocks = (rows % 3 < 2) & (columns % 4 < 3)  # 10 x 20 blocks of 2 x 3 pixels, one pixel apart
    classes[:30][blocks] = np.where((columns // 4) % 2, vision.YELLOW, vision.SKYBLUE)[blocks]
    classes[32:58, 2:78:2] = vision.PINK  # a comb: 38 teeth ...
    classes[58, 2:78] = vision.YELLOW  # ... joined at their foot
    regions = vision.landmark_regions(classes)
    assert len(regions) > 64
    assert regions == _regions_by_scipy(classes)


def test_segment_reads_the_colour_table_for_every_pixel():
    rgb = np.random.default_rng(3).integers(0, 256, (40, 50, 3), dtype=np.uint8)
    r, g, b = (rgb[..., channel].astype(int) >> 3 for channel in range(3))
    index = r * 1024 + g * 32 + b
    assert (vision.segment(rgb) == vision.COLOUR_TABLE.reshape(-1)[index]).all()


def test_camera_model_matches_the_simulated_camera(scene):
    world, _ = scene
    rng = np.random.default_rng(0)
    for _ in range(4):
        head = np.array([rng.uniform(-1.2, 0.0), rng.uniform(-1.5, 1.5), rng.uniform(-0.25, 0.7)])
        world.place(LocusGait(LOCUS.defaults, robot("ers7")).standing_joints(), head, 0.0, 0.0, 0.3, 0.4)
        torso_rot = world.data.xmat[world.model.body("torso").id].reshape(3, 3)
        cam = world.model.camera("head_camera").id
        pos = torso_rot.T @ (world.data.cam_xpos[cam] - world.data.xpos[world.model.body("torso").id])
        rot = torso_rot.T @ world.data.cam_xmat[cam].reshape(3, 3)
        model_pos, model_rot = vision.CameraModel(world).camera_in_body(head)
        np.testing.assert_allclose(model_pos, pos, atol=1e-9)
        np.testing.assert_allclose(model_rot, rot, atol=1e-9)


@pytest.mark.parametrize("distance", [1.2, 2.0, 3.0])
@pytest.mark.parametrize("beacon", field.BEACONS, ids=lambda b: b.name)
def test_beacons_are_identified_with_bearing_and_distance(scene, beacon, distance):
    rng = np.random.default_rng(int(distance * 10) + len(beacon.name))
    inward = -math.copysign(1.0, beacon.y)
    angle = rng.uniform(-0.6, 0.6)
    x, y = beacon.x + distance * math.sin(angle), beacon.y + inward * distance * math.cos(angle)
    yaw = math.atan2(beacon.y - y, beacon.x - x) + rng.uniform(-0.25, 0.25)
    frame, head, pose = _view(scene, x, y, yaw, head=(0.0, rng.uniform(-0.2, 0.2), 0.1))
    seen = {o.landmark: o for o in vision.observe(frame, head, vision.CameraModel(scene[0]))}
    assert beacon.name in seen, sorted(seen)
    bearing, true_distance = _truth(pose, beacon.x, beacon.y)
    assert abs(math.degrees(seen[beacon.name].bearing_rad - bearing)) < 2.0
    assert abs(seen[beacon.name].distance_m / true_distance - 1.0) < 0.10


@pytest.mark.parametrize("goal", ["yellow", "skyblue"])
def test_goals_are_identified_with_their_bearing(scene, goal):
    gx, _ = field.GOALS[goal]
    frame, head, pose = _view(scene, gx * 0.3, 0.4, math.atan2(-0.4, gx * 0.7) + 0.1)
    seen = {o.landmark: o for o in vision.observe(frame, head, vision.CameraModel(scene[0]))}
    lx, ly = vision.landmark_positions()[f"goal_{goal}"]
    bearing, distance = _truth(pose, lx, ly)
    assert f"goal_{goal}" in seen and not any(name.startswith("beacon") for name in seen)
    assert abs(math.degrees(seen[f"goal_{goal}"].bearing_rad - bearing)) < 3.0
    assert abs(seen[f"goal_{goal}"].distance_m / distance - 1.0) < 0.25


def test_nothing_is_seen_looking_at_bare_carpet(scene):
    frame, head, _ = _view(scene, 0.0, 0.0, 0.0, head=(-1.2, 0.0, 0.0))
    assert vision.observe(frame, head, vision.CameraModel(scene[0])) == []
