"""Validation of strategy options and the unit box the non-GA strategies search in.

Every check raises ValueError naming the option, the value received and what is allowed, so that the CLI can
print it as is (``--strategy-option popsize=0`` -> "population must be an integer >= 2, got 0").
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from protocol import GaitSpace


def integer(name: str, value: object, low: int, high: int | None = None) -> int:
    """An integer in [low, high] (no upper bound when high is None); bools are refused."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    ok = ok and value >= low and (high is None or value <= high)
    if not ok:
        allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be an integer {allowed}, got {value!r}")
    return int(value)


def optional_integer(name: str, value: object, low: int) -> int | None:
    """None, or an integer >= low."""
    if value is None:
        return None
    try:
        return integer(name, value, low)
    except ValueError:
        raise ValueError(f"{name} must be null or an integer >= {low}, got {value!r}") from None


def number(name: str, value: object, low: float, high: float, low_open: bool = False) -> float:
    """A finite real in [low, high], or (low, high] with low_open; bools are refused."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > low if low_open else value >= low) and value <= high
    if not ok:
        interval = f"{'(' if low_open else '['}{low}, {high}]"
        raise ValueError(f"{name} must be a number in {interval}, got {value!r}")
    return float(value)


def choice(name: str, value: object, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}")
    return str(value)


def initial_gait(space: GaitSpace, gait: Mapping[str, float] | None) -> np.ndarray:
    """The starting gait as a vector: the space's defaults, or the given parameters (ValueError if bad)."""
    if gait is not None and not isinstance(gait, Mapping):
        raise ValueError(f"initial_gait must be null or a mapping of parameters, got {gait!r}")
    return space.to_vector(space.defaults if gait is None else gait)


def parameter_names(name: str, space: GaitSpace, names: object) -> list[str] | None:
    """None, or a non-empty list of distinct parameters of the space (returned in the space's order)."""
    if names is None:
        return None
    ok = isinstance(names, list | tuple) and names and all(isinstance(n, str) for n in names)
    if not ok or len(set(names)) != len(names):
        raise ValueError(
            f"{name} must be null or a non-empty list of distinct parameter names, got {names!r}"
        )
    _known(name, space, names)
    return [n for n in space.names if n in names]


def _known(option: str, space: GaitSpace, names) -> None:
    """ValueError naming the first of these names that is no parameter of the space."""
    unknown = sorted(set(map(str, names)) - set(space.names))
    if unknown:
        raise ValueError(
            f"{option} names unknown {space.kind} parameter {unknown[0]!r}; known: {', '.join(space.names)}"
        )


STEP_FACTOR_MAX = 10.0  # the largest per-parameter step factor (of sigma0) accepted


def step_factors(space: GaitSpace, stds: Mapping[str, float] | str | None) -> dict[str, float] | None:
    """Per-parameter factors of the initial step (pycma's ``CMA_stds``): None (one step for all), a mapping
    of parameter names to factors in (0, STEP_FACTOR_MAX] (a parameter not named keeps 1), or the path of
    a JSON file whose "stds" entry is such a mapping (benchmarks/sensitivity.py writes one). Returns every
    parameter's factor in space order, so that a run's options hold the numbers, not the file."""
    if stds is None:
        return None
    if isinstance(stds, str):
        path = Path(stds)
        try:
            stds = json.loads(path.read_text())["stds"]
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(
                f'stds: {path} must be a readable JSON file with a "stds" mapping of parameters to step '
                f"factors (benchmarks/sensitivity.py writes one): {exc!r}"
            ) from None
    if not isinstance(stds, Mapping):
        raise ValueError(
            f"stds must be null, a mapping of parameters to step factors or a file path, got {stds!r}"
        )
    _known("stds", space, stds)
    return {
        name: number(f"stds[{name!r}]", stds.get(name, 1.0), 0.0, STEP_FACTOR_MAX, low_open=True)
        for name in space.names
    }


class UnitBox:
    """Maps a gait space onto [0, 1]^n: u = (x - low) / (high - low); a zero-width parameter maps to 0.

    Strategies that step or sample with one scale for every parameter work here, so that "0.1" means a tenth
    of each parameter's range whatever its unit (a period of 0.75 s and a lift of 0.05 m alike).
    """

    def __init__(self, space: GaitSpace) -> None:
        self.lows, self.highs = space.lows, space.highs
        self.spans = self.highs - self.lows
        self._safe = np.where(self.spans > 0, self.spans, 1.0)

    def to_unit(self, vector: np.ndarray) -> np.ndarray:
        return np.clip((np.asarray(vector, dtype=float) - self.lows) / self._safe, 0.0, 1.0)

    def from_unit(self, unit: np.ndarray) -> np.ndarray:
        """The gait vector of a unit-box point, clipped into the bounds (rounding may leave them by 1 ulp)."""
        return np.clip(self.lows + np.asarray(unit, dtype=float) * self.spans, self.lows, self.highs)
