"""Which robot a run evolves gaits for, and that robot's gait space.

The robots of protocol's table (protocol.ROBOTS: the ERS-7, the biped) walk protocol's gait spaces, and
the table gives their gait kinds, fitnesses, course and time limit. For any other robot (a profile) the
agents' side knows the space: ``robot-agent gait-space`` reads the robot's profile and model (bounds scaled
to its size, docs/robot_profiles.md), and the base station asks it once, when the run is created; the
run's config.json keeps the space, so a resumed run and the results need no agent. The base station still
imports nothing of the simulation: it runs a command, as it does to start local agents.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

from basestation.local_agents import robot_agent_command
from protocol import ROBOTS, GaitSpace, ProtocolError, Robot, gait_space

DEFAULT_ROBOT = "ers7"
SEARCH_ENV = "GAITEVO_ROBOTS"  # where agents look profile names up (sim_field.profile)
TIMEOUT_S = 60.0


@dataclass(frozen=True)
class RobotChoice:
    """A run's robot: the name agents are sent, its gait space, what it can measure its speed by (the
    default first), its entry in protocol's table (None for a profile: the trial defaults are the
    ERS-7's), and the profile's directory (for local agents' $GAITEVO_ROBOTS) when it was given as a
    path."""

    name: str
    space: GaitSpace
    fitnesses: tuple[str, ...]
    info: Robot | None = None
    profile_dir: str | None = None


def choose_robot(robot: str, kind: str | None = None) -> RobotChoice:
    """The robot of ``--robot`` (a name or a profile path) with its ``kind`` gait space (default the
    robot's first kind); ValueError (with the agent's message) if the robot or the kind is unknown, the
    robot does not walk the kind, or robot-agent cannot be run."""
    if robot in ROBOTS:
        info = ROBOTS[robot]
        space = gait_space(kind or info.default_gait)
        if space.kind not in info.gait_kinds:
            walks = ", ".join(info.gait_kinds)
            raise ValueError(f"robot {robot!r} walks gait kinds {walks}, got {space.kind!r}")
        return RobotChoice(robot, space, info.fitnesses, info)
    try:
        command = [robot_agent_command(), "gait-space", "--robot", robot, *(["--gait", kind] if kind else [])]
        done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    except (FileNotFoundError, subprocess.TimeoutExpired) as exc:
        raise ValueError(f"cannot ask robot-agent for robot {robot!r}'s gait space: {exc}") from None
    if done.returncode != 0:
        message = " ".join(done.stderr.split()).removeprefix("error: ")
        raise ValueError(message or f"robot-agent gait-space failed with exit code {done.returncode}")
    try:
        answer = json.loads(done.stdout)
        space = GaitSpace.from_dict(answer["gait_space"])
        name, profile = str(answer["robot"]), Path(answer["profile"])
        fitnesses = tuple(map(str, answer["fitnesses"]))
        if not fitnesses:
            raise ValueError("no fitness")
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, ProtocolError) as exc:
        raise ValueError(f"robot-agent gait-space gave an unreadable answer: {exc}") from None
    from_path = robot.endswith(".toml") or "/" in robot
    return RobotChoice(name, space, fitnesses, profile_dir=str(profile.parent) if from_path else None)
