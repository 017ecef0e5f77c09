"""The dashboard without a network: a run directory as the page shows it, the hub's live messages from
events, and the web server's read-only, escaped, loopback-only answers (the browser test,
test_dashboard_browser.py, runs it all against a live run)."""

from __future__ import annotations

import http.client
import json
from pathlib import Path

import pytest
from conftest import outcome
from test_evaluators import ANALYTIC

from basestation.dashboard.hub import Hub
from basestation.dashboard.server import DashboardServer
from basestation.dashboard.state import RunState
from basestation.run_config import new_config
from basestation.run_dir import RunDir
from protocol import LOCUS, Candidate, ErrorReport, Result, TrialSettings

STATIC = Path(__file__).parents[1] / "basestation" / "dashboard" / "static"


def make_run(runs: Path, name: str = "r1", **options) -> RunDir:
    config = new_config(name, 1, "ga", {"population": 4, **options}, robot=ANALYTIC, generations=3)
    return RunDir.create(runs / name, config)


def walks(generation: int = 0) -> list:
    """Four outcomes of one generation: completed, cut, fell, error."""
    ids = [f"g{generation:03d}-c{k:02d}" for k in range(4)]
    made = [
        outcome(0.30, candidate_id=ids[0]),
        outcome(0.10, cut="hopeless", candidate_id=ids[1]),
        outcome(0.20, fell=True, cut="fall", candidate_id=ids[2]),
        outcome(error="unsafe_gait", candidate_id=ids[3]),
    ]
    return [o.__class__(**{**o.__dict__, "generation": generation}) for o in made]


def candidate(run_id: str, cid: str, generation: int = 1, attempt: int = 1) -> Candidate:
    return Candidate(
        run_id, generation, cid, "locus", LOCUS.defaults, TrialSettings(robot="analytic"), attempt, 30.0
    )


def result(run_id: str, cid: str, agent: str, speed: float = 0.4) -> Result:
    return Result(run_id, cid, 1, agent, speed, speed, False, None, 3.0, 0.1)


def messages(page) -> list[dict]:
    found = []
    while not page.messages.empty():
        found.append(json.loads(page.messages.get_nowait()))
    return found


# ----- a run directory as the page shows it


def test_a_run_directory_reads_as_points_told_apart_generations_and_the_best_gait_with_units(tmp_path):
    run = make_run(tmp_path)
    run.append_results(walks())
    state = RunState("r1", run.path)
    new, _, _ = state.sync()
    assert len(new) == 4
    snapshot = state.snapshot("r1")
    points = json.loads(state.points_json())  # as columns
    assert points["count"] == 4 and points["kind"] == ["completed", "cut", "failed", "error"]
    assert points["k"] == [0, 1, 2, 3] and points["speed_m_s"] == [0.30, 0.10, 0.20, None]
    assert snapshot["param_names"] == list(LOCUS.names)
    assert points["params"][0] == [LOCUS.defaults[n] for n in LOCUS.names]
    assert state.point(state.outcomes[1]) == {
        "i": 1,
        **{name: values[1] for name, values in points.items() if name != "count"},
    }
    (row,) = snapshot["generations"]
    assert row["best_speed_m_s"] == 0.30 and row["mean_speed_m_s"] == pytest.approx(0.2)
    best = snapshot["best"]
    assert best["candidate_id"] == "g000-c00" and best["speed_m_s"] == 0.30
    period = next(p for p in best["parameters"] if p["name"] == "period_s")
    space = LOCUS.parameter("period_s")
    assert (period["unit"], period["low"], period["high"]) == (space.unit, space.low, space.high)
    assert snapshot["run"]["evaluations"] == 4 and snapshot["run"]["strategy"] == "ga"
    assert snapshot["summary"] is None and snapshot["run"]["status"] == "running"  # just written


def test_sync_reads_only_what_was_appended_and_waits_for_a_line_being_written(tmp_path):
    run = make_run(tmp_path)
    run.append_results(walks()[:2])
    state = RunState("r1", run.path)
    assert len(state.sync()[0]) == 2
    run.append_results(walks()[2:3])
    with open(run.path / "results.jsonl", "ab") as f:
        f.write(b'{"candidate_id": "g000-c0')  # a torn line: not yet an outcome
    assert [o.candidate_id for o in state.sync()[0]] == ["g000-c02"]
    assert state.sync()[0] == []
    run.log("rejected submission: <b>bold</b>")
    assert state.sync()[1][0].endswith("rejected submission: <b>bold</b>")


def test_a_finished_run_shows_its_summary_and_its_files(tmp_path):
    run = make_run(tmp_path)
    run.append_results(walks())
    (run.path / "walk.mp4").write_bytes(b"\0")
    run.write_summary({"finished": False, "evaluations": 4})
    state = RunState("r1", run.path)
    state.sync()
    assert state.snapshot("r1")["summary"] is None and state.status == "running"
    run.write_summary({"finished": True, "evaluations": 4, "wall_time_s": 12.5})
    assert state.sync()[2]
    snapshot = state.snapshot("r1")
    assert state.status == "finished" and snapshot["summary"]["evaluations"] == 4
    assert snapshot["run"]["wall_time_s"] == 12.5
    assert {"results.jsonl", "summary.json", "config.json", "walk.mp4"} <= set(snapshot["files"])


def test_the_final_replay_is_a_table_of_its_own_not_evaluations_of_the_last_generation(tmp_path):
    run = make_run(tmp_path)
    run.append_results(walks())
    fast = outcome(0.50, candidate_id="replay-r00-t00")  # faster than any walk of the search
    fell = outcome(0.05, fell=True, cut="fall", candidate_id="replay-r00-t01")
    run.append_results([fast, fell])
    state = RunState("r1", run.path)
    assert len(state.sync()[0]) == 6
    snapshot = state.snapshot("r1")
    points = json.loads(state.points_json())
    assert points["count"] == 4 and "replay-r00-t00" not in points["candidate_id"]
    (row,) = snapshot["generations"]  # generation 0's row is the search's four walks only
    assert row["best_speed_m_s"] == 0.30 and row["mean_speed_m_s"] == pytest.approx(0.2)
    assert snapshot["best"]["candidate_id"] == "g000-c00" and state.best_so_far[-1] == 0.30
    assert snapshot["run"]["evaluations"] == 4 and snapshot["run"]["best_speed_m_s"] == 0.30
    assert [(w["candidate_id"], w["kind"], w["speed_m_s"]) for w in snapshot["replay"]] == [
        ("replay-r00-t00", "completed", 0.50),
        ("replay-r00-t01", "failed", 0.05),
    ]
    assert state.add(fast) is False and len(state.replay) == 2  # the first outcome of a walk wins


# ----- the hub: live messages from events


def test_a_result_event_is_a_point_at_once_and_tells_who_holds_what(tmp_path):
    run = make_run(tmp_path)
    hub = Hub(tmp_path)
    hub.agent_up("a")
    page = hub.watch("r1")
    (snapshot,) = messages(page)
    assert snapshot["type"] == "snapshot" and snapshot["points"]["count"] == 0
    assert [a["agent_id"] for a in snapshot["agents"]] == ["a"]
    hub.candidate(candidate("r1", "g001-c00"), "a")
    hub.tick()
    (state,) = messages(page)
    assert [h["candidate_id"] for h in state["agents"][0]["holds"]] == ["g001-c00"]
    hub.result(result("r1", "g001-c00", "a"))  # nothing on disk: the event alone makes the point
    (message,) = messages(page)
    assert message["type"] == "outcome" and message["point"]["speed_m_s"] == 0.4
    assert message["point"]["agent_id"] == "a" and message["generation"]["best_speed_m_s"] == 0.4
    assert message["run"]["evaluations"] == 1 and message["best"]["candidate_id"] == "g001-c00"
    hub.tick()
    (state,) = messages(page)
    assert state["agents"][0]["holds"] == [] and state["agents"][0]["evaluations"] == 1
    assert run.results().records == []


def test_a_replay_walk_from_the_network_reaches_the_page_in_the_replay_table_not_on_the_curve(tmp_path):
    make_run(tmp_path)
    hub = Hub(tmp_path)
    hub.agent_up("a")
    page = hub.watch("r1")
    hub.candidate(candidate("r1", "replay-r00-t00", generation=2), "a")
    hub.tick()
    messages(page)
    hub.result(result("r1", "replay-r00-t00", "a", speed=0.45))
    hub.tick()
    sent = messages(page)
    assert [m["type"] for m in sent] == ["state"]  # no point on the curve: a state with the replay table
    (state,) = sent
    assert [(w["candidate_id"], w["speed_m_s"]) for w in state["replay"]] == [("replay-r00-t00", 0.45)]
    assert state["run"]["evaluations"] == 0 and state["best"] is None
    assert state["agents"][0]["holds"] == []


def test_an_outcome_read_from_disk_first_is_not_counted_twice_and_its_hold_ends(tmp_path):
    run = make_run(tmp_path)
    hub = Hub(tmp_path)
    hub.agent_up("a")
    page = hub.watch("r1")
    hub.candidate(candidate("r1", "g000-c00", generation=0), "a")
    run.append_results(walks()[:1])
    run.log("a generation ended")  # the log grew: the tick reads the directory
    hub.tick()
    kinds = [m["type"] for m in messages(page)]
    assert kinds == ["snapshot", "outcome", "state"]
    hub.result(result("r1", "g000-c00", "a"))
    hub.tick()
    (state,) = messages(page)
    assert state["run"]["evaluations"] == 1 and state["agents"][0]["holds"] == []


def test_a_result_for_a_candidate_dispatched_before_the_dashboard_started_comes_from_the_directory(tmp_path):
    run = make_run(tmp_path)
    hub = Hub(tmp_path)
    page = hub.watch("r1")
    run.append_results(walks()[:1])  # recorded before it is published
    hub.result(result("r1", "g000-c00", "a"))
    hub.tick()
    outcomes = [m for m in messages(page) if m["type"] == "outcome"]
    assert [m["point"]["candidate_id"] for m in outcomes] == ["g000-c00"]


def test_a_lost_agent_leaves_the_agents_and_a_redispatch_is_an_event(tmp_path):
    make_run(tmp_path)
    hub = Hub(tmp_path)
    for agent in ("a", "b"):
        hub.agent_up(agent)
    page = hub.watch("r1")
    hub.candidate(candidate("r1", "g001-c00"), "a")
    hub.agent_down("a")
    hub.candidate(candidate("r1", "g001-c00", attempt=2), "b")
    hub.tick()
    state = messages(page)[-1]
    assert [a["agent_id"] for a in state["agents"]] == ["b"]
    assert [h["candidate_id"] for h in state["agents"][0]["holds"]] == ["g001-c00"]
    notes = [n["text"] for n in state["notes"]]
    assert notes == ["agent a is gone, holding g001-c00", "g001-c00 re-dispatched to b (attempt 2)"]


def test_a_run_seen_only_on_the_network_is_listed_and_a_finished_one_compared(tmp_path):
    run = make_run(tmp_path)
    run.append_results(walks())
    hub = Hub(tmp_path)
    hub.candidate(candidate("elsewhere", "g001-c00"), None)
    hub.result(result("elsewhere", "g001-c00", "a", speed=0.5))
    rows = {r["run_id"]: r for r in hub.runs()}
    assert rows["elsewhere"]["evaluations"] == 1 and rows["elsewhere"]["best_speed_m_s"] == 0.5
    assert rows["r1"]["evaluations"] == 4
    (curve,) = hub.compare(["r1", "nonexistent"])
    assert curve["best_m_s"] == [0.30, 0.30, 0.30, 0.30]


def test_a_page_that_falls_behind_is_dropped(tmp_path, monkeypatch):
    make_run(tmp_path)
    monkeypatch.setattr("basestation.dashboard.hub.QUEUE_MESSAGES", 3)
    hub = Hub(tmp_path)
    page = hub.watch("r1")
    for k in range(4):
        hub.candidate(candidate("r1", f"g001-c{k:02d}"), None)
        hub.result(result("r1", f"g001-c{k:02d}", "a"))
    assert page.messages.qsize() == 3 + 1  # its messages, then the end of its stream
    assert hub.watch("r1") is not None


# ----- the web server


@pytest.fixture
def server(tmp_path):
    run = make_run(tmp_path)
    run.append_results(walks())
    run.log("rejected submission: Result.agent_id must be ..., got '<img src=x onerror=alert(1)>'")
    served = DashboardServer(Hub(tmp_path))
    served.start()
    try:
        yield served
    finally:
        served.close()


def get(server, path: str, method: str = "GET", host: str | None = None) -> http.client.HTTPResponse:
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=5)
    connection.putrequest(method, path, skip_host=host is not None)
    if host is not None:
        connection.putheader("Host", host)
    connection.endheaders()
    return connection.getresponse()


def test_the_server_listens_on_loopback_by_default():
    assert DashboardServer.__init__.__defaults__[0] == "127.0.0.1"
    from basestation import dashboard

    assert dashboard.serve.__defaults__[0] == "127.0.0.1"


def test_the_page_and_its_vendored_plot_library_are_served_with_a_strict_policy(server):
    page = get(server, "/")
    assert page.status == 200 and b"/static/app.js" in page.read()
    policy = page.getheader("Content-Security-Policy")
    assert "script-src 'self'" in policy and "default-src 'none'" in policy and "unsafe" not in policy
    library = get(server, "/static/vendor/uPlot.iife.min.js")
    assert library.status == 200 and library.read().startswith(b"/*! https://github.com/leeoniya/uPlot")
    assert (STATIC / "vendor" / "uPlot.LICENSE").read_text().startswith("The MIT License")


def test_the_api_lists_runs_and_streams_a_snapshot(server):
    (row,) = json.loads(get(server, "/api/runs").read())
    assert row["run_id"] == "r1" and row["evaluations"] == 4
    stream = get(server, "/api/runs/r1/stream")
    assert stream.getheader("Content-Type") == "text/event-stream"
    first = stream.readline()
    assert first.startswith(b"data: ")
    snapshot = json.loads(first[len(b"data: ") :])
    assert snapshot["type"] == "snapshot" and snapshot["points"]["count"] == 4
    assert snapshot["log"][-1].endswith("got '<img src=x onerror=alert(1)>'")  # data, shown as text
    stream.close()


def test_the_server_is_read_only_and_serves_only_the_runs_listed_files(server):
    for method in ("POST", "PUT", "DELETE", "PATCH"):
        assert get(server, "/api/runs", method).status == 405
    assert get(server, "/runs/r1/results.jsonl").status == 200
    for path in (
        "/runs/r1/../../etc/passwd",
        "/runs/r1/%2e%2e%2fconfig.json",
        "/runs/r1/checkpoint.json",
        "/runs/nope/config.json",
        "/static/../server.py",
        "/api/runs/..%2fx/stream",
    ):
        assert get(server, path).status == 404, path


def test_a_loopback_server_refuses_other_host_names(server):
    assert get(server, "/api/runs", host=f"localhost:{server.port}").status == 200
    assert get(server, "/api/runs", host="attacker.example:8470").status == 403


def test_the_page_puts_network_text_in_the_document_only_as_text():
    script = (STATIC / "app.js").read_text()
    for sink in ("innerHTML", "outerHTML", "insertAdjacentHTML", "document.write", "eval("):
        assert sink not in script


def test_a_corrupt_run_directory_is_left_out_not_a_failure(tmp_path):
    make_run(tmp_path, "good")
    bad = make_run(tmp_path, "bad")
    (bad.path / "results.jsonl").write_bytes(b"not json\n")
    hub = Hub(tmp_path)
    assert [r["run_id"] for r in hub.runs()] == ["good"]
    assert hub.watch("bad") is None and hub.compare(["bad", "good"])[0]["run"]["run_id"] == "good"


def test_a_finished_run_is_listed_from_its_summary_and_read_when_its_page_opens(tmp_path):
    run = make_run(tmp_path)
    run.append_results(walks())
    run.write_summary({"finished": True, "evaluations": 4, "best_speed_m_s": 0.3, "wall_time_s": 2.0})
    hub = Hub(tmp_path)
    (row,) = hub.runs()
    assert (row["evaluations"], row["best_speed_m_s"], row["status"]) == (4, 0.3, "finished")
    assert hub._runs["r1"].outcomes == []  # not read for the table
    (snapshot,) = messages(hub.watch("r1"))
    assert snapshot["points"]["count"] == 4 and snapshot["summary"]["evaluations"] == 4


def test_preload_reads_every_run_directory_before_a_page_asks(tmp_path):
    for name in ("r1", "r2"):
        run = make_run(tmp_path, name)
        run.append_results(walks())
        run.write_summary({"finished": True, "evaluations": 4, "wall_time_s": 2.0})
    hub = Hub(tmp_path)
    hub.preload()
    assert [len(hub._runs[name].outcomes) for name in ("r1", "r2")] == [4, 4]


def test_an_error_report_event_is_a_note_and_its_outcome_comes_from_the_directory(tmp_path):
    run = make_run(tmp_path)
    hub = Hub(tmp_path)
    page = hub.watch("r1")
    run.append_results(walks()[3:])  # the error's outcome, recorded before it is published
    hub.error(ErrorReport("r1", "g000-c03", "a", "unsafe_gait", "<i>knee</i> beyond its limit"))
    hub.tick()
    found = messages(page)
    assert [m["point"]["kind"] for m in found if m["type"] == "outcome"] == ["error"]
    (state,) = [m for m in found if m["type"] == "state"]
    assert state["notes"][-1]["text"] == "a reported g000-c03: unsafe_gait: <i>knee</i> beyond its limit"
