"""The dashboard on a real network: `evolve --dashboard` serves the run's page while the run lasts, the
monitor hears who holds what, and under access control the dashboard joins with a monitor's certificate
and follows a run from the events alone."""

from __future__ import annotations

import json
import threading
import urllib.request

from conftest import wait_until
from test_dashboard import make_run, walks
from test_dashboard_browser import TREADMILL, free_port, served
from test_security import EXAMPLES, agent, secrets, station  # noqa: F401  (secrets: the fixture)

from basestation.link import MonitorSession
from protocol.transport import agent_settings


def runs_table(port: int) -> dict[str, dict]:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/runs", timeout=2) as response:
            return {row["run_id"]: row for row in json.loads(response.read())}
    except OSError:
        return {}


class Heard:
    """A MonitorSession's watcher that notes what it is told."""

    def __init__(self) -> None:
        self.dispatched: list[tuple[str, str | None]] = []
        self.results: list[str] = []
        self.lock = threading.Lock()

    def candidate(self, candidate, agent_id):
        with self.lock:
            self.dispatched.append((candidate.candidate_id, agent_id))

    def result(self, result):
        with self.lock:
            self.results.append(result.candidate_id)

    def error(self, report): ...
    def agent_up(self, agent_id): ...
    def agent_down(self, agent_id): ...
    def announce(self, announce): ...


def test_evolve_with_dashboard_serves_the_run_while_it_lasts_and_a_monitor_hears_who_holds_what(
    tmp_path, procs
):
    web, heard = free_port(), Heard()
    args = ["--robot", "treadmill", "--agents", "0", "--evaluations", "24", "--population", "4"]
    run_dir = tmp_path / "runs" / "beside"
    station_proc = procs.basestation(
        "evolve",
        *args,
        "--run-dir",
        str(run_dir),
        "--listen",
        procs.endpoint,
        "--dashboard",
        "--dashboard-port",
        str(web),
    )
    monitor = MonitorSession(agent_settings([procs.endpoint]), heard)  # once the station listens
    procs.agent("walker", "--evaluator", f"{TREADMILL}:make", "--pace", "20")  # the run starts with it
    try:
        wait_until(lambda: served(web), 30, "the dashboard beside the run")
        row = wait_until(
            lambda: runs_table(web).get("beside", {}).get("evaluations"), 30, "a result on the page"
        )
        assert row >= 1 and runs_table(web)["beside"]["status"] == "running"
        assert procs.wait(station_proc, 90) == 0, procs.log("basestation")
    finally:
        monitor.close()
    assert f"dashboard: http://127.0.0.1:{web}/" in procs.log("basestation")
    wait_until(lambda: not served(web), 10, "the dashboard to stop with the run")
    assert monitor.dropped == 0
    assert heard.dispatched and {holder for _, holder in heard.dispatched} == {"walker"}
    assert len(heard.results) == 24


def test_evolve_with_dashboard_refuses_a_zenoh_configuration(tmp_path, procs):
    proc = procs.basestation(
        "evolve", "--agents", "0", "--dashboard", "--zenoh-config", str(EXAMPLES / "basestation-acl.json5")
    )
    assert procs.wait(proc, 30) == 2
    assert "monitor-mtls.json5" in " ".join(procs.log("basestation").split())


def test_under_access_control_the_dashboard_joins_as_a_monitor_and_follows_the_events(
    secrets,  # noqa: F811  (the fixture)
    procs,
    monkeypatch,
    tmp_path,
):
    monkeypatch.chdir(secrets)
    endpoint, web, elsewhere = f"tls/localhost:{procs.port}", free_port(), tmp_path / "not-the-runs"
    elsewhere.mkdir()
    run_dir = tmp_path / "secure"
    proc = station(procs, secrets, "basestation-acl.json5", f"tls/127.0.0.1:{procs.port}", run_dir)
    procs.robot_specs(endpoint=endpoint, config=EXAMPLES / "agent-mtls.json5", cwd=secrets)
    monitor_config = str(EXAMPLES / "monitor-mtls.json5")
    argv = ["basestation", "dashboard", str(elsewhere), "--port", str(web), "--zenoh-config", monitor_config]
    procs.start("dashboard", *argv, "--connect", endpoint, cwd=secrets)
    wait_until(lambda: served(web), 30, "the dashboard")
    wait_until(lambda: (run_dir / "events.log").exists(), 15, "the run")
    agent(procs, secrets, "agent-1", EXAMPLES / "agent-mtls.json5", endpoint)  # its certificate's id
    assert procs.wait(proc, 60) == 0, procs.log("basestation")
    # its run directory is not in the dashboard's RUNS_DIR: what it shows came over the network
    row = wait_until(lambda: runs_table(web).get("secure"), 10, "the run, from its events")
    assert row["evaluations"] >= 1 and row["strategy"] is None


def test_the_dashboard_without_a_base_station_still_shows_finished_runs(tmp_path, procs):
    run = make_run(tmp_path)
    run.append_results(walks())
    run.write_summary({"finished": True, "evaluations": 4, "wall_time_s": 3.0})
    web = free_port()
    procs.basestation(
        "dashboard", str(tmp_path), "--port", str(web), "--connect", procs.endpoint, name="dashboard"
    )
    row = wait_until(lambda: runs_table(web).get("r1"), 30, "the run directory's row")
    assert (row["evaluations"], row["status"], row["wall_time_s"]) == (4, "finished", 3.0)
