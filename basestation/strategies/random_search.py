"""Random search, the floor every other strategy must beat: independent gaits, no learning.

Each generation draws ``population`` gaits independently, either uniformly in the whole box
(``sampling="uniform"``) or uniformly within ``radius`` of each parameter's range around the initial gait
(``sampling="local"``, clipped into the box). Generation 0's first candidate is the initial gait itself
(``initial_gait``, default the space's defaults), so the run measures its starting point.

The default, local sampling within 0.2 of each range, was chosen by measurement
(``benchmarks/learning_curves.py``): uniform samples of the whole box mostly fall or time out (median best
33.5 cm/s after 300 trials, seeds 1-5), local ones reach 38.9 cm/s after 150 (seeds 101-108), and a floor
should be the best that no learning can do.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Self

import numpy as np

from basestation.strategies import checks
from basestation.strategies.base import BestSoFar, Strategy, match_told
from protocol import GaitSpace

SAMPLINGS = ("uniform", "local")


class RandomSearch(Strategy):
    """``population`` independent random gaits per generation; the best one walked is the result."""

    name = "random"

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int = 10,
        sampling: str = "local",
        radius: float = 0.2,
        initial_gait: Mapping[str, float] | None = None,
        max_generations: int | None = None,
    ) -> None:
        super().__init__(space, seed)
        start = checks.initial_gait(space, initial_gait)
        self._options: dict[str, Any] = {
            "population": checks.integer("population", population, 1, 100_000),
            "sampling": checks.choice("sampling", sampling, SAMPLINGS),
            "radius": checks.number("radius", radius, 0.0, 1.0, low_open=True),
            "initial_gait": None if initial_gait is None else space.from_vector(start),
            "max_generations": checks.optional_integer("max_generations", max_generations, 1),
        }
        self._box = checks.UnitBox(space)
        self._start = start
        self._generation = 0
        self._best = BestSoFar()
        self._pending = self._draw()

    @property
    def generation(self) -> int:
        return self._generation

    def _draw(self) -> list[np.ndarray]:
        opts = self._options
        n = opts["population"] - (1 if self._generation == 0 else 0)
        unit = self._rng.random((n, len(self.space)))
        if opts["sampling"] == "local":
            centre = self._box.to_unit(self._start)
            unit = np.clip(centre + opts["radius"] * (2.0 * unit - 1.0), 0.0, 1.0)
        drawn = [self._box.from_unit(u) for u in unit]
        return ([self._start.copy()] if self._generation == 0 else []) + drawn

    def ask(self) -> list[np.ndarray]:
        return [v.copy() for v in self._pending]

    def tell(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        order = match_told(self._pending, vectors, fitnesses)
        self._best.offer([self._pending[k] for k in order], [float(f) for f in fitnesses])
        self._generation += 1
        self._pending = self._draw()

    def best(self) -> tuple[np.ndarray, float] | None:
        return self._best.get()

    def state(self) -> dict[str, Any]:
        return {
            **self._base_state(),
            "generation": self._generation,
            "pending": [v.tolist() for v in self._pending],
            "best": self._best.state(),
        }

    @classmethod
    def from_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        obj = cls._from_base_state(space, state)
        try:
            generation = int(state["generation"])
            pending = [np.asarray(v, dtype=float) for v in state["pending"]]
            best = BestSoFar.from_state(state["best"])
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ValueError(f"malformed random-search state: {exc!r}") from None
        if (
            generation < 0
            or not pending
            or any(v.shape != (len(space),) or not np.array_equal(space.clip(v), v) for v in pending)
        ):
            raise ValueError(f"random-search state must hold pending gaits of {len(space)} in-bounds entries")
        obj._generation, obj._pending, obj._best = generation, pending, best
        return obj
