"""How long the paper's GA takes to build its first population, and one generation's breeding, at scale.

Issue 21 point 8: the first population of 10,000 members must build in under 1 s (it took 3 s for 1,000
and 22 s for 3,000 when every child was compared with every member). Prints, for N = 1,000, 3,000 and
10,000 (basestation's upper bound, MAX_POPULATION), the best of three wall times (s) of
``make_strategy("ga", LOCUS, seed, population=N)`` and of one tell() (selection and breeding N/2
children), and writes benchmarks/results/population_scale.json.

    python benchmarks/population_scale.py
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from basestation.run_config import MAX_POPULATION
from basestation.strategies import make_strategy
from protocol import LOCUS

SIZES = (1_000, 3_000, MAX_POPULATION)
OUT = Path(__file__).resolve().parent / "results" / "population_scale.json"


def best_of(runs: int, work) -> float:
    """The shortest wall time of runs calls of work(), s."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    rows = []
    for n in SIZES:
        build_s = best_of(3, lambda n=n: make_strategy("ga", LOCUS, 1, population=n))

        def generation(n: int = n) -> None:
            ga = make_strategy("ga", LOCUS, 1, population=n)
            vectors = ga.ask()
            ga.tell(vectors, list(np.random.default_rng(0).random(len(vectors))))

        tell_s = best_of(3, generation) - build_s
        rows.append({"population": n, "first_population_s": round(build_s, 4), "tell_s": round(tell_s, 4)})
        print(f"population {n:>6}: first population {build_s:.3f} s, one generation's tell {tell_s:.3f} s")
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
