"""A live dashboard of the evolution in a browser: `basestation dashboard`, `basestation evolve --dashboard`.

- ``state``: one run as the page shows it, from its run directory and the outcomes that came over the
  network (no network, no threads);
- ``hub``: every run, the agents alive, the watching pages and their streams (thread-safe);
- ``server``: the read-only web server (standard library http.server, Server-Sent Events) and its page
  (``static/``: plain JavaScript and uPlot, vendored from the npm registry with its licence);
- the Zenoh monitor is basestation.link.MonitorSession (the base station's only module that imports zenoh).

``serve`` runs all of it until Ctrl-C; ``Beside`` runs it as a process of its own beside a run, so that the
pages' work never competes with the run's loop for the interpreter.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from basestation.dashboard.hub import Hub
from basestation.dashboard.server import DashboardServer
from basestation.link import LinkError, MonitorSession
from protocol.transport import ZenohSettings

DEFAULT_PORT = 8470


def serve(
    runs_dir: Path,
    settings: ZenohSettings,
    host: str = "127.0.0.1",
    port: int = DEFAULT_PORT,
    ready: Callable[[str], None] = lambda url: None,
    exit_with_parent: bool = False,
    say: Callable[[str], None] = lambda line: None,
) -> None:
    """Serve the dashboard of runs_dir on (host, port), live from the Zenoh network of settings, until
    Ctrl-C or SIGTERM (or, with exit_with_parent, until the process that started this one is gone); ready
    is told the page's URL once it is up, say what becomes of the network. The page serves the run
    directories at once: the session opens on a thread of its own (a client's open waits until it
    connects to a base station). OSError if the port cannot be bound."""
    hub = Hub(runs_dir)
    stop = threading.Event()
    monitor: list[MonitorSession] = []

    def join() -> None:
        try:
            session = MonitorSession(settings, hub)
        except LinkError as exc:
            say(f"not live: {exc}")
            return
        if stop.is_set():
            session.close()
        else:
            monitor.append(session)
            say("live: connected to the Zenoh network")

    server = DashboardServer(hub, host, port)
    try:
        server.start()
        threading.Thread(target=join, name="dashboard-zenoh", daemon=True).start()
        threading.Thread(target=hub.preload, name="dashboard-preload", daemon=True).start()
        shown = f"[{host}]" if ":" in host else host
        ready(f"http://{shown}:{server.port}/")
        signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
        parent = os.getppid()
        while not stop.wait(0.5):
            if exit_with_parent and os.getppid() != parent:
                break
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        server.close()
        for session in monitor:
            session.close()


class Beside:
    """`basestation dashboard` in a process of its own beside a run: runs_dir's dashboard on 127.0.0.1:port,
    connected to the run's Zenoh endpoint, logging to log; it exits with the run's process (stop(), or
    when that process dies)."""

    def __init__(self, runs_dir: Path, port: int, connect: str, log: Path) -> None:
        self.argv = [
            sys.executable,
            "-m",
            "basestation.dashboard",
            str(runs_dir),
            "--port",
            str(port),
            "--connect",
            connect,
            "--exit-with-parent",
        ]
        self.log, self.url = log, f"http://127.0.0.1:{port}/"
        self._proc: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        with open(self.log, "ab") as log:
            self._proc = subprocess.Popen(
                self.argv,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )

    def stop(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
