"""What distribution costs: evaluations per second over Zenoh against the same trials in one process.

Usage: python benchmarks/throughput.py [--agents 1 2] [--evaluations 200] [--populations 10 40]
       [--strategy ga] [--fitness vision|true] [--seed 1] [--out benchmarks/results/throughput.json]

For each population and agent count:

- zenoh: a real `basestation evolve --agents A --strategy S --population P --evaluations E` run over
  loopback Zenoh with A local robot-agent processes, on the run's default fitness (the robot's vision, 2 m
  course: trials of about 0.4 s) or with --fitness true (ground truth, no camera, 1 m: about 0.06 s);
- pool: the same run (its config.json) again through the same loop (basestation.evolution) with an
  in-process evaluator instead of Zenoh: basestation.evaluators.PoolEvaluator, a process pool of A
  workers in one process tree, each walking robot_agent.simulation.evaluate (what an agent does for a
  candidate but the networking: the safety check, then the trial), generation by generation (a
  generation's trials are all handed out, then all awaited, as over Zenoh); the trials are the zenoh
  run's, bit for bit ("same trials" checks it). Also the same trials all at once (no generation
  barriers: the ideal). Every pool worker walks the default gait once before the clock starts.

Rates are (n - 1) / (time of the last result - time of the first), so start-up (agents building their
worlds) is left out on both sides; "steady" is the rate between the 10th and 90th percentile of the result
times. "ratio" is zenoh over pool by generation for the medians; "pair ratios" the lowest and highest of
the ratios of each zenoh run to the pool run that followed it, to show how much the machine moved; the
last line pools every pair of every configuration (mean and two standard errors).
Also reported: the agents' idle time per evaluation over Zenoh (A * elapsed - sum of the trials' wall_s,
over n: what an evaluation costs beyond walking it, the agent's safety check included, as the
agent's wall_s leaves it out) and the base station's CPU time per evaluation between the first and the
last result. On a shared machine, compare runs made at the same load.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from datetime import datetime
from pathlib import Path

import numpy as np

BASESTATION = Path(sys.executable).parent / "basestation"
WALKED = ("candidate_id", "params", "seed", "must_beat_m_s", "speed_m_s", "true_speed_m_s", "cut_reason")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rates(times: list[float]) -> dict[str, float]:
    """Whole-run and steady (10th-90th percentile) evaluations per second from result times (s)."""
    t = np.sort(times)
    lo, hi = int(0.1 * len(t)), int(0.9 * len(t))
    return {"rate": (len(t) - 1) / (t[-1] - t[0]), "steady": (hi - lo) / (t[hi] - t[lo])}


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0


def zenoh_run(agents: int, population: int, args: argparse.Namespace, root: Path) -> dict:
    """One real run; its records and figures."""
    run_dir = root / f"zenoh-a{agents}-p{population}"
    argv = [str(BASESTATION), "evolve", "--agents", str(agents), "--strategy", args.strategy]
    argv += [
        "--population",
        str(population),
        "--evaluations",
        str(args.evaluations),
        "--seed",
        str(args.seed),
    ]
    argv += ["--run-dir", str(run_dir), "--listen", f"tcp/127.0.0.1:{free_port()}"]
    argv += ["--fitness", args.fitness] if args.fitness else []
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    samples = []  # (time s, the base station's CPU time s)
    while proc.poll() is None:
        try:
            samples.append((time.time(), cpu_s(proc.pid)))
        except OSError:
            break
        time.sleep(0.05)
    if proc.wait() != 0:
        raise SystemExit(f"basestation exited {proc.returncode}: {proc.stderr.read()[-2000:]}")
    records = read_records(run_dir)
    times = [datetime.fromisoformat(r.recorded_at).timestamp() for r in records]
    elapsed = max(times) - min(times)
    walking = sum(r.wall_s or 0.0 for r in records[1:])  # the first walk lies before the clock starts
    at, cpu = np.array(samples).T
    busy = np.interp(max(times), at, cpu) - np.interp(min(times), at, cpu)  # start-up and the end left out
    return {
        "records": records,
        **rates(times),
        "idle_ms_per_evaluation": 1000 * (agents * elapsed - walking) / (len(records) - 1),
        "basestation_cpu_ms_per_evaluation": 1000 * busy / (len(records) - 1),
    }


def candidate(config: dict, generation: int, candidate_id: str, params: dict, seed: int, must_beat):
    from basestation.run_config import trial_settings
    from protocol import Candidate

    trial = trial_settings(config, seed, must_beat)
    kind = config["gait_kind"]
    return Candidate(config["run_id"], generation, candidate_id, kind, params, trial, attempt=1, lease_s=30.0)


def pool_runs(zenoh_dir: Path, workers: int) -> dict:
    """The zenoh run's config evolved again by the loop with a pool evaluator (by generation), and its
    trials walked all at once."""
    from basestation.evaluators import PoolEvaluator
    from basestation.evolution import Evolution
    from basestation.run_config import run_space
    from basestation.run_dir import RunDir
    from robot_agent.simulation import evaluate

    config = json.loads((zenoh_dir / "config.json").read_text())
    warm_up = candidate(config, 0, "warm-up", run_space(config).defaults, 0, None)
    run = RunDir.create(zenoh_dir.with_name(f"{zenoh_dir.name}-pool"), config)
    Evolution(run).run(PoolEvaluator(evaluate, workers, warm_up=warm_up))
    records = run.results().records
    zenoh = {r.candidate_id: [getattr(r, k) for k in WALKED] for r in read_records(zenoh_dir)}
    same = zenoh == {r.candidate_id: [getattr(r, k) for k in WALKED] for r in records}
    times = [datetime.fromisoformat(r.recorded_at).timestamp() for r in records]
    out = {"by_generation": rates(times), "same_trials": same}
    jobs = [
        candidate(config, r.generation, r.candidate_id, r.params, r.seed, r.must_beat_m_s) for r in records
    ]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=context, initializer=evaluate, initargs=(warm_up,)) as pool:
        list(pool.map(evaluate, [warm_up] * workers))  # every worker started and warm
        futures = [pool.submit(evaluate, job) for job in jobs]
        times = []
        for future in as_completed(futures):
            future.result()
            times.append(time.time())
        out["all_at_once"] = rates(times)
    return out


def read_records(run_dir: Path) -> list:
    """The run's outcomes (basestation.outcomes.Outcome), in file order."""
    from basestation.run_dir import RunDir

    return RunDir.open(run_dir).results().records


def median_of(runs: list) -> dict | float:
    """Element-wise median of nested dicts of numbers."""
    if isinstance(runs[0], dict):
        return {k: median_of([r[k] for r in runs]) for k in runs[0]}
    return float(np.median(runs))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--evaluations", type=int, default=200)
    parser.add_argument("--populations", type=int, nargs="+", default=[10, 40])
    parser.add_argument("--strategy", default="ga")
    parser.add_argument("--fitness", choices=["vision", "true"], help="default: the run's (vision)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=3, help="zenoh and pool runs alternated; medians")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/throughput.json"))
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="throughput-") as tmp:
        for population in args.populations:
            for agents in args.agents:
                zenohs, pools = [], []
                for k in range(args.repeat):
                    root = Path(tmp) / str(k)
                    zenohs.append(zenoh_run(agents, population, args, root))
                    zenohs[-1].pop("records")
                    pools.append(pool_runs(root / f"zenoh-a{agents}-p{population}", agents))
                    if not pools[-1].pop("same_trials"):
                        raise SystemExit("the pool run walked other trials than the zenoh run")
                ratios = [z["rate"] / q["by_generation"]["rate"] for z, q in zip(zenohs, pools, strict=True)]
                zenoh, pool = median_of(zenohs), median_of(pools)
                row = {"population": population, "agents": agents, "zenoh": zenoh, "pool": pool}
                rows.append({**row, "ratios": ratios})
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fitness = args.fitness or "default (vision)"
    report = {"strategy": args.strategy, "fitness": fitness, "evaluations": args.evaluations}
    report = {**report, "repeat": args.repeat, "rows": rows}
    args.out.write_text(json.dumps(report, indent=1))

    print(
        f"{args.strategy}, fitness {fitness}, {args.evaluations} evaluations, medians of {args.repeat} runs"
    )
    print(
        f"{'pop':>4} {'agents':>6} {'zenoh':>15} {'pool by gen':>15} {'ratio':>13} {'pair ratios':>12} "
        f"{'pool no barrier':>16} {'idle ms/eval':>12} {'BS cpu ms/eval':>14}"
    )
    for r in rows:
        z, p, q = r["zenoh"], r["pool"]["by_generation"], r["pool"]["all_at_once"]
        print(
            f"{r['population']:>4} {r['agents']:>6} {z['rate']:>7.1f} | {z['steady']:<5.1f} "
            f"{p['rate']:>7.1f} | "
            f"{p['steady']:<5.1f} {z['rate'] / p['rate']:>5.3f} | {z['steady'] / p['steady']:<5.3f} "
            f"{min(r['ratios']):>5.3f}-{max(r['ratios']):<5.3f} "
            f"{q['rate']:>7.1f} | {q['steady']:<6.1f} {z['idle_ms_per_evaluation']:>12.1f} "
            f"{z['basestation_cpu_ms_per_evaluation']:>14.2f}"
        )
    pairs = np.array([ratio for r in rows for ratio in r["ratios"]])
    if len(pairs) > 1:
        se = pairs.std(ddof=1) / np.sqrt(len(pairs))
        print(f"all {len(pairs)} pair ratios: mean {pairs.mean():.3f} +- {2 * se:.3f} (2 standard errors)")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
