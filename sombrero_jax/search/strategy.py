"""The optimisers optimize mode can drive (evolution.strategy) and what they share.

Every strategy is a frozen dataclass over a :class:`.ga.GenomeSpec` with pure-style methods on an
immutable NamedTuple state (evosax / optax style; evaluation stays with the caller)::

    state = s.init(key, warm)                       # nothing evaluated yet
    g0 = s.initial(state)                           # genomes to evaluate first (may be empty)
    state = s.tell(state, g0, J_of(g0))
    genomes, state = s.ask(state, spec, hyper)      # spec: the launch bounds of this generation
    state = s.tell(state, genomes, J_of(genomes))
    state = s.rebase(state, spec, release)          # a continuation step (the band narrowed)
    s.population(state), s.to_arrays(state), s.from_arrays(arrays)

All of them share the evaluator, the ranking (search/ranking.py), the chromosome and its bounds
(:func:`.ga.constrain`) and the continuation schedule (:class:`.ga.Schedule`); ``generational``
says whether the schedule runs on their generations (ga, islands) or on the share of the
evaluation budget spent (cmaes and portfolio, whose generations change size with their restarts
and halving steps).
"""

from __future__ import annotations

STRATEGIES = ("ga", "islands", "cmaes", "portfolio")  # evolution.strategy
RESTARTS = ("none", "ipop", "bipop")  # evolution.cmaes.restarts
CMA_INIT_MEANS = ("centre", "random")  # evolution.cmaes.init_mean

__all__ = ["CMA_INIT_MEANS", "RESTARTS", "STRATEGIES"]
