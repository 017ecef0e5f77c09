"""The genetic algorithm of seed 000 (Xu & Chen 2009): a small steady population that keeps its survivors.

Fig. 4 flow: every member carries an "evaluated" flag and its fitness. ask() returns only the members not
yet evaluated; once all are evaluated (tell), the population is sorted by fitness and the worst
round(r_os * N) members are replaced by children of the survivors. Survivors keep their fitness and are
never evaluated again, so after generation 0 each generation costs round(r_os * N) trials.

Operators, with ``low``/``high`` a parameter's bounds and every result clipped into them:

- mutation (eq. 1): ``g' = g + theta * rand * a * (high - low)``, theta a random sign, rand ~ U[0, 1);
- interpolation crossover (eq. 2): ``child = f*w + m*(1-w) + (f-m)*delta`` with f the fitter and m the less
  fit parent, w ~ U(0, 1) and delta ~ U(0, delta_max), one w and one delta per child (default), so that the
  child lies on the line through the parents, between m and f + (f-m)*delta_max (before clipping).

Where the paper is silent, these choices (each a constructor option). The defaults were chosen by
measurement: ``benchmarks/ga_choices.py`` runs 24 generations for 20 seeds on the simulated quadruped.

- a *mutant* is a gait with each gene mutated by eq. 1 with probability ``mutant_gene_prob`` (default 1:
  every gene). Generation 0 is the initial gait (``initial_gait``, default the space's defaults) plus N-1
  mutants of it, so the first population spreads around the hand-tuned gait, or the N gaits of
  ``initial_population`` (an earlier run's last population: ``carry_over``, ``basestation evolve --from``);
- a child is a crossover of two parents with probability r_c, then each of its genes is mutated with
  probability r_mut; otherwise (probability 1 - r_c) it is a mutant of one survivor. With
  ``mutant_gene_prob=r_mut`` the non-crossover child is instead a lightly mutated copy, the other reading of
  the seed; measured, that reading lets the population of ten collapse early (0.43 m/s reached in 2 of 20
  seeds against 14 of 20);
- w and delta (``interpolation``): "child" (default) draws one pair per child, so children lie on the line
  through the parents; "gene" draws them for each gene, so children fill the box between them. Measured,
  runs reaching 0.43 m/s in 125 evaluations, "gene" against "child": with ground truth
  (`ga_choices.py '{"interpolation": "gene"}' '{}' --seeds ... --course C`) seeds 101-120 course 2 m 15 vs
  12, seeds 121-140 19 vs 9, seeds 101-120 course 1 m 14 vs 11, seeds 1-20 course 2 m 11 vs 13 (59 of 80
  against 45 of 80); but with the robot's vision as the fitness (`evolution_seeds.py --seeds 1..20 --
  --fitness vision [--strategy-option interpolation=gene]`) 8 of 20 against 10 of 20. Mixed evidence, so
  the default stays the reading every earlier figure was measured with;
- delta (``delta_max``, default 1): the seed's text gives delta "between 0 and 1";
- parents (``selection``): "uniform" (default) draws two distinct survivors uniformly; "rank" weights
  survivors by rank (best weight n, worst weight 1); with a single survivor every child is a mutant;
- duplicates (``avoid_duplicates``, default on): a child equal to a current member gets one random gene
  mutated by eq. 1 (up to 10 tries), so no trial is spent re-measuring a known gait;
- ties in fitness keep the older member (stable sort), and the number of children rounds half up.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Self

import numpy as np

from basestation.strategies.base import Strategy, match_told
from protocol import GaitSpace

_DEDUPE_TRIES = 10


@dataclass(frozen=True)
class Member:
    """One gait of the population: vector (read-only, space order), fitness once evaluated, provenance."""

    vector: np.ndarray
    fitness: float | None
    evaluated: bool
    born: int  # generation in which it was created
    origin: str  # "initial", "mutant", "crossover" or "carried" (the initial_population option)

    def to_json(self) -> dict[str, Any]:
        return {
            "vector": self.vector.tolist(),
            "fitness": self.fitness,
            "evaluated": self.evaluated,
            "born": self.born,
            "origin": self.origin,
        }


def _key(vector: np.ndarray) -> bytes:
    """A vector's identity for duplicate checks: equal vectors (np.array_equal, -0.0 == 0.0) share it."""
    return (np.asarray(vector, dtype=float) + 0.0).tobytes()


def _carried(space: GaitSpace, gaits: object, population: int) -> list[Member]:
    """Generation 0 of the initial_population option: ``population`` gaits of the space, none evaluated
    (ValueError naming the option otherwise)."""
    if not isinstance(gaits, Sequence) or isinstance(gaits, str) or len(gaits) != population:
        raise ValueError(
            f"initial_population must be null or a list of population ({population}) gaits, got {gaits!r:.80}"
        )
    members = []
    for k, gait in enumerate(gaits):
        if not isinstance(gait, Mapping):
            raise ValueError(f"initial_population[{k}] must be a mapping of parameters, got {gait!r:.80}")
        members.append(_member(space.to_vector(gait), 0, "carried"))
    return members


def _member(vector: np.ndarray, born: int, origin: str, fitness: float | None = None) -> Member:
    vector = np.array(vector, dtype=float)
    vector.setflags(write=False)
    return Member(vector, fitness, fitness is not None, born, origin)


def mutate(
    vector: np.ndarray,
    lows: np.ndarray,
    highs: np.ndarray,
    a: float,
    rng: np.random.Generator,
    gene_prob: float = 1.0,
) -> np.ndarray:
    """Eq. 1 on each gene with probability gene_prob: a step of at most a * (high - low), clipped."""
    n = len(vector)
    chosen = rng.random(n) < gene_prob
    theta = rng.integers(0, 2, size=n) * 2.0 - 1.0
    step = theta * rng.random(n) * a * (highs - lows)
    return np.clip(vector + np.where(chosen, step, 0.0), lows, highs)


def crossover(
    fitter: np.ndarray,
    other: np.ndarray,
    lows: np.ndarray,
    highs: np.ndarray,
    delta_max: float,
    rng: np.random.Generator,
    per_gene: bool = False,
) -> np.ndarray:
    """Eq. 2: interpolate between the parents and extrapolate by delta towards/beyond the fitter, clipped;
    one (w, delta) for the child, or (per_gene) one for each gene."""
    size = len(fitter) if per_gene else None
    w = rng.random(size)
    delta = rng.uniform(0.0, delta_max, size)
    return np.clip(fitter * w + other * (1.0 - w) + (fitter - other) * delta, lows, highs)


def _fraction(name: str, value: object, low_open: bool, high_open: bool) -> float:
    """A number in the unit interval, open or closed at either end, or ValueError saying which."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (value > 0.0 if low_open else value >= 0.0) and (value < 1.0 if high_open else value <= 1.0)
    if not ok:
        interval = f"{'(' if low_open else '['}0, 1{')' if high_open else ']'}"
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return float(value)


def _choice(name: str, value: object, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}")
    return str(value)


class PaperGA(Strategy):
    """The seed-000 GA; defaults are the paper's Table 1 (N=10, r_os=0.5, r_mut=0.05, a=0.2, r_c=0.6).

    ``population`` is N, ``a`` the mutation amplitude as a fraction of each parameter's range, and
    ``n_children`` = round(r_os * N) the trials per generation after the first.
    """

    name = "ga"
    keeps_survivors = True

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int = 10,
        r_os: float = 0.5,
        r_mut: float = 0.05,
        a: float = 0.2,
        r_c: float = 0.6,
        delta_max: float = 1.0,
        selection: str = "uniform",
        interpolation: str = "child",
        mutant_gene_prob: float = 1.0,
        avoid_duplicates: bool = True,
        initial_gait: Mapping[str, float] | None = None,
        initial_population: Sequence[Mapping[str, float]] | None = None,
        max_generations: int | None = None,
    ) -> None:
        super().__init__(space, seed)
        if isinstance(population, bool) or not isinstance(population, numbers.Integral) or population < 2:
            raise ValueError(f"population must be an integer >= 2, got {population!r}")
        self.n_children = math.floor(_fraction("r_os", r_os, True, True) * population + 0.5)
        if not 1 <= self.n_children <= population - 1:
            raise ValueError(
                f"r_os * population must leave at least one survivor and one child, got r_os={r_os} and "
                f"population={population} ({self.n_children} children)"
            )
        if not isinstance(avoid_duplicates, bool):
            raise ValueError(f"avoid_duplicates must be true or false, got {avoid_duplicates!r}")
        if max_generations is not None and (
            isinstance(max_generations, bool)
            or not isinstance(max_generations, numbers.Integral)
            or max_generations < 1
        ):
            raise ValueError(f"max_generations must be None or an integer >= 1, got {max_generations!r}")
        start = space.to_vector(space.defaults if initial_gait is None else initial_gait)
        self._options: dict[str, Any] = {
            "population": int(population),
            "r_os": float(r_os),
            "r_mut": _fraction("r_mut", r_mut, False, False),
            "a": _fraction("a", a, True, False),
            "r_c": _fraction("r_c", r_c, False, False),
            "delta_max": _fraction("delta_max", delta_max, False, False),
            "selection": _choice("selection", selection, ("uniform", "rank")),
            "interpolation": _choice("interpolation", interpolation, ("child", "gene")),
            "mutant_gene_prob": _fraction("mutant_gene_prob", mutant_gene_prob, False, False),
            "avoid_duplicates": avoid_duplicates,
            "initial_gait": None if initial_gait is None else space.from_vector(start),
            "initial_population": None,
            "max_generations": None if max_generations is None else int(max_generations),
        }
        self._lows, self._highs = space.lows, space.highs
        self._generation = 0
        self._history: list[dict[str, float | int]] = []
        if initial_population is not None:
            self._members = _carried(space, initial_population, population)
            self._options["initial_population"] = [space.from_vector(m.vector) for m in self._members]
            return
        self._members = [_member(start, 0, "initial")]
        seen = {_key(start)}
        for _ in range(population - 1):
            child = self._distinct(self._mutant(start), seen)
            seen.add(_key(child))
            self._members.append(_member(child, 0, "mutant"))

    @property
    def generation(self) -> int:
        return self._generation

    def carry_over(self) -> dict[str, Any]:
        """The population as it stands (survivors best first, then the children) as the next run's
        generation 0: all of it walked again there, on the changed field."""
        return {"initial_population": [self.space.from_vector(m.vector) for m in self._members]}

    @property
    def population(self) -> tuple[Member, ...]:
        """The members (immutable snapshots); after a generation: survivors, best first, then children."""
        return tuple(self._members)

    @property
    def history(self) -> list[dict[str, float | int]]:
        """Per completed generation: generation, best, mean and worst fitness of the full population, and
        evaluations (trials spent on that generation)."""
        return [dict(row) for row in self._history]

    def ask(self) -> list[np.ndarray]:
        return [m.vector.copy() for m in self._members if not m.evaluated]

    def tell(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        """Record the fitness of every asked vector (any order), then breed the next generation."""
        pending = [i for i, m in enumerate(self._members) if not m.evaluated]
        matches = match_told([self._members[i].vector for i in pending], vectors, fitnesses)
        for k, fitness in zip(matches, fitnesses, strict=True):
            i = pending[k]
            self._members[i] = replace(self._members[i], fitness=float(fitness), evaluated=True)
        fits = np.array([m.fitness for m in self._members])
        self._history.append(
            {
                "generation": self._generation,
                "best": float(fits.max()),
                "mean": float(fits.mean()),
                "worst": float(fits.min()),
                "evaluations": len(pending),
            }
        )
        order = sorted(range(len(self._members)), key=lambda i: -fits[i])
        survivors = [self._members[i] for i in order[: len(self._members) - self.n_children]]
        self._generation += 1
        self._members = survivors + self._breed(survivors)

    def must_beat(self) -> float | None:
        """The worst survivor's fitness (None in generation 0): a child no fitter ranks below every survivor
        (ties keep the older member), so it is among the round(r_os * N) replaced."""
        survivors = [m.fitness for m in self._members if m.evaluated]
        return min(survivors) if survivors else None

    def survivors(self) -> list[tuple[np.ndarray, float]]:
        return [(m.vector.copy(), float(m.fitness)) for m in self._members if m.evaluated]

    def best(self) -> tuple[np.ndarray, float] | None:
        evaluated = [m for m in self._members if m.evaluated]
        if not evaluated:
            return None
        top = max(evaluated, key=lambda m: m.fitness)
        return top.vector.copy(), float(top.fitness)

    def _breed(self, survivors: list[Member]) -> list[Member]:
        """The children of one generation (survivors sorted best first)."""
        opts, rng = self._options, self._rng
        vectors = [s.vector for s in survivors]
        seen = {_key(v) for v in vectors}
        per_gene = opts["interpolation"] == "gene"
        children = []
        for _ in range(self.n_children):
            if len(survivors) >= 2 and rng.random() < opts["r_c"]:
                i, j = sorted(self._parents(len(survivors), 2))
                child = crossover(
                    vectors[i], vectors[j], self._lows, self._highs, opts["delta_max"], rng, per_gene
                )
                child = mutate(child, self._lows, self._highs, opts["a"], rng, opts["r_mut"])
                origin = "crossover"
            else:
                child = self._mutant(vectors[self._parents(len(survivors), 1)[0]])
                origin = "mutant"
            child = self._distinct(child, seen)
            seen.add(_key(child))
            children.append(_member(child, self._generation, origin))
        return children

    def _mutant(self, vector: np.ndarray) -> np.ndarray:
        """A mutant of a gait: each gene mutated by eq. 1 with probability mutant_gene_prob."""
        opts = self._options
        return mutate(vector, self._lows, self._highs, opts["a"], self._rng, opts["mutant_gene_prob"])

    def _parents(self, n_survivors: int, k: int) -> list[int]:
        """k distinct survivor indices, uniformly or weighted by rank (index 0 is the best)."""
        weights = None
        if self._options["selection"] == "rank":
            ranks = np.arange(n_survivors, 0, -1, dtype=float)
            weights = ranks / ranks.sum()
        return [int(i) for i in self._rng.choice(n_survivors, size=k, replace=False, p=weights)]

    def _distinct(self, child: np.ndarray, seen: set[bytes]) -> np.ndarray:
        """The child, with one random gene re-mutated while it equals another member (bounded tries);
        seen holds the members' _key()s, so each look-up is O(1) and a population of N builds in O(N)."""
        if not self._options["avoid_duplicates"]:
            return child
        for _ in range(_DEDUPE_TRIES):
            if _key(child) not in seen:
                break
            j = int(self._rng.integers(len(child)))
            child = child.copy()
            child[j] = mutate(
                child[j : j + 1], self._lows[j : j + 1], self._highs[j : j + 1], self._options["a"], self._rng
            )[0]
        return child

    def state(self) -> dict[str, Any]:
        return {
            **self._base_state(),
            "generation": self._generation,
            "members": [m.to_json() for m in self._members],
            "history": self.history,
        }

    @classmethod
    def from_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        obj = cls._from_base_state(space, state)
        try:
            generation, rows, history = int(state["generation"]), state["members"], state["history"]
            members = [
                _member(
                    r["vector"], int(r["born"]), r["origin"], float(r["fitness"]) if r["evaluated"] else None
                )
                for r in rows
            ]
            history = [dict(row) for row in history]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"malformed GA state: {exc!r}") from None
        if (
            len(members) != obj._options["population"]
            or all(m.evaluated for m in members)
            or any(
                m.vector.shape != (len(space),) or not np.array_equal(space.clip(m.vector), m.vector)
                for m in members
            )
        ):
            raise ValueError(
                f"GA state must hold {obj._options['population']} members of {len(space)} in-bounds "
                f"entries, at least one not yet evaluated"
            )
        obj._generation, obj._members, obj._history = generation, members, history
        return obj
