"""Real-time factor of a speed trial on one core, beside the physics-only factor of the same world.

Usage: python benchmarks/trial_speed.py [--repeats N] [--walk-s S] [--modes MODE ...]

The process pins itself to one CPU (Mesa's llvmpipe renders in the calling thread: sim_field's default
LP_NUM_THREADS=0), so the figures are what one robot agent costs on one core. Modes: the ERS-7's default
locus gait with no camera, with the head camera at 30 Hz (its noisy frames rendered and none looked at:
the trial's vision.observe sees nothing, the fitness is ground truth; the cost of seeing), and
with vision at 30 Hz (vision and self-localisation on every frame, measuring the speed, as in an
evolution); the default CPG gait without a camera, and with vision; the biped's walking gains.

Each trial's factor is simulated time (settling and walk) over the process's CPU time. Alternated with
each trial, the same compiled world replays the physics alone: the state the trial started from and the
controls it applied at every step, stepped by bare ``mj_step`` with nothing else in the loop. Its factor
is what the trial would reach if the robot's mind cost nothing; the fraction says how much of a trial's
CPU is physics. For the modes with the head camera, the replay also renders the camera's frames where the
trial rendered them ("physics + frames"): what a trial that sees costs at the least with this renderer,
its floor. Wall-clock factors are printed too: on a busy machine they drop while the CPU figures
stay close to what a core of its own gives.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import mujoco
import numpy as np

from protocol import LOCUS, TrialSettings, gait_space
from robot_agent import vision
from robot_agent.closed_loop import Record
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import World
from sim_field.camera import HeadCamera

WALKING_BIPED = {**gait_space("biped").defaults, "roll_hip_y": 2.5}  # robot_agent.biped.figures' WALKING


class _Recorder:
    """Wraps a world's step() to keep the state before the first step and every control period's
    controls, whichever way the trial stepped the physics: a walk's compiled chunks
    (robot_agent.closed_loop) keep their own controls in their Records, which it keeps too; and where the
    head camera's frames were rendered."""

    def __init__(self, world: World, substeps: int) -> None:
        self.world, self.step = world, world.step
        self.start: tuple[np.ndarray, np.ndarray, float] | None = None
        self.steps: list[tuple[np.ndarray, int]] = []
        self.records: list[Record] = []  # after the steps: a closed-loop chunk follows the settling
        self.frames: list[tuple[HeadCamera, int]] = []  # each head-camera frame: after how many steps
        self.substeps, self.empty, self.frame = substeps, Record.__dict__["empty"], HeadCamera.frame
        world.step = self._step  # type: ignore[method-assign]
        Record.empty = self._record  # type: ignore[method-assign]
        recorder = self

        def frame(camera: HeadCamera) -> np.ndarray:
            rolled = sum(len(record.controls) - 1 for record in recorder.records)  # chunks before it
            recorder.frames.append((camera, len(recorder.steps) + rolled))
            return recorder.frame(camera)

        HeadCamera.frame = frame  # type: ignore[method-assign]

    def _record(self, steps: int, physics) -> Record:
        record = self.empty.__func__(Record, steps, physics)
        self.records.append(record)
        return record

    def _step(self, n: int = 1) -> None:
        d = self.world.data
        if self.start is None:
            self.start = (d.qpos.copy(), d.qvel.copy(), float(d.time))
        self.steps.append((self.world.data.ctrl.copy(), n))
        self.step(n)

    def detach(self) -> None:
        self.world.step = self.step  # type: ignore[method-assign]
        Record.empty, HeadCamera.frame = self.empty, self.frame  # type: ignore[method-assign]
        self.steps += [(ctrl, self.substeps) for record in self.records for ctrl in record.controls[1:]]

    def replay_cpu_s(self, frames: bool = False) -> float:
        """CPU seconds to step the recorded controls from the recorded state with bare mj_step, and
        with ``frames``, to render the head camera's frames after the steps the trial rendered them."""
        m, d = self.world.model, self.world.data
        qpos, qvel, t = self.start
        d.qpos[:], d.qvel[:], d.time = qpos, qvel, t
        mujoco.mj_forward(m, d)
        at = {} if not frames else {after: camera for camera, after in self.frames}
        started = time.process_time()
        for k, (ctrl, n) in enumerate(self.steps):
            if k in at:
                at[k].frame()
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d, nstep=n)
        return time.process_time() - started


@dataclasses.dataclass(frozen=True)
class Mode:
    key: str  # what --modes names it by
    label: str
    robot: str
    kind: str
    params: dict[str, float]
    fitness: str
    blind: bool = False  # the head camera at 30 Hz, its frames not looked at (the fitness is ground truth)

    def settings(self, walk_s: float) -> TrialSettings:
        """A 10 m course (nothing but the time limit ends the walk) of walk_s, s."""
        settings = robot(self.robot).settings(self.fitness, course_m=10.0, time_limit_s=walk_s)
        return settings.replace(camera_hz=30.0) if self.blind else settings


def _sees_nothing(*args, **kwargs) -> list:
    """vision.observe for a blind mode: the frame is rendered, nothing in it is recognised."""
    return []


MODES = (
    Mode("locus", "no camera", "ers7", "locus", LOCUS.defaults, "true"),
    Mode("camera", "camera 30 Hz", "ers7", "locus", LOCUS.defaults, "true", blind=True),
    Mode("vision", "vision 30 Hz", "ers7", "locus", LOCUS.defaults, "vision"),
    Mode("cpg", "cpg, no camera", "ers7", "cpg", gait_space("cpg").defaults, "true"),
    Mode("cpg-vision", "cpg, vision", "ers7", "cpg", gait_space("cpg").defaults, "vision"),
    Mode("biped", "biped", "biped", "biped", WALKING_BIPED, "true"),
)


def factors(mode: Mode, repeats: int, walk_s: float) -> dict[str, float]:
    """Medians over ``repeats`` trials of the mode: wall-clock factor, factor per CPU second, and the
    physics-only factor per CPU second of the same steps (alternated with the trials), and for a mode
    with the head camera, that of the same steps and frames ("frames")."""
    chosen = robot(mode.robot)
    wide = dataclasses.replace(chosen.layout, half_width_m=10 * chosen.layout.half_width_m)  # never left
    trial = Trial(chosen, layout=wide)
    settings = mode.settings(walk_s)
    observe = vision.observe
    if mode.blind:
        vision.observe = _sees_nothing
    trial.walk(mode.kind, mode.params, settings)  # warm up (renderer, caches)
    wall, cpu, physics, frames = [], [], [], []
    for seed in range(repeats):
        recorder = _Recorder(trial.world, trial.drive.substeps)
        cpu_s = time.process_time()
        result = trial.walk(mode.kind, mode.params, settings.replace(seed=seed))
        cpu_s = time.process_time() - cpu_s
        recorder.detach()
        simulated_s = result.duration_s + trial.layout.settle_s
        wall.append(simulated_s / result.wall_s)
        cpu.append(simulated_s / cpu_s)
        physics.append(simulated_s / recorder.replay_cpu_s())
        if recorder.frames:
            frames.append(simulated_s / recorder.replay_cpu_s(frames=True))
    vision.observe = observe
    kept = {"wall": wall, "cpu": cpu, "physics": physics, "frames": frames}
    return {key: statistics.median(v) for key, v in kept.items() if v}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--walk-s", type=float, default=10.0)
    keys = {mode.key: mode for mode in MODES}
    parser.add_argument("--modes", nargs="+", choices=keys, default=list(keys), help="modes to run")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    print(f"trial real-time factor on one core ({args.repeats} trials of {args.walk_s:.0f} s each)")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    header = f"{'mode':>15} {'wall':>8} {'per CPU s':>10} {'physics only':>13} {'fraction':>9}"
    print(f"{header} {'physics + frames':>17} {'fraction':>9}")
    for mode in (keys[key] for key in args.modes):
        f = factors(mode, args.repeats, args.walk_s)
        fraction = f["cpu"] / f["physics"]
        line = f"{mode.label:>15} {f['wall']:7.1f}x {f['cpu']:9.1f}x {f['physics']:12.1f}x {fraction:9.2f}"
        if "frames" in f:
            line += f" {f['frames']:16.1f}x {f['cpu'] / f['frames']:9.2f}"
        print(line)


if __name__ == "__main__":
    main()
