"""Issue 6's target: `basestation evolve --robot biped --agents 2` finds feedback gains with which the biped
walks 30 s without falling at >= 0.2 m/s, for seeds 1..5.

Usage: python benchmarks/biped_evolution.py [--seeds 1 2 3 4 5] [--generations 10] [--agents 2]
       [--replays 3] [--keep DIR] [-- EXTRA_EVOLVE_OPTIONS ...]

Each seed runs as its own `basestation evolve --robot biped --agents A --generations G --seed S` process
(benchmarks/evolution_seeds.py's ``evolve``: fresh run directory, free loopback port, the wall time is the
whole process's). The run's best gains (best_gait.json) are then walked again ``--replays`` times in this
process, with trial seeds the evolution never used, over the same 30 s walk (robot_agent.biped.trial): a
seed passes if every replay walks the whole 30 s without falling at >= 0.2 m/s (the GA keeps a survivor's
first measurement, so the replays are the honest test). Prints a table and writes
benchmarks/results/biped_evolution.json (rows with the best gains, which benchmarks/biped_push.py reads).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from evolution_seeds import evolve
from rich.console import Console
from rich.table import Table

from robot_agent.robots import robot
from robot_agent.trial import Trial

TARGET_M_S = 0.2
REPLAY_SEED = 1000  # replays use trial seeds REPLAY_SEED + k, outside any run's seed stream
RESULTS = Path(__file__).parent / "results" / "biped_evolution.json"


def replay(params: dict[str, float], replays: int) -> list[dict]:
    """The 30 s walk of the gains for trial seeds REPLAY_SEED + k: speed m/s, fell, cut reason."""
    biped = robot("biped")
    trial = Trial(biped)
    walks = (trial.walk("biped", params, biped.settings(seed=REPLAY_SEED + k)) for k in range(replays))
    return [
        {"speed_m_s": r.speed_m_s, "fell": r.fell, "cut_reason": r.cut_reason, "duration_s": r.duration_s}
        for r in walks
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument("--replays", type=int, default=3)
    parser.add_argument("--keep", type=Path, help="keep the run directories under this directory")
    parser.add_argument("extra", nargs="*", help="more `basestation evolve` options, after --")
    args = parser.parse_args()
    args.extra = ["--robot", "biped", *args.extra]

    rows = []
    with tempfile.TemporaryDirectory(prefix="biped-evolution-") as tmp:
        root = args.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        for seed in args.seeds:
            row = evolve(seed, args, root)
            best = root / f"seed{seed}" / "best_gait.json"
            row["params"] = json.loads(best.read_text())["params"] if best.exists() else None
            row["replays"] = replay(row["params"], args.replays) if row["params"] else []
            row["passed"] = bool(row["replays"]) and all(
                r["cut_reason"] is None and not r["fell"] and r["speed_m_s"] >= TARGET_M_S
                for r in row["replays"]
            )
            rows.append(row)
            print(
                f"seed {seed}: {'walks' if row['passed'] else 'does not walk'} ({row['wall_s']:.1f} s)",
                flush=True,
            )

    table = Table(
        title=f"basestation evolve --robot biped --agents {args.agents} --generations {args.generations}"
    )
    for name in ("seed", "initial cm/s", "best cm/s", "replays cm/s", "walks 30 s", "evals", "wall s"):
        table.add_column(name, justify="right", no_wrap=True)
    for row in rows:
        replays = " ".join(f"{100 * r['speed_m_s']:.1f}{'F' if r['fell'] else ''}" for r in row["replays"])
        table.add_row(
            str(row["seed"]),
            f"{100 * row.get('initial_speed_m_s', 0.0):.1f}",
            f"{100 * (row.get('best_speed_m_s') or 0.0):.1f}",
            replays or "-",
            "yes" if row["passed"] else ("failed" if row["returncode"] else "no"),
            str(row.get("evaluations", "-")),
            f"{row['wall_s']:.1f}",
        )
    console = Console()
    console.print(table)
    passed = sum(r["passed"] for r in rows)
    console.print(f"{passed} of {len(rows)} seeds found gains that walk 30 s without falling at >= 20 cm/s")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    keep = (
        "seed",
        "initial_speed_m_s",
        "best_speed_m_s",
        "evaluations",
        "wall_s",
        "params",
        "replays",
        "passed",
    )
    RESULTS.write_text(json.dumps([{k: row.get(k) for k in keep} for row in rows], indent=1) + "\n")
    console.print(f"written {RESULTS}")


if __name__ == "__main__":
    main()
