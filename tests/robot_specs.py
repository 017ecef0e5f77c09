"""A stand-in agent that only describes robots:
``python tests/robot_specs.py ENDPOINT [--zenoh-config FILE] [ROBOT ...]``.

It connects to a base station at ENDPOINT and answers get()s on robot keys with the RobotSpec of the
robots named (default ers7 and biped; a path is a profile), as robot agents do, and walks nothing: for
tests of what `basestation evolve` does with a robot's description before any trial, and tests whose
base station must start its run before a real agent comes.
"""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path

import zenoh

from protocol import ANY_ROBOT, encode, robot_from_key, robot_key
from protocol.transport import agent_settings
from robot_agent.agent import zenoh_config
from robot_agent.simulation import describe


def main(endpoint: str, robots: list[str], config: Path | None) -> None:
    specs = {spec.name: spec for spec in map(describe, robots or ["ers7", "biped"])}

    def answer(query: zenoh.Query) -> None:
        with query:
            name = robot_from_key(str(query.key_expr))
            if name in specs:
                query.reply(robot_key(name), encode(specs[name]))

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with zenoh.open(zenoh_config(agent_settings([endpoint], config))) as session:
        queryable = session.declare_queryable(ANY_ROBOT, answer)
        print("serving", ", ".join(specs), flush=True)
        stop.wait()
        queryable.undeclare()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("endpoint")
    parser.add_argument("robots", nargs="*")
    parser.add_argument("--zenoh-config", type=Path)
    args = parser.parse_args()
    main(args.endpoint, args.robots, args.zenoh_config)
