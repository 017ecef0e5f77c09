"""The paper's GA over a gait space, in process (no Zenoh, no agents): for comparing the CPG and locus spaces.

Usage: python benchmarks/cpg_evolution.py [--kind cpg|locus] [--seeds 1 2 3 4 5] [--generations 24]
       [--workers 2] [--target 0.43]

Each seed runs ``basestation.strategies.make_strategy("ga", space, seed)`` against
``robot_agent.trial.Trial`` with the settings of ``basestation evolve`` (1 m course, 12 s limit, 1 s ramp,
no camera, true speed as the fitness, fitness bands of basestation.outcomes), in its own process. Prints
per seed the best completed walk's true speed, the share of trials that completed the course, evaluations
and wall time, and how many seeds reached the target. ``basestation evolve --gait KIND`` is the real
thing (with hopeless cuts, which shorten trials that cannot survive selection; they did not change any
best speed in our runs); this script is for quick comparisons of spaces.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from basestation import outcomes
from basestation.strategies import make_strategy
from protocol import gait_space
from robot_agent.trial import Trial, TrialConfig

CONFIG = TrialConfig(course_m=1.0, time_limit_s=12.0, ramp_s=1.0, camera_hz=0.0, measure="true")


def evolve(kind: str, seed: int, generations: int) -> dict:
    """One seed's run: best completed true speed, its parameters, completed share, evaluations, wall s."""
    started = time.monotonic()
    space = gait_space(kind)
    strategy = make_strategy("ga", space, seed)
    trial = Trial(CONFIG)
    best, best_params, completed, evaluations = 0.0, None, 0, 0
    for generation in range(generations):
        vectors = strategy.ask()
        fitnesses = []
        for index, vector in enumerate(vectors):
            params = space.from_vector(vector)
            result = trial.run(params, seed=outcomes.trial_seed(seed, generation, index), kind=kind)
            record = {"outcome": "result", **result.to_dict()}
            fitnesses.append(outcomes.fitness(record))
            evaluations += 1
            if outcomes.is_walk(record) and result.cut_reason is None:
                completed += 1
                if result.true_speed_m_s > best:
                    best, best_params = result.true_speed_m_s, params
        strategy.tell(vectors, fitnesses)
    wall = time.monotonic() - started
    return {
        "seed": seed,
        "best": best,
        "params": best_params,
        "completed": completed / evaluations,
        "evaluations": evaluations,
        "wall_s": wall,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kind", default="cpg")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--generations", type=int, default=24)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--target", type=float, default=0.43, help="best true speed to reach, m/s")
    args = parser.parse_args()
    with ProcessPoolExecutor(args.workers) as pool:
        jobs = [pool.submit(evolve, args.kind, s, args.generations) for s in args.seeds]
        rows = [job.result() for job in jobs]
    print(f"paper GA, {args.kind} space, {args.generations} generations (in process)")
    print(f"{'seed':>4} {'best cm/s':>9} {'completed':>9} {'evals':>5} {'wall s':>7}")
    for r in rows:
        best, completed = 100 * r["best"], r["completed"]
        print(f"{r['seed']:>4} {best:9.1f} {completed:9.0%} {r['evaluations']:5d} {r['wall_s']:7.1f}")
    reached = sum(r["best"] >= args.target for r in rows)
    print(f"{reached} of {len(rows)} seeds reached {100 * args.target:.1f} cm/s")
    for r in rows:
        print(f"seed {r['seed']} best gait: {r['params']}")


if __name__ == "__main__":
    main()
