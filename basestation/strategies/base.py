"""The interface every search strategy speaks: ask/tell over a gait space, with checkpointing.

A strategy proposes parameter vectors (in the space's order, within its bounds) and learns their fitness
(higher is better; for gaits the measured speed in m/s). It knows nothing of Zenoh, agents or the run
directory, prints nothing and owns its random generator, so that the flow control can distribute
evaluations however it likes and a run can be replayed or resumed bit for bit.
"""

from __future__ import annotations

import inspect
import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, Self

import numpy as np

from protocol import GaitSpace


class Strategy(ABC):
    """Base class: holds the space, the seed and the generator; subclasses implement the search.

    Constructor: ``Strategy(space, seed, **options)`` with options as keyword-only arguments with defaults,
    validated at once (ValueError naming the option, what was received and what is allowed).
    """

    name: ClassVar[str]
    keeps_survivors: ClassVar[bool] = False  # survivors() can be non-empty (what re-evaluation needs)

    def __init__(self, space: GaitSpace, seed: int) -> None:
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.space = space
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)

    @classmethod
    def default_options(cls) -> dict[str, Any]:
        """The constructor's options and their defaults (for the CLI and the run's config.json)."""
        params = inspect.signature(cls.__init__).parameters.values()
        return {p.name: p.default for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY}

    @property
    def options(self) -> dict[str, Any]:
        """The validated options of this instance, JSON-serialisable (a subclass keeps them in _options)."""
        return dict(self._options)

    @property
    @abstractmethod
    def generation(self) -> int:
        """Number of completed generations (0 while the first one is being evaluated)."""

    @abstractmethod
    def ask(self) -> list[np.ndarray]:
        """The vectors that need evaluating now; asking again before tell() returns the same ones."""

    @abstractmethod
    def tell(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        """Report the fitness of the vectors returned by ask(); ValueError if they do not match."""

    def stop(self) -> bool:
        """True once the max_generations option is reached (None: no limit; the caller's budget decides)."""
        limit = self.options.get("max_generations")
        return limit is not None and self.generation >= limit

    def must_beat(self) -> float | None:
        """The fitness a candidate now asked for must beat to survive selection; None when there is no such
        threshold (no selection, or nothing evaluated yet). Flow control may pass it to agents so that they
        cut a hopeless trial short, so it must be a bound that no survivor-to-be falls below."""
        return None

    def survivors(self) -> list[tuple[np.ndarray, float]]:
        """The evaluated vectors kept into the generation now asked for, with their fitness (a GA's
        survivors, best first): they compete with its candidates. [] for a strategy that keeps none."""
        return []

    def carry_over(self) -> dict[str, Any]:
        """Options for a new run of this strategy that goes on from where this one is, on a changed field
        (``basestation evolve --from``): {} by default, and the new run starts from this run's best gait."""
        return {}

    @abstractmethod
    def best(self) -> tuple[np.ndarray, float] | None:
        """The best evaluated vector and its fitness, or None before any evaluation."""

    @abstractmethod
    def state(self) -> dict[str, Any]:
        """Everything needed to resume, as a JSON-serialisable dict (see from_state)."""

    @classmethod
    @abstractmethod
    def from_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        """A strategy that continues exactly where state() was taken: same population, same random stream."""

    def _base_state(self) -> dict[str, Any]:
        """The part of state() common to all strategies: name, space, seed, options and generator state."""
        return {
            "strategy": self.name,
            "space": space_signature(self.space),
            "seed": self.seed,
            "options": self.options,
            "rng": self._rng.bit_generator.state,
        }

    @classmethod
    def _from_base_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        """A new instance with the state's seed and options and its generator state restored."""
        if not isinstance(state, Mapping):
            raise ValueError(f"strategy state must be a mapping, got {type(state).__name__}")
        missing = [k for k in ("strategy", "space", "seed", "options", "rng") if k not in state]
        if missing:
            raise ValueError(f"strategy state lacks {', '.join(missing)}")
        if state["strategy"] != cls.name:
            raise ValueError(f"state is for strategy {state['strategy']!r}, not {cls.name!r}")
        if state["space"] != space_signature(space):
            theirs = state["space"] if isinstance(state["space"], Mapping) else {}
            raise ValueError(
                f"state was taken on gait space {theirs.get('kind')!r} with parameters {theirs.get('names')} "
                f"and its bounds, which differs from {space.kind!r} {list(space.names)}"
            )
        obj = cls(space, state["seed"], **state["options"])
        rng_state = state["rng"]
        expected = type(obj._rng.bit_generator).__name__
        if not isinstance(rng_state, Mapping) or rng_state.get("bit_generator") != expected:
            raise ValueError(f"state's random generator must be a {expected} state, got {rng_state!r}")
        obj._rng.bit_generator.state = dict(rng_state)
        return obj


class BestSoFar:
    """The best vector told so far and its fitness: what ``Strategy.best()`` returns, checkpointed as
    ``[vector, fitness]`` or None."""

    def __init__(self) -> None:
        self._best: tuple[np.ndarray, float] | None = None

    def offer(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        """Keep the first of the fittest of these if it beats the best so far."""
        if len(vectors):
            top = int(np.argmax(fitnesses))
            if self._best is None or fitnesses[top] > self._best[1]:
                self._best = (np.array(vectors[top], dtype=float), float(fitnesses[top]))

    def get(self) -> tuple[np.ndarray, float] | None:
        return None if self._best is None else (self._best[0].copy(), self._best[1])

    def state(self) -> list | None:
        return None if self._best is None else [self._best[0].tolist(), self._best[1]]

    @classmethod
    def from_state(cls, saved: Any) -> BestSoFar:
        """From state(); TypeError, ValueError or IndexError if malformed."""
        best = cls()
        if saved is not None:
            best._best = (np.asarray(saved[0], dtype=float), float(saved[1]))
        return best


def space_signature(space: GaitSpace) -> dict[str, Any]:
    """What a state must agree on with the space it is restored into: kind, names and bounds."""
    return {
        "kind": space.kind,
        "names": list(space.names),
        "lows": space.lows.tolist(),
        "highs": space.highs.tolist(),
    }


def match_told(
    pending: Sequence[np.ndarray], vectors: Sequence[np.ndarray], fitnesses: Sequence[float]
) -> list[int]:
    """For each told vector, the index of the pending (asked) vector it equals; ValueError on any mismatch.

    The told vectors may come in any order but must be exactly the asked ones, each once, with one finite
    fitness per vector. Equality is exact: floats survive msgpack and JSON unchanged.
    """
    if len(vectors) != len(pending):
        raise ValueError(f"tell() expects the {len(pending)} vectors returned by ask(), got {len(vectors)}")
    if len(fitnesses) != len(vectors):
        raise ValueError(f"tell() got {len(vectors)} vectors but {len(fitnesses)} fitnesses")
    for k, fitness in enumerate(fitnesses):
        if isinstance(fitness, bool) or not isinstance(fitness, numbers.Real) or not math.isfinite(fitness):
            raise ValueError(f"fitness {k} must be a finite number, got {fitness!r}")
    free = list(range(len(pending)))
    indices = []
    for k, vector in enumerate(vectors):
        vector = np.asarray(vector, dtype=float)
        if vector.shape != pending[0].shape:
            raise ValueError(f"vector {k} has shape {vector.shape}, expected {pending[0].shape}")
        match = next((i for i in free if np.array_equal(pending[i], vector)), None)
        if match is None:
            raise ValueError(f"vector {k} was not asked, or was told twice: {vector.tolist()}")
        free.remove(match)
        indices.append(match)
    return indices
