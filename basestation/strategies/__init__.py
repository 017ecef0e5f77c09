"""Search strategies behind one ask/tell interface, chosen by name; re-evaluation wraps one with survivors."""

from collections.abc import Mapping
from typing import Any

from basestation.strategies.base import Strategy
from basestation.strategies.bayes_opt import BayesOpt
from basestation.strategies.catalogue import BUDGET_ADVICE, OPTION_DOCS, SUMMARIES, parse_options
from basestation.strategies.cmaes import CMAES
from basestation.strategies.kohl_stone import KohlStone
from basestation.strategies.lra_cmaes import LRACMAES
from basestation.strategies.paper_ga import Member, PaperGA
from basestation.strategies.random_search import RandomSearch
from basestation.strategies.reevaluation import Reevaluated
from basestation.strategies.uh_cmaes import UHCMAES
from protocol import GaitSpace

STRATEGIES: dict[str, type[Strategy]] = {
    cls.name: cls for cls in (PaperGA, CMAES, UHCMAES, LRACMAES, BayesOpt, KohlStone, RandomSearch)
}


def _strategy_class(name: object) -> type[Strategy]:
    try:
        return STRATEGIES[name]  # type: ignore[index]
    except (KeyError, TypeError):
        raise ValueError(f"unknown strategy {name!r}; known: {', '.join(STRATEGIES)}") from None


def check_strategy(name: str, options: Mapping[str, Any], reevaluate: int = 0) -> type[Strategy]:
    """The strategy class of a name, if it has these options and can be re-evaluated when asked to
    (the checks that need no gait space); ValueError otherwise."""
    cls = _strategy_class(name)
    known = cls.default_options()
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"unknown option {unknown[0]!r} for strategy {name!r}; known: {', '.join(known)}")
    if reevaluate and not cls.keeps_survivors:
        raise ValueError(Reevaluated.refusal(name))
    return cls


def make_strategy(name: str, space: GaitSpace, seed: int, *, reevaluate: int = 0, **options: Any) -> Strategy:
    """A new strategy by registry name, wrapped in Reevaluated when reevaluate > 0; ValueError for an
    unknown name or option, or a bad option value."""
    cls = check_strategy(name, options, reevaluate)
    strategy = cls(space, seed, **options)
    return Reevaluated(strategy, reevaluate) if reevaluate else strategy


def strategy_from_state(space: GaitSpace, state: Mapping[str, Any]) -> Strategy:
    """Resume whichever strategy took the state (its "strategy" entry names it)."""
    if not isinstance(state, Mapping):
        raise ValueError(f"strategy state must be a mapping, got {type(state).__name__}")
    if state.get("strategy") == Reevaluated.name:
        return Reevaluated.from_state(space, state)
    return _strategy_class(state.get("strategy")).from_state(space, state)


__all__ = [
    "BUDGET_ADVICE",
    "CMAES",
    "LRACMAES",
    "OPTION_DOCS",
    "STRATEGIES",
    "SUMMARIES",
    "UHCMAES",
    "BayesOpt",
    "KohlStone",
    "Member",
    "PaperGA",
    "RandomSearch",
    "Reevaluated",
    "Strategy",
    "check_strategy",
    "make_strategy",
    "parse_options",
    "strategy_from_state",
]
