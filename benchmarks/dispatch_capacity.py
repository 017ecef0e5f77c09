"""How many evaluations per second one base station sustains, with 1, 10 and 50 stub agents, and its memory.

Usage: python benchmarks/dispatch_capacity.py [--agents 1 10 50] [--evaluations 10000] [--population 1000]
       [--agent-processes 2] [--out benchmarks/results/dispatch_capacity.json]

The base station is a real `basestation evolve --agents 0 --strategy random --population P --evaluations E`
process (random search: no learning cost to speak of, big generations so the agents are rarely held at a
generation's end), listening on a loopback TCP port, with its run directory (group-committed, fsynced
results.jsonl) on the local disk.

The agents are stubs, not simulations: each is a thread that speaks the real protocol over real Zenoh (its
own liveliness token, an Announce, WorkRequest gets on the run's work key, Result gets on its result key)
but "walks" a candidate at once: the stub trial's speed is stride_m / period_s + 0.05 m/s (or 0.3 m/s for a
gait without those parameters), it completes the course (course_m / speed seconds of walking time) and
reports wall_s 0. A stub reads the base station's replies with plain msgpack (it trusts them, the base
station is what is measured) and builds its Result with the protocol package, so every submission is
validated as usual. The agents share `--agent-processes` client sessions (one per process, threads within);
each session describes the ERS-7 (its RobotSpec, from robot_agent.simulation.describe), as agents do.

Reported per agent count: the sustained rate (evaluations per second between the 10th and the 90th
percentile of the results' recorded_at times), the whole run's rate (first to last result), the base
station's peak resident memory (VmHWM), and its CPU time per evaluation.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import socket
import subprocess
import sys
import tempfile
import threading
import time
from datetime import datetime
from pathlib import Path

import msgpack
import numpy as np

BASESTATION = Path(sys.executable).parent / "basestation"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stub_speed_m_s(params: dict) -> float:
    """The stub trial: a nominal speed from the gait's stride and period, never below 0.05 m/s."""
    if "stride_m" in params and params.get("period_s", 0) > 0:
        return min(10.0, 0.05 + params["stride_m"] / params["period_s"])
    return 0.3


def stub_agent(session, agent_id: str, stop) -> int:
    """One stub agent's life: announce, then pull, 'walk' at once and submit until the run is done."""
    from protocol import (
        Announce,
        Result,
        WorkRequest,
        any_run_work,
        encode,
        result_key,
        run_id_from_key,
        work_key,
    )

    announce = Announce(agent_id, ["locus"], ["ers7"], socket.gethostname()[:128], 0, "stub")
    session.put(f"gaitevo/agents/{agent_id}/announce", encode(announce))
    request = encode(WorkRequest(agent_id, announce))
    run_id, served = None, 0
    with session.liveliness().declare_token(f"gaitevo/agents/{agent_id}"):
        while not stop.is_set():
            key = work_key(run_id, agent_id) if run_id else any_run_work(agent_id)
            replies = [r.ok for r in session.get(key, payload=request, timeout=5.0) if r.ok is not None]
            if not replies:
                run_id = None
                time.sleep(0.2)
                continue
            run_id = run_id_from_key(str(replies[0].key_expr))
            message = msgpack.unpackb(replies[0].payload.to_bytes())
            if message["type"] == "idle":
                if message["done"]:
                    return served
                time.sleep(message["retry_after_s"])
                continue
            speed = stub_speed_m_s(message["params"])
            result = Result(
                run_id,
                message["candidate_id"],
                message["attempt"],
                agent_id,
                speed,
                speed,
                False,
                None,
                min(3600.0, message["trial"]["course_m"] / speed),
                0.0,
                lease=message["lease"],
            )
            for reply in session.get(result_key(run_id, agent_id), payload=encode(result), timeout=5.0):
                if reply.ok is not None:
                    served += 1
    return served


def agent_process(endpoint: str, ids: list[str], stop, served) -> None:
    """A process with one client session serving len(ids) stub agents in threads."""
    import zenoh

    config = zenoh.Config()
    for path, value in (
        ("mode", "client"),
        ("connect/endpoints", [endpoint]),
        ("connect/timeout_ms", -1),
        ("scouting/multicast/enabled", False),
    ):
        config.insert_json5(path, json.dumps(value))
    from protocol import ANY_ROBOT, encode, robot_from_key, robot_key
    from robot_agent.simulation import describe

    spec = describe("ers7")

    def describe_robot(query: zenoh.Query) -> None:  # as real agents do, before the run starts
        with query:
            if robot_from_key(str(query.key_expr)) == spec.name:
                query.reply(robot_key(spec.name), encode(spec))

    with zenoh.open(config) as session:
        session.declare_queryable(ANY_ROBOT, describe_robot)
        counts = [0] * len(ids)

        def run(k: int) -> None:
            counts[k] = stub_agent(session, ids[k], stop)

        threads = [threading.Thread(target=run, args=(k,)) for k in range(len(ids))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        served.value += sum(counts)


def memory_kib(pid: int) -> dict[str, int]:
    """VmRSS and VmHWM of a process, KiB (empty once it has exited)."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return {}
    return {
        k: int(v.split()[0]) for k, v in (line.split(":", 1) for line in lines) if k in ("VmRSS", "VmHWM")
    }


def cpu_s(pid: int) -> float:
    """User + system CPU time of a live process, s."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0  # clock ticks of 10 ms


def station_argv(args: argparse.Namespace, run_dir: Path, endpoint: str) -> list[str]:
    """The measured base station's command line: random search, listening on endpoint for --agents 0."""
    return [
        str(BASESTATION),
        "evolve",
        "--agents",
        "0",
        "--strategy",
        "random",
        "--population",
        str(args.population),
        "--evaluations",
        str(args.evaluations),
        "--no-hopeless-cut",
        "--run-dir",
        str(run_dir),
        "--listen",
        endpoint,
    ]


def watch(station: subprocess.Popen, pid: int | None = None) -> tuple[dict[str, int], float]:
    """Until the station exits: the peak memory (memory_kib) and the CPU time (s) of its process pid
    (default: station's own)."""
    pid = pid or station.pid
    peak, cpu = {}, 0.0
    while station.poll() is None:
        peak = memory_kib(pid) or peak
        try:
            cpu = cpu_s(pid)
        except OSError:
            break
        time.sleep(0.1)
    station.wait()
    return peak, cpu


def figures(agents: int, run_dir: Path, peak: dict[str, int], cpu: float) -> dict:
    """One row of figures from a finished run directory and its base station's peak memory and CPU time."""
    records = [json.loads(line) for line in (run_dir / "results.jsonl").read_text().splitlines()]
    times = np.sort([datetime.fromisoformat(r["recorded_at"]).timestamp() for r in records])
    lo, hi = int(0.1 * len(times)), int(0.9 * len(times))
    summary = json.loads((run_dir / "summary.json").read_text())
    return {
        "agents": agents,
        "evaluations": len(records),
        "sustained_evaluations_per_s": (hi - lo) / (times[hi] - times[lo]),
        "run_evaluations_per_s": (len(times) - 1) / (times[-1] - times[0]),
        "session_evaluations_per_s": summary["evaluations_per_s"],
        "peak_rss_mib": peak.get("VmHWM", 0) / 1024,
        "cpu_ms_per_evaluation": 1000 * cpu / len(records),
        "redispatched": summary["redispatched"],
    }


def measure(agents: int, args: argparse.Namespace, root: Path) -> dict:
    """One base station and `agents` stub agents; its figures."""
    run_dir = root / f"agents{agents}"
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    argv = station_argv(args, run_dir, endpoint)
    station = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    ctx = multiprocessing.get_context("spawn")
    stop, served = ctx.Event(), ctx.Value("i", 0)
    groups = np.array_split(np.arange(agents), min(agents, args.agent_processes))
    procs = [
        ctx.Process(target=agent_process, args=(endpoint, [f"stub-{k}" for k in g], stop, served))
        for g in groups
    ]
    for p in procs:
        p.start()
    peak, cpu = watch(station)
    stop.set()
    for p in procs:
        p.join(15)
        if p.is_alive():
            p.kill()
    if station.returncode != 0:
        raise SystemExit(f"basestation exited {station.returncode}: {station.stderr.read()[-2000:]}")
    return figures(agents, run_dir, peak, cpu)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[1, 10, 50])
    parser.add_argument("--evaluations", type=int, default=10_000)
    parser.add_argument("--population", type=int, default=1000)
    parser.add_argument("--agent-processes", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/dispatch_capacity.json"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="dispatch-capacity-") as tmp:
        rows = [measure(n, args, Path(tmp)) for n in args.agents]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"population": args.population, "rows": rows}, indent=1))
    print(f"{'agents':>6} {'sustained/s':>12} {'whole run/s':>12} {'peak RSS MiB':>13} {'CPU ms/eval':>12}")
    for r in rows:
        print(
            f"{r['agents']:>6} {r['sustained_evaluations_per_s']:>12.0f} {r['run_evaluations_per_s']:>12.0f} "
            f"{r['peak_rss_mib']:>13.1f} {r['cpu_ms_per_evaluation']:>12.3f}"
        )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
