"""Learning-rate-adapting CMA-ES (LRA-CMA-ES, Nomura, Akimoto & Ono 2023) through the ``cmaes`` package's
ask/tell (``CMA(..., lr_adapt=True)``), in the gait space's unit box.

LRA-CMA-ES adapts the learning rates of the mean and covariance to keep the signal-to-noise ratio of their
updates constant, which is what makes plain CMA-ES stall on noisy (or multimodal) fitness: on noise it
slows down learning instead of taking noise for progress.

- The unit box, the initial gait as generation 0's first candidate, maximising, and checkpoints replayed
  from the seed are those of ``cmaes.UnitBoxES`` (CMAES's). The initial gait takes the place of the first
  sample of generation 0: the package's tell() accepts any point (it is the distribution's mean, a step of
  zero).
- Bounds: the package resamples a point outside [0, 1]^n (up to 100 times, then clips it), so every
  candidate is walked as asked.
- Randomness: the package's own numpy RandomState, seeded once from this strategy's generator.
- stop(): the package's termination criteria, or ``max_generations``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from basestation.strategies.cmaes import UnitBoxES
from protocol import GaitSpace


class LRACMAES(UnitBoxES):
    """The ``cmaes`` package's CMA with learning-rate adaptation, ``population`` samples a generation."""

    name = "lra_cmaes"
    library = "cmaes"

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int = 6,
        sigma0: float = 0.15,
        initial_gait: Mapping[str, float] | None = None,
        max_generations: int | None = None,
    ) -> None:
        from cmaes import CMA

        super().__init__(
            space,
            seed,
            population=population,
            sigma0=sigma0,
            initial_gait=initial_gait,
            max_generations=max_generations,
        )
        self._cma = CMA(
            mean=self._x0.copy(),
            sigma=self._options["sigma0"],
            bounds=np.array([[0.0, 1.0]] * len(self._x0)),
            seed=int(self._rng.integers(2**31)),
            population_size=self._options["population"],
            lr_adapt=True,
        )

    def _sample(self) -> list[np.ndarray]:
        points = [np.asarray(self._cma.ask(), dtype=float) for _ in range(self._options["population"])]
        if self.generation == 0:
            points[0] = self._x0.copy()
        return points

    def _learn(self, fitnesses: list[float]) -> None:
        self._cma.tell([(x, -f) for x, f in zip(self._asked, fitnesses, strict=True)])
        super()._learn(fitnesses)

    def _library_stop(self) -> bool:
        return bool(self._cma.should_stop())

    @staticmethod
    def _library_version() -> str:
        from importlib.metadata import version

        return version("cmaes")
