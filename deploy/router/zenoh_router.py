"""A Zenoh router from the Python package (eclipse-zenoh's session in mode "router"): robot agents on other
hosts connect to it, and it carries their traffic to the base station (deploy/router/README.md).

    python deploy/router/zenoh_router.py [--config FILE] [--listen ENDPOINT ...] [--connect ENDPOINT ...]

FILE (default: router.json5 beside this script) is the whole configuration; --listen and --connect
replace its endpoints. Runs until SIGTERM or SIGINT, then closes the session. Exit 2 for a configuration
Zenoh refuses, 1 if the session cannot be opened.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path

import zenoh

DEFAULT_CONFIG = Path(__file__).with_name("router.json5")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="Zenoh JSON5 configuration file")
    parser.add_argument("--listen", action="append", metavar="ENDPOINT", help="endpoint agents connect to")
    parser.add_argument("--connect", action="append", metavar="ENDPOINT", help="the base station's endpoint")
    args = parser.parse_args(argv)
    try:
        config = zenoh.Config.from_file(str(args.config))
        if args.listen:
            config.insert_json5("listen/endpoints", json.dumps(args.listen))
        if args.connect:
            config.insert_json5("connect/endpoints", json.dumps(args.connect))
        config.insert_json5("mode", json.dumps("router"))
    except zenoh.ZError as exc:
        print(f"zenoh_router: invalid configuration {args.config}: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    try:
        session = zenoh.open(config)
    except zenoh.ZError as exc:
        print(f"zenoh_router: cannot open the router: {exc}", file=sys.stderr)
        return 1
    print(f"zenoh_router: router {session.zid()} up", flush=True)
    stop.wait()
    session.close()
    print("zenoh_router: stopped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
