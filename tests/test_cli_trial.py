"""`robot-agent trial` as a user runs it: JSON output, videos, and clear errors for bad gait files."""

import json
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from typer.testing import CliRunner

from protocol import LOCUS
from robot_agent.cli import app

pytestmark = pytest.mark.slow  # robot-agent runs as a process, or walks
AGENT = [str(Path(sys.executable).with_name("robot-agent"))]


def _run(*args, timeout=60):
    return subprocess.run([*AGENT, "trial", *args], capture_output=True, text=True, timeout=timeout)


def test_default_trial_prints_json_with_the_calibrated_speed():
    proc = _run("--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert {"speed_m_s", "true_speed_m_s", "fell", "duration_s"} <= result.keys()
    assert 0.24 <= result["true_speed_m_s"] <= 0.30 and result["fell"] is False


def test_a_best_gait_file_runs_and_a_video_is_written(tmp_path):
    gait = tmp_path / "best_gait.json"
    gait.write_text(json.dumps({"gait_kind": "locus", "params": LOCUS.defaults, "speed_m_s": 0.27}))
    video = tmp_path / "walk.gif"
    proc = _run("--gait", str(gait), "--video", str(video), "--json", "--time-limit-s", "1.5", "--seed", "3")
    assert proc.returncode == 0, proc.stderr
    assert video.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


def test_camera_video_shows_the_robots_view_and_its_map(tmp_path):
    video = tmp_path / "eyes.gif"
    proc = _run("--camera-video", str(video), "--json", "--time-limit-s", "1.5")
    assert proc.returncode == 0, proc.stderr
    frames = iio.imread(video)
    assert frames.shape[0] >= 40 and frames.shape[1:] == (320, 2 * 208 + 432, 3)  # view x2 beside the map
    chart = frames[-1][:, 2 * 208 :]
    assert np.mean(chart[:288].sum(axis=2) == 0) < 0.01  # the map fills its side: no empty quarter
    legend = chart[288:]
    assert (np.abs(legend.astype(int) - (255, 40, 40)).sum(axis=2) < 30).sum() > 40  # the estimated path's
    assert (legend.min(axis=2) > 240).sum() > 40  # and the true path's line in the legend
    assert json.loads(proc.stdout)["duration_s"] == pytest.approx(1.5, abs=0.01)


def _params(**changes):
    params = dict(LOCUS.defaults)
    for name, value in changes.items():
        if value is None:
            del params[name]
        else:
            params[name] = value
    return params


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (_params(stride_m=None), "missing locus gait parameter 'stride_m'"),
        (_params(speed_boost=1.0), "unknown locus gait parameter 'speed_boost'"),
        (_params(period_s="fast"), "period_s must be a number in [0.25, 1.0] s, got 'fast'"),
        (_params(period_s=1.7), "period_s must be in [0.25, 1.0] s, got 1.7"),
        (_params(duty_factor=0.1), "duty_factor must be in [0.35, 0.8] 1, got 0.1"),
    ],
)
def test_a_bad_gait_file_exits_2_naming_the_parameter(tmp_path, content, message):
    """In this process (the console script's own exit is test_a_missing_or_malformed_gait_file_exits_2)."""
    gait = tmp_path / "gait.json"
    gait.write_text(json.dumps(content))
    result = CliRunner().invoke(app, ["trial", "--gait", str(gait)])
    assert result.exit_code == 2
    assert message in " ".join(result.stderr.split())


def test_a_missing_or_malformed_gait_file_exits_2(tmp_path):
    proc = _run("--gait", str(tmp_path / "nope.json"))
    assert proc.returncode == 2 and "cannot read gait file" in proc.stderr
    bad = tmp_path / "bad.json"
    bad.write_text("{period_s: 0.4")
    proc = _run("--gait", str(bad))
    assert proc.returncode == 2 and "not valid JSON" in proc.stderr


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--course-m", "0.2", "--seed", "1"], "completed the course"),
        (["--robot", "biped", "--time-limit-s", "2.5", "--seed", "1"], "walked the whole time"),
    ],
)
def test_the_summary_line_says_how_a_walk_that_was_not_cut_ended(args, says):
    proc = _run(*args)
    assert proc.returncode == 0, proc.stderr
    assert says in proc.stdout and "fell" not in proc.stdout, proc.stdout


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--course-m", "-1"], "--course-m must be finite and in (0, 10] m, got -1.0"),
        (["--time-limit-s", "0"], "--time-limit-s must be finite and in (0, 600] s, got 0.0"),
        (["--seed", "-1"], "--seed must be an integer in [0, 9223372036854775807], got -1"),
        (["--fitness", "sight"], "--fitness must be one of 'vision', 'true', got 'sight'"),
        (
            ["--sensor-latency-steps", "-1"],
            "--sensor-latency-steps must be a whole number of control steps >= 0",
        ),
    ],
)
def test_a_bad_trial_option_exits_2_naming_the_option_and_its_value(args, says):
    proc = _run(*args)
    assert proc.returncode == 2
    assert says in " ".join(proc.stderr.split())


def test_a_cpg_walk_with_the_imu_read_late_is_another_walk():
    """--sensor-latency-steps delays what the CPG feeds back; 0 is the walk without the option."""
    speeds = {}
    for latency in (None, "0", "3"):
        proc = _run(
            "--kind",
            "cpg",
            "--fitness",
            "true",
            "--time-limit-s",
            "2",
            "--json",
            *(["--sensor-latency-steps", latency] if latency else []),
        )
        assert proc.returncode == 0, proc.stderr
        speeds[latency] = json.loads(proc.stdout)["true_speed_m_s"]
    assert speeds[None] == speeds["0"] != speeds["3"]


NO_RENDERER = {"MUJOCO_GL": "osmesa", "PYOPENGL_PLATFORM": "osmesa"}  # Mesa's OSMesa is not installed here


def test_a_broken_renderer_is_one_line_and_exit_1_and_debug_shows_the_traceback():
    import os

    env = {**os.environ, **NO_RENDERER}
    plain = subprocess.run([*AGENT, "trial"], capture_output=True, text=True, timeout=120, env=env)
    if plain.returncode == 0:
        pytest.skip("OSMesa is installed here: the renderer works")
    assert plain.returncode == 1 and "Traceback" not in plain.stderr + plain.stdout
    (line,) = plain.stderr.strip().splitlines()
    assert line.startswith("error: RenderError: offscreen rendering failed") and "MUJOCO_GL=egl" in line
    debug = subprocess.run([*AGENT, "trial", "--debug"], capture_output=True, text=True, timeout=120, env=env)
    assert debug.returncode == 1 and "Traceback" in debug.stderr and "RenderError" in debug.stderr


def test_a_trial_without_videos_rolls_its_engine_compiled(monkeypatch):
    """Only a video needs the step-by-step loop (its per-step hook); without one the trial is the walk an
    evolution's agent walks, rolled in compiled chunks, which a hook would prevent."""
    from robot_agent.trial import Trial

    hooks = []
    run = Trial.run

    def spy(self, engine, settings, on_control_step=None, **kwargs):
        hooks.append(on_control_step)
        return run(self, engine, settings, on_control_step=on_control_step, **kwargs)

    monkeypatch.setattr(Trial, "run", spy)
    result = CliRunner().invoke(app, ["trial", "--json", "--fitness", "true", "--time-limit-s", "1"])
    assert result.exit_code == 0, result.output
    assert hooks == [None]
