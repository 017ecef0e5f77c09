"""Every robot the agent walks, through one registry: ``robot(name)`` gives its Robot (robots.base).

One rule resolves a name or a path: a built-in robot's name first (``BUILTIN``: seed 001's biped), else a
robot profile (sim_field.profile: a name looked up in the built-in profiles such as ers7, then
$GAITEVO_ROBOTS, then ``search``; or a path to a .toml), walked as a Quadruped (robots.quadruped). A name
that resolves to nothing is a WorldError (ProfileError) listing where it was looked up.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from pathlib import Path

from robot_agent.robots.base import Layout, Robot, TrialDefaults
from robot_agent.robots.quadruped import Quadruped, load_quadruped
from sim_field import load_profile, robot_names

__all__ = ["BUILTIN", "Layout", "Quadruped", "Robot", "TrialDefaults", "known_robots", "robot"]
MAX_ROBOTS = 32  # what an Announce carries


def _biped() -> Robot:
    from robot_agent.robots.biped import make_biped  # the biped's modules, loaded only when asked for

    return make_biped()


BUILTIN: dict[str, Callable[[], Robot]] = {"biped": _biped}


def robot(name: str, search: Sequence[Path | str] = ()) -> Robot:
    """The robot of a name or profile path (see the module docstring); WorldError if none resolves, or
    ProfileError for a profile that cannot be used."""
    if name in BUILTIN:
        return BUILTIN[name]()
    return _quadruped(load_profile(name, search, builtin=tuple(BUILTIN)).path)


@functools.cache
def _quadruped(path: Path) -> Quadruped:
    """One Quadruped per profile file and process (its model is read and its standing pose solved once)."""
    return load_quadruped(load_profile(str(path)))


def known_robots(search: Sequence[Path | str] = ()) -> tuple[str, ...]:
    """Every robot name ``robot`` resolves without a path: the built-in robots, then the profiles on the
    search path (at most MAX_ROBOTS)."""
    return (*BUILTIN, *(name for name in robot_names(search) if name not in BUILTIN))[:MAX_ROBOTS]
