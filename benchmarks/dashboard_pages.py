"""Does watching a run slow it? A run's evaluations per second with and without two open dashboard pages
(issue 19, point 2).

Usage: python benchmarks/dashboard_pages.py [--pairs 3] [--fast-evaluations 1500] [--paced-evaluations 120]
       [--out benchmarks/results/dashboard_pages.json]

Each run is a real `basestation evolve --robot treadmill --agents 0 --population 20` with two real
`robot-agent run --evaluator examples/evaluators/treadmill.py:make` processes over loopback Zenoh, in two
modes: "fast", the agents unpaced (a trial takes well under a millisecond: the run is as fast as the base
station dispatches and records, the harshest case for a watcher), and "paced", the agents at 20 times real
time (a trial takes about 0.2 s, a simulated robot's order). With pages: a `basestation dashboard` of the
runs directory, connected to the run, and two headless Chromium pages (selenium, two browsers) on the run's
page from the moment its directory exists (the first fraction of a second of the run goes unwatched);
also the dashboard alone, no page open. Without: neither. The conditions are alternated (in turn forwards
and backwards), ``--pairs`` times per mode, each round with its own seed; the rate is the run's own
summary.json evaluations_per_s. Everything shares the machine's cores (on the development
machine: 2, with other work going on; the load average is recorded).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from headless_chromium import browser

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TREADMILL = ROOT / "examples" / "evaluators" / "treadmill.py"
MODES = {"fast": 0.0, "paced": 20.0}  # agents' --pace
CONDITIONS = {"without": None, "dashboard_no_page": 0, "with_two_pages": 2}  # pages open (None: no dashboard)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def served(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def until(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no {what} within {timeout_s} s")
        time.sleep(0.02)


def cpu_s(pid: int) -> float:
    """User and system CPU seconds of a process so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def one_run(work: Path, name: str, evaluations: int, pace: float, seed: int, pages: int | None) -> dict:
    """One run's figures: without a dashboard (pages None), or with one and that many pages open."""
    runs, zenoh_port = work / name, free_port()
    runs.mkdir()
    endpoint = f"tcp/127.0.0.1:{zenoh_port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "stdin": subprocess.DEVNULL}
    args = ["--robot", "treadmill", "--agents", "0", "--population", "20", "--evaluations", str(evaluations)]
    args += ["--seed", str(seed), "--run-dir", str(runs / "run"), "--listen", endpoint]
    station = subprocess.Popen([str(BIN / "basestation"), "evolve", *args], **quiet)
    procs, drivers = [station], []
    try:
        if pages is not None:
            web = free_port()
            dashboard = subprocess.Popen(
                [str(BIN / "basestation"), "dashboard", str(runs), "--port", str(web), "--connect", endpoint],
                **quiet,
            )
            procs.append(dashboard)
            until(lambda: served(web), 30, "dashboard")
            drivers = [browser(work / f"{name}-profile-{k}") for k in range(pages)]
            for driver in drivers:
                driver.get(f"http://127.0.0.1:{web}/")
        agent = [str(BIN / "robot-agent"), "run", "--connect", endpoint, "--evaluator", f"{TREADMILL}:make"]
        for k in range(2):
            procs.append(subprocess.Popen([*agent, "--id", f"{name}-{k}", "--pace", str(pace)], **quiet))
        until(lambda: (runs / "run" / "config.json").exists(), 60, "run directory")
        for driver in drivers:
            driver.get(f"http://127.0.0.1:{web}/#/run/run")
        if station.wait(600) != 0:
            raise RuntimeError(f"the run {name} failed")
        summary = json.loads((runs / "run" / "summary.json").read_text())
        shown = [
            int(d.execute_script("return document.getElementById('chart').dataset.points")) for d in drivers
        ]
        return {
            "evaluations_per_s": summary["evaluations_per_s"],
            "wall_time_s": summary["wall_time_s"],
            "dashboard_cpu_s": round(cpu_s(dashboard.pid), 2) if pages is not None else None,
            "points_on_pages": shown,
        }
    finally:
        for driver in drivers:
            driver.quit()
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
                proc.wait(10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--fast-evaluations", type=int, default=1500)
    parser.add_argument("--paced-evaluations", type=int, default=120)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/dashboard_pages.json"))
    args = parser.parse_args()
    sizes = {"fast": args.fast_evaluations, "paced": args.paced_evaluations}
    report: dict = {"cpus": os.cpu_count(), "load_average_before": os.getloadavg(), "modes": {}}
    with tempfile.TemporaryDirectory(prefix="dashboard-pages-") as tmp:
        work = Path(tmp)
        for mode, pace in MODES.items():
            runs: dict[str, list] = {condition: [] for condition in CONDITIONS}
            for pair in range(args.pairs):
                order = list(CONDITIONS) if pair % 2 == 0 else list(reversed(CONDITIONS))
                for condition in order:
                    seed = 100 + pair
                    name = f"{mode}-{pair}-{condition}"
                    result = one_run(work, name, sizes[mode], pace, seed, CONDITIONS[condition])
                    runs[condition].append(result)
                    print(mode, pair, condition, result, flush=True)
            rates = {c: [r["evaluations_per_s"] for r in rs] for c, rs in runs.items()}
            report["modes"][mode] = {
                "evaluations": sizes[mode],
                "agent_pace": pace,
                "runs": runs,
                "median_evaluations_per_s": {c: statistics.median(v) for c, v in rates.items()},
                "ratio_to_without": {
                    c: round(statistics.median(v) / statistics.median(rates["without"]), 3)
                    for c, v in rates.items()
                },
            }
    report["load_average_after"] = os.getloadavg()
    print(
        json.dumps(
            {m: {k: v for k, v in r.items() if k != "runs"} for m, r in report["modes"].items()}, indent=2
        )
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
