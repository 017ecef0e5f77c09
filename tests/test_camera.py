"""The head camera sees the field's colours, noisy as a real camera: facing a beacon or a goal, its colours
fill the view."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from protocol import LOCUS
from robot_agent import vision
from robot_agent.locus_gait import LocusGait
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import build_world, field
from sim_field.camera import HeadCamera

_CLASS = {
    "carpet": vision.CARPET,
    "yellow": vision.YELLOW,
    "skyblue": vision.SKYBLUE,
    "pink": vision.PINK,
}


def _fraction(frame, colour_name):
    """Fraction of pixels that the robot's colour table names as this field colour."""
    return float(np.mean(vision.segment(frame) == _CLASS[colour_name]))


@pytest.fixture(scope="module")
def world():
    return build_world()


def _look_at(world, x, y, target_x, target_y):
    gait = LocusGait(LOCUS.defaults, robot("ers7"))
    yaw = math.atan2(target_y - y, target_x - x)
    world.place(gait.standing_joints(), np.zeros(3), x, y, 0.115, yaw)
    world.step(25)
    with HeadCamera(world) as camera:
        return camera.frame()


@pytest.mark.parametrize("beacon", field.BEACONS, ids=lambda b: b.name)
def test_facing_a_beacon_shows_its_two_band_colours(world, beacon):
    frame = _look_at(world, beacon.x * 0.4, beacon.y * 0.4, beacon.x, beacon.y)
    assert frame.shape == (160, 208, 3) and frame.dtype == np.uint8
    for colour in {beacon.top, beacon.bottom}:
        assert _fraction(frame, colour) > 0.002, colour
    other_goal = {"yellow", "skyblue"} - {beacon.top, beacon.bottom}
    assert _fraction(frame, other_goal.pop()) < 0.001


@pytest.mark.parametrize("goal", ["yellow", "skyblue"])
def test_facing_a_goal_shows_its_colour_on_green_carpet(world, goal):
    gx, gy = field.GOALS[goal]
    frame = _look_at(world, gx * 0.5, 0.0, gx, gy)
    assert _fraction(frame, goal) > 0.02
    assert _fraction(frame, "carpet") > 0.2
    other = "skyblue" if goal == "yellow" else "yellow"
    assert _fraction(frame, other) < 0.001


@pytest.mark.slow
def test_frames_are_rasterised_in_the_rendering_thread():
    """sim_field asks Mesa's llvmpipe for no worker threads: handing every frame to one on the other core and
    waiting for it made vision trials about 20% slower (sim_field/__init__.py). In a fresh process with
    Mesa's defaults otherwise."""
    script = (
        "from pathlib import Path\n"
        "from sim_field import build_world\n"
        "from sim_field.camera import HeadCamera\n"
        "with HeadCamera(build_world()) as camera:\n"
        "    camera.frame()\n"
        "    print(*[p.read_text().strip() for p in Path('/proc/self/task').glob('*/comm')])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"}
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    threads = done.stdout.split()
    assert threads and not [name for name in threads if name.startswith("llvmpipe")], threads


def test_geoms_out_of_view_are_left_out_of_the_scene_and_no_frame_changes():
    """Frustum culling: along walks that turn the head about, the frames drawn without the geoms wholly
    out of view are the frames drawn with everything, pixel for pixel; the robot's own body is never in
    its camera's view, so it is always left out."""
    chosen = robot("ers7")
    trial = Trial(chosen)
    camera = HeadCamera(trial.world)
    everything = np.zeros(0, dtype=int)
    model, data, cam = trial.world.model, trial.world.data, camera._camera_id
    own = {g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] != 0}
    culled, frames = [], 0

    def compare(world, walk_time_s):
        nonlocal frames
        if round(walk_time_s / trial.control_period_s) % 8:
            return
        hidden = camera._culled.outside(data.geom_xpos, data.cam_xpos[cam], data.cam_xmat[cam])
        culled_frame = camera._draw(camera._camera, hidden).copy()  # the renderer's buffer: the next draw's
        assert np.array_equal(culled_frame, camera._draw(camera._camera, everything))
        culled.append(set(hidden.tolist()))
        frames += 1

    gaits = (LOCUS.defaults, {**LOCUS.defaults, "period_s": 0.3, "stride_m": 0.09, "front_height_m": 0.08})
    for seed, params in enumerate(gaits):
        trial.walk(
            "locus", params, chosen.settings("vision", time_limit_s=3.0, seed=seed), on_control_step=compare
        )
    camera.close()
    trial.close()
    assert frames > 40
    assert all(own <= hidden for hidden in culled)
    assert min(len(hidden) for hidden in culled) > len(own)  # field geoms behind the camera too
