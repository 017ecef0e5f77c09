"""How much the default gait's true speed changes with each parameter: per-parameter initial steps for CMA-ES.

Usage: python benchmarks/sensitivity.py [--robot ers7] [--gait locus] [--deltas 0.05 0.1 0.15 0.2]
       [--trials 2] [--floor 0.25] [--out benchmarks/results/sensitivity_ers7_locus]

Walks the robot's default gait (ground truth, no hopeless cut, the run's trial settings of `basestation
evolve --fitness true`) on trial seeds 1..TRIALS, and the same gait with each parameter moved by each of
-DELTAS and +DELTAS of its range (clipped into its bounds) on the same seeds, in this process
(robot_agent.simulation.evaluate, the trial an agent walks). A parameter's sensitivity is the sum over
its moves of |mean true speed moved - mean true speed of the default| over the sum of the moves' sizes
(m/s per whole range; a walk that falls or is cut counts with the speed it made). Several sizes, up to
about what CMA-ES's first steps move (sigma0 0.15), because the response is far from linear: on the
ERS-7 a period 0.05 of its range shorter leaves the trot stuck (6.6 cm/s), 0.1 shorter walks 12.4 cm/s.

Its step factor is its sensitivity over the root mean square of all of them, at least FLOOR of that
(so no parameter is frozen): factors of root mean square about 1, so ``sigma0`` keeps its meaning as the
typical step and the steps are moved from the parameters that hardly change the speed to those that do.
OUT.json holds the walks, the sensitivities, ``stds`` (parameter -> factor), which `basestation evolve
--strategy cmaes --strategy-option stds=OUT.json` reads (pycma's ``CMA_stds``: each parameter's initial
step is sigma0 times its factor), and ``sensitive``: the parameters whose sensitivity is at least
SENSITIVE of the largest, for `--strategy-option 'search=[...]'` (CMA-ES moves only those; on the ERS-7's
locus gait that reached 43 cm/s sooner, the step factors did not: README). Measured on the default gait
only, never on a run's results.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from basestation.outcomes import Outcome
from basestation.run_config import new_config, run_space, trial_settings
from protocol import DEFAULT_ROBOT, Candidate
from robot_agent.simulation import describe, evaluate

SENSITIVE = 0.25  # a parameter is sensitive if its sensitivity is at least this share of the largest


def walk(config: dict, params: dict[str, float], seed: int) -> Outcome:
    """One ground-truth walk of a gait on a trial seed, without hopeless cut."""
    trial = trial_settings(config, seed, None)
    candidate = Candidate(config["run_id"], 0, "sensitivity", config["gait_kind"], params, trial, 1, 30.0)
    return Outcome.of(candidate, evaluate(candidate))


def factors(sensitivity: np.ndarray, floor: float) -> np.ndarray:
    """Step factors: sensitivities over their root mean square, at least floor, then scaled so that
    their root mean square is 1."""
    rms = float(np.sqrt(np.mean(sensitivity**2)))
    raw = np.maximum(sensitivity / rms, floor) if rms > 0 else np.ones_like(sensitivity)
    return raw / float(np.sqrt(np.mean(raw**2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default=DEFAULT_ROBOT)
    parser.add_argument("--gait", default=None, help="gait kind (default: the robot's)")
    parser.add_argument("--deltas", type=float, nargs="+", default=[0.05, 0.1, 0.15, 0.2])
    parser.add_argument("--trials", type=int, default=2, help="trial seeds 1..N for every gait walked")
    parser.add_argument("--floor", type=float, default=0.25)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    if not all(0 < d <= 0.5 for d in args.deltas) or args.trials < 1 or not 0 < args.floor <= 1:
        parser.error("--deltas must be in (0, 0.5], --trials >= 1, --floor in (0, 1]")
    config = new_config(
        "sensitivity", 0, "cmaes", {}, robot=describe(args.robot), gait_kind=args.gait, fitness="true",
        hopeless_cut=False, replay_best=0,
    )  # fmt: skip
    space = run_space(config)
    out = args.out or Path(f"benchmarks/results/sensitivity_{args.robot}_{space.kind}")
    seeds = range(1, args.trials + 1)
    default = space.defaults

    def speeds(params: dict[str, float]) -> list[dict]:
        walks = [walk(config, params, s) for s in seeds]
        return [{"true_speed_m_s": w.true_speed_m_s, "fell": w.fell, "cut": w.cut_reason} for w in walks]

    base = speeds(default)
    base_mean = float(np.mean([w["true_speed_m_s"] for w in base]))
    rows, sensitivity = {}, []
    print(f"true speed, cm/s, moved by {sorted({-d for d in args.deltas} | set(args.deltas))} of the range")
    for p in space.parameters:
        span = p.high - p.low
        moves = {}
        for delta in sorted({-d for d in args.deltas} | set(args.deltas)):
            value = float(np.clip(default[p.name] + delta * span, p.low, p.high))
            moved = round((value - default[p.name]) / span, 6)
            if moved == 0 or f"{moved:+g}" in moves:
                continue  # the default sits on this bound
            walks = speeds({**default, p.name: value})
            mean = float(np.mean([w["true_speed_m_s"] for w in walks]))
            moves[f"{moved:+g}"] = {"moved": moved, "mean_m_s": mean, "walks": walks}
        change = sum(abs(m["mean_m_s"] - base_mean) for m in moves.values())
        slope = change / sum(abs(m["moved"]) for m in moves.values())
        sensitivity.append(slope)
        rows[p.name] = {"sensitivity_m_s": slope, "moves": moves}
        cells = " ".join(f"{100 * m['mean_m_s']:4.1f}" for m in moves.values())
        print(f"{p.name:<16} {cells}  sensitivity {100 * slope:6.1f} cm/s per range", flush=True)
    stds = factors(np.array(sensitivity), args.floor)
    report = {
        "command": " ".join(["python", "benchmarks/sensitivity.py", *sys.argv[1:]]),
        "robot": args.robot,
        "gait_kind": space.kind,
        "deltas": args.deltas,
        "trial_seeds": list(seeds),
        "floor": args.floor,
        "default_mean_m_s": base_mean,
        "default_walks": base,
        "parameters": rows,
        "stds": {name: round(float(f), 4) for name, f in zip(space.names, stds, strict=True)},
        "sensitive": [
            n for n, v in zip(space.names, sensitivity, strict=True) if v >= SENSITIVE * max(sensitivity)
        ],
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{out}.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"default {100 * base_mean:.1f} cm/s; step factors (root mean square 1, floor {args.floor}):")
    print(" ".join(f"{n} {f:.2f}" for n, f in report["stds"].items()))
    print(f"sensitive (at least {SENSITIVE} of the largest): {json.dumps(report['sensitive'])}")
    print(f"wrote {out}.json")


if __name__ == "__main__":
    main()
