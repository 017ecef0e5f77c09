"""Do evolved gaits hold? Evolve a robot for several seeds, then replay each best gait over a longer course.

Usage: python benchmarks/gaits_hold.py --robot ROBOT [--seeds 1 2 3 4 5] [--replays 10] [--factor 3]
       [--out FILE] [-- EXTRA_EVOLVE_OPTIONS ...]   (default evolve options: --fitness true --generations 24)

Each seed is one real `basestation evolve --robot ROBOT --seed S ...` process (two local agents, a fresh run
directory, a free loopback port); each best gait is then walked ``--replays`` times by the real
`robot-agent trial --json`, seeds 1000.., over ``--factor`` times the course the run measured it on, with
``--factor`` times its time limit. Prints, per seed, the best fitness, the replays' mean and sd true speed,
their falls, the peak joint speed and time at the torque limit where the trial reports them, and the wall
times; the issue asks for at most one fall in 50 replays (5 seeds x 10). ``--out`` writes it all as JSON.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def evolve(robot: str, seed: int, extra: list[str], run_dir: Path) -> tuple[dict, float]:
    """One seed's run: its summary.json and the process's wall time, s."""
    argv = [str(BIN / "basestation"), "evolve", "--robot", robot, "--seed", str(seed), "--agents", "2"]
    argv += ["--run-dir", str(run_dir), "--listen", f"tcp/127.0.0.1:{free_port()}", *extra]
    started = time.monotonic()
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    wall_s = time.monotonic() - started
    if proc.returncode != 0:
        raise SystemExit(
            f"seed {seed}: basestation exited {proc.returncode}\n{proc.stdout[-2000:]}{proc.stderr}"
        )
    return json.loads((run_dir / "summary.json").read_text()), wall_s


def replay(robot: str, gait: Path, seed: int, factor: float) -> dict:
    """One `robot-agent trial --json` of a best gait over ``factor`` times its course and time limit."""
    trial = json.loads(gait.read_text())["trial"]
    argv = [str(BIN / "robot-agent"), "trial", "--robot", robot, "--gait", str(gait), "--json"]
    argv += ["--seed", str(seed)]
    argv += [
        "--course-m",
        f"{factor * trial['course_m']:g}",
        "--time-limit-s",
        f"{factor * trial['time_limit_s']:g}",
    ]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited {proc.returncode}: {proc.stderr}")
    return json.loads(proc.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--replays", type=int, default=10)
    parser.add_argument("--factor", type=float, default=3.0, help="replay course and time limit, x the run's")
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    parser.add_argument("extra", nargs="*", help="`basestation evolve` options, after --")
    args = parser.parse_args()
    extra = args.extra or ["--fitness", "true", "--generations", "24"]
    rows = []
    with tempfile.TemporaryDirectory(prefix="gaits-hold-") as tmp:
        for seed in args.seeds:
            summary, evolve_s = evolve(args.robot, seed, extra, Path(tmp) / f"seed{seed}")
            started = time.monotonic()
            gait = Path(tmp) / f"seed{seed}" / "best_gait.json"
            trials = [replay(args.robot, gait, 1000 + k, args.factor) for k in range(args.replays)]
            speeds = [t["true_speed_m_s"] for t in trials]
            row = {
                "seed": seed,
                "initial_m_s": summary.get("initial_speed_m_s"),
                "best_m_s": summary.get("best_speed_m_s"),
                "evaluations": summary.get("evaluations"),
                "evolve_wall_s": round(evolve_s, 1),
                "replay_mean_m_s": statistics.fmean(speeds),
                "replay_sd_m_s": statistics.stdev(speeds) if len(speeds) > 1 else 0.0,
                "falls": sum(t["fell"] for t in trials),
                "cuts": [t["cut_reason"] for t in trials],
                "peak_joint_speed_rad_s": max(t.get("peak_joint_speed_rad_s", 0.0) for t in trials),
                "torque_limit_fraction": max(t.get("torque_limit_fraction", 0.0) for t in trials),
                "replay_wall_s": round(time.monotonic() - started, 1),
                "gait": json.loads(gait.read_text()),
            }
            rows.append(row)
            print(
                f"{args.robot} seed {seed}: best {100 * (row['best_m_s'] or 0):.1f} cm/s "
                f"({row['evaluations']} evaluations, {row['evolve_wall_s']} s); {args.replays} replays over "
                f"{args.factor:g}x the course: {100 * row['replay_mean_m_s']:.1f} +- "
                f"{100 * row['replay_sd_m_s']:.1f} cm/s, {row['falls']} falls, cuts {row['cuts']}; "
                f"peak joint speed {row['peak_joint_speed_rad_s']:.1f} rad/s, at torque limit "
                f"{100 * row['torque_limit_fraction']:.1f}% ({row['replay_wall_s']} s)",
                flush=True,
            )
    falls = sum(r["falls"] for r in rows)
    print(f"{args.robot}: {falls} falls in {args.replays * len(rows)} replays ({' '.join(extra)})")
    if args.out:
        args.out.write_text(json.dumps({"robot": args.robot, "evolve": extra, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
