"""The dashboard's web server: the standard library's ThreadingHTTPServer, one page of static files and a
small read-only JSON and Server-Sent Events API over a Hub.

- ``GET /``: the page (static/index.html; static/app.js draws it, static/vendor/ has uPlot and its licence);
- ``GET /api/runs``: the runs table; ``GET /api/compare?run=A&run=B``: their best-so-far curves;
- ``GET /api/runs/<run_id>/stream``: the run's messages as Server-Sent Events, a snapshot first (the hub);
- ``GET /runs/<run_id>/<file>``: one of the run's files the page links to (results.jsonl, videos, ...).

Read-only: every other method is answered 405 and nothing here writes. What the network said (agent ids,
error texts, log lines) reaches the page as JSON data and the page puts it in the document as text, never
as markup; the Content-Security-Policy allows only this server's own scripts and styles, none inline. A
server on a loopback address answers only requests whose Host is a loopback name (no DNS rebinding).
"""

from __future__ import annotations

import ipaddress
import json
import mimetypes
import queue
import sys
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

from basestation.dashboard.hub import Hub
from protocol.keys import ID_RE

STATIC = Path(__file__).with_name("static")
KEEPALIVE_S = 15.0  # an idle stream sends a comment this often, so that a closed page is noticed
BATCH_S = 0.1  # a stream sends what came within this long of a message with it, in one write
TICK_S = 0.5
LOOPBACK_NAMES = {"localhost", "127.0.0.1", "[::1]"}
SECURITY_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; connect-src 'self'; "
        "media-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
    ),
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def static_files() -> dict[str, Path]:
    """URL path -> file of everything under static/ (the only files served from this package)."""
    return {"/static/" + p.relative_to(STATIC).as_posix(): p for p in STATIC.rglob("*") if p.is_file()}


class Handler(BaseHTTPRequestHandler):
    server: DashboardServer
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # the dashboard's output is its own
        pass

    def do_GET(self) -> None:
        if not self._host_allowed():
            self._plain(HTTPStatus.FORBIDDEN, "this dashboard answers only to a loopback host name")
            return
        url = urlsplit(self.path)
        path = unquote(url.path)
        parts = path.strip("/").split("/")
        if path in ("/", "/index.html"):
            self._file(STATIC / "index.html")
        elif path in self.server.static:
            self._file(self.server.static[path])
        elif path == "/api/runs":
            self._json(self.server.hub.runs())
        elif path == "/api/compare":
            runs = [r for r in parse_qs(url.query).get("run", []) if _id(r)]
            self._json(self.server.hub.compare(runs))
        elif len(parts) == 4 and parts[:2] == ["api", "runs"] and parts[3] == "stream" and _id(parts[2]):
            self._stream(parts[2])
        elif len(parts) == 3 and parts[0] == "runs" and _id(parts[1]):
            self._run_file(parts[1], parts[2])
        else:
            self._plain(HTTPStatus.NOT_FOUND, "not found")

    def _refuse(self) -> None:
        self._plain(HTTPStatus.METHOD_NOT_ALLOWED, "the dashboard is read-only", {"Allow": "GET"})

    do_POST = do_PUT = do_DELETE = do_PATCH = _refuse

    def _host_allowed(self) -> bool:
        if not self.server.loopback_only:
            return True
        host = (self.headers.get("Host") or "").lower()
        name = host.rsplit(":", 1)[0] if not host.endswith("]") else host
        return name in LOOPBACK_NAMES

    def _headers(self, status: int, content_type: str, length: int | None, extra: dict | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        if length is not None:
            self.send_header("Content-Length", str(length))
        for name, value in {**SECURITY_HEADERS, **(extra or {})}.items():
            self.send_header(name, value)
        self.end_headers()

    def _plain(self, status: int, text: str, extra: dict | None = None) -> None:
        body = text.encode()
        self._headers(status, "text/plain; charset=utf-8", len(body), extra)
        self.wfile.write(body)

    def _json(self, value: object) -> None:
        body = json.dumps(value, allow_nan=False, separators=(",", ":")).encode()
        self._headers(HTTPStatus.OK, "application/json", len(body))
        self.wfile.write(body)

    def _file(self, path: Path, download: bool = False) -> None:
        data = path.read_bytes()
        content_type = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        if content_type.startswith("text/") or path.suffix in (".js", ".jsonl", ".log", ".csv"):
            content_type = f"{'text/plain' if download else content_type}; charset=utf-8"
        self._headers(HTTPStatus.OK, content_type, len(data))
        self.wfile.write(data)

    def _run_file(self, run_id: str, name: str) -> None:
        path = self.server.hub.run_file(run_id, name)
        if path is None:
            self._plain(HTTPStatus.NOT_FOUND, "no such file in that run")
        else:
            self._file(path, download=True)

    def _stream(self, run_id: str) -> None:
        page = self.server.hub.watch(run_id)
        if page is None:
            self._plain(HTTPStatus.NOT_FOUND, "no such run")
            return
        self._headers(HTTPStatus.OK, "text/event-stream", None, {"Connection": "close"})
        self.close_connection = True
        try:
            while True:
                try:
                    message = page.messages.get(timeout=KEEPALIVE_S)
                except queue.Empty:
                    self.wfile.write(b": keepalive\n\n")
                    self.wfile.flush()
                    continue
                batch = [message]
                if message is not None and not message.startswith('{"type": "snapshot"'):
                    time.sleep(BATCH_S)  # a fast run's results go out a few at a time, not one by one
                while message is not None:  # whatever else is queued goes in the same write
                    try:
                        message = page.messages.get_nowait()
                    except queue.Empty:
                        break
                    batch.append(message)
                self.wfile.write(b"".join(f"data: {m}\n\n".encode() for m in batch if m is not None))
                self.wfile.flush()
                if batch[-1] is None:
                    return
        except (BrokenPipeError, ConnectionResetError):
            pass
        finally:
            self.server.hub.unwatch(page)


class DashboardServer(ThreadingHTTPServer):
    """The web server of a Hub on (host, port); port 0 takes a free one (see ``port``). start() serves it
    and ticks the hub on threads, close() stops both and ends every stream."""

    daemon_threads = True

    def __init__(self, hub: Hub, host: str = "127.0.0.1", port: int = 0) -> None:
        self.hub = hub
        self.static = static_files()
        self.loopback_only = _is_loopback(host)
        super().__init__((host, port), Handler)
        self._stop = threading.Event()
        self._workers: list[threading.Thread] = []

    def handle_error(self, request: Any, client_address: Any) -> None:
        """A page that went away mid-request is no error; anything else is told as usual."""
        if not isinstance(sys.exc_info()[1], ConnectionError):
            super().handle_error(request, client_address)

    @property
    def port(self) -> int:
        return self.server_address[1]

    def start(self) -> None:
        self._workers = [
            threading.Thread(target=self.serve_forever, name="dashboard-http", daemon=True),
            threading.Thread(target=self._tick, name="dashboard-tick", daemon=True),
        ]
        for thread in self._workers:
            thread.start()

    def _tick(self) -> None:
        while not self._stop.wait(TICK_S):
            self.hub.tick()

    def close(self) -> None:
        self._stop.set()
        self.hub.close()
        self.shutdown()
        self.server_close()
        for thread in self._workers:
            thread.join(timeout=5)


def _id(text: str) -> bool:
    return ID_RE.fullmatch(text) is not None


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False
