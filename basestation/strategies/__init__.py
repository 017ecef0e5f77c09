"""Search strategies behind one ask/tell interface, chosen by name."""

from collections.abc import Mapping
from typing import Any

from basestation.strategies.base import Strategy
from basestation.strategies.paper_ga import Member, PaperGA
from protocol import GaitSpace

STRATEGIES: dict[str, type[Strategy]] = {PaperGA.name: PaperGA}


def _strategy_class(name: object) -> type[Strategy]:
    try:
        return STRATEGIES[name]  # type: ignore[index]
    except (KeyError, TypeError):
        raise ValueError(f"unknown strategy {name!r}; known: {', '.join(STRATEGIES)}") from None


def make_strategy(name: str, space: GaitSpace, seed: int, **options: Any) -> Strategy:
    """A new strategy by registry name; ValueError for an unknown name or option, or a bad option value."""
    cls = _strategy_class(name)
    known = cls.default_options()
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"unknown option {unknown[0]!r} for strategy {name!r}; known: {', '.join(known)}")
    return cls(space, seed, **options)


def strategy_from_state(space: GaitSpace, state: Mapping[str, Any]) -> Strategy:
    """Resume whichever strategy took the state (its "strategy" entry names it)."""
    if not isinstance(state, Mapping):
        raise ValueError(f"strategy state must be a mapping, got {type(state).__name__}")
    return _strategy_class(state.get("strategy")).from_state(space, state)


__all__ = ["STRATEGIES", "Member", "PaperGA", "Strategy", "make_strategy", "strategy_from_state"]
