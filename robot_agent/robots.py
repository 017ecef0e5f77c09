"""What the agent and the CLI need of each robot they can walk, by the robot's name (protocol.ROBOTS).

A ``Kit`` holds the robot's MJCF module (sim_field.ers7 or sim_field.biped: joints, limits, control
period), its walk engines by gait kind, its trial runner and how that runner's TrialConfig is made. The
agent dispatches a candidate on ``settings.robot`` through ``kit``; a new robot is one entry in KITS.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import ModuleType

from protocol import ProtocolError, gait_space
from robot_agent.biped.gait import BipedGait
from robot_agent.biped.trial import BipedTrial, biped_config
from robot_agent.engines import ENGINES
from robot_agent.trial import Trial, TrialConfig
from sim_field import biped, ers7


@dataclass(frozen=True)
class Kit:
    """One robot's model module, engines (gait kind -> engine class), trial runner class and config maker."""

    name: str
    model: ModuleType
    engines: Mapping[str, type]
    trial: Callable[..., object]  # (config) -> a runner with .config, .world and .run(params, ...)
    config: Callable[..., TrialConfig]  # keyword settings -> the runner's TrialConfig

    def engine(self, kind: str, params: Mapping[str, object]):
        """The walk engine of a gait kind for this robot; ProtocolError for a kind it does not walk."""
        gait_space(kind)  # names the known kinds if this one is unknown
        if kind not in self.engines:
            raise ProtocolError(
                f"robot {self.name!r} walks gait kinds {', '.join(self.engines)}, got {kind!r}"
            )
        return self.engines[kind](params)


KITS: dict[str, Kit] = {
    "ers7": Kit("ers7", ers7, ENGINES, Trial, TrialConfig),
    "biped": Kit("biped", biped, {BipedGait.kind: BipedGait}, BipedTrial, biped_config),
}


def kit(name: str) -> Kit:
    """The kit of a robot, or ProtocolError listing the known robots."""
    try:
        return KITS[name]
    except KeyError:
        raise ProtocolError(f"unknown robot {name!r}; known: {', '.join(KITS)}") from None
