"""Domain randomisation: what evolving on randomised physics costs on the nominal field, buys on changed ones.

Usage: python benchmarks/randomise.py [--seeds 1 2 3] [--strategy cmaes] [--budget 125] [--replays 5]
       [--gait KIND] [--arms nominal randomised] [--out benchmarks/results/randomise]

Per seed S, two real `basestation evolve --fitness true --seed S --evaluations BUDGET` runs (relearn.py's
evolve: two local agents, the final replay picks the best gait; --gait KIND evolves that gait kind instead
of the robot's default, the locus gait): on the nominal field, and with `--randomise` (each trial's
friction, softness, masses and motor strengths drawn from its seed: sim_field.conditions.RANDOMISE, and
its IMU latency: SENSOR_LATENCY_S). Each run's best gait is then walked by the real `robot-agent trial
--json` on --replays fresh trial seeds on the nominal field and on each changed field of FIELDS (the last:
the IMU read 3 control steps late), without randomisation. Prints and writes (OUT.json) the mean true
speeds, cm/s, and falls. --arms runs only the arms named (the nominal arm does not change with what
--randomise draws).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

from relearn import evolve, replayed

from basestation.run_dir import BEST_GAIT

FIELDS = {
    "nominal": [],
    "softness x4": ["--carpet-softness", "4"],
    "friction x0.5": ["--carpet-friction", "0.5"],
    "uphill 4 deg": ["--slope-deg", "4"],
    "payload 0.8 kg": ["--payload-kg", "0.8"],
    "IMU 24 ms late": ["--sensor-latency-steps", "3"],  # the most --randomise draws (robot_agent.latency)
}
ARMS = {"nominal": [], "randomised": ["--randomise"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--strategy", default="cmaes")
    parser.add_argument("--budget", type=int, default=125)
    parser.add_argument("--replays", type=int, default=5)
    parser.add_argument("--gait", default=None, help="the gait kind evolved (default: the robot's)")
    parser.add_argument("--arms", nargs="+", choices=list(ARMS), default=list(ARMS))
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/randomise"))
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="randomise-") as tmp:
        for seed in args.seeds:
            for arm in args.arms:
                options = ARMS[arm]
                run_dir = Path(tmp) / f"seed{seed}-{arm}"
                gait_kind = ["--gait", args.gait] if args.gait else []
                evolve(run_dir, seed, args.budget, args.strategy, [*gait_kind, *options])
                gait = run_dir / BEST_GAIT  # walked without randomisation, whatever it was evolved on
                walks = {n: replayed(gait, args.replays, [*f, "--no-randomise"]) for n, f in FIELDS.items()}
                rows.append({"seed": seed, "evolved": arm, "walks": walks})
                cells = ", ".join(
                    f"{n} {100 * w['mean_m_s']:.1f} ({w['falls']} falls)" for n, w in walks.items()
                )
                print(f"seed {seed}, evolved {arm}: {cells}", flush=True)
    table = {
        arm: {
            name: {
                "mean_m_s": statistics.fmean(
                    r["walks"][name]["mean_m_s"] for r in rows if r["evolved"] == arm
                ),
                "falls": sum(r["walks"][name]["falls"] for r in rows if r["evolved"] == arm),
            }
            for name in FIELDS
        }
        for arm in args.arms
    }
    for arm, cells in table.items():
        line = ", ".join(f"{n} {100 * c['mean_m_s']:.1f} cm/s ({c['falls']} falls)" for n, c in cells.items())
        print(f"evolved {arm}, mean over seeds {args.seeds}: {line}")
    report = {
        "command": " ".join(["python", "benchmarks/randomise.py", *sys.argv[1:]]),
        "fitness": "true",
        "strategy": args.strategy,
        "gait": args.gait or "the robot's default",
        "budget": args.budget,
        "replays": args.replays,
        "fields": FIELDS,
        "table": table,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Path(f"{args.out}.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {args.out}.json")


if __name__ == "__main__":
    main()
