"""Failed starts: endpoints are checked before anything is created, errors are one line without the Zenoh
library's source paths and exit 2, nothing is left behind; plain TCP on a non-loopback address needs
--insecure; run directory names cannot collide."""

from __future__ import annotations

import socket

import pytest
from typer.testing import CliRunner

from basestation import link
from basestation.cli import _create, app
from basestation.run_dir import RunExists

runner = CliRunner()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(tmp_path, *args: str):
    run_dir = tmp_path / "runs" / "run"
    result = runner.invoke(
        app, ["evolve", "--agents", "0", "--robot-wait-s", "0.2", "--run-dir", str(run_dir), *args]
    )
    return result, run_dir


@pytest.mark.parametrize(
    ("listen", "message"),
    [
        ("tcp/127.0.0.1:99999", "the port must be a number in 0-65535, got '99999'"),
        ("tcp/no-such-host.invalid:7447", "cannot resolve host 'no-such-host.invalid'"),
        ("tcp/127.0.0.1:x", "the port must be a number in 0-65535, got 'x'"),
    ],
)
def test_a_bad_endpoint_is_one_line_exit_2_and_creates_nothing(tmp_path, listen, message):
    result, _ = start(tmp_path, "--listen", listen)
    assert result.exit_code == 2, result.output
    assert result.output.count("\n") == 1 and message in result.output and ".rs:" not in result.output
    assert not (tmp_path / "runs").exists()


def test_a_port_in_use_is_refused_before_anything_is_created(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result, _ = start(tmp_path, "--listen", f"tcp/127.0.0.1:{port}")
    assert (
        result.exit_code == 2
        and f"cannot listen on 127.0.0.1 port {port}: Address already in use" in result.output
    )
    assert not (tmp_path / "runs").exists()


def test_plain_tcp_on_every_interface_needs_insecure_and_says_what_it_exposes(tmp_path):
    listen = f"tcp/0.0.0.0:{free_port()}"
    refused, _ = start(tmp_path, "--listen", listen)
    assert refused.exit_code == 2 and "without TLS" in refused.output and "--insecure" in refused.output
    assert not (tmp_path / "runs").exists()
    allowed, run_dir = start(tmp_path, "--listen", listen, "--insecure")
    text = " ".join(allowed.output.split())
    assert "warning: no TLS (--insecure): anyone who can reach" in text
    assert (
        allowed.exit_code == 1 and "no agent that walks robot 'ers7' answered" in text
    )  # started: nobody came
    assert not run_dir.exists()
    tls, _ = start(tmp_path, "--listen", f"tls/0.0.0.0:{free_port()}")  # encrypted: no flag needed
    assert "without TLS" not in tls.output


def test_zenohs_errors_lose_the_librarys_source_paths():
    raw = (
        "bound to tcp/127.0.0.1:1: [oops at /root/.cargo/git/x/tcp.rs:61.] at /root/.cargo/y/unicast.rs:338."
    )
    assert link._plain(Exception(raw)) == "bound to tcp/127.0.0.1:1: [oops]"


def test_default_run_directory_names_do_not_collide(tmp_path):
    path = tmp_path / "20261221-120000-seed0"
    made = [_create(path, lambda p: {"run_id": p.name}, unique=True) for _ in range(3)]
    assert [r.path.name for r in made] == [path.name, f"{path.name}-2", f"{path.name}-3"]
    assert [r.config["run_id"] for r in made] == [r.path.name for r in made]
    with pytest.raises(RunExists):
        _create(path, lambda p: {"run_id": p.name}, unique=False)  # --run-dir given: refused
