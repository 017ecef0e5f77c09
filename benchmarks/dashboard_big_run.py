"""How fast the dashboard opens a big run, and how responsive its page stays (issue 19, point 5).

Usage: python benchmarks/dashboard_big_run.py [--evaluations 10000] [--population 50] [--repeats 5]
       [--out benchmarks/results/dashboard_big_run.json]

The run directory is synthesised with the real writer (basestation.run_dir.RunDir.create and
append_results, one fsync per generation): ``--evaluations`` outcomes of the locus gait in generations of
``--population``, with completed, cut and fallen walks and error reports mixed in, and a finished summary.
A real `basestation dashboard` process serves it (no base station: a finished run is read from its
directory), and Debian's headless Chromium (selenium) opens it, each time in a fresh browser profile:

- ``run_page_cold_s``: from navigating to the run's page, as soon as a fresh dashboard process serves, until
  every evaluation is drawn (the chart's data-points equals the evaluations that have a speed): the run
  directory read, the snapshot built, sent and drawn (``dashboard_cpu_for_it_s``: the dashboard process's
  CPU time meanwhile, a figure the machine's load does not inflate);
- ``runs_table_s``: then from navigating to the runs table until the run's row is shown;
- ``run_page_s``: then the run's page again, loaded anew (the dashboard has read the run: snapshot, send,
  draw);
- ``hover_ms``: the page's own time to handle one mouse move over the chart (uPlot's cursor and the
  dashboard's hover panel: the nearest evaluation found and its parameters shown), median and worst of 200
  moves across the plot, measured in the page with performance.now();
- ``snapshot_bytes``: the size of the snapshot message.

Printed and written to --out as JSON, with the machine's load average.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from headless_chromium import browser
from selenium import webdriver

from basestation.outcomes import Outcome, candidate_id
from basestation.run_config import new_config
from basestation.run_dir import RunDir
from protocol import LOCUS, RobotSpec

SPEC = RobotSpec("synthetic", (LOCUS,), ("true",), "distance", 1.0, 1.0, 12.0, 1.0, "a synthesised run")
DASHBOARD = [str(Path(sys.executable).with_name("basestation")), "dashboard"]
HOVER = """
const over = document.querySelector('#chart .u-over');
const box = over.getBoundingClientRect();
const times = [];
for (let k = 0; k < 200; k++) {
  const x = box.left + (k + 0.5) * box.width / 200;
  const y = box.top + box.height * (0.2 + 0.6 * ((k * 37) % 100) / 100);
  const t0 = performance.now();
  over.dispatchEvent(new MouseEvent('mousemove', {clientX: x, clientY: y, bubbles: true}));
  times.push(performance.now() - t0);
}
return [times, document.getElementById('hover').textContent.length];
"""


def synthesise(path: Path, evaluations: int, population: int) -> int:
    """A finished run of that many outcomes; how many have a speed (are drawn)."""
    config = new_config(
        path.name, 1, "random", {"population": population}, robot=SPEC, evaluations=evaluations
    )
    config["generations"] = None
    run = RunDir.create(path, config)
    rng = np.random.default_rng(1)
    drawn = 0
    for generation in range(-(-evaluations // population)):
        batch = []
        for index in range(min(population, evaluations - generation * population)):
            vector = LOCUS.lows + rng.random(len(LOCUS)) * (LOCUS.highs - LOCUS.lows)
            common = {
                "candidate_id": candidate_id(generation, index),
                "generation": generation,
                "attempt": 1,
                "agent_id": f"agent-{index % 4}",
                "gait_kind": "locus",
                "params": LOCUS.from_vector(vector),
                "seed": int(rng.integers(2**62)),
                "must_beat_m_s": None,
                "recorded_at": "2026-01-01T00:00:00.000+00:00",
            }
            draw = rng.random()
            if draw < 0.03:
                batch.append(
                    Outcome(**common, kind="error", error_code="unsafe_gait", error_message="too far")
                )
                continue
            speed = float(0.1 + 0.4 * generation / (evaluations / population) + rng.normal(0, 0.05))
            fell, cut = (True, "fall") if draw < 0.1 else (False, "time") if draw < 0.2 else (False, None)
            batch.append(
                Outcome(
                    **common,
                    kind="result",
                    speed_m_s=speed,
                    true_speed_m_s=speed,
                    fell=fell,
                    cut_reason=cut,
                    duration_s=4.0,
                    wall_s=0.5,
                )
            )
            drawn += 1
        run.append_results(batch)
    run.write_summary({"finished": True, "evaluations": evaluations, "wall_time_s": 3600.0})
    return drawn


def cpu_s(pid: int) -> float:
    """User and system CPU seconds of a process so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def until(predicate, timeout_s: float = 60.0, every_s: float = 0.01) -> float:
    """Seconds until predicate() is true."""
    start = time.perf_counter()
    while not predicate():
        if time.perf_counter() - start > timeout_s:
            raise TimeoutError("the page did not get there")
        time.sleep(every_s)
    return time.perf_counter() - start


def measure(profile: Path, runs: Path, drawn: int) -> dict[str, float]:
    """One fresh browser's times on a dashboard started once the browser is up: the run's page opened
    as soon as the dashboard serves (it reads the run directory then), the runs table, the run's page
    again, hovering."""
    driver = browser(profile)
    driver.get("about:blank")
    port = free_port()
    server = subprocess.Popen(
        [*DASHBOARD, str(runs), "--port", str(port), "--connect", f"tcp/127.0.0.1:{free_port()}"]
    )
    try:
        until(lambda: _served(port), 30)
        return _times(driver, port, drawn, server.pid)
    finally:
        driver.quit()
        server.terminate()
        server.wait(10)


def _times(driver: webdriver.Chrome, port: int, drawn: int, server: int) -> dict[str, float]:
    """The figures of one dashboard (process id server) in one browser."""
    drawn_script = "return document.getElementById('chart').dataset.points"

    def page_s(url: str, done: str) -> float:
        driver.get("about:blank")  # each time a page loaded anew
        t0 = time.perf_counter()
        driver.get(url)
        until(lambda: driver.execute_script(done))
        return time.perf_counter() - t0

    run_page = f"http://127.0.0.1:{port}/#/run/big"
    drawn_done = f"return document.getElementById('chart').dataset.points === '{drawn}'"
    cpu = cpu_s(server)
    cold = page_s(run_page, drawn_done)
    cold_cpu = cpu_s(server) - cpu
    table = page_s(f"http://127.0.0.1:{port}/", "return !!document.querySelector('tr[data-run=\"big\"]')")
    warm = page_s(run_page, drawn_done)
    times, shown = driver.execute_script(HOVER)
    assert shown > 100 and driver.execute_script(drawn_script) == str(drawn), "the page is not whole"
    result = {
        "run_page_cold_s": round(cold, 3),
        "dashboard_cpu_for_it_s": round(cold_cpu, 3),
        "runs_table_s": round(table, 3),
        "run_page_s": round(warm, 3),
        "hover_ms_median": round(statistics.median(times), 3),
        "hover_ms_worst": round(max(times), 3),
    }
    print(result)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--evaluations", type=int, default=10_000)
    parser.add_argument("--population", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/dashboard_big_run.json"))
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="dashboard-big-"))
    try:
        started = time.perf_counter()
        drawn = synthesise(work / "runs" / "big", args.evaluations, args.population)
        print(f"synthesised {args.evaluations} evaluations in {time.perf_counter() - started:.1f} s")
        results = []
        for repeat in range(args.repeats):  # each time a fresh dashboard (it reads the run anew) and browser
            results.append(measure(work / f"profile-{repeat}", work / "runs", drawn))
        snapshot_bytes = _snapshot_bytes(work / "runs")
        report = {
            "evaluations": args.evaluations,
            "drawn": drawn,
            "population": args.population,
            "snapshot_bytes": snapshot_bytes,
            "load_average": os.getloadavg(),
            "cpus": os.cpu_count(),
            "repeats": results,
            "median": {key: statistics.median(r[key] for r in results) for key in results[0]},
            "worst": {key: max(r[key] for r in results) for key in results[0]},
        }
        print(json.dumps(report, indent=2))
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=2) + "\n")
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _snapshot_bytes(runs: Path) -> int:
    from basestation.dashboard.hub import Hub

    page = Hub(runs).watch("big")
    assert page is not None
    return len(page.messages.get_nowait() or "")


def _served(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


if __name__ == "__main__":
    main()
