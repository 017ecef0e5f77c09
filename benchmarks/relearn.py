"""In-field re-learning: the carpet changes under an evolved gait; learning again from it, or from scratch.

Usage: python benchmarks/relearn.py [--seeds 1 2 3 4 5] [--strategy cmaes] [--nominal-budget 125]
       [--budget 100] [--field carpet_softness=4 ...] [--replays 5] [--out benchmarks/results/relearn]

Per seed S, every run a real `basestation evolve --fitness true --agents 2` process (a fresh run directory,
a free loopback port, its final replay of its 3 best gaits on 5 fresh seeds: basestation.replay):
1. ``nominal``: evolve on the nominal field from the hand-tuned gait, --seed S, --nominal-budget
   evaluations; its best gait is the best by that replay;
2. the old best gait walked by the real `robot-agent trial --json` on --replays fresh trial seeds
   (1000, 1001, ...) on the nominal field and on the changed one (--field: FieldConditions' fields, given
   to evolve and trial as their options): the drop;
3. three runs on the changed field, --seed 100+S, --budget evaluations each:
   ``from state``: `--from` the nominal run `--carry-state` (its CMA-ES mean and step size carry over:
   Strategy.carry_over);
   ``from best gait``: `--from` the nominal run (its best gait, the default step size);
   ``fresh``: from the hand-tuned gait, as if nothing had been learnt.
The curve of a run is the best true speed of a completed walk among its first e evaluations, in the order
they were recorded (benchmarks/learning_curves.py's curve). The level to regain is stated before the runs:
90% of the old best gait's mean speed on the nominal field (its replays), per seed: what "the gait walks
about as fast as before the carpet changed" means here; the evaluations to 100% of it are given too.
Fitness is ground truth throughout (a trial costs
a few ms of CPU against vision's 0.3-0.6 s; the curves are true speeds either way).

Prints per seed and arm the evaluations to the level and the best speeds at the marks, and the medians;
writes OUT.json (every curve and figure) and OUT.png (the curves, median and range over the seeds).
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from learning_curves import curve, reach

from basestation import replay
from basestation.run_dir import BEST_GAIT, RunDir

BIN = Path(sys.executable).parent
LEVEL = 0.9  # of the old best gait's nominal speed: the level re-learning must regain
ARMS = ("from state", "from best gait", "fresh")
DEFAULT_FIELD = ["carpet_softness=4"]


def field_options(pairs: list[str]) -> list[str]:
    """Field conditions given as NAME=VALUE (carpet_softness=4) as `evolve`'s and `trial`'s options."""
    options = []
    for pair in pairs:
        name, _, value = pair.partition("=")
        options += [f"--{name.replace('_', '-')}", value]
    return options


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def evolve(run_dir: Path, seed: int, budget: int, strategy: str, extra: list[str]) -> dict:
    """One real `basestation evolve` run; its summary.json."""
    argv = [str(BIN / "basestation"), "evolve", "--strategy", strategy, "--fitness", "true", "--agents", "2"]
    argv += ["--seed", str(seed), "--evaluations", str(budget), "--run-dir", str(run_dir)]
    argv += ["--listen", f"tcp/127.0.0.1:{free_port()}", *extra]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {proc.returncode}\n{proc.stdout[-2000:]}{proc.stderr}")
    return json.loads((run_dir / "summary.json").read_text())


def walk(gait: Path, seed: int, field: list[str]) -> dict:
    """One `robot-agent trial --json` of a gait file on a trial seed, on the field given (options)."""
    argv = [str(BIN / "robot-agent"), "trial", "--gait", str(gait), "--json", "--seed", str(seed), *field]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {proc.returncode}: {proc.stderr}")
    return json.loads(proc.stdout)


def replayed(gait: Path, replays: int, field: list[str]) -> dict:
    """A gait's mean and sd true speed (m/s) and falls over fresh trial seeds 1000.., on a field."""
    trials = [walk(gait, 1000 + k, field) for k in range(replays)]
    speeds = [t["true_speed_m_s"] for t in trials]
    return {
        "mean_m_s": statistics.fmean(speeds),
        "sd_m_s": statistics.stdev(speeds) if len(speeds) > 1 else 0.0,
        "falls": sum(t["fell"] for t in trials),
    }


def search_curve(run_dir: Path, budget: int) -> np.ndarray:
    """The run's best true speed of a completed walk among its first e search evaluations (m/s)."""
    records = [r for r in RunDir.open(run_dir).results().records if not replay.is_replay(r)]
    return curve(records, budget)


def kept_speed(summary: dict) -> float | None:
    """The mean true speed, over the run's final replay, of the gait it keeps (m/s)."""
    rows = (summary.get("replay") or {}).get("gaits") or []
    best = summary["replay"].get("best_rank") if rows else None
    return next((r["true_speed_mean_m_s"] for r in rows if r["rank"] == best), None)


def _median(evaluations: list[int | None]) -> float | None:
    """The median of evaluations to a level, a seed that never reached it counting as infinitely many
    (None if that is the median)."""
    median = float(np.median([np.inf if e is None else e for e in evaluations]))
    return median if np.isfinite(median) else None


def plot(rows: list[dict], args: argparse.Namespace, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(1, args.budget + 1)
    for arm in ARMS:
        curves = 100 * np.array([r["curves"][arm] for r in rows], dtype=float)
        (line,) = ax.plot(x, np.nanmedian(curves, axis=0), label=f"{arm} (median of {len(rows)} seeds)")
        ax.fill_between(
            x, np.nanmin(curves, axis=0), np.nanmax(curves, axis=0), color=line.get_color(), alpha=0.15
        )
    before = 100 * np.median([r["old_nominal"]["mean_m_s"] for r in rows])
    after = 100 * np.median([r["old_changed"]["mean_m_s"] for r in rows])
    ax.axhline(before, color="black", linestyle="--", label=f"old best gait, nominal field ({before:.1f})")
    ax.axhline(after, color="grey", linestyle="--", label=f"old best gait, changed field ({after:.1f})")
    level = LEVEL * before
    ax.axhline(
        level, color="grey", linestyle=":", label=f"level: {LEVEL:.0%} of the old gait's nominal speed"
    )
    ax.set_xlabel("evaluations on the changed field")
    ax.set_ylabel("best true speed so far (cm/s)")
    ax.set_title(f"Re-learning on a changed field ({' '.join(args.field)}), {args.strategy}, ground truth")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    fig.savefig(path, dpi=100)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--strategy", default="cmaes")
    parser.add_argument("--nominal-budget", type=int, default=125)
    parser.add_argument("--budget", type=int, default=100, help="evaluations of each re-learning run")
    parser.add_argument("--replays", type=int, default=5)
    parser.add_argument(
        "--field", nargs="+", default=DEFAULT_FIELD, metavar="NAME=VALUE", help="the change (FieldConditions)"
    )
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/relearn"))
    args = parser.parse_args()
    change = field_options(args.field)
    marks = [m for m in (25, 50, 100) if m <= args.budget]
    rows = []
    with tempfile.TemporaryDirectory(prefix="relearn-") as tmp:
        for seed in args.seeds:
            root = Path(tmp) / f"seed{seed}"
            nominal = root / "nominal"
            evolve(nominal, seed, args.nominal_budget, args.strategy, [])
            old = nominal / BEST_GAIT
            row = {
                "seed": seed,
                "old_nominal": replayed(old, args.replays, []),
                "old_changed": replayed(old, args.replays, change),
                "curves": {},
                "kept_m_s": {},
            }
            level = LEVEL * row["old_nominal"]["mean_m_s"]
            starts = {
                "from state": ["--from", str(nominal), "--carry-state"],
                "from best gait": ["--from", str(nominal)],
                "fresh": [],
            }
            for arm in ARMS:
                run_dir = root / arm.replace(" ", "-")
                summary = evolve(run_dir, 100 + seed, args.budget, args.strategy, [*starts[arm], *change])
                c = search_curve(run_dir, args.budget)
                row["curves"][arm] = [None if np.isnan(v) else float(v) for v in c]
                row["kept_m_s"][arm] = kept_speed(summary)
                row.setdefault("to_level", {})[arm] = reach(c, level)
                row.setdefault("to_old_speed", {})[arm] = reach(c, row["old_nominal"]["mean_m_s"])
                row.setdefault("best_at", {})[arm] = {str(m): float(c[m - 1]) for m in marks}
            rows.append(row)
            cells = "  ".join(
                f"{arm}: {row['to_level'][arm] or '>' + str(args.budget)} "
                f"({row['to_old_speed'][arm] or '>' + str(args.budget)}) evals, "
                + "/".join(f"{100 * row['best_at'][arm][str(m)]:.1f}" for m in marks)
                for arm in ARMS
            )
            print(
                f"seed {seed}: old best {100 * row['old_nominal']['mean_m_s']:.1f} -> "
                f"{100 * row['old_changed']['mean_m_s']:.1f} cm/s ({row['old_changed']['falls']} falls), "
                f"level {100 * level:.1f}; {cells}",
                flush=True,
            )
    table = {}
    for arm in ARMS:
        reached = [r["to_level"][arm] for r in rows]
        table[arm] = {
            "evaluations_to_level": reached,
            "median_evaluations_to_level": _median(reached),
            "reached": sum(e is not None for e in reached),
            "evaluations_to_old_speed": [r["to_old_speed"][arm] for r in rows],
            "median_evaluations_to_old_speed": _median([r["to_old_speed"][arm] for r in rows]),
            "median_best_at": {
                str(m): float(np.median([r["best_at"][arm][str(m)] for r in rows])) for m in marks
            },
            "median_kept_m_s": float(
                np.median([r["kept_m_s"][arm] for r in rows if r["kept_m_s"][arm] is not None])
            ),
        }
        best = ", ".join(f"@{m} {100 * v:.1f}" for m, v in table[arm]["median_best_at"].items())
        print(
            f"{arm}: reached the level in {table[arm]['reached']}/{len(rows)} seeds, median "
            f"{table[arm]['median_evaluations_to_level']} evaluations (to the old speed: "
            f"{table[arm]['median_evaluations_to_old_speed']}); median best {best} cm/s; kept gait "
            f"{100 * table[arm]['median_kept_m_s']:.1f} cm/s"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    plot(rows, args, Path(f"{args.out}.png"))
    report = {
        "command": " ".join(["python", "benchmarks/relearn.py", *sys.argv[1:]]),
        "fitness": "true",
        "strategy": args.strategy,
        "field": args.field,
        "nominal_budget": args.nominal_budget,
        "budget": args.budget,
        "level": f"{LEVEL:.0%} of the old best gait's mean true speed on the nominal field, per seed",
        "seeds": args.seeds,
        "table": table,
        "rows": rows,
    }
    Path(f"{args.out}.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {args.out}.json and {args.out}.png")


if __name__ == "__main__":
    main()
