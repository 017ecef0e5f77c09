"""The paper GA's open choices, measured: the true speed of each run's best gait over many seeds.

Usage: python benchmarks/ga_choices.py [--seeds 1 ... 20] [--budget 125] [--course 1.0] [--workers 2]
       [--no-hopeless-cut] [OPTIONS_JSON ...]

Each OPTIONS_JSON (default: the GA's defaults and the "lightly mutated copy" reading) is a set of PaperGA
options. For each, every seed replays `basestation evolve --evaluations BUDGET` with ground-truth trials in
this process (learning_curves.evolve: the same strategy, trial seeds, fitness bands and must_beat; no Zenoh,
so this measures the algorithm). 125 evaluations are the paper's 24 generations (10 + 23 x 5). Prints the
true speed of each run's best walk (what `basestation evolve` reports as its best), how many seeds reached
0.43 m/s, and the median best-so-far at a few budgets.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from itertools import repeat

import numpy as np
from learning_curves import TARGET_M_S, evolve

from basestation import outcomes as oc


def best_so_far(records: list[oc.Outcome]) -> np.ndarray:
    """True speed of the best walk (by fitness, as the run reports it) among the first e evaluations."""
    out, best = np.zeros(len(records)), None
    for e, record in enumerate(records):
        best = oc.best_walk([r for r in (best, record) if r is not None])  # the earlier one on ties
        out[e] = best.true_speed_m_s if best else np.nan
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 21)))
    parser.add_argument("--budget", type=int, default=125)
    parser.add_argument("--course", type=float, help="m (default: the robot's, 1 m with ground truth)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-hopeless-cut", dest="cut", action="store_false")
    parser.add_argument("options", nargs="*", default=["{}", '{"mutant_gene_prob": 0.05}'])
    args = parser.parse_args()
    course = "the robot's course" if args.course is None else f"course {args.course} m"
    print(f"GA, {args.budget} evaluations, {course}, seeds {args.seeds[0]}..{args.seeds[-1]}")
    with ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        for text in args.options:
            options = json.loads(text)
            n = len(args.seeds)
            runs = pool.map(
                evolve,
                repeat("ga", n),
                repeat(options, n),
                args.seeds,
                repeat(args.budget, n),
                repeat(0, n),
                repeat(args.cut, n),
                repeat(args.course, n),
            )
            curves = np.array([best_so_far(records) for records in runs])
            best = curves[:, -1]
            print(f"options {json.dumps(options)}")
            print(f"  best true speed per seed (m/s): {' '.join(f'{b:.3f}' for b in best)}")
            reached = int(np.sum(best >= TARGET_M_S))
            print(f"  reached {TARGET_M_S} m/s: {reached} of {n}; median best {np.median(best):.3f} m/s")
            marks = sorted({*range(25, args.budget, 25), args.budget})
            print(
                "  median best-so-far: "
                + " ".join(f"e{m}:{np.nanmedian(curves[:, m - 1]):.3f}" for m in marks)
            )


if __name__ == "__main__":
    main()
