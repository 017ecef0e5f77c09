"""Which strategy learns fastest: the true speed of the gait a run keeps against evaluations, per strategy.

Usage: python benchmarks/learning_curves.py [--strategies ga cmaes ...] [--seeds 1 2 3 4 5]
       [--budget 250] [--fitness true|vision] [--workers 2] [--option cmaes.sigma0=0.2 ...] [--reevaluate K]
       [--no-hopeless-cut] [--course-m M] [--tell-true] [--out benchmarks/results/learning_curves_true]

Each (strategy, seed) run evolves the locus gait of the quadruped from the default gait on a budget of
evaluations: it is `basestation evolve --fitness FITNESS --evaluations N --replay-best 0` (the same loop,
benchmarks/in_process.py: basestation.evolution with an in-process evaluator), with trials walked in
this process (robot_agent.simulation.evaluate, the trial an agent walks, safety check included): it
measures the algorithms, not the distribution. With ``--fitness vision`` the strategy learns from the
robot's own measurement (head camera, about 0.45 s of CPU a trial against ground truth's few ms); the
curves are read from the true speed either way. Runs go to a process pool (--workers), a line on
stderr as each ends.

The curve of a run is the true speed of the gait it would keep after its first e evaluations: the best walk
by fitness so far (``outcomes.best_walk``, what summary.json reports as best_true_speed_m_s without a final
replay), not the fastest of the gaits it walked. With ground truth the two are the same once a walk has
completed; with vision the run keeps what its eyes measured fastest, which may be truly slower than
another gait it walked, and that is what a user of the run gets.

Writes OUT.png (median and interquartile band per strategy, in cm/s) and OUT.json (every curve and the
table), keeps each finished run in OUT.runs/ (a stopped benchmark resumes from them: ``run_all``), and
prints per strategy: evaluations until the kept gait's true speed reaches the target (0.43 m/s)
per seed and their median, the share of seeds that reach it within 125 evaluations, and the median true
speed of the kept gait at 60, 125 and 250 evaluations; and per seed when a gait truly that fast was first
walked (a completed walk), whether kept or not: where a slower kept gait's lucky measurement costs
evaluations, the two differ. OUT.json's ``walks`` keep every evaluation's fitness, true speed and whether
it completed. ``--course-m`` walks another course (ground truth over the vision trial's 2 m, say), and
``--tell-true`` tells the strategy each trial's ground truth (benchmarks/in_process.py).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import in_process
import numpy as np

from basestation import outcomes as oc
from basestation.run_dir import outcome_from_line, outcome_line
from basestation.strategies import STRATEGIES, parse_options

TARGET_M_S = 0.43
MARKS = (60, 125, 250)
RATE_AT = 125  # evaluations by which a seed must reach the target


def evolve(
    name: str,
    options: dict,
    seed: int,
    budget: int,
    reevaluate: int,
    cut: bool,
    course_m: float | None = None,
    fitness: str = "true",
    tell_true: bool = False,
) -> list[oc.Outcome]:
    """The records of one run (`basestation evolve --strategy NAME --seed SEED --evaluations BUDGET
    --fitness FITNESS --replay-best 0`; course_m None: the robot's), in evaluation order."""
    records, _ = in_process.evolve(
        name,
        options,
        seed,
        evaluations=budget,
        generations=None,
        reevaluate=reevaluate,
        hopeless_cut=cut,
        fitness=fitness,
        course_m=course_m,
        replay_best=0,
        tell_true=tell_true,
    )
    return records


def curve(records: list[oc.Outcome], budget: int) -> np.ndarray:
    """True speed of the kept gait (the best walk by fitness, ``oc.best_walk``) after the first e
    evaluations, e = 1..budget (m/s; NaN before the first walk; the last value carried on if the strategy
    stopped early)."""
    kept, out = None, np.full(budget, np.nan)
    for e in range(budget):
        if e < len(records):
            kept = oc.best_walk([records[e]] if kept is None else [kept, records[e]])
        out[e] = np.nan if kept is None else kept.true_speed_m_s
    return out


def walked(records: list[oc.Outcome], budget: int) -> np.ndarray:
    """True speed of the truly fastest completed walk after the first e evaluations, e = 1..budget (m/s;
    NaN before the first): what the run has walked, whether or not its fitness ranks it the best. Its gap
    to ``curve`` is what the measurement's noise costs in what is kept (none with ground truth)."""
    speeds = np.full(budget, np.nan)
    for e, record in enumerate(records[:budget]):
        if record.completed:
            speeds[e] = record.true_speed_m_s
    return np.fmax.accumulate(speeds)


def reach(values: np.ndarray, target: float) -> int | None:
    """Evaluations needed to reach the target speed, or None within the budget."""
    hits = np.nonzero(np.nan_to_num(values, nan=-np.inf) >= target)[0]
    return int(hits[0]) + 1 if len(hits) else None


def summarise(curves: np.ndarray, records: list[list[oc.Outcome]]) -> dict:
    """The table row of one strategy: evaluations to the target, best at the marks, walking time."""
    reached = [reach(c, TARGET_M_S) for c in curves]
    walked_first = [reach(walked(r, curves.shape[1]), TARGET_M_S) for r in records]
    as_inf = np.array([np.inf if r is None else r for r in reached])
    median = float(np.median(as_inf))
    marks = {m: curves[:, m - 1] for m in MARKS if m <= curves.shape[1]}
    return {
        "evaluations_to_target": reached,
        "median_evaluations_to_target": None if not np.isfinite(median) else median,
        f"rate_at_{RATE_AT}": float(np.mean(as_inf <= RATE_AT)),
        "evaluations_to_walk_target": walked_first,
        "best_at": {
            str(m): {
                "median": float(np.nanmedian(v)),
                "q25": float(np.nanpercentile(v, 25)),
                "q75": float(np.nanpercentile(v, 75)),
            }
            for m, v in marks.items()
        },
        "walking_time_s_per_run": float(np.mean([oc.walking_time_s(r) for r in records])),
        "cut_reasons": oc.cut_reasons([r for rs in records for r in rs]),
    }


def walk_row(record: oc.Outcome) -> list:
    """One evaluation as the json keeps it: [fitness, true speed m/s (None for an error), completed]."""
    true = None if record.true_speed_m_s is None else round(float(record.true_speed_m_s), 5)
    return [round(record.fitness, 5), true, record.completed]


def plot(table: dict, curves: dict[str, np.ndarray], path: Path, budget: int, fitness: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(1, budget + 1)
    for name, c in curves.items():
        median = 100 * np.nanmedian(c, axis=0)
        (line,) = ax.plot(x, median, label=f"{name} (median of {len(c)} seeds)")
        low, high = (100 * np.nanpercentile(c, q, axis=0) for q in (25, 75))
        ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2)
    ax.axhline(100 * TARGET_M_S, color="grey", linestyle=":", label=f"target {100 * TARGET_M_S:.0f} cm/s")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("true speed of the kept gait (cm/s)")
    ax.set_title(
        f"Learning curves, {fitness} fitness: locus gait of the ERS-7 from the default (band: quartiles)"
    )
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.savefig(path, dpi=100)


def run_all(jobs: list[tuple], workers: int, kept: Path) -> list[list[oc.Outcome]]:
    """``evolve(*job)`` for every job on a pool of ``workers`` processes, in the jobs' order; a line on
    stderr as each run ends (its seed, when its kept gait reached the target, the time so far).

    Each finished run's records are kept in the directory ``kept`` (OUT.runs), one file a job named by
    a hash of its arguments, and a job found there is not walked again: a benchmark stopped part way
    (a vision row of 20 seeds is CPU-hours) resumes where it was. They are the code's results at the
    time they were walked: delete the directory after changing what a trial or a strategy does."""
    kept.mkdir(parents=True, exist_ok=True)
    paths = [
        kept / f"{hashlib.sha256(json.dumps(job, sort_keys=True).encode()).hexdigest()[:16]}.json"
        for job in jobs
    ]
    runs: list[list[oc.Outcome] | None] = [
        [
            outcome_from_line(line, f"{path}, record {n}")
            for n, line in enumerate(json.loads(path.read_text())["records"], 1)
        ]
        if path.exists()
        else None
        for path in paths
    ]
    todo = [k for k, run in enumerate(runs) if run is None]
    if len(todo) < len(jobs):
        print(f"{len(jobs) - len(todo)} of {len(jobs)} runs read from {kept}", file=sys.stderr, flush=True)
    started = time.monotonic()
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(evolve, *jobs[k]): k for k in todo}
        for done, future in enumerate(as_completed(futures), 1):
            k = futures[future]
            runs[k] = records = future.result()
            run = {"job": jobs[k], "records": [outcome_line(r) for r in records]}  # results.jsonl's lines
            paths[k].with_suffix(".tmp").write_text(json.dumps(run))
            paths[k].with_suffix(".tmp").replace(paths[k])  # whole or not at all
            name, seed, budget = jobs[k][0], jobs[k][2], jobs[k][3]
            reached = reach(curve(records, budget), TARGET_M_S)
            when = f"kept {100 * TARGET_M_S:.0f} cm/s at {reached}" if reached else f"not within {budget}"
            print(
                f"[{done}/{len(todo)}] {name} seed {seed}: {when} ({time.monotonic() - started:.0f} s)",
                file=sys.stderr,
                flush=True,
            )
    return runs  # type: ignore[return-value]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--strategies", nargs="+", default=list(STRATEGIES), choices=list(STRATEGIES))
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--budget", type=int, default=250)
    parser.add_argument("--fitness", choices=("true", "vision"), default="true")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--course-m", type=float, default=None, help="course, m (default: the robot's)")
    parser.add_argument("--option", action="append", default=[], help="STRATEGY.KEY=VALUE (repeatable)")
    parser.add_argument("--reevaluate", type=int, default=0, help="re-measured survivors (ga only)")
    parser.add_argument(
        "--tell-true",
        action="store_true",
        help="diagnostic: walk FITNESS's trial but tell the strategy its ground truth (in_process.py)",
    )
    parser.add_argument("--no-hopeless-cut", dest="cut", action="store_false")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/learning_curves_true"))
    args = parser.parse_args()
    options: dict[str, dict] = {name: {} for name in args.strategies}
    for text in args.option:
        name, _, pair = text.partition(".")
        if name not in options:
            parser.error(f"--option {text!r}: {name!r} is not one of the strategies run")
        options[name].update(parse_options([pair]))

    jobs = [
        (
            n,
            options[n],
            s,
            args.budget,
            args.reevaluate if n == "ga" else 0,
            args.cut,
            args.course_m,
            args.fitness,
            args.tell_true,
        )
        for n in args.strategies
        for s in args.seeds
    ]
    runs = run_all(jobs, args.workers, Path(f"{args.out}.runs"))
    by_name: dict[str, list[list[oc.Outcome]]] = {n: [] for n in args.strategies}
    for job, records in zip(jobs, runs, strict=True):
        by_name[job[0]].append(records)

    curves = {n: np.array([curve(r, args.budget) for r in rs]) for n, rs in by_name.items()}
    table = {n: {"options": options[n], **summarise(curves[n], by_name[n])} for n in args.strategies}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    plot(table, curves, Path(f"{args.out}.png"), args.budget, args.fitness)
    report = {
        "budget": args.budget,
        "fitness": args.fitness,
        "seeds": args.seeds,
        "target_m_s": TARGET_M_S,
        "hopeless_cut": args.cut,
        "reevaluate": args.reevaluate,
        "course_m": args.course_m,
        "tell_true": args.tell_true,
        "table": table,
        "curves_m_s": {
            n: [[None if np.isnan(v) else round(float(v), 5) for v in c] for c in cs]
            for n, cs in curves.items()
        },
        "walks": {n: [[walk_row(r) for r in rs] for rs in runs] for n, runs in by_name.items()},
    }
    Path(f"{args.out}.json").write_text(json.dumps(report, indent=1))

    print(
        f"budget {args.budget} evaluations, fitness {args.fitness}, seeds {args.seeds}, "
        f"target {100 * TARGET_M_S:.0f} cm/s true"
    )
    header = f"{'strategy':<11} {'evals to target (per seed)':<30} {'median':>7} {'rate@' + str(RATE_AT):>9}"
    print(header + "".join(f" {'best@' + str(m):>9}" for m in MARKS if m <= args.budget))
    for name, row in table.items():
        per_seed = " ".join("-" if r is None else str(r) for r in row["evaluations_to_target"])
        median = row["median_evaluations_to_target"]
        shown = ">" + str(args.budget) if median is None else f"{median:.0f}"
        line = f"{name:<11} {per_seed:<30} {shown:>7} {row[f'rate_at_{RATE_AT}']:>9.0%}"
        print(line + "".join(f" {100 * v['median']:>6.1f}cm" for v in row["best_at"].values()))
        walked_first = " ".join("-" if r is None else str(r) for r in row["evaluations_to_walk_target"])
        print(f"{'':<11} first walked a {100 * TARGET_M_S:.0f} cm/s gait: {walked_first}")
    print(f"wrote {args.out}.png and {args.out}.json")


if __name__ == "__main__":
    main()
