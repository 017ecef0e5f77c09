"""Which robot a run evolves gaits for: the robot ``--robot`` names, and its RobotSpec from the agents.

The base station knows no robot of its own and runs no simulator: it asks the agents that walk the robot
(a get() on ``robot_key(name)``, PROTOCOL.md) and takes the first valid RobotSpec of that name. Agents
that describe the robot differently, answer for another robot or send a bad reply are logged and ignored.
The run's config.json keeps the spec, so a resumed run and its report need no agent.

``--robot`` is a name the agents know (the built-in ERS-7 and biped, a profile on their search path) or a
profile's path: then the robot's name is the file's stem and local agents get its directory.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from protocol import RobotSpec, check_id

ASK_EVERY_S = 0.2  # a get() at most this often while waiting: a run starts within that of its first agent
ANSWER_S = 1.0  # how long a get() waits for the agents' answers (an agent's first one builds the robot)
WAIT_S = 60.0  # how long `basestation evolve` waits for an agent that walks the robot, by default

Answers = Callable[[float], list[tuple[str, RobotSpec | str]]]  # timeout s -> (who, spec or reason)


class NoRobotSpec(RuntimeError):
    """No agent described the robot in time (or the local agents that could have are gone)."""


@dataclass(frozen=True)
class RobotName:
    """The robot --robot names: its name for agents, and (a profile given as a path) the profile's
    directory, for local agents' $GAITEVO_ROBOTS."""

    name: str
    profile_dir: str | None = None


def robot_name(robot: str) -> RobotName:
    """The name (or profile path) of --robot; ValueError for a path that is no file or a bad name."""
    if robot.endswith(".toml") or "/" in robot:
        path = Path(robot)
        if not path.is_file():
            raise ValueError(f"robot profile {robot!r} does not exist")
        name = check_id(f"the robot's name (the stem of {robot!r})", path.stem)
        return RobotName(name, str(path.resolve().parent))
    return RobotName(check_id("--robot", robot))


def wait_for_spec(
    answers: Answers,
    name: str,
    timeout_s: float,
    log: Callable[[str], None],
    *,
    gone: Callable[[], str | None] = lambda: None,
) -> RobotSpec:
    """The first valid RobotSpec named ``name`` among the agents' answers, asking at most every
    ASK_EVERY_S (each round waiting up to ANSWER_S for answers) for up to timeout_s; the other answers of
    that round that disagree are logged. NoRobotSpec after the timeout, or as soon as ``gone()`` gives a
    reason to stop waiting (e.g. every local agent exited)."""
    deadline = time.monotonic() + timeout_s
    said: set[str] = set()

    def once(line: str) -> None:  # the same answer comes every round: say it once
        if line not in said:
            said.add(line)
            log(line)

    while True:
        started = time.monotonic()
        chosen: tuple[str, RobotSpec] | None = None
        for who, answer in answers(max(0.1, min(ANSWER_S, deadline - started))):
            if isinstance(answer, str):
                once(f"{who} sent a bad description of robot {name!r} (ignored): {answer}")
            elif answer.name != name:
                once(f"{who} described robot {answer.name!r} when asked for {name!r} (ignored)")
            elif chosen is None:
                chosen = (who, answer)
            elif answer.to_map() != chosen[1].to_map():
                once(f"{who} describes robot {name!r} differently from {chosen[0]}; using {chosen[0]}'s")
        if chosen is not None:
            return chosen[1]
        reason = gone()
        if reason is not None:
            raise NoRobotSpec(f"no agent described robot {name!r}: {reason}")
        if time.monotonic() >= deadline:
            raise NoRobotSpec(
                f"no agent that walks robot {name!r} answered within {timeout_s:g} s: check the name "
                "(agents find a profile name on their search path; or give the profile's path), or start "
                "an agent that walks it (robot-agent run --connect ...)"
            )
        time.sleep(max(0.0, started + ASK_EVERY_S - time.monotonic()))
