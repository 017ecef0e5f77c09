"""docker-compose.yml's commands, run as local processes (this machine has no Docker engine).

Each service's command line runs as compose would run it: variables interpolated the way compose does, with
the service's environment, in a directory standing in for its working_dir (the "runs" volume is a folder
in it) and with the Zenoh endpoint pointed at a free loopback port. Two robot-agent processes stand for
`--scale robot-agent=2`. The same for deploy/compose.secure.yml laid over it, with fresh certificates
(there the two are agent-1 and agent-2, each with its own).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import tomllib
from collections import Counter
from collections.abc import Mapping
from fnmatch import fnmatch
from pathlib import Path, PurePosixPath

import pytest
import yaml
from conftest import BIN, read_records

ROOT = Path(__file__).resolve().parent.parent
IMAGE_SOURCE = PurePosixPath("/opt/gaitevo")  # where the Dockerfile puts the source tree (and deploy/)
SETTINGS = {"RUN_NAME": "demo", "GENERATIONS": "2", "POPULATION": "4", "SEED": "1"}
EXPECTED = 4 + 2  # a population of 4, then the GA replaces half of it


def interpolate(text: str, variables: Mapping[str, str]) -> str:
    """Compose's interpolation: $$ is a dollar sign; ${VAR}, $VAR, ${VAR:-default}, ${VAR-default}."""

    def one(match: re.Match[str]) -> str:
        if match.group(0) == "$$":
            return "$"
        name = match.group(1) or match.group(4)
        value = variables.get(name)
        if match.group(2) == ":-" and not value:
            return match.group(3)
        if match.group(2) == "-" and value is None:
            return match.group(3)
        return value or ""

    return re.sub(r"\$\$|\$\{(\w+)(?:(:?-)([^}]*))?\}|\$(\w+)", one, text)


def merged_services(*files: str) -> dict:
    """The services of the compose files merged as compose does it for the keys used here: a later file's
    command or environment replaces the earlier one; volumes are merged by their mount target."""
    services: dict = {}
    for name in files:
        data = yaml.safe_load((ROOT / name).read_text())
        for service, spec in data["services"].items():
            merged = services.setdefault(service, {})
            volumes = {v.split(":")[1]: v for v in merged.get("volumes", []) + spec.get("volumes", [])}
            merged.update(spec)
            if volumes:
                merged["volumes"] = list(volumes.values())
    return services


class Local:
    """How one compose service's container maps onto this machine for the test."""

    def __init__(self, spec: dict, data_dir: Path, port: int) -> None:
        self.spec, self.data_dir, self.port = spec, data_dir, port
        self.working_dir = PurePosixPath(spec["working_dir"])

    def path(self, container_path: str) -> Path:
        """A container path under working_dir or the image's source tree, on this machine."""
        p = PurePosixPath(container_path)
        if p.is_relative_to(self.working_dir):
            return self.data_dir / p.relative_to(self.working_dir)
        assert p.is_relative_to(IMAGE_SOURCE), f"{p} is neither under working_dir nor in the image's source"
        return ROOT / p.relative_to(IMAGE_SOURCE)

    def localise(self, arg: str) -> str:
        arg = re.sub(r"\b(tcp|tls)/[A-Za-z0-9_.-]+:7447\b", rf"\1/127.0.0.1:{self.port}", arg)
        return re.sub(rf"{IMAGE_SOURCE}/[^\s\"']+", lambda m: str(self.path(m.group(0))), arg)

    def environment(self) -> dict[str, str]:
        env = self.spec.get("environment") or {}
        if isinstance(env, list):
            env = dict(item.split("=", 1) for item in env)
        values = {k: interpolate(str(v), SETTINGS) for k, v in env.items()}
        return {**os.environ, **values, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}

    def argv(self, **variables: str) -> list[str]:
        command = self.spec["command"]
        assert isinstance(command, list), "commands are in exec form"
        return [self.localise(interpolate(str(arg), {**SETTINGS, **variables})) for arg in command]

    def mounts(self) -> dict[str, str]:
        """Volume target -> source."""
        return {v.split(":")[1]: v.split(":")[0] for v in self.spec.get("volumes", [])}


def run_compose(procs, tmp_path: Path, *files: str) -> Path:
    services = merged_services(*files)
    data = tmp_path / "data"
    station = Local(services["basestation"], data, procs.port)
    agent = Local(services["robot-agent"], data, procs.port)
    for local in (station, agent):
        for target in local.mounts():
            local.path(target).mkdir(parents=True, exist_ok=True)  # the volumes and bind mounts
    assert station.mounts().get(str(station.working_dir / "runs")) == "runs"
    if "./certs" in station.mounts().values():
        make_certs = ["bash", str(ROOT / "deploy" / "make_certs.sh"), str(data / "certs")]
        subprocess.run(make_certs, check=True, capture_output=True)

    proc = procs.start("basestation", *station.argv(), cwd=data, env=station.environment())
    agents = [  # as two scaled replicas, or (secure) agent-1 and agent-2, each with its own certificate
        procs.start(f"agent{k}", *agent.argv(AGENT_ID=f"agent-{k + 1}"), cwd=data, env=agent.environment())
        for k in (0, 1)
    ]
    assert procs.wait(proc, 60) == 0, procs.log("basestation")

    run_dir = data / "runs" / SETTINGS["RUN_NAME"]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["finished"] and summary["generations"] == 2 and summary["evaluations"] == EXPECTED
    ids = Counter(r["candidate_id"] for r in read_records(run_dir))
    searched = [i for i in ids if not i.startswith("replay-")]  # then its 3 best gaits on 5 seeds each
    assert len(searched) == EXPECTED and len(ids) == EXPECTED + 15 and set(ids.values()) == {1}

    again = procs.start("again", *station.argv(), cwd=data, env=station.environment())  # `compose up` again
    assert procs.wait(again, 30, "again") == 0 and "already complete" in procs.log("again")
    for p in agents:
        p.terminate()
    assert [p.wait(10) for p in agents] == [0, 0]
    return run_dir


def test_the_compose_demo_runs_as_the_file_says(procs, tmp_path):
    run_dir = run_compose(procs, tmp_path, "docker-compose.yml")
    config = json.loads((run_dir / "config.json").read_text())
    assert config["agents"] == 0 and config["listen"] == [f"tcp/127.0.0.1:{procs.port}"]


def test_the_secure_compose_demo_runs_with_mutual_tls_and_access_control(procs, tmp_path):
    run_dir = run_compose(procs, tmp_path, "docker-compose.yml", "deploy/compose.secure.yml")
    config = json.loads((run_dir / "config.json").read_text())
    assert config["zenoh_config"].endswith("deploy/zenoh/basestation-acl.json5")
    assert config["listen"] == [f"tls/127.0.0.1:{procs.port}"]


def test_the_image_installs_every_package_and_renders_headless():
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert re.search(r"^ENV MUJOCO_GL=egl", dockerfile, re.M)
    assert "COPY deploy/system-packages.sh" in dockerfile and "RUN sh /tmp/system-packages.sh" in dockerfile
    assert "WORKDIR /data" in dockerfile and f"WORKDIR {IMAGE_SOURCE}" in dockerfile
    include = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]
    packages = [
        ".".join(init.parent.relative_to(ROOT).parts)
        for root in ("protocol", "sim_field", "robot_agent", "basestation")
        for init in (ROOT / root).rglob("__init__.py")
    ]
    assert "basestation.strategies" in packages
    for package in packages:  # `pip install .` in the image takes subpackages too
        assert any(fnmatch(package, pattern) for pattern in include["include"]), package
        assert f"COPY {package.split('.')[0]} " in dockerfile


@pytest.mark.parametrize("name", ["docker-compose.yml", "deploy/compose.secure.yml"])
def test_compose_files_name_only_what_exists(name):
    services = merged_services("docker-compose.yml", name)
    assert set(services) == {"basestation", "robot-agent"}
    for spec in services.values():
        for volume in spec.get("volumes", []):
            source = volume.split(":")[0]
            assert not source.startswith("./") or source == "./certs", volume
        for arg in spec["command"]:
            for path in re.findall(rf"{IMAGE_SOURCE}/[^\s\"']+", str(arg)):
                assert (ROOT / PurePosixPath(path).relative_to(IMAGE_SOURCE)).is_file(), path


def test_the_rendering_packages_are_listed_once_installed_by_make_setup_and_named_in_the_readme():
    script = ROOT / "deploy" / "system-packages.sh"
    packages = re.search(r'^rendering\)\n +PACKAGES="([^"]+)"', script.read_text(), re.M).group(1).split()
    assert {"libegl1", "libegl-mesa0", "libgl1", "libgl1-mesa-dri", "libgles2"} <= set(packages)
    makefile = (ROOT / "Makefile").read_text()
    assert re.search(r"^setup: system-packages ", makefile, re.M)
    assert "\tsh deploy/system-packages.sh rendering" in makefile
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert " ".join(packages) in readme
    # on this machine they are installed: the step finds nothing to do, says nothing and succeeds
    argv = ["sh", str(script), "rendering"]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0 and done.stdout == "", done.stdout + done.stderr


def test_the_demo_publishes_its_port_on_loopback_unless_configured_otherwise():
    (port,) = merged_services("docker-compose.yml")["basestation"]["ports"]
    assert interpolate(port, {}) == "127.0.0.1:7447:7447"
    assert interpolate(port, {"PUBLISH_ADDRESS": "0.0.0.0"}) == "0.0.0.0:7447:7447"
    command = " ".join(merged_services("docker-compose.yml")["basestation"]["command"])
    assert "--listen tcp/0.0.0.0:7447 --insecure" in command  # plain TCP beyond loopback: said so
