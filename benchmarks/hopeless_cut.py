"""What the hopeless cut saves: the same evolutions with and without it, seed by seed.

Usage: python benchmarks/hopeless_cut.py [--seeds 1 2 3 4 5] [--generations 24] [--agents 2]
       [--keep DIR] [-- EXTRA_EVOLVE_OPTIONS ...]   (e.g. -- --fitness true; default: the robot's vision)

Each seed runs `basestation evolve ... --hopeless-cut` and `... --no-hopeless-cut` (see evolution_seeds.py
for how a run is made). With the cut, every candidate carries the speed it must beat to survive selection
and the robot stops walking once its own measurement shows it cannot. Prints per seed the simulated walking
time of the whole run (the sum of the trials' durations: what real robots would spend walking) with and
without the cut, the fraction saved, and the true speed of each run's best gait; then the total fraction
saved and the mean difference of the best speeds beside their seed-to-seed spread.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from evolution_seeds import evolve
from rich.console import Console
from rich.table import Table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--generations", type=int, default=24)
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument("--keep", type=Path, help="keep the run directories under this directory")
    parser.add_argument("extra", nargs="*", help="more `basestation evolve` options, after --")
    args = parser.parse_args()

    runs: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix="hopeless-cut-") as tmp:
        root = args.keep or Path(tmp)
        for name in ("hopeless-cut", "no-hopeless-cut"):
            options = [*args.extra, f"--{name}"]
            run_args = argparse.Namespace(agents=args.agents, generations=args.generations, extra=options)
            (root / name).mkdir(parents=True, exist_ok=True)
            runs[name] = [evolve(seed, run_args, root / name) for seed in args.seeds]

    table = Table(
        title=f"hopeless cut, {args.generations} generations, {' '.join(args.extra) or 'default fitness'}"
    )
    for name in ("seed", "walking s cut", "walking s no cut", "saved", "best true cm/s cut", "no cut"):
        table.add_column(name, justify="right")
    pairs = []
    for cut, full in zip(runs["hopeless-cut"], runs["no-hopeless-cut"], strict=True):
        if cut["returncode"] or full["returncode"]:
            table.add_row(str(cut["seed"]), *["failed"] * 5)
            continue
        pairs.append((cut, full))
        table.add_row(
            str(cut["seed"]),
            f"{cut['walking_time_s']:.0f}",
            f"{full['walking_time_s']:.0f}",
            f"{100 * (1 - cut['walking_time_s'] / full['walking_time_s']):.0f}%",
            f"{100 * cut['best_true_speed_m_s']:.1f}",
            f"{100 * full['best_true_speed_m_s']:.1f}",
        )
    console = Console()
    console.print(table)
    if not pairs:
        return
    saved = 1 - sum(c["walking_time_s"] for c, _ in pairs) / sum(f["walking_time_s"] for _, f in pairs)
    diffs = [c["best_true_speed_m_s"] - f["best_true_speed_m_s"] for c, f in pairs]
    bests = [f["best_true_speed_m_s"] for _, f in pairs]
    spread = statistics.stdev(bests) if len(bests) > 1 else 0.0
    console.print(
        f"walking time saved by the cut: {100 * saved:.0f}% over {len(pairs)} seeds; best true speed "
        f"with minus without the cut: mean {100 * statistics.mean(diffs):+.1f} cm/s (seed-to-seed sd "
        f"without the cut {100 * spread:.1f} cm/s)"
    )


if __name__ == "__main__":
    main()
