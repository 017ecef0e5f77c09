"""A small network of hosts on this machine, in Linux network namespaces: the base station's host, a Zenoh
router's host and robot hosts, joined by veth pairs, so that their traffic crosses real interfaces.

    station (10.77.0.1) --veth-- router (10.77.0.2 | 10.77.1.1, a bridge) --veth-- robot k (10.77.1.(10+k))

The router's host forwards nothing (a new namespace's default): robot hosts reach the base station only
through the router process. A partition is a link taken down (``down``/``up``: tc and iptables are not
available here). Needs root and `ip netns`; ``unavailable()`` says why not. Used by
tests/test_router_netns.py and benchmarks/router_capacity.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Sequence

STATION_ADDRESS, ROUTER_STATION_ADDRESS, ROUTER_ROBOTS_ADDRESS = "10.77.0.1", "10.77.0.2", "10.77.1.1"
PORT = 7447


def robot_address(k: int) -> str:
    """Robot host k's address (k from 0)."""
    return f"10.77.1.{10 + k}"


def _ip(*args: str) -> None:
    done = subprocess.run(["ip", *args], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {done.stderr.strip()}")


def unavailable() -> str | None:
    """Why this machine cannot make the lab (not root, no ip command, namespaces refused), or None."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    if shutil.which("ip") is None:
        return "no ip command (iproute2)"
    probe = f"gxprobe{os.getpid()}"
    done = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        return f"ip netns add failed: {done.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], check=False)
    return None


class Lab:
    """The namespaces of one lab, named with a prefix of its own (several labs may exist at once, with
    the same addresses: each namespace has its own stack). ``close`` deletes them all."""

    def __init__(self, robots: int, prefix: str | None = None) -> None:
        self.prefix = prefix or f"gx{os.getpid() % 100000}"
        self.station, self.router = f"{self.prefix}-st", f"{self.prefix}-rt"
        self.robots = [f"{self.prefix}-r{k}" for k in range(robots)]
        self.station_link = "st0"  # the station's interface (in its namespace)
        self.made: list[str] = []
        try:
            self._make()
        except BaseException:
            self.close()
            raise

    def _make(self) -> None:
        for ns in (self.station, self.router, *self.robots):
            _ip("netns", "add", ns)
            self.made.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        # station <-> router
        _ip(
            "-n",
            self.station,
            "link",
            "add",
            "st0",
            "type",
            "veth",
            "peer",
            "name",
            "rt0",
            "netns",
            self.router,
        )
        _ip("-n", self.station, "addr", "add", f"{STATION_ADDRESS}/24", "dev", "st0")
        _ip("-n", self.router, "addr", "add", f"{ROUTER_STATION_ADDRESS}/24", "dev", "rt0")
        # the robots' segment: a bridge in the router's namespace, one veth pair per robot host
        _ip("-n", self.router, "link", "add", "br0", "type", "bridge")
        _ip("-n", self.router, "addr", "add", f"{ROUTER_ROBOTS_ADDRESS}/24", "dev", "br0")
        for k, ns in enumerate(self.robots):
            _ip(
                "-n", ns, "link", "add", "eth0", "type", "veth", "peer", "name", f"p{k}", "netns", self.router
            )
            _ip("-n", ns, "addr", "add", f"{robot_address(k)}/24", "dev", "eth0")
            _ip("-n", self.router, "link", "set", f"p{k}", "master", "br0", "up")
            _ip("-n", ns, "link", "set", "eth0", "up")
        for dev in ("st0",):
            _ip("-n", self.station, "link", "set", dev, "up")
        for dev in ("rt0", "br0"):
            _ip("-n", self.router, "link", "set", dev, "up")

    def argv(self, ns: str, argv: Sequence[str]) -> list[str]:
        """argv run in namespace ns."""
        return ["ip", "netns", "exec", ns, *argv]

    def down(self, ns: str) -> None:
        """Cut host ns off: its link goes down (the station's, or a robot's)."""
        _ip("-n", ns, "link", "set", self._link(ns), "down")

    def up(self, ns: str) -> None:
        _ip("-n", ns, "link", "set", self._link(ns), "up")

    def _link(self, ns: str) -> str:
        if ns == self.station:
            return "st0"
        if ns in self.robots:
            return "eth0"
        raise ValueError(f"{ns} is not one of the lab's station or robot hosts")

    def close(self) -> None:
        """Delete the namespaces (and with them their links)."""
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, check=False)
        self.made.clear()
