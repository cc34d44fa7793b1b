"""CMA-ES with IPOP / BIPOP restarts (evosax) on the chromosome, as init / ask / tell.

evosax's ``CMA_ES`` (or ``Sep_CMA_ES``) and its ``IPOPRestart`` / ``BIPOPRestart``
controllers do the search; this module adapts the chromosome to them:

- coordinates: CMA-ES samples x in normalised coordinates, gene = centre + scale * x, where
  (centre, scale) are the middle and half-width of the GA's initialisation box
  (``GenomeSpec.init_bounds``; a fixed launch gene: its value and its continuation half-band),
  so that one step size suits every gene and x = 0 is the middle of the box;
- bounds: evosax has none. A sample is repaired with the GA's :func:`.ga.constrain` (C3 >= 0,
  mu_pp in (0, 1 - mu_s), angle wrapped, fixed genes at their value or in their continuation
  band), the repaired genome is what is evaluated and reported, and the sample is ranked at
  ``J - penalty_weight * |x - x_repaired|^2`` so that the distribution is pulled back inside;
- direction and ties: evosax minimises and gives tied values one weight (a rank shared by
  every J = 0 failure). It is told distinct ranks (0 = best) of the penalised value, ties
  broken by sample order (the samples are i.i.d.), so every sample has its own weight;
- restarts: after tell, evosax's restart controller decides with its CMA criteria (tol_x,
  condition number, no effect of a step), OR'ed with a stall test of ours (the best J of the
  current restart improved by less than ``stall_tol`` in ``stall_generations`` generations);
  IPOP doubles the population at each restart, BIPOP interleaves small, randomised-step
  regimes, both as evosax implements them.

The state is a NamedTuple of arrays and evosax pytrees: ``to_arrays`` / ``from_arrays`` give a
checkpoint (restored bitwise). Every random draw of generation g comes from
``fold_in(key, g)``, so a resumed run draws what an uninterrupted one draws.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache, partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from evosax.algorithms import CMA_ES, Sep_CMA_ES
from evosax.core.restart import (
    BIPOPRestart,
    BIPOPRestartParams,
    IPOPRestart,
    IPOPRestartParams,
    cma_cond,
)
from jaxtyping import Array, Float

from .ga import IC_RELEASE_HI, IC_RELEASE_LO, GenomeSpec, Hyper, constrain
from .strategy import RESTARTS

ASK_STREAM, TELL_STREAM, RESTART_STREAM, MEAN_STREAM = 0, 1, 2, 3
CHECK_EVERY = 10  # generations between evaluations of evosax's restart criteria


@lru_cache(maxsize=64)
def evosax_cma(popsize: int, dims: int, separable: bool):
    """The evosax strategy for a population size (its jitted ask / tell compile once per size)."""
    cls = Sep_CMA_ES if separable else CMA_ES
    return cls(population_size=int(popsize), solution=jnp.zeros(dims))


class CMAState(NamedTuple):
    """Everything a generation needs (a checkpoint is this state as arrays)."""

    es: Any  # evosax CMA-ES state (mean, std, C, paths, ...)
    es_params: Any  # evosax CMA-ES params of the current population size (weights, rates)
    restart: Any  # evosax IPOP / BIPOP restart state (population size, counters, budgets)
    key: jax.Array  # base key; generation g draws from fold_in(key, g)
    generation: jax.Array  # generations told so far (all restarts)
    best_genome: Float[Array, " L"]
    best_fitness: Float[Array, ""]  # -inf before the first tell
    restart_best: Float[Array, ""]  # best J of the current restart
    stall: jax.Array  # generations since restart_best last improved by stall_tol
    last_x: Float[Array, "M D"]  # the last generation's samples (normalised), for tell


@dataclass(frozen=True)
class CMAES:
    """CMA-ES settings (evolution.cmaes.*); the chromosome comes from ``spec``."""

    spec: GenomeSpec
    popsize: int = 128  # initial lambda
    sigma0: float = 0.5  # initial step size, normalised coordinates
    restarts: str = "ipop"  # none | ipop | bipop
    separable: bool = False  # Sep-CMA-ES (diagonal covariance)
    max_popsize: int = 4096  # IPOP / BIPOP stop growing here
    stall_generations: int = 300
    stall_tol: float = 1e-4  # J units (1e-4 = 0.1 kg of payload)
    penalty_weight: float = 1e-2  # J per squared normalised distance to the repaired genome
    min_generations: int = 50  # no restart before this many generations of a restart
    init_mean: str = "centre"  # centre | random: the mean of the start and of every restart

    generational = False  # the schedule runs on evaluations, not generations

    def describe(self) -> str:
        """The settings, for the start line of a run."""
        restarts = "no restarts" if self.restarts == "none" else f"{self.restarts.upper()} restarts"
        return f"lambda {self.popsize} ({restarts})"

    @property
    def dims(self) -> int:
        return self.spec.length

    @cached_property
    def frame(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre, scale) of the normalised coordinates, per gene."""
        lo, hi = (np.asarray(b, dtype=np.float64) for b in self.spec.init_bounds)
        centre, scale = (lo + hi) / 2.0, (hi - lo) / 2.0
        for i, fixed in enumerate(self.spec.fixed):
            if fixed:
                centre[i] = self.spec.fixed_value[i]
                scale[i] = (IC_RELEASE_HI[i] - IC_RELEASE_LO[i]) / 2.0 or 1.0
        return centre, np.where(scale > 0.0, scale, 1.0)

    def _new_controller(self):
        """A new evosax restart controller of these settings (cached per strategy below)."""
        factory = lambda n: evosax_cma(  # noqa: E731
            min(int(n), self.max_popsize), self.dims, self.separable
        )
        if self.restarts == "bipop":
            return BIPOPRestart(
                factory,
                self.popsize,
                stop_criteria=(cma_cond,),
                restart_params=BIPOPRestartParams(min_num_gens=self.min_generations),
            )
        return IPOPRestart(
            factory,
            self.popsize,
            stop_criteria=(cma_cond,),
            restart_params=IPOPRestartParams(
                min_num_gens=self.min_generations,
                population_size_multiplier=2 if self.restarts == "ipop" else 1,
            ),
        )

    def params_of(self, es) -> Any:
        """evosax params of ``es`` with this strategy's initial step size sigma0."""
        return es.default_params.replace(std_init=jnp.asarray(self.sigma0, dtype=jnp.float64))

    # --- genes <-> normalised coordinates --------------------------------------------------

    def decode(
        self, x: jax.Array, release: float = 0.0, spec: GenomeSpec | None = None
    ) -> jax.Array:
        """Repaired genomes (M, L) of samples x (M, L) (normalised), in the bounds of ``spec``
        (default: this strategy's; a launch hold fixes more genes) at continuation band
        ``release``."""
        centre, scale = (jnp.asarray(a) for a in self.frame)
        return _decode(spec or self.spec, centre, scale, x, release)

    def encode(self, genomes: jax.Array) -> jax.Array:
        centre, scale = (jnp.asarray(a) for a in self.frame)
        return (jnp.asarray(genomes) - centre) / scale

    def encode_np(self, genomes: np.ndarray) -> np.ndarray:
        """:meth:`encode` in numpy, for the host-side ranking of every tell, without its ~0.2 ms
        of eager dispatch per call. XLA on CPU divides by an array as a multiplication by its
        reciprocal, so this does too: the same bits (``tests/test_strategies.py``)."""
        centre, scale = self.frame
        return (np.asarray(genomes, dtype=np.float64) - centre) * (1.0 / scale)

    def ranks(self, x: np.ndarray, genomes, fit: np.ndarray) -> np.ndarray:
        """Distinct ranks (0 = best, what evosax minimises) of samples x (M, L) whose repaired
        genomes scored ``fit`` (M,): ``fit - penalty_weight * |x - x_repaired|^2``, ties broken
        by sample order (the samples are i.i.d.)."""
        penalty = np.sum((x - self.encode_np(genomes)) ** 2, axis=-1)
        value = fit - self.penalty_weight * penalty
        order = np.lexsort((np.arange(fit.size), -value))
        rank = np.empty(fit.size)
        rank[order] = np.arange(fit.size)
        return rank

    def _start_mean(self, key: jax.Array, g: int | jax.Array) -> jax.Array:
        """The mean a (re)start at generation g begins from: the middle of the box (x = 0), or
        (init_mean = random) a point drawn uniformly in the box (|x| <= 1), so that restarts and
        seeds do not all begin at the same point."""
        if self.init_mean == "centre":
            return jnp.zeros(self.dims)
        k = jax.random.fold_in(jax.random.fold_in(key, MEAN_STREAM), g)
        return jax.random.uniform(k, (self.dims,), minval=-1.0, maxval=1.0)

    # --- init / ask / tell -----------------------------------------------------------------

    def initial(self, state: CMAState) -> jax.Array:
        """Nothing to evaluate before the first generation (nor after a continuation step)."""
        return jnp.zeros((0, self.dims))

    def popsize_of(self, state: CMAState) -> int:
        return int(state.restart.active_population_size)

    def init(
        self,
        key: jax.Array,
        warm: jax.Array | None = None,
        release: float = 0.0,
        spec: GenomeSpec | None = None,
    ) -> CMAState:
        """Nothing evaluated yet: the mean at the middle of the box (or at ``warm``, with a tenth
        of sigma0)."""
        es = evosax_cma(self.popsize, self.dims, self.separable)
        params = self.params_of(es)
        key = jnp.asarray(key, dtype=jnp.uint32).reshape(2)
        mean = self._start_mean(key, 0)
        if warm is not None:
            mean = self.encode(warm)
            params = params.replace(std_init=jnp.asarray(self.sigma0 / 10.0, dtype=jnp.float64))
        es_state = es.init(jax.random.fold_in(key, RESTART_STREAM), mean, params)
        return CMAState(
            es=es_state,
            es_params=params,
            restart=_controller(self).init(es),
            key=key,
            generation=jnp.asarray(0, dtype=jnp.int32),
            best_genome=self.decode(mean[None], release, spec)[0],
            best_fitness=jnp.asarray(-jnp.inf, dtype=jnp.float64),
            restart_best=jnp.asarray(-jnp.inf, dtype=jnp.float64),
            stall=jnp.asarray(0, dtype=jnp.int32),
            last_x=jnp.zeros((self.popsize, self.dims)),
        )

    def ask(self, state: CMAState, spec: GenomeSpec, hyper: Hyper) -> tuple[jax.Array, CMAState]:
        """(repaired genomes (lambda, L) to evaluate, state); ``spec`` must be this strategy's
        chromosome with the launch bounds of this generation (a launch hold may fix more)."""
        es = evosax_cma(self.popsize_of(state), self.dims, self.separable)
        g = state.generation + 1
        k = jax.random.fold_in(jax.random.fold_in(state.key, ASK_STREAM), g)
        x, es_state = es.ask(k, state.es, state.es_params)
        return self.decode(x, hyper.release, spec), state._replace(es=es_state, last_x=x)

    def tell(
        self,
        state: CMAState,
        genomes: jax.Array,
        fitness: jax.Array,
    ) -> CMAState:
        """Update the distribution with the ranking values of the last ask's genomes; restart
        when evosax's criteria or the stall test say so."""
        es = evosax_cma(self.popsize_of(state), self.dims, self.separable)
        fit = finite_fitness(fitness)
        x = np.asarray(state.last_x)
        rank = self.ranks(x, genomes, fit)
        g = state.generation + 1
        k_tell = jax.random.fold_in(jax.random.fold_in(state.key, TELL_STREAM), g)
        es_state, _ = es.tell(k_tell, jnp.asarray(x), jnp.asarray(rank), state.es, state.es_params)
        i = int(np.argmax(fit))
        better = fit[i] > float(state.best_fitness)
        improved = fit[i] > float(state.restart_best) + self.stall_tol
        restart_best = max(float(state.restart_best), float(fit[i]))
        stall = 0 if improved else int(state.stall) + 1
        state = state._replace(
            es=es_state,
            generation=jnp.asarray(g, dtype=jnp.int32),
            best_genome=jnp.asarray(genomes[i]) if better else state.best_genome,
            best_fitness=jnp.asarray(fit[i] if better else state.best_fitness, dtype=jnp.float64),
            restart_best=jnp.asarray(restart_best, dtype=jnp.float64),
            stall=jnp.asarray(stall, dtype=jnp.int32),
        )
        if self.restarts == "none":
            return state
        # evosax's criteria decompose C (~10 ms at L = 145): checked every CHECK_EVERY generations
        done = g % CHECK_EVERY == 0 and bool(
            _should_restart(self)(
                jnp.asarray(x), jnp.asarray(-fit), es_state, state.es_params, state.restart
            )
        )
        if not (done or stall >= self.stall_generations):
            return state
        k_re = jax.random.fold_in(jax.random.fold_in(state.key, RESTART_STREAM), g)
        es_new, params, es_state, restart = _controller(self).restart(
            k_re, es, es_state, state.es_params, state.restart
        )
        if self.init_mean != "centre":  # evosax restarts every run at the same mean
            es_state = es_state.replace(mean=self._start_mean(state.key, g))
        return state._replace(
            es=es_state,
            es_params=params,
            restart=restart,
            restart_best=jnp.asarray(-jnp.inf, dtype=jnp.float64),
            stall=jnp.asarray(0, dtype=jnp.int32),
            last_x=jnp.zeros((es_new.population_size, self.dims)),
        )

    def rebase(self, state: CMAState, spec: GenomeSpec, release: float) -> CMAState:
        """A continuation step: the best so far belongs to the wider band and is forgotten."""
        del spec, release
        return state._replace(
            best_fitness=jnp.asarray(-jnp.inf, dtype=jnp.float64),
            restart_best=jnp.asarray(-jnp.inf, dtype=jnp.float64),
            stall=jnp.asarray(0, dtype=jnp.int32),
        )

    def population(self, state: CMAState) -> tuple[np.ndarray, np.ndarray]:
        """(genomes, fitness) to pick refinement candidates from: the best genome found."""
        return np.asarray(state.best_genome)[None], np.asarray(state.best_fitness)[None]

    def inject(self, state: CMAState, genomes: jax.Array, fitness: jax.Array) -> CMAState:
        """Evaluated genomes from outside the distribution (a memetic polish): kept as the best
        when better; the distribution itself is not moved (its update assumes its own samples)."""
        return keep_best(state, genomes, fitness)

    # --- checkpoints -----------------------------------------------------------------------

    def to_arrays(self, state: CMAState) -> dict[str, np.ndarray]:
        return state_arrays(state)

    def from_arrays(self, arrays: dict[str, np.ndarray]) -> CMAState:
        """The state ``to_arrays`` saved (bitwise); KeyError / ValueError for a foreign one."""
        popsize = int(arrays[".restart.active_population_size"])
        es = evosax_cma(popsize, self.dims, self.separable)
        template = self.init(jnp.zeros(2, dtype=jnp.uint32))
        template = template._replace(
            es_params=self.params_of(es), last_x=jnp.zeros((popsize, self.dims))
        )
        return state_from_arrays(template, arrays)


def keep_best(state, genomes, fitness):
    """``state`` with ``best_genome`` / ``best_fitness`` taken from evaluated ``genomes`` (from
    outside the distribution, e.g. a memetic polish) where one is better."""
    fit = finite_fitness(fitness)
    i = int(np.argmax(fit))
    if fit[i] <= float(state.best_fitness):
        return state
    return state._replace(
        best_genome=jnp.asarray(genomes[i]),
        best_fitness=jnp.asarray(fit[i], dtype=jnp.float64),
    )


def state_arrays(state) -> dict[str, np.ndarray]:
    """A state pytree as {key path: array} (a checkpoint's arrays)."""
    leaves = jax.tree_util.tree_flatten_with_path(state)[0]
    return {jax.tree_util.keystr(p): np.asarray(v) for p, v in leaves}


def state_from_arrays(template, arrays: dict[str, np.ndarray]):
    """The state :func:`state_arrays` saved, in the structure, shapes and dtypes of ``template``
    (bitwise); KeyError / ValueError for arrays of another structure or shape."""
    paths, tree = jax.tree_util.tree_flatten_with_path(template)
    leaves = []
    for p, v in paths:
        a = arrays[jax.tree_util.keystr(p)]
        if np.shape(a) != np.shape(v):
            raise ValueError(f"{jax.tree_util.keystr(p)}: shape {np.shape(a)} != {np.shape(v)}")
        leaves.append(jnp.asarray(a, dtype=jnp.asarray(v).dtype))
    return jax.tree_util.tree_unflatten(tree, leaves)


def finite_fitness(fitness) -> np.ndarray:
    """Fitness as float64 with non-finite values (a failed individual) at 0."""
    fit = np.asarray(fitness, dtype=np.float64)
    return np.where(np.isfinite(fit), fit, 0.0)


@partial(jax.jit, static_argnames=("spec",))
def _decode(spec: GenomeSpec, centre, scale, x, release):
    return constrain(spec, centre + scale * x, release)


@lru_cache(maxsize=16)
def _controller(s: CMAES):
    """The evosax restart controller of a strategy (cached: its methods are called per
    generation)."""
    return s._new_controller()


@lru_cache(maxsize=16)
def _should_restart(s: CMAES):
    return jax.jit(_controller(s).should_restart)


def sigma_of(state: CMAState) -> float:
    """The current step size (normalised coordinates)."""
    return float(state.es.std) if np.ndim(state.es.std) == 0 else float(np.mean(state.es.std))


__all__ = ["CMAES", "RESTARTS", "CMAState", "sigma_of"]
