"""What the operator reads about each strategy and its options, and how ``KEY=VALUE`` options are parsed."""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

SUMMARIES = {
    "ga": "the paper's GA (Xu & Chen 2009): survivors kept, worst replaced by mutants and crossovers",
    "cmaes": "CMA-ES (pycma ask/tell) in the unit box, bounds by pycma's BoundTransform",
    "uh_cmaes": "CMA-ES with uncertainty handling (Hansen et al. 2009): some samples walked twice, the noise "
    "measured from how much that reorders them, the step widened when it does",
    "lra_cmaes": "learning-rate-adapting CMA-ES (Nomura et al. 2023, the cmaes package): slower learning "
    "where the fitness is noisy",
    "bayes": "Bayesian optimisation, a Gaussian process with upper confidence bounds (bayesian-optimization "
    "package, the bayes extra; Lizotte et al. 2007) around the initial gait",
    "kohl_stone": "Kohl & Stone 2004 policy gradient: +eps/0/-eps perturbed policies, normalised step eta",
    "random": "random search, the floor: independent gaits around the initial gait or uniform in the box",
}

BUDGET_STRATEGY = "cmaes"  # what `basestation strategies` and the README advise when trials are scarce
BUDGET_SEARCH = [
    "period_s",
    "stride_m",
    "front_x_m",
    "front_y_m",
    "front_height_m",
    "rear_height_m",
]  # the ERS-7 locus gait's sensitive ones
BUDGET_POPULATION = 8  # with BUDGET_SEARCH: the population that met issue 18's target with vision
BUDGET_ADVICE = (
    f"when trials are scarce use {BUDGET_STRATEGY} searching the sensitive parameters with population "
    f"{BUDGET_POPULATION} (ERS-7 locus gait: --strategy-option population={BUDGET_POPULATION} "
    f"--strategy-option 'search={json.dumps(BUDGET_SEARCH)}'; benchmarks/sensitivity.py lists another's): "
    "within 125 evaluations its kept gait reached 43 cm/s true in 20 of seeds 1-20 with vision (median 54; "
    "population 6: 18 of 20, all twelve searched: 12 of 20, the paper's GA: 10 of 20; "
    "benchmarks/learning_curves.py, README); ga stays the default (the paper's)"
)

_COMMON = {
    "initial_gait": "starting gait as a JSON mapping of every parameter (null: the space's defaults)",
    "max_generations": "stop after this many generations (null: the run's budget decides)",
}

_STDS = (
    "per-parameter factors of sigma0 (pycma's CMA_stds): a JSON mapping of parameters to factors (1 for a "
    "parameter not named), or the path of a JSON file with a stds mapping (benchmarks/sensitivity.py "
    "writes one); null: one step for all"
)

_SEARCH = (
    "the parameters CMA-ES moves, a JSON list (the others stay at the initial gait; null: all); "
    "benchmarks/sensitivity.py lists the sensitive ones"
)

OPTION_DOCS: dict[str, dict[str, str]] = {
    "ga": {
        "population": "N, members of the population (Table 1: 10)",
        "r_os": "elimination ratio: round(r_os * N) children replace the worst each generation (0.5)",
        "r_mut": "probability of mutating each gene of a crossover child (0.05)",
        "a": "mutation amplitude, a fraction of each parameter's range (0.2)",
        "r_c": "probability that a child is a crossover rather than a mutant (0.6)",
        "initial_population": "generation 0's gaits, a JSON list of population mappings (null: the initial "
        "gait and its mutants; evolve --from a GA run gives its last population)",
        "delta_max": "largest extrapolation step of the interpolation crossover, eq. 2",
        "selection": "parents drawn 'uniform'ly or weighted by 'rank'",
        "interpolation": "eq. 2's w and delta drawn per 'gene' (children fill the box between the parents) "
        "or per 'child' (children on the line through them)",
        "mutant_gene_prob": "probability of mutating each gene of a mutant (1: every gene)",
        "avoid_duplicates": "re-mutate a child equal to a current member (true/false)",
        **_COMMON,
    },
    "cmaes": {
        "population": "lambda, samples per generation",
        "sigma0": "initial step size, a fraction of each parameter's range",
        "stds": _STDS,
        "search": _SEARCH,
        **_COMMON,
    },
    "uh_cmaes": {
        "population": "lambda, samples per generation",
        "sigma0": "initial step size, a fraction of each parameter's range",
        "reevaluations": "samples walked a second time each generation (the noise measurement's lambda_reev)",
        "stds": _STDS,
        "search": _SEARCH,
        **_COMMON,
    },
    "lra_cmaes": {
        "population": "lambda, samples per generation",
        "sigma0": "initial step size, a fraction of each parameter's range",
        **_COMMON,
    },
    "bayes": {
        "population": "suggestions per generation (a batch by the constant liar)",
        "kappa": "upper confidence bound's weight of the GP's standard deviation (exploration)",
        "radius": "half-width of the searched box around the initial gait, a fraction of each range",
        **_COMMON,
    },
    "kohl_stone": {
        "population": "t, random perturbed policies per iteration (the paper's 15)",
        "epsilon": "perturbation of each parameter, a fraction of its range",
        "eta": "step size of the normalised adjustment, a fraction of each parameter's range",
        **_COMMON,
    },
    "random": {
        "population": "gaits drawn per generation",
        "sampling": "'uniform' in the whole box, or 'local': within radius of the initial gait",
        "radius": "half-width of the 'local' box, a fraction of each parameter's range",
        **_COMMON,
    },
}


def parse_options(pairs: Iterable[str]) -> dict[str, Any]:
    """``KEY=VALUE`` strings as a dict; a VALUE is read as JSON (``10``, ``0.2``, ``true``, ``null``,
    ``{"period_s": 0.5, ...}``), else taken as a plain string (``selection=rank``). ValueError for a pair
    without '=' or an empty key, or a key given twice."""
    options: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"a strategy option must look like KEY=VALUE, got {pair!r}")
        if key in options:
            raise ValueError(f"strategy option {key!r} is given twice")
        try:
            options[key] = json.loads(text)
        except json.JSONDecodeError:
            options[key] = text
    return options
