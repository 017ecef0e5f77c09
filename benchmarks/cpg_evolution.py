"""The paper's GA over a gait space, in process (no Zenoh, no agents): for comparing the CPG and locus spaces.

Usage: python benchmarks/cpg_evolution.py [--kind cpg|locus] [--seeds 1 2 3 4 5] [--generations 24]
       [--workers 2] [--target 0.43]

Each seed runs `basestation evolve --gait KIND --fitness true --no-hopeless-cut --generations G --seed S`
in its own process: the real loop (benchmarks/in_process.py: basestation.evolution with an in-process
evaluator) with the robot's trial (1 m course, 12 s limit, 1 s ramp, no camera, true speed as the fitness)
walked by robot_agent.simulation.evaluate, as an agent walks it. Prints
per seed the best completed walk's true speed, the share of trials that completed the course, evaluations
and wall time, and how many seeds reached the target. ``basestation evolve --gait KIND`` is the real
thing over Zenoh (by default with hopeless cuts, which shorten trials that cannot survive selection; they
did not change any best speed in our runs); this script is for quick comparisons of spaces.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import in_process


def evolve(kind: str, seed: int, generations: int) -> dict:
    """One seed's run: best completed true speed, its parameters, completed share, evaluations, wall s."""
    started = time.monotonic()
    records, _ = in_process.evolve(
        "ga", {}, seed, gait_kind=kind, generations=generations, fitness="true", hopeless_cut=False
    )
    best, best_params, completed, evaluations = 0.0, None, 0, len(records)
    for record in records:
        if record.completed:
            completed += 1
            if record.true_speed_m_s > best:
                best, best_params = record.true_speed_m_s, record.params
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
