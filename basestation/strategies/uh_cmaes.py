"""CMA-ES with uncertainty handling (UH-CMA-ES, Hansen, Niederberger, Guzzella & Koumoutsakos 2009), in
ask/tell: the noise is measured from re-evaluations that go out as ordinary candidates.

pycma's NoiseHandler re-evaluates inside its synchronous ``fmin`` (it calls the objective itself), which a
run whose trials are leased to agents cannot do. Here each generation asks for its ``population`` samples
and, in the same batch, for ``reevaluations`` of them again (drawn at random from this strategy's
generator: the samples are independent, so this is the paper's "first lambda_reev"; each is walked on a
trial seed of its own). On tell:

- the uncertainty measurement is the paper's: the rank change of each re-evaluated sample between the
  ranking with its first and the ranking with its second measurement, against the rank-change limit of its
  theta-percentile, averaged and smoothed over generations (``s``); pycma's ``NoiseHandler.update_measure``
  computes it (the same code fmin runs, with pycma's theta 0.5 and smoothing 0.3);
- treatment: where ``s > 0`` (the noise changes the ranking more than the selection can bear) the step size
  grows by pycma's alpha_sigma = 1 + 2 / (n + 10) (the paper's sigma treatment; its alternative, longer
  trials, would change the trial settings), at most to SIGMA_MAX;
- the fitness told to CMA-ES for a re-evaluated sample is the mean of its two measurements.

Everything else (unit box, BoundTransform, the initial gait first, checkpoints replayed from the seed) is
``cmaes.CMAES``'s; the told rows (population + reevaluations fitnesses each) replay the measurement, the
step and the choices of what to re-walk. A generation costs population + reevaluations trials.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from basestation.strategies import checks
from basestation.strategies.cmaes import CMAES
from protocol import GaitSpace

SIGMA_MAX = 0.5  # of each parameter's range: the noise treatment never widens the search beyond it


class UHCMAES(CMAES):
    """CMA-ES that re-walks ``reevaluations`` of its ``population`` samples each generation, measures how
    much the noise reorders them and widens its step when it does."""

    name = "uh_cmaes"

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int = 8,
        sigma0: float = 0.15,
        reevaluations: int = 2,
        stds: Mapping[str, float] | str | None = None,
        search: Sequence[str] | None = None,
        initial_gait: Mapping[str, float] | None = None,
        max_generations: int | None = None,
    ) -> None:
        import cma

        super().__init__(
            space,
            seed,
            population=population,
            sigma0=sigma0,
            stds=stds,
            search=search,
            initial_gait=initial_gait,
            max_generations=max_generations,
        )
        limit = self._options["population"]
        self._options["reevaluations"] = checks.integer("reevaluations", reevaluations, 1, limit)
        self._noise = cma.NoiseHandler(len(self._moved))  # its measurement and constants; no evaluation
        self._again: list[int] = []  # indices of the samples asked again, in the order asked

    @property
    def noise(self) -> float:
        """The smoothed uncertainty measurement s (> 0: the noise reorders the samples)."""
        return float(self._noise.noiseS)

    def ask(self) -> list[np.ndarray]:
        if self._asked is None:
            super().ask()
            count = self._options["reevaluations"]
            self._again = sorted(int(i) for i in self._rng.choice(len(self._asked), count, replace=False))
            self._pending += [self._pending[i].copy() for i in self._again]
        return [v.copy() for v in self._pending]

    def _learn(self, fitnesses: list[float]) -> None:
        lam = len(self._asked)
        first, second = list(fitnesses[:lam]), fitnesses[lam:]
        fit = [-f for f in first]  # pycma's measurement ranks values to minimise
        again = list(fit)
        for i, f in zip(self._again, second, strict=True):
            again[i] = -f
            first[i] = (first[i] + f) / 2
        self._noise.fit, self._noise.fitre, self._noise.idx = fit, again, np.asarray(self._again)
        self._noise.update_measure()
        super()._learn(first)
        if self._noise.noiseS > 0:
            self._es.sigma = min(self._es.sigma * self._noise.alphasigma, SIGMA_MAX)
