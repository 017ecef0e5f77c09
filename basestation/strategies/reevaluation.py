"""Re-evaluation of survivors, for noisy fitness: a wrapper around a strategy that keeps evaluated survivors.

On a real robot one trial's speed is noisy, and a strategy that keeps survivors with their fitness (the
paper's GA) keeps a lucky gait for ever. With ``Reevaluated(inner, k)`` every generation also walks the k
best survivors again (as well as the inner strategy's own candidates, which come first); each survivor's
fitness becomes the mean of all its measurements, and only then does the inner strategy select and breed.

- Fitnesses are averaged as they are (``basestation.outcomes``): a re-measured fall pulls a gait's mean far
  below every clean walk, which is the point (a gait that falls one time in two should not survive).
- The survivors' fitness is changed through the inner strategy's checkpoint (``state()`` with the members'
  mean fitness, then ``from_state``), the public way to set it, so the inner strategy's code is unchanged;
  its generator state travels with the checkpoint, so the run stays reproducible.
- must_beat() is None: a re-measured survivor can end up below the worst one, so no safe threshold is known
  when a generation is dispatched, and hopeless cuts are off.
- Off by default; generation 0 (nothing evaluated yet) has no re-evaluations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Self

import numpy as np

from basestation.strategies import checks
from basestation.strategies.base import Strategy, match_told
from protocol import GaitSpace


def _key(vector: np.ndarray) -> tuple[float, ...]:
    return tuple(np.asarray(vector, dtype=float).tolist())


class Reevaluated(Strategy):
    """``inner`` plus a re-measurement of its ``k`` best survivors each generation, fitness averaged."""

    name = "reevaluated"

    def __init__(self, inner: Strategy, k: int) -> None:
        if not inner.keeps_survivors:
            raise ValueError(self.refusal(inner.name))
        super().__init__(inner.space, inner.seed)
        self.inner, self.k = inner, checks.integer("reevaluate", k, 1, 1000)
        self._measured: dict[tuple[float, ...], list[float]] = {}  # survivor -> each fitness measured

    @staticmethod
    def refusal(strategy: str) -> str:
        """Why a strategy without survivors cannot be re-evaluated."""
        return f"re-evaluation needs a strategy that keeps evaluated survivors (ga); {strategy!r} has none"

    @property
    def options(self) -> dict[str, Any]:
        return self.inner.options

    @property
    def generation(self) -> int:
        return self.inner.generation

    def survivors(self) -> list[tuple[np.ndarray, float]]:
        return self.inner.survivors()

    def measurements(self, vector: np.ndarray) -> list[float]:
        """Every fitness measured of a current survivor (just its first if never re-measured)."""
        return list(self._measured.get(_key(vector), []))

    def _again(self) -> list[np.ndarray]:
        """The k best evaluated members, best first (ties: the earlier member)."""
        evaluated = sorted(self.inner.survivors(), key=lambda pair: -pair[1])
        return [vector for vector, _ in evaluated[: self.k]]

    def ask(self) -> list[np.ndarray]:
        return self.inner.ask() + self._again()

    def tell(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        own, again = self.inner.ask(), self._again()
        ordered = [0.0] * (len(own) + len(again))
        for k, fitness in zip(match_told(own + again, vectors, fitnesses), fitnesses, strict=True):
            ordered[k] = float(fitness)
        if again:
            current = {_key(vector): fitness for vector, fitness in self.inner.survivors()}
            for vector, fitness in zip(again, ordered[len(own) :], strict=True):
                key = _key(vector)
                self._measured.setdefault(key, [current[key]]).append(fitness)
            state = self.inner.state()
            for row in state["members"]:
                key = _key(row["vector"])
                if row["evaluated"] and key in self._measured:
                    row["fitness"] = float(np.mean(self._measured[key]))
            self.inner = type(self.inner).from_state(self.space, state)
        self.inner.tell(own, ordered[: len(own)])
        alive = {_key(vector) for vector, _ in self.inner.survivors()}  # measurements are of survivors
        self._measured = {k: v for k, v in self._measured.items() if k in alive}

    def stop(self) -> bool:
        return self.inner.stop()

    def best(self) -> tuple[np.ndarray, float] | None:
        return self.inner.best()

    def state(self) -> dict[str, Any]:
        return {
            "strategy": self.name,
            "reevaluate": self.k,
            "inner": self.inner.state(),
            "measured": [[list(k), v] for k, v in self._measured.items()],
        }

    @classmethod
    def from_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        from basestation.strategies import strategy_from_state  # the registry imports this module

        try:
            obj = cls(strategy_from_state(space, state["inner"]), state["reevaluate"])
            obj._measured = {_key(k): [float(f) for f in v] for k, v in state["measured"]}
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed re-evaluation state: {exc!r}") from None
        return obj
