"""Issue 21's flood: one client sends ErrorReports for unknown candidates, each with 1,000 characters of
text, as fast as the base station answers (4 threads), for 10 s, while two local agents walk a run
paced to real time (6 trials of about 4.7 s). Before, that wrote
37,157 rejections and a 41 MB events.log in 10 s (a full disk then ends the run). Prints the rejections
counted, the events.log size and its rejection lines, and writes benchmarks/results/flood.json.

    python benchmarks/flood.py
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import zenoh

from protocol import ErrorReport, encode, result_key
from protocol.transport import agent_settings
from robot_agent.agent import zenoh_config

BIN = Path(sys.executable).parent
FLOOD_S, SENDERS = 10.0, 4
OUT = Path(__file__).resolve().parent / "results" / "flood.json"


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def main() -> None:
    endpoint = free_endpoint()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "flood"
        argv = [str(BIN / "basestation"), "evolve", "--generations", "2", "--population", "4"]
        argv += ["--fitness", "true", "--agents", "2", "--agent-pace", "1", "--run-dir", str(run_dir)]
        station = subprocess.Popen([*argv, "--listen", endpoint], stdout=subprocess.DEVNULL)
        settings = agent_settings([endpoint])
        settings.inserts["connect/timeout_ms"] = 10_000
        sent = [0] * SENDERS
        with zenoh.open(zenoh_config(settings)) as session:
            while not (run_dir / "results.jsonl").exists():
                time.sleep(0.2)
            junk = encode(ErrorReport("flood", "g999-c99", "flooder", "trial_failed", "x" * 1000))
            end = time.monotonic() + FLOOD_S

            def send(k: int) -> None:
                while time.monotonic() < end:
                    list(session.get(result_key("flood", "flooder"), payload=junk, timeout=5.0))
                    sent[k] += 1

            threads = [threading.Thread(target=send, args=(k,)) for k in range(SENDERS)]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            alive = station.poll() is None
        finished = station.wait(120) == 0  # the run goes on to its end: its summary counts everything
        summary = json.loads((run_dir / "summary.json").read_text())
        events = (run_dir / "events.log").read_text()
        figures = {
            "flood_s": FLOOD_S,
            "sent": sum(sent),
            "rejected_counted": summary["rejected_messages"],
            "events_log_bytes": len(events.encode()),
            "rejection_lines": sum(" rejected " in line for line in events.splitlines()),
            "base_station_alive_after": alive,
            "run_finished": finished,
        }
    print(
        f"{figures['sent']} ErrorReports in {FLOOD_S:g} s: {figures['rejected_counted']} rejections counted, "
        f"events.log {figures['events_log_bytes'] / 1e3:.0f} kB with {figures['rejection_lines']} rejection "
        f"lines; base station alive: {alive}"
    )
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
