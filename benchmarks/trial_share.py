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
getrusage of the children) against the wall time, the machine's load, and where the agents' core-seconds
went (``where_time_went``: from the agents' logs, each walk's start and end, and the run's events.log).

On a virtual machine the host may not run a vCPU that wants to run: /proc/stat's steal time, printed
for each run ("stolen s", the machine's over the run, both CPUs), and the share of what was left
("share of the unstolen": the trials' CPU over the agents' core-seconds less the stolen ones). Stolen
time shows in a run as walks without CPU, so it lowers the share by what the run could not use.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from datetime import datetime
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


def stolen_s() -> float:
    """The CPU time the hypervisor has stolen from this machine's CPUs so far (s, all of them together:
    /proc/stat's steal), or NaN where there is no /proc/stat. A virtual machine's vCPU that wants to run
    and is not run by its host shows as wall time without CPU time: in a run, as walks with no CPU."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
    except OSError:
        return float("nan")
    if fields[0] != "cpu" or len(fields) < 9:
        return float("nan")
    return int(fields[8]) / os.sysconf("SC_CLK_TCK")


def in_order_s(trials_s: list[float], agents: int) -> float:
    """How long ``agents`` take for these trials when each goes, in order, to the agent free first."""
    free = [0.0] * agents
    for t in trials_s:
        free[free.index(min(free))] += t
    return max(free)


WALK_STARTS = re.compile(r"^(\S+ \S+) robot_agent INFO walking (\S+) attempt \d+$")
WALK_ENDS = re.compile(r"^(\S+ \S+) robot_agent INFO (\S+) attempt \d+: -?[\d.]+ cm/s")
PARTS = (
    "trials",
    "walking, no CPU",
    "before the first walk",
    "within a generation",
    "at barriers",
    "after the last walk",
)


def _walks(log: Path) -> list[tuple[float, float, str]]:
    """(start, end, candidate id) of every walk an agent's log records, Unix time."""
    stamp = lambda text: datetime.strptime(text, "%Y-%m-%d %H:%M:%S,%f").timestamp()  # noqa: E731
    walks, started = [], None
    for line in log.read_text().splitlines():
        if m := WALK_STARTS.match(line):
            started = (stamp(m[1]), m[2])
        elif (m := WALK_ENDS.match(line)) and started and m[2] == started[1]:
            walks.append((started[0], stamp(m[1]), m[2]))
            started = None
    return walks


def where_time_went(run_dir: Path, summary: dict) -> dict[str, float]:
    """The agents' core-seconds of the run (summary's agent_core_s) split into PARTS, as fractions: the
    trials' CPU, the rest of the walks' wall time, and the gaps of each agent between the session's start,
    its walks and the session's end (between walks of one generation, or across a generation's barrier:
    the final replay counts as one generation); what is left is in "other"."""
    events = (run_dir / "events.log").read_text().splitlines()
    at = lambda what: next(  # noqa: E731
        datetime.fromisoformat(line.split(" ")[0]).timestamp() for line in events if what in line
    )
    start, end = at("session started"), at("session ended")
    generation = lambda cid: cid.split("-")[0]  # noqa: E731  g007 of g007-c02; replay of replay-r00-t01
    parts = dict.fromkeys(PARTS, 0.0)
    parts["trials"] = summary["trial_cpu_s"]
    for log in (run_dir / "agents").glob("*.log"):
        walks = _walks(log)
        if not walks:
            continue
        parts["walking, no CPU"] += sum(e - s for s, e, _ in walks)
        parts["before the first walk"] += walks[0][0] - start
        parts["after the last walk"] += end - walks[-1][1]
        for (_, ended, before), (began, _, after) in itertools.pairwise(walks):
            gap = "within a generation" if generation(before) == generation(after) else "at barriers"
            parts[gap] += began - ended
    parts["walking, no CPU"] -= summary["trial_cpu_s"]
    total = summary["agent_core_s"]
    fractions = {k: v / total for k, v in parts.items()}
    fractions["other"] = 1.0 - sum(fractions.values())
    return fractions


def run(seed: int, generations: int, agents: int, runs_dir: Path) -> dict:
    run_dir = runs_dir / f"seed{seed}"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started, stolen = time.monotonic(), stolen_s()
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
    wall_s, stolen = time.monotonic() - started, stolen_s() - stolen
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
    stolen *= summary["wall_time_s"] / wall_s  # the run's part of the process's time
    return {
        "seed": seed,
        "parts": where_time_went(run_dir, summary),
        "share": summary["trial_share"],
        "stolen_s": stolen,
        "share_unstolen": summary["trial_cpu_s"] / (summary["agent_core_s"] - stolen),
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
        f"{'cores':>5} {'all CPU s':>9} {'stolen s':>8} {'share of the unstolen':>21}"
    )
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            r = run(seed, args.generations, args.agents, Path(tmp))
            results.append(r)
            print(
                f"{r['seed']:>4} {r['share']:6.2f} {r['in_order']:8.2f} {r['best']:5.2f} "
                f"{r['trial_cpu_s']:11.1f} {r['wall_s']:7.1f} {r['cores']:5.2f} {r['all_cpu_s']:9.1f} "
                f"{r['stolen_s']:8.1f} {r['share_unstolen']:21.2f}"
            )
    print(f"load average {os.getloadavg()[0]:.1f} after")
    print("where the agents' core-seconds went, per seed:")
    for r in results:
        print(f"{r['seed']:>4} " + ", ".join(f"{k} {v:.1%}" for k, v in r["parts"].items()))


if __name__ == "__main__":
    main()
