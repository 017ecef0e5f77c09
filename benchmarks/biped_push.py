"""Sideways pushes on the walking biped: the largest push survived with evolved feedback gains, and with zero
gains.

Usage: python benchmarks/biped_push.py [--forces 0 1 2 3 4 5 6 8] [--push-s 0.2] [--at-s 8.0]
       [--walk-s 12.0] [--seeds 0 1 2] [--gait FILE ...]

Gaits: zero gains (protocol.BIPED's defaults), then every seed's best gains that passed in
benchmarks/results/biped_evolution.json, then any gait files (best_gait.json). Each walks
robot_agent.biped.trial's walk for ``--walk-s`` after the 1 s ramp; at ``--at-s`` of walk time a force of F
newtons pushes the torso sideways (benchmarks/cpg_push.py's push_hook) for ``--push-s``, to the left (+F)
and to the right (-F); force 0 is the walk without a push. A push is survived when no trial of any seed
falls; a gait's largest push is the largest F survived with every smaller F survived too (none if it falls
without a push). The zero-gain biped falls within seconds anyway: the last column counts the falls that
came before the push (not the push's doing).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from biped_evolution import RESULTS
from cpg_push import Push, push_hook

from protocol import BIPED
from robot_agent.robots import robot
from robot_agent.trial import Trial


def gaits(files: list[Path]) -> list[tuple[str, dict]]:
    """(name, gains): zero gains, the passing evolved gains of biped_evolution.json, the files."""
    out = [("zero gains", BIPED.defaults)]
    if RESULTS.exists():
        rows = json.loads(RESULTS.read_text())
        out += [(f"evolved, seed {r['seed']}", r["params"]) for r in rows if r["passed"]]
    for path in files:
        data = json.loads(path.read_text())
        out.append((path.name, BIPED.validate(data.get("params", data))))
    return out


def pushed(trial: Trial, params: dict, push: Push, seed: int, walk_s: float) -> tuple[bool, float]:
    """(fell, walk time at the end s) of one walk of walk_s (after the 1 s ramp) with the push."""
    settings = trial.robot.settings(time_limit_s=trial.robot.defaults.ramp_s + walk_s, seed=seed)
    result = trial.walk("biped", params, settings, on_control_step=push_hook(trial.world, push))
    trial.world.data.xfrc_applied[:] = 0.0
    return result.fell, result.duration_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--forces", type=float, nargs="+", default=[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0])
    parser.add_argument("--push-s", type=float, default=0.2)
    parser.add_argument("--at-s", type=float, default=8.0, help="walk time of the push, ramp included, s")
    parser.add_argument("--walk-s", type=float, default=12.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--gait", type=Path, nargs="*", default=[], help="more gait files to push")
    args = parser.parse_args()
    trial = Trial(robot("biped"))
    print(f"sideways push for {args.push_s} s at {args.at_s} s, walks of {args.walk_s} s, seeds {args.seeds}")
    print(f"{'gait':>18} {'force N':>7} {'falls to the left, right':>24} {'before the push':>15}")
    for name, params in gaits(args.gait):
        largest, unbroken = None, True
        for force in sorted(args.forces):
            falls, early = [], 0
            for sign in (1.0, -1.0) if force else (1.0,):  # force 0: one walk without a push
                push = Push(sign * force, args.at_s, args.push_s)
                runs = [pushed(trial, params, push, seed, args.walk_s) for seed in args.seeds]
                falls.append(sum(fell for fell, _ in runs))
                early += sum(fell and t < args.at_s for fell, t in runs)
            unbroken = unbroken and sum(falls) == 0
            largest = force if unbroken else largest
            shown = ", ".join(map(str, falls))
            print(f"{name:>18} {force:7.1f} {shown:>24} {early:15d}", flush=True)
        what = "falls without a push" if largest is None else f"{largest:.1f} N for {args.push_s} s"
        print(f"{name:>18}: largest push survived: {what}", flush=True)


if __name__ == "__main__":
    main()
