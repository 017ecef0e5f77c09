"""CMA-ES through pycma's ask/tell, searching the gait space's unit box.

Bounds: pycma works on the unit box [0, 1]^n (``checks.UnitBox``), so that one step size ``sigma0`` (a
fraction of every parameter's range) suits parameters of any unit, with pycma's own ``bounds=[0, 1]``
option and its default ``BoundTransform`` handler. BoundTransform maps pycma's unbounded internal samples
smoothly into the box (the identity away from the edges, a quadratic fold near them), so every candidate
it asks for is feasible and is walked as asked: no trial is spent on a gait that must be clipped or
penalised (BoundPenalty would evaluate a repaired point and fold a penalty into its fitness, and on a
robot every trial counts), and tell() gets exactly the fitness of what was walked.

- fitness is maximised: pycma minimises, so it is told minus the fitness (it uses ranks only, so the
  outcome bands of ``basestation.outcomes`` need no rescaling);
- generation 0's first candidate is the initial gait (``initial_gait``, default the space's defaults),
  injected with ``inject(force=True)`` in place of one sample, so the run measures its starting point;
- randomness: pycma's ``randn`` option draws from this strategy's generator, and ``seed`` is NaN so
  pycma leaves numpy's global state alone;
- checkpoints hold the fitnesses told so far, and from_state replays them into a fresh pycma from the
  seed (a few ms per generation): the state is plain JSON rather than a pickle, and the replay is checked
  against the stored candidates and generator state, so a pycma or numpy that would continue differently
  is a clear error, not a silently different run;
- defaults (population 6, sigma0 0.15) were chosen by measurement (``benchmarks/learning_curves.py`` on
  seeds 11-30, not the reported 1-5): median evaluations to 0.43 m/s 62 with sigma0 0.15 against 74 with
  0.1 and 82 with population 8 (20 seeds each), 80 with sigma0 0.125 (seeds 21-30) and 108 with 0.2
  (seeds 11-20); smaller steps than pycma's usual 0.2-0.3 of the range keep the trot from falling, and a small
  population updates more often on a budget of a few hundred trials;
- ``search`` (cmaes, uh_cmaes): pycma searches only the named parameters, the others held at the initial
  gait: on the ERS-7's locus gait the six that benchmarks/sensitivity.py finds sensitive reached 43 cm/s
  true in a median 49 evaluations against 72 with all twelve (ground truth, held-out seeds 21-40; README);
  ``stds`` (per-parameter step factors from the same file) did not help;
- stop(): pycma's own termination criteria, or ``max_generations``;
- pycma is imported when a CMAES is made: importing it pulls in scipy.stats and matplotlib (about a second),
  which every other strategy and every ``basestation`` command would otherwise pay at start-up.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any, Self

import numpy as np

from basestation.strategies import checks
from basestation.strategies.base import BestSoFar, Strategy, match_told
from protocol import GaitSpace

CARRIED_SIGMA_MIN = 0.05  # the least step size a run started --from a CMA-ES run carries over (of each range)


def _pycma_version() -> str:
    import cma

    return cma.__version__


class UnitBoxES(Strategy):
    """What the CMA-ES of either library shares: ``population`` samples a generation in the unit box, the
    initial gait first, fitness maximised, and checkpoints that replay the told fitnesses from the seed.

    A subclass makes its library's optimiser in __init__ and implements _sample (the unit-box points of a
    generation), _learn (the library's update; then super()._learn for the best so far), _library_stop
    and _library_version.
    """

    library: str  # the state's key for the library's version

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int,
        sigma0: float,
        initial_gait: Mapping[str, float] | None,
        max_generations: int | None,
    ) -> None:
        super().__init__(space, seed)
        start = checks.initial_gait(space, initial_gait)
        self._options: dict[str, Any] = {
            "population": checks.integer("population", population, 2, 1000),
            "sigma0": checks.number("sigma0", sigma0, 0.0, 1.0, low_open=True),
            "initial_gait": None if initial_gait is None else space.from_vector(start),
            "max_generations": checks.optional_integer("max_generations", max_generations, 1),
        }
        self._box = checks.UnitBox(space)
        self._start, self._x0 = start, self._box.to_unit(start)
        self._told: list[list[float]] = []
        self._asked: list[np.ndarray] | None = None  # the library's unit-box points
        self._pending: list[np.ndarray] = []  # the same as gait vectors
        self._best = BestSoFar()

    @property
    def generation(self) -> int:
        return len(self._told)

    def _sample(self) -> list[np.ndarray]:
        """The library's unit-box points of the generation now asked for (generation 0: x0 first)."""
        raise NotImplementedError

    def _library_stop(self) -> bool:
        raise NotImplementedError

    @staticmethod
    def _library_version() -> str:
        raise NotImplementedError

    def ask(self) -> list[np.ndarray]:
        if self._asked is None:
            self._asked = self._sample()
            self._pending = [self._gait(x) for x in self._asked]
        return [v.copy() for v in self._pending]

    def _gait(self, x: np.ndarray) -> np.ndarray:
        """The gait vector of a unit-box point; the initial gait exactly (the round trip may cost an ulp)."""
        return self._start.copy() if np.array_equal(x, self._x0) else self._box.from_unit(x)

    def tell(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        self.ask()
        ordered = [0.0] * len(self._pending)
        for k, fitness in zip(match_told(self._pending, vectors, fitnesses), fitnesses, strict=True):
            ordered[k] = float(fitness)
        self._tell_ordered(ordered)

    def _tell_ordered(self, fitnesses: list[float]) -> None:
        """Tell the fitnesses of the asked candidates in ask order (the checkpoint's row)."""
        self._learn(fitnesses)
        self._told.append(fitnesses)
        self._asked, self._pending = None, []

    def _learn(self, fitnesses: list[float]) -> None:
        """The update from one fitness per asked point, in ask order (a subclass's library first): here,
        the best so far."""
        self._best.offer(self._pending[: len(fitnesses)], fitnesses)

    def stop(self) -> bool:
        return super().stop() or self._library_stop()

    def best(self) -> tuple[np.ndarray, float] | None:
        return self._best.get()

    def state(self) -> dict[str, Any]:
        return {
            **self._base_state(),
            self.library: self._library_version(),
            "told": [list(row) for row in self._told],
            "pending": None if self._asked is None else [v.tolist() for v in self._pending],
        }

    @classmethod
    def from_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        obj = cls._from_base_state(space, state)
        try:
            told = [[float(f) for f in row] for row in state["told"]]
            pending = state["pending"]
            pending = None if pending is None else [np.asarray(v, dtype=float) for v in pending]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"malformed {cls.name} state: {exc!r}") from None
        obj = cls(space, obj.seed, **obj.options)  # replay from the seed
        for row in told:
            if len(obj.ask()) != len(row):
                raise ValueError(
                    f"{cls.name} state: a generation of {len(row)} fitnesses, not the population"
                )
            obj._tell_ordered(row)
        replayed = obj.ask() if pending is not None else None
        same = (replayed is None) == (pending is None) and (
            pending is None or (len(replayed) == len(pending) and all(map(np.array_equal, replayed, pending)))
        )
        if not same or obj._rng.bit_generator.state != state["rng"]:
            raise ValueError(
                f"the {cls.name} state ({cls.library} {state.get(cls.library)}) does not replay to the same "
                f"candidates with {cls.library} {cls._library_version()}: resume it where it was started"
            )
        return obj


class CMAES(UnitBoxES):
    """pycma's CMA-ES (active, weighted recombination) with ``population`` samples per generation; with
    ``search``, pycma moves only the named parameters (its dimension is theirs, and so are its learning
    rates) and the others stay at the initial gait's values (to the unit box's rounding); with ``stds``,
    parameter i's initial step is sigma0 times its factor (pycma's ``CMA_stds``)."""

    name = "cmaes"
    library = "pycma"

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int = 6,
        sigma0: float = 0.15,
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
            initial_gait=initial_gait,
            max_generations=max_generations,
        )
        self._options["stds"] = factors = checks.step_factors(space, stds)
        self._options["search"] = searched = checks.parameter_names("search", space, search)
        names = list(space.names)
        self._moved = np.array([names.index(n) for n in (names if searched is None else searched)])
        self._reduced: list[np.ndarray] = []  # pycma's points of the generation asked (the moved parameters)
        self._es = cma.CMAEvolutionStrategy(
            self._x0[self._moved].tolist(),
            self._options["sigma0"],
            {
                "bounds": [0.0, 1.0],
                "BoundaryHandler": cma.BoundTransform,
                "popsize": self._options["population"],
                "CMA_stds": None if factors is None else [list(factors.values())[i] for i in self._moved],
                "randn": lambda lam, n: self._rng.standard_normal((lam, n)),
                "seed": np.nan,
                "verbose": -9,
                "verb_log": 0,
                "verb_disp": 0,
            },
        )
        self._es.inject([self._x0[self._moved]], force=True)

    @property
    def sigma(self) -> float:
        """pycma's current overall step size, in units of the parameters' ranges."""
        return float(self._es.sigma)

    def carry_over(self) -> dict[str, Any]:
        """The search distribution's mean as the initial gait and its step size as sigma0, at least
        CARRIED_SIGMA_MIN so that a converged search can still move on a changed field (the covariance is
        not carried: a run's state is its told fitnesses replayed from its own seed)."""
        mean = self._gait(self._full(np.clip(np.asarray(self._es.result.xfavorite, dtype=float), 0.0, 1.0)))
        return {
            "initial_gait": self.space.from_vector(mean),
            "sigma0": min(1.0, max(self.sigma, CARRIED_SIGMA_MIN)),
        }

    def _full(self, moved: np.ndarray) -> np.ndarray:
        """The unit-box point of pycma's point: its moved parameters, the initial gait's others."""
        point = self._x0.copy()
        point[self._moved] = moved
        return point

    def _sample(self) -> list[np.ndarray]:
        with warnings.catch_warnings():  # pycma's notes (flat fitness, ...) must not reach the console
            warnings.simplefilter("ignore")
            self._reduced = [np.asarray(x, dtype=float) for x in self._es.ask()]
        return [self._full(x) for x in self._reduced]

    def _learn(self, fitnesses: list[float]) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._es.tell(self._reduced, [-f for f in fitnesses])
        super()._learn(fitnesses)

    def _library_stop(self) -> bool:
        return bool(self._es.stop())

    @staticmethod
    def _library_version() -> str:
        return _pycma_version()
