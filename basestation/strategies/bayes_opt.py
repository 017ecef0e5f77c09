"""Bayesian optimisation with a Gaussian process (the ``bayesian-optimization`` package's suggest/register),
the approach Lizotte et al. (2007) used to tune an AIBO's gait in fewer trials than policy gradient.

- The GP models the fitness over a box around the initial gait in the unit box (``radius``: its half-width,
  a fraction of each parameter's range, cut at the bounds); a parameter of zero width stays put.
- Targets: a completed walk's speed (m/s); anything else (cut, fall, error: the outcome bands of
  ``basestation.outcomes``, 25 to 100 below any speed) is told as FLOOR_M_S, standing still, so that one
  fall does not flatten the model of every walk.
- Generation 0: the initial gait and population - 1 points drawn uniformly in the box. Later generations:
  population suggestions of the upper confidence bound (``kappa``) in one batch, by the constant liar: each
  suggestion is registered with the lowest target seen before the next is asked (so a batch spreads out;
  the lies are dropped once the batch is told). The package's GP (Matern 5/2, normalised targets) and
  acquisition optimiser are used as they are.
- Randomness: each generation's optimiser is seeded from this strategy's generator; the checkpoint holds
  the observations, the batch asked for and the generator, so a resumed run asks the same batch.
- Cost: a suggestion fits the GP on every observation and maximises the bound from ACQUISITION_EFFORT's
  random points and local searches (less than the package's defaults, which cost seconds a suggestion).
- The package (and scikit-learn under it) is the ``bayes`` extra: pip install 'gaitevo[bayes]'.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Self

import numpy as np

from basestation.strategies import checks
from basestation.strategies.base import BestSoFar, Strategy, match_told
from protocol import GaitSpace

FLOOR_M_S = 0.0
COMPLETED_LOW = -10.0  # the lowest fitness of a completed walk (basestation.outcomes)
ACQUISITION_EFFORT = {"n_random": 2000, "n_smart": 3}  # the package's 10,000 and 10 cost seconds a suggestion
GP_RESTARTS = 1  # of the GP's kernel fit (the package's 5)


def _ucb(kappa: float):
    """The package's upper confidence bound, its maximisation with ACQUISITION_EFFORT."""
    from bayes_opt import acquisition

    class Bounded(acquisition.UpperConfidenceBound):
        def suggest(self, gp, target_space, n_random=0, n_smart=0, fit_gp=True, random_state=None):
            return super().suggest(
                gp, target_space, **ACQUISITION_EFFORT, fit_gp=fit_gp, random_state=random_state
            )

    return Bounded(kappa=kappa)


def _target(fitness: float) -> float:
    return fitness if fitness >= COMPLETED_LOW else FLOOR_M_S


class BayesOpt(Strategy):
    """GP-UCB over a box around the initial gait, ``population`` suggestions per generation."""

    name = "bayes"

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int = 4,
        kappa: float = 1.0,
        radius: float = 0.3,
        initial_gait: Mapping[str, float] | None = None,
        max_generations: int | None = None,
    ) -> None:
        super().__init__(space, seed)
        start = checks.initial_gait(space, initial_gait)
        self._options: dict[str, Any] = {
            "population": checks.integer("population", population, 1, 100),
            "kappa": checks.number("kappa", kappa, 0.0, 100.0),
            "radius": checks.number("radius", radius, 0.0, 1.0, low_open=True),
            "initial_gait": None if initial_gait is None else space.from_vector(start),
            "max_generations": checks.optional_integer("max_generations", max_generations, 1),
        }
        self._box = checks.UnitBox(space)
        self._start, self._x0 = start, self._box.to_unit(start)
        self._free = np.flatnonzero(self._box.spans > 0)  # the GP's dimensions
        r = self._options["radius"]
        self._low = np.clip(self._x0[self._free] - r, 0.0, 1.0)
        self._high = np.clip(self._x0[self._free] + r, 0.0, 1.0)
        self._seen: list[tuple[np.ndarray, float]] = []  # (free unit coordinates, target)
        self._generation = 0
        self._asked: list[np.ndarray] | None = None  # free unit coordinates
        self._best = BestSoFar()

    @property
    def generation(self) -> int:
        return self._generation

    def _gait(self, z: np.ndarray) -> np.ndarray:
        if np.array_equal(z, self._x0[self._free]):
            return self._start.copy()
        unit = self._x0.copy()
        unit[self._free] = z
        return self._box.from_unit(unit)

    def _batch(self) -> list[np.ndarray]:
        n = self._options["population"]
        if not self._seen:
            draws = self._rng.uniform(self._low, self._high, size=(n - 1, len(self._free)))
            return [self._x0[self._free].copy(), *draws]
        from bayes_opt import BayesianOptimization

        names = [f"x{i:02d}" for i in range(len(self._free))]
        optimiser = BayesianOptimization(
            f=None,
            pbounds={k: (lo, hi) for k, lo, hi in zip(names, self._low, self._high, strict=True)},
            acquisition_function=_ucb(self._options["kappa"]),
            random_state=int(self._rng.integers(2**31)),
            verbose=0,
            allow_duplicate_points=True,
        )
        optimiser.set_gp_params(n_restarts_optimizer=GP_RESTARTS)
        for z, target in self._seen:
            optimiser.register(params=z, target=target)
        lie = min(target for _, target in self._seen)
        batch = []
        with warnings.catch_warnings():  # the GP's convergence notes must not reach the console
            warnings.simplefilter("ignore")
            logging.getLogger("bayes_opt").setLevel(logging.ERROR)
            for _ in range(n):
                suggestion = optimiser.suggest()
                z = np.clip(np.array([suggestion[k] for k in names], dtype=float), self._low, self._high)
                batch.append(z)
                optimiser.register(params=z, target=lie)
        return batch

    def ask(self) -> list[np.ndarray]:
        if self._asked is None:
            self._asked = self._batch()
        return [self._gait(z) for z in self._asked]

    def tell(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        pending = self.ask()
        ordered = [0.0] * len(pending)
        for k, fitness in zip(match_told(pending, vectors, fitnesses), fitnesses, strict=True):
            ordered[k] = float(fitness)
        self._seen += [(z, _target(f)) for z, f in zip(self._asked, ordered, strict=True)]
        self._best.offer(pending, ordered)
        self._asked = None
        self._generation += 1

    def best(self) -> tuple[np.ndarray, float] | None:
        return self._best.get()

    def state(self) -> dict[str, Any]:
        return {
            **self._base_state(),
            "generation": self._generation,
            "seen": [[z.tolist(), target] for z, target in self._seen],
            "asked": None if self._asked is None else [z.tolist() for z in self._asked],
            "best": self._best.state(),
        }

    @classmethod
    def from_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        obj = cls._from_base_state(space, state)
        try:
            obj._generation = checks.integer("generation", state["generation"], 0)
            obj._seen = [(np.asarray(z, dtype=float), float(t)) for z, t in state["seen"]]
            asked = state["asked"]
            obj._asked = None if asked is None else [np.asarray(z, dtype=float) for z in asked]
            obj._best = BestSoFar.from_state(state["best"])
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ValueError(f"malformed bayes state: {exc!r}") from None
        width = len(obj._free)
        if any(z.shape != (width,) for z, _ in obj._seen) or (
            obj._asked is not None and any(z.shape != (width,) for z in obj._asked)
        ):
            raise ValueError(f"bayes state: points must have the space's {width} free coordinates")
        return obj
