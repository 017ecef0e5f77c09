"""The dashboard in a real browser: Debian's headless Chromium, driven by selenium, follows a live run of a
real base station and real robot-agent processes (the treadmill evaluator: the point here is the page, not
the physics) through `basestation dashboard`, from the runs table to the finished run's summary.

The test saves screenshots in its tmp_path: dashboard-live.png (the run's page mid-run, also copied to
$DASHBOARD_SCREENSHOT when that is set: docs/dashboard.png was made so) and dashboard-finished.png.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import sys
import time
from datetime import datetime
from pathlib import Path

import msgpack
import pytest
import zenoh
from conftest import read_records, wait_until
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from test_dashboard import make_run, walks

from basestation.link import zenoh_config
from protocol import Result, encode, result_key
from protocol.transport import agent_settings

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
import headless_chromium

TREADMILL = Path(__file__).parents[1] / "examples" / "evaluators" / "treadmill.py"
EVALUATIONS = 80
REPLAY_TRIALS = 2  # the run's final replay: its best gait re-walked twice
MARKUP = "<b id=injected>x</b>"  # an agent id no agent may have: the rejection's reason quotes it


@pytest.fixture
def browser(tmp_path):
    if not (headless_chromium.CHROMIUM.exists() and headless_chromium.CHROMEDRIVER.exists()):
        pytest.fail(
            "the browser test needs Debian's chromium and chromium-driver: make setup installs them as root"
        )
    driver = headless_chromium.browser(tmp_path / "chromium", window="1400,1500")
    try:
        yield driver
    finally:
        driver.quit()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def served(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def js(browser, script: str, *args):
    """Run script in the page (read in one go: its tables are redrawn as messages arrive)."""
    return browser.execute_script(script, *args)


def rows(browser, table: str, key: str) -> list[str]:
    """The data-KEY of each row of a table, in order."""
    return js(
        browser,
        "return [...document.querySelectorAll(`#${arguments[0]} tr[data-${arguments[1]}]`)]"
        ".map((tr) => tr.dataset[arguments[1]])",
        table,
        key,
    )


def text(browser, element_id: str) -> str:
    return js(
        browser, "const e = document.getElementById(arguments[0]); return e ? e.innerText : ''", element_id
    )


def points(browser) -> int:
    return int(js(browser, "return document.getElementById('chart')?.dataset.points || '0'"))


def reject_a_submission_quoting_markup(endpoint: str, run_id: str) -> None:
    """Submit a Result whose agent id is markup: the base station rejects it and logs the reason."""
    fields = msgpack.unpackb(encode(Result(run_id, "g000-c00", 1, "w1", 0.1, 0.1, False, None, 1.0, 0.1)))
    fields["agent_id"] = MARKUP
    with zenoh.open(zenoh_config(agent_settings([endpoint]))) as session:
        list(session.get(result_key(run_id, "w1"), payload=msgpack.packb(fields), timeout=5.0))


def test_the_dashboard_follows_a_live_run_with_real_agents_in_a_browser(tmp_path, procs, browser):
    runs, web = tmp_path / "runs", free_port()
    runs.mkdir()
    earlier = make_run(runs, "earlier")  # a finished run beside it, to compare with
    earlier.append_results(walks())
    earlier.write_summary({"finished": True, "evaluations": 4, "wall_time_s": 1.0})
    procs.basestation(
        "dashboard", str(runs), "--port", str(web), "--connect", procs.endpoint, name="dashboard"
    )
    run = ["--robot", "treadmill", "--agents", "0", "--evaluations", str(EVALUATIONS), "--population", "6"]
    run += ["--replay-best", "1", "--replay-trials", str(REPLAY_TRIALS)]  # walked after the search
    station = procs.basestation("evolve", *run, "--run-dir", str(runs / "live"), "--listen", procs.endpoint)
    walkers = {
        name: procs.agent(name, "--evaluator", f"{TREADMILL}:make", "--pace", "15") for name in ("w1", "w2")
    }
    wait_until(lambda: served(web), 30, "the dashboard's port")

    browser.get(f"http://127.0.0.1:{web}/")  # the runs table lists the run, running
    wait_until(
        lambda: set(rows(browser, "runs", "run")) == {"live", "earlier"}, 30, "the runs in the runs table"
    )
    assert "running" in js(browser, "return document.querySelector('tr[data-run=\"live\"]').innerText")
    browser.get(f"http://127.0.0.1:{web}/#/run/live")

    first = wait_until(lambda: points(browser), 30, "the first points of the curve")
    wait_until(lambda: points(browser) >= first + 5, 30, "the curve to gain points as results arrive")
    for _ in range(5):  # every result recorded more than a second ago is on the page
        before = time.time() - 1.0
        shown = points(browser)
        recorded = [datetime.fromisoformat(r["recorded_at"]) for r in read_records(runs / "live")]
        assert shown >= sum(1 for t in recorded if t.timestamp() < before)
        time.sleep(0.3)

    wait_until(lambda: set(rows(browser, "agents", "agent")) == {"w1", "w2"}, 15, "both agents")
    os.killpg(walkers["w2"].pid, signal.SIGKILL)
    wait_until(lambda: rows(browser, "agents", "agent") == ["w1"], 15, "the killed agent to leave")
    assert points(browser) < EVALUATIONS, "the run ended before the agent was killed: slow the agents down"

    plot = browser.find_element(By.CSS_SELECTOR, "#chart .u-over")  # hovering tells an evaluation
    ActionChains(browser).move_to_element(plot).move_by_offset(20, 0).perform()
    hover = wait_until(lambda: "period_s = " in text(browser, "hover") and text(browser, "hover"), 5, "hover")
    assert " by w" in hover and "speed " in hover and "true speed " in hover
    if os.environ.get("DASHBOARD_SCREENSHOT"):  # the picture for the docs: a fuller curve
        wait_until(lambda: points(browser) >= EVALUATIONS // 2, 60, "half the run")
    shot = tmp_path / "dashboard-live.png"
    browser.save_screenshot(str(shot))
    if os.environ.get("DASHBOARD_SCREENSHOT"):
        shutil.copyfile(shot, os.environ["DASHBOARD_SCREENSHOT"])

    reject_a_submission_quoting_markup(procs.endpoint, "live")
    wait_until(lambda: MARKUP in text(browser, "log"), 15, "the rejection in the events")
    assert browser.find_elements(By.ID, "injected") == []  # shown as text, not made an element

    assert procs.wait(station, 120) == 0, procs.log("basestation")
    wait_until(lambda: not js(browser, "return document.getElementById('summary').hidden"), 15, "the summary")
    assert f"evaluations\t{EVALUATIONS}" in text(browser, "summary-table")
    links = js(browser, "return [...document.querySelectorAll('#files a')].map((a) => a.textContent)")
    assert {"results.jsonl", "generations.csv", "best_gait.json", "summary.json"} <= set(links)
    wait_until(lambda: points(browser) == EVALUATIONS, 5, "every evaluation on the curve")
    assert "finished" in text(browser, "run-facts")
    walks_shown = rows(browser, "replay-walks", "walk")  # the replay: a table of its own, not points
    assert len(walks_shown) == REPLAY_TRIALS and all(w.startswith("replay-r00-t") for w in walks_shown)
    assert "(kept)" in text(browser, "replay-gaits") and points(browser) == EVALUATIONS

    browser.save_screenshot(str(tmp_path / "dashboard-finished.png"))

    browser.get(f"http://127.0.0.1:{web}/#/")  # several runs' curves in one plot
    wait_until(
        lambda: "finished" in text(browser, "runs") and "running" not in text(browser, "runs"), 10, "both"
    )
    for run_id in ("live", "earlier"):
        js(browser, "document.querySelector(`tr[data-run='${arguments[0]}'] input`).click()", run_id)
    browser.find_element(By.ID, "compare-button").click()
    wait_until(
        lambda: js(browser, "return document.getElementById('compare-chart').dataset.series") == "2", 10, "2"
    )
    legend = text(browser, "compare-view")
    assert "live (ga, seed 0)" in legend and "earlier (ga, seed 1)" in legend
