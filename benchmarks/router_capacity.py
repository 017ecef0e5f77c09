"""Dispatch capacity through a Zenoh router: stub agents on 4 robot hosts (network namespaces) reach the base
station only through a router on a host between them (benchmarks/netns_lab.py), beside the same base
station and stub agents on loopback.

Usage (as root): python benchmarks/router_capacity.py [--agents 50 200] [--hosts 4] [--evaluations 10000]
       [--population 1000] [--out benchmarks/results/router_capacity.json]

The base station, its run and the stub agents are dispatch_capacity.py's (its station_argv, agent_process,
watch and figures): here each robot host runs one process with a client session of its own and
agents/hosts stub agents in threads, connected to the router (deploy/router/zenoh_router.py, the Python
package's router mode), which connects to the base station's host. Rows: "loopback" (dispatch_capacity's
set-up, agents in 2 processes) and "router" for each --agents count, each a fresh base station and run.
Reported per row as dispatch_capacity does (sustained and whole-run evaluations/s, peak memory, the base
station's CPU ms per evaluation), plus the router's CPU ms per evaluation, and the machine's load
(1-minute load average) before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import dispatch_capacity as dc
import netns_lab

WIDTHS = (16, 6, 12, 12, 13, 12, 15)  # the printed table's columns
ROUTER = Path(__file__).resolve().parents[1] / "deploy" / "router" / "zenoh_router.py"


def through_router(agents: int, hosts: int, args: argparse.Namespace, root: Path) -> dict:
    """One base station, a router and `agents` stub agents spread over `hosts` robot hosts; its figures."""
    run_dir = root / f"router{agents}"
    station_endpoint = f"tcp/{netns_lab.STATION_ADDRESS}:{netns_lab.PORT}"
    router_endpoint = f"tcp/{netns_lab.ROUTER_ROBOTS_ADDRESS}:{netns_lab.PORT}"
    lab = netns_lab.Lab(robots=hosts)
    started: list[subprocess.Popen] = []
    try:
        router_argv = [
            sys.executable,
            str(ROUTER),
            "--listen",
            router_endpoint,
            "--connect",
            station_endpoint,
        ]
        router = subprocess.Popen(lab.argv(lab.router, router_argv), stdout=subprocess.DEVNULL)
        started.append(router)
        argv = [*dc.station_argv(args, run_dir, station_endpoint), "--insecure"]
        station = subprocess.Popen(
            lab.argv(lab.station, argv), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
        started.append(station)
        per_host = [agents // hosts + (k < agents % hosts) for k in range(hosts)]
        for k, count in enumerate(per_host):
            serve = [sys.executable, __file__, "--serve", router_endpoint, f"h{k}-", str(count)]
            started.append(subprocess.Popen(lab.argv(lab.robots[k], serve), stdout=subprocess.DEVNULL))
        peak, cpu = dc.watch(station)
        router_cpu = dc.cpu_s(router.pid)
        if station.returncode != 0:
            raise SystemExit(f"basestation exited {station.returncode}: {station.stderr.read()[-2000:]}")
        row = dc.figures(agents, run_dir, peak, cpu)
        return {
            "set_up": f"router, {hosts} hosts",
            **row,
            "router_cpu_ms_per_evaluation": 1000 * router_cpu / row["evaluations"],
        }
    finally:
        for proc in started:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
        lab.close()


def serve(endpoint: str, prefix: str, count: int) -> None:
    """The stub agents of one robot host: dispatch_capacity's agent_process until the run is done."""
    dc.agent_process(
        endpoint, [f"stub-{prefix}{j}" for j in range(count)], threading.Event(), SimpleNamespace(value=0)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[50, 200])
    parser.add_argument("--hosts", type=int, default=4)
    parser.add_argument("--evaluations", type=int, default=10_000)
    parser.add_argument("--population", type=int, default=1000)
    parser.add_argument("--agent-processes", type=int, default=2, help="loopback rows' agent processes")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/router_capacity.json"))
    parser.add_argument("--serve", nargs=3, metavar=("ENDPOINT", "PREFIX", "COUNT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        endpoint, prefix, count = args.serve
        serve(endpoint, prefix, int(count))
        return
    why_not = netns_lab.unavailable()
    if why_not:
        raise SystemExit(f"router_capacity: {why_not}")
    load_before = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory(prefix="router-capacity-") as tmp:
        for agents in args.agents:
            rows.append({"set_up": "loopback", **dc.measure(agents, args, Path(tmp))})
            rows.append(through_router(agents, args.hosts, args, Path(tmp)))
            time.sleep(1)
    load_after = os.getloadavg()[0]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    result = {
        "population": args.population,
        "load_before": load_before,
        "load_after": load_after,
        "rows": rows,
    }
    args.out.write_text(json.dumps(result, indent=1))
    print(f"load average (1 min): {load_before:.2f} before, {load_after:.2f} after")
    header = (
        "set-up",
        "agents",
        "sustained/s",
        "whole run/s",
        "peak RSS MiB",
        "CPU ms/eval",
        "router ms/eval",
    )
    print(" ".join(f"{h:>{w}}" for h, w in zip(header, WIDTHS, strict=True)))
    for r in rows:
        router = r.get("router_cpu_ms_per_evaluation")
        cells = (
            r["set_up"],
            r["agents"],
            f"{r['sustained_evaluations_per_s']:.0f}",
            f"{r['run_evaluations_per_s']:.0f}",
            f"{r['peak_rss_mib']:.1f}",
            f"{r['cpu_ms_per_evaluation']:.3f}",
            "" if router is None else f"{router:.3f}",
        )
        print(" ".join(f"{c:>{w}}" for c, w in zip(cells, WIDTHS, strict=True)))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
