"""The paper GA's open choices, measured: best speed after 24 generations over many seeds, in one process.

Usage: python benchmarks/ga_choices.py [--seeds 20] [--generations 24] [OPTIONS_JSON ...]

Each OPTIONS_JSON (default: the GA's defaults and the "lightly mutated copy" reading) is a set of PaperGA
options. For each, the script evolves the locus gait from the default gait with ground-truth trials run in
this process (no Zenoh: this measures the algorithm, not the distribution), and prints the best speed per
seed, how many seeds reached 0.43 m/s, and the median best-so-far curve.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from basestation.strategies import make_strategy
from protocol import LOCUS
from robot_agent.trial import Trial, TrialConfig

TARGET_M_S = 0.43


def evolve(trial: Trial, options: dict, seed: int, generations: int) -> list[float]:
    """Best fitness after each generation of one run (falls rank 10 m/s below any walk)."""
    strategy = make_strategy("ga", LOCUS, seed, **options)
    curve, evaluation = [], 0
    for _ in range(generations):
        vectors = strategy.ask()
        fitnesses = []
        for vector in vectors:
            result = trial.run(LOCUS.from_vector(vector), seed=seed * 100_000 + evaluation)
            evaluation += 1
            fitnesses.append(result.speed_m_s - (10.0 if result.fell else 0.0))
        strategy.tell(vectors, fitnesses)
        curve.append(strategy.best()[1])
    return curve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--generations", type=int, default=24)
    parser.add_argument("options", nargs="*", default=["{}", '{"mutant_gene_prob": 0.05}'])
    args = parser.parse_args()
    trial = Trial(TrialConfig(measure="true", camera_hz=0))
    for text in args.options:
        options = json.loads(text)
        curves = np.array([evolve(trial, options, s, args.generations) for s in range(1, args.seeds + 1)])
        best = curves[:, -1]
        reached = int(np.sum(best >= TARGET_M_S))
        print(f"options {json.dumps(options)}")
        print(f"  best per seed (m/s): {' '.join(f'{b:.3f}' for b in best)}")
        print(f"  reached {TARGET_M_S} m/s: {reached} of {args.seeds}; median best {np.median(best):.3f} m/s")
        marks = [*range(3, args.generations, 4), args.generations - 1]
        curve = " ".join(f"g{g + 1}:{np.median(curves[:, g]):.3f}" for g in marks)
        print(f"  median best-so-far: {curve}")


if __name__ == "__main__":
    main()
