"""The paper's GA stated honestly: `basestation evolve` over Zenoh with local agents, for seeds 1..20.

Usage: python benchmarks/evolution_seeds.py [--seeds 1 2 ... 20] [--generations 24] [--agents 2]
       [--target 0.43] [--keep DIR] [--plot benchmarks/results/evolution_seeds.png] [-- EXTRA_OPTIONS ...]

Each seed runs as its own `basestation evolve --agents A --generations G --seed S` process with a fresh run
directory and a free loopback port; the wall time is the whole process's, start-up included. Prints a table
of seed, initial and best speed (as measured: the fitness), the best gait's true speed, evaluations,
simulated walking time and wall time, and how many seeds reached the target with their best gait's TRUE
speed (with `--fitness true` the two are the same; the default fitness is the robot's vision), and the
rate of seeds reaching it; with the run's final replay (`--replay-best`, on by default) also the mean true
speed of the gait the run keeps. The plot (--plot) draws the distribution of the best gaits' true speeds
over the seeds, with the paper's single result (43 cm/s after 24 generations on real ERS-7s) marked.
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

BASESTATION = Path(sys.executable).parent / "basestation"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def evolve(seed: int, args: argparse.Namespace, root: Path) -> dict:
    """Run one seed; its summary.json plus the process's wall time and exit code."""
    run_dir = root / f"seed{seed}"
    argv = [str(BASESTATION), "evolve", "--agents", str(args.agents), "--generations", str(args.generations)]
    argv += ["--seed", str(seed), "--run-dir", str(run_dir), "--listen", f"tcp/127.0.0.1:{free_port()}"]
    started = time.monotonic()
    proc = subprocess.run([*argv, *args.extra], capture_output=True, text=True, check=False)
    wall_s = time.monotonic() - started
    if proc.returncode != 0:
        print(
            f"seed {seed}: basestation exited {proc.returncode}\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"
        )
        return {"seed": seed, "wall_s": wall_s, "returncode": proc.returncode}
    summary = json.loads((run_dir / "summary.json").read_text())
    return {**summary, "seed": seed, "wall_s": wall_s, "returncode": 0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(1, 21)))
    parser.add_argument("--generations", type=int, default=24)
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument("--target", type=float, default=0.43, help="best speed to reach, m/s")
    parser.add_argument("--keep", type=Path, help="keep the run directories under this directory")
    parser.add_argument("--plot", type=Path, default=Path("benchmarks/results/evolution_seeds.png"))
    parser.add_argument("extra", nargs="*", help="more `basestation evolve` options, after --")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="evolution-seeds-") as tmp:
        root = args.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        rows = [evolve(seed, args, root) for seed in args.seeds]

    def cm(value: float | None) -> str:
        return "-" if value is None else f"{100 * value:.1f}"

    command = (
        f"basestation evolve --agents {args.agents} --generations {args.generations} {' '.join(args.extra)}"
    )
    fitnesses = sorted({r["fitness"] for r in rows if r["returncode"] == 0})
    table = Table(title=f"{command.rstrip()} (fitness {', '.join(fitnesses) or '?'})")
    columns = ("seed", "initial cm/s", "best cm/s", "best true cm/s", "kept true cm/s", "evaluations")
    columns += ("walking s", "wall s")
    for name in (*columns, "reached"):
        table.add_column(name, justify="right")
    reached = 0
    for row in rows:
        best = row.get("best_true_speed_m_s")
        ok = best is not None and best >= args.target
        reached += ok
        table.add_row(
            str(row["seed"]),
            cm(row.get("initial_speed_m_s")),
            cm(row.get("best_speed_m_s")),
            cm(best),
            cm(kept_true_speed(row)),
            str(row.get("evaluations", "-")),
            f"{row.get('walking_time_s', 0.0):.0f}",
            f"{row['wall_s']:.1f}",
            "yes" if ok else ("failed" if row["returncode"] else "no"),
        )
    console = Console()
    console.print(table)
    slowest = max(row["wall_s"] for row in rows)
    console.print(
        f"{reached} of {len(rows)} seeds reached {cm(args.target)} cm/s (true speed of the best gait): rate "
        f"{reached / len(rows):.0%}; slowest run {slowest:.1f} s of wall time"
    )
    plot(rows, args, command)
    console.print(f"wrote {args.plot}")


def kept_true_speed(summary: dict) -> float | None:
    """Mean true speed, over the final replay's trials, of the gait the run kept (None without a replay)."""
    replayed = summary.get("replay") or {}
    rank = replayed.get("best_rank")
    return None if rank is None else replayed["gaits"][rank]["true_speed_mean_m_s"]


def plot(rows: list[dict], args: argparse.Namespace, command: str) -> None:
    """The best gaits' true speeds over the seeds (and the kept gaits' replayed ones), the paper's marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    best = [100 * r["best_true_speed_m_s"] for r in rows if r.get("best_true_speed_m_s") is not None]
    kept = [100 * v for r in rows if (v := kept_true_speed(r)) is not None]
    bins = [20 + 1.0 * k for k in range(41)]
    ax.hist(best, bins=bins, alpha=0.7, label=f"best gait's true speed ({len(best)} seeds)")
    if kept:
        ax.hist(kept, bins=bins, alpha=0.5, label="kept gait, mean true speed over the replay")
    ax.axvline(100 * args.target, color="red", linestyle="--", label="the paper's one result: 43 cm/s")
    ax.set_xlabel("true speed (cm/s)")
    ax.set_ylabel("seeds")
    ax.set_title(f"{command.rstrip()}: seeds {min(args.seeds)}-{max(args.seeds)}", fontsize=9)
    ax.legend(fontsize=8)
    args.plot.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.plot, dpi=100)


if __name__ == "__main__":
    main()
