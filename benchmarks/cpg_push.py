"""The push test: a sideways push on the torso while walking, and how long the trot's phase relation takes to
come back, measured from the foot contacts (robot_agent.cpg.contact_phase).

Usage: python benchmarks/cpg_push.py [--forces 3 5 7 9] [--push-s 0.2] [--at-s 4.0] [--walk-s 8.0]
       [--seeds 0 1 2] [--gait FILE ...]

Each gait (the CPG and locus defaults, then any gait files: best_gait.json, or flat with "gait_kind")
walks a long straight course with the camera off; at ``--at-s`` a force of F newtons along the torso's left
(+y) is applied for ``--push-s`` through world.data.xfrc_applied. The reference phase relation is the walk's
own over the 2 s before the push; the recovery time is from the end of the push until the relation error
is within TOLERANCE_RAD and stays there. Prints per gait and force: falls, the recovery time of each seed,
the worst error after the push and the worst before it (rad).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from protocol import gait_space
from robot_agent.cpg import contact_phase as cp
from robot_agent.robots import robot
from robot_agent.trial import Trial
from sim_field import LEGS, World

TOLERANCE_RAD = math.pi / 4  # an eighth of a cycle: twice the contact timing jitter of an undisturbed walk
REFERENCE_S = 2.0  # the phase relation before the push is the mean over this long


@dataclass(frozen=True)
class Push:
    """A sideways push: force along the torso's +y, N, from at_s for duration_s (walk time, s)."""

    force_n: float
    at_s: float = 4.0
    duration_s: float = 0.2


@dataclass(frozen=True)
class PushResult:
    fell: bool
    recovery_s: float  # inf if the relation never came back
    worst_error_rad: float
    baseline_error_rad: float  # the largest error over the reference interval


def push_hook(
    world: World, push: Push, then: Callable[[World, float], None] | None = None
) -> Callable[[World, float], None]:
    """A trial's per-control-step hook that applies the push to the torso (world +y, the robot's left when
    it walks along +x), then calls ``then``. Clear world.data.xfrc_applied after the trial."""
    torso = world.model.body("torso").id

    def on_step(w: World, t: float) -> None:
        w.data.xfrc_applied[torso, :] = 0.0
        if push.at_s <= t < push.at_s + push.duration_s:
            w.data.xfrc_applied[torso, 1] = push.force_n
        if then is not None:
            then(w, t)

    return on_step


def push_trial(
    trial: Trial, kind: str, params: dict, push: Push, seed: int = 0, walk_s: float = 8.0
) -> PushResult:
    """Walk the gait for walk_s (s, ramp included) with the push, on a 10 m course measured by ground truth,
    and measure the phase relation's recovery from the paw switches."""
    world = trial.world
    touch = [world.model.sensor(f"gaitevo_{leg}_touch").adr[0] for leg in LEGS]
    times, contacts = [], []

    def record(w: World, t: float) -> None:
        times.append(t)
        contacts.append(w.data.sensordata[touch] > 0.0)

    settings = trial.robot.settings("true", course_m=10.0, time_limit_s=walk_s, seed=seed)
    result = trial.walk(kind, params, settings, on_control_step=push_hook(world, push, record))
    world.data.xfrc_applied[:] = 0.0
    events = cp.relation_events(np.array(times), np.array(contacts))
    t, error = cp.relation_errors(events, (push.at_s - REFERENCE_S, push.at_s))
    end = push.at_s + push.duration_s
    recovery = math.inf if result.fell else cp.recovery_time(t, error, end, TOLERANCE_RAD)
    before = (t >= push.at_s - REFERENCE_S) & (t < push.at_s)
    return PushResult(
        fell=result.fell,
        recovery_s=recovery,
        worst_error_rad=float(error[t >= push.at_s].max(initial=0.0)),
        baseline_error_rad=float(error[before].max()),
    )


def pushed_trial() -> Trial:
    """The ERS-7's trial with a lane 5 m either side, so that nothing but a fall ends a pushed walk."""
    ers7 = robot("ers7")
    return Trial(ers7, layout=dataclasses.replace(ers7.layout, half_width_m=5.0))


def _gaits(files: list[Path]) -> list[tuple[str, str, dict]]:
    gaits = [
        ("cpg default", "cpg", gait_space("cpg").defaults),
        ("locus default", "locus", gait_space("locus").defaults),
    ]
    for path in files:
        data = json.loads(path.read_text())
        kind = data.get("gait_kind", "locus")
        gaits.append((path.name, kind, gait_space(kind).validate(data.get("params", data))))
    return gaits


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--forces", type=float, nargs="+", default=[3.0, 5.0, 7.0, 9.0])
    parser.add_argument("--push-s", type=float, default=0.2)
    parser.add_argument("--at-s", type=float, default=4.0)
    parser.add_argument("--walk-s", type=float, default=8.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--gait", type=Path, nargs="*", default=[], help="more gait files to push")
    args = parser.parse_args()
    trial = pushed_trial()
    print(f"sideways push for {args.push_s} s at {args.at_s} s, seeds {args.seeds}")
    print(f"recovery: relation error back within {TOLERANCE_RAD:.2f} rad for good; inf: not in the walk")
    print(
        f"{'gait':>22} {'force N':>7} {'falls':>5} {'recovery s per seed':>22} {'worst rad':>9} {'before':>6}"
    )
    for name, kind, params in _gaits(args.gait):
        for force in args.forces:
            push = Push(force, args.at_s, args.push_s)
            runs = [push_trial(trial, kind, params, push, seed, args.walk_s) for seed in args.seeds]
            recoveries = " ".join(f"{r.recovery_s:.2f}" for r in runs)
            worst = max(r.worst_error_rad for r in runs)
            before = max(r.baseline_error_rad for r in runs)
            falls = sum(r.fell for r in runs)
            print(
                f"{name:>22} {force:7.1f} {falls:5d} {recoveries:>22} {worst:9.2f} {before:6.2f}", flush=True
            )


if __name__ == "__main__":
    main()
