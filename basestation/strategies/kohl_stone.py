"""The policy-gradient walk learning of Kohl & Stone (ICRA 2004), as docs/facts.md ("Peers") describes it.

One iteration (a generation): from the current policy pi, draw ``population`` (the paper's t) random
policies, each parameter of each perturbed by +epsilon, 0 or -epsilon (uniformly); walk them all. For
each parameter j, average the fitness of the policies in the +epsilon, 0 and -epsilon groups; the
adjustment A_j is 0 if Avg(0) is better than both others, else Avg(+epsilon) - Avg(-epsilon). A is
normalised to unit length and pi moves by ``eta`` along it.

Here pi lives in the space's unit box (``checks.UnitBox``), so ``epsilon`` and ``eta`` are fractions of
each parameter's range; perturbed policies and pi are clipped into the box. Choices the paper leaves open:

- a parameter whose +epsilon or -epsilon group is empty this iteration gets A_j = 0 (no estimate);
- if every A_j is 0 (Avg(0) best everywhere), pi stays where it is;
- generation 0 also walks pi itself (the initial gait, ``initial_gait``) as its first candidate, so the
  run measures its starting point; that walk is not used in the gradient estimate;
- fitness is what the evolution tells (falls and cut walks rank below walks, ``basestation.outcomes``), so
  a group with a fall in it averages low and pi steers away from it.

Defaults: t = 15 is the paper's; its epsilons and eta were in the ERS-210's own units and do not carry
over, so epsilon and eta here were chosen by measurement (``benchmarks/learning_curves.py``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Self

import numpy as np

from basestation.strategies import checks
from basestation.strategies.base import BestSoFar, Strategy, match_told
from protocol import GaitSpace


def adjustment(signs: np.ndarray, fitnesses: np.ndarray) -> np.ndarray:
    """The paper's A per parameter from the (t, n) perturbation signs and the t fitnesses (unnormalised)."""
    out = np.zeros(signs.shape[1])
    for j in range(signs.shape[1]):
        plus, zero, minus = (fitnesses[signs[:, j] == s] for s in (1, 0, -1))
        if len(plus) == 0 or len(minus) == 0:
            continue
        avg_plus, avg_minus = plus.mean(), minus.mean()
        if len(zero) and zero.mean() > max(avg_plus, avg_minus):
            continue
        out[j] = avg_plus - avg_minus
    return out


class KohlStone(Strategy):
    """Kohl-Stone policy gradient: ``population`` (t) perturbed policies per iteration, step ``eta``."""

    name = "kohl_stone"

    def __init__(
        self,
        space: GaitSpace,
        seed: int,
        *,
        population: int = 15,
        epsilon: float = 0.05,
        eta: float = 0.1,
        initial_gait: Mapping[str, float] | None = None,
        max_generations: int | None = None,
    ) -> None:
        super().__init__(space, seed)
        start = checks.initial_gait(space, initial_gait)
        self._options: dict[str, Any] = {
            "population": checks.integer("population", population, 2, 1000),
            "epsilon": checks.number("epsilon", epsilon, 0.0, 1.0, low_open=True),
            "eta": checks.number("eta", eta, 0.0, 1.0, low_open=True),
            "initial_gait": None if initial_gait is None else space.from_vector(start),
            "max_generations": checks.optional_integer("max_generations", max_generations, 1),
        }
        self._box = checks.UnitBox(space)
        self._start, self._policy = start, self._box.to_unit(start)
        self._generation = 0
        self._best = BestSoFar()
        self._signs = self._draw()

    @property
    def generation(self) -> int:
        return self._generation

    @property
    def policy(self) -> np.ndarray:
        """The current policy pi as a gait vector."""
        return self._box.from_unit(self._policy)

    def _draw(self) -> np.ndarray:
        """This iteration's perturbation signs, (t, n) in {-1, 0, 1}."""
        return self._rng.integers(-1, 2, size=(self._options["population"], len(self.space)))

    def ask(self) -> list[np.ndarray]:
        eps = self._options["epsilon"]
        vectors = [self._box.from_unit(np.clip(self._policy + eps * s, 0.0, 1.0)) for s in self._signs]
        return ([self._start.copy()] if self._generation == 0 else []) + vectors

    def tell(self, vectors: Sequence[np.ndarray], fitnesses: Sequence[float]) -> None:
        pending = self.ask()
        ordered = np.zeros(len(pending))
        for k, fitness in zip(match_told(pending, vectors, fitnesses), fitnesses, strict=True):
            ordered[k] = float(fitness)
        self._best.offer(pending, ordered)
        scores = ordered[1:] if self._generation == 0 else ordered
        step = adjustment(self._signs, scores)
        norm = float(np.linalg.norm(step))
        if norm > 0:
            self._policy = np.clip(self._policy + self._options["eta"] * step / norm, 0.0, 1.0)
        self._generation += 1
        self._signs = self._draw()

    def best(self) -> tuple[np.ndarray, float] | None:
        return self._best.get()

    def state(self) -> dict[str, Any]:
        return {
            **self._base_state(),
            "generation": self._generation,
            "policy": self._policy.tolist(),
            "signs": self._signs.tolist(),
            "best": self._best.state(),
        }

    @classmethod
    def from_state(cls, space: GaitSpace, state: Mapping[str, Any]) -> Self:
        obj = cls._from_base_state(space, state)
        try:
            generation = int(state["generation"])
            policy = np.asarray(state["policy"], dtype=float)
            signs = np.asarray(state["signs"], dtype=int)
            best = BestSoFar.from_state(state["best"])
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ValueError(f"malformed Kohl-Stone state: {exc!r}") from None
        shape = (obj._options["population"], len(space))
        if (
            generation < 0
            or policy.shape != (len(space),)
            or not np.all((policy >= 0) & (policy <= 1))
            or signs.shape != shape
            or not np.all(np.isin(signs, (-1, 0, 1)))
        ):
            raise ValueError(
                f"Kohl-Stone state must hold a policy of {len(space)} entries in [0, 1] and {shape[0]} x "
                f"{shape[1]} perturbation signs in {{-1, 0, 1}}"
            )
        obj._generation, obj._policy, obj._signs, obj._best = generation, policy, signs, best
        return obj
