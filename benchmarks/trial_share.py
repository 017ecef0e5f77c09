"""How much of the agents' time a run spends in trials, beside the most a generational run could spend.

Usage: python benchmarks/trial_share.py [--seeds 1 2 3] [--generations 24] [--agents 2]

Runs the paper's run (``basestation evolve --generations 24``, vision, two local agents) for each seed and
prints what its summary.json says: the trials' CPU time (each Result's cpu_s, the walking thread's) over
the core-seconds the agents had (wall time times their cores), ``trial_share``. Beside it, the bound that
the generational flow sets: a generation's trials can only start once the generation before is told, so
even if nothing but trials ran, each generation lasts at least the best split of its trials over the
agents (the exact best split of the recorded trial times: the GA's five children a generation on two
agents leave one agent idle for one trial). The bound is the trials' CPU time over the agents' cores times
the sum of those best splits. Also printed: every process's CPU time (base station and agents, from
getrusage of the children) against the wall time, and the machine's load.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

BIN = Path(sys.executable).parent


def best_split_s(trials_s: list[float], agents: int) -> float:
    """The shortest time in which ``agents`` can walk these trials, each trial on one agent (exact for up
    to 12 trials, by trying every assignment; longest-first greedy beyond)."""
    if agents == 1 or len(trials_s) <= 1:
        return sum(trials_s)
    if len(trials_s) > 12:
        loads = [0.0] * agents
        for t in sorted(trials_s, reverse=True):
            loads[loads.index(min(loads))] += t
        return max(loads)
    best = float("inf")
    for assignment in itertools.product(range(agents), repeat=len(trials_s) - 1):
        loads = [0.0] * agents
        loads[0] = trials_s[0]  # the first trial's agent is any: fix it
        for agent, t in zip(assignment, trials_s[1:], strict=True):
            loads[agent] += t
        best = min(best, max(loads))
    return best


def in_order_s(trials_s: list[float], agents: int) -> float:
    """How long ``agents`` take for these trials when each goes, in order, to the agent free first."""
    free = [0.0] * agents
    for t in trials_s:
        free[free.index(min(free))] += t
    return max(free)


def run(seed: int, generations: int, agents: int, runs_dir: Path) -> dict:
    run_dir = runs_dir / f"seed{seed}"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.monotonic()
    proc = subprocess.run(
        [
            str(BIN / "basestation"),
            "evolve",
            "--generations",
            str(generations),
            "--seed",
            str(seed),
            "--agents",
            str(agents),
            "--run-dir",
            str(run_dir),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    wall_s = time.monotonic() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"seed {seed}: basestation exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}")
    summary = json.loads((run_dir / "summary.json").read_text())
    records = [json.loads(line) for line in (run_dir / "results.jsonl").read_text().splitlines()]
    by_generation: dict[int, list[float]] = defaultdict(list)
    for record in sorted(records, key=lambda r: r["candidate_id"]):
        by_generation[record["generation"]].append(record["cpu_s"] or 0.0)
    cores = summary["agent_core_s"] / summary["wall_time_s"]
    agents_n = round(cores)
    in_order = sum(in_order_s(v, agents_n) for v in by_generation.values())
    best = sum(best_split_s(v, agents_n) for v in by_generation.values())
    all_cpu_s = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return {
        "seed": seed,
        "share": summary["trial_share"],
        "in_order": summary["trial_cpu_s"] / (agents_n * in_order),
        "best": summary["trial_cpu_s"] / (agents_n * best),
        "trial_cpu_s": summary["trial_cpu_s"],
        "wall_s": summary["wall_time_s"],
        "cores": cores,
        "all_cpu_s": all_cpu_s,
        "process_wall_s": wall_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--generations", type=int, default=24)
    parser.add_argument("--agents", type=int, default=2)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(
        f"{'seed':>4} {'share':>6} {'in order':>8} {'best':>5} {'trial CPU s':>11} {'wall s':>7} "
        f"{'cores':>5} {'all CPU s':>9}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            r = run(seed, args.generations, args.agents, Path(tmp))
            print(
                f"{r['seed']:>4} {r['share']:6.2f} {r['in_order']:8.2f} {r['best']:5.2f} "
                f"{r['trial_cpu_s']:11.1f} {r['wall_s']:7.1f} {r['cores']:5.2f} {r['all_cpu_s']:9.1f}"
            )
    print(f"load average {os.getloadavg()[0]:.1f} after")


if __name__ == "__main__":
    main()
