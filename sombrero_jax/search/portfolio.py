"""A portfolio of independent CMA-ES runs with successive halving, as init / ask / tell.

K = ``instances`` CMA-ES runs (evosax, the coordinates, repair and ranking of
:class:`.cmaes.CMAES`) of lambda = ``popsize`` each start from their own uniform random mean
in the initialisation box. Their K * lambda samples of a generation are evaluated in one batch;
each run is told only its own. When the evaluations told reach a share ``halve_at[i]`` of
``budget``, the worse half of the surviving runs (by the best J each found) is dropped, so that
the survivors get the rest of the budget.

Why: a run's basin is decided early and by rounding-level differences (docs/optimiser.md), so
one long run reaches the best basin in some seeds and not in others. Several short starts raise
the odds that one of them does, and halving spends the budget on those that did.

Lazy decomposition (``lazy_decomposition``): evosax decomposes every run's covariance (an
``eigh`` of D x D) in every ask. As CMA-ES implementations commonly do (Hansen's purecma /
pycma), the decomposition can instead be renewed only every
``max(1, floor(0.5 / ((c_1 + c_mu) * D)))`` generations, the samples of the generations between
drawn from the last one: B and D of a covariance a few generations old. With D = 145 and lambda
16 that is every 9th generation; at lambda 128 and more, every generation.

Random streams: run k (its index among the K started, ``ids[k]``) draws generation g's samples
from ``fold_in(fold_in(fold_in(key, ASK), g), k)``, so a run draws the same samples whichever
others survive, and a resumed portfolio draws what an uninterrupted one draws.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .cmaes import (
    ASK_STREAM,
    CMAES,
    MEAN_STREAM,
    RESTART_STREAM,
    TELL_STREAM,
    evosax_cma,
    finite_fitness,
    keep_best,
    state_arrays,
    state_from_arrays,
)
from .ga import GenomeSpec, Hyper


class PortfolioState(NamedTuple):
    """The surviving runs' stacked evosax states (leading axis: run) and the portfolio's best."""

    es: Any  # evosax CMA-ES states, every leaf (K, ...)
    es_params: Any  # evosax params (shared by the runs)
    key: jax.Array  # base key
    generation: jax.Array  # generations told
    evaluations: jax.Array  # genomes told so far
    halvings: jax.Array  # halving steps done
    ids: Int[Array, " K"]  # each surviving run's index among the runs started
    run_best: Float[Array, " K"]  # the best J each surviving run found (-inf before a tell)
    best_genome: Float[Array, " L"]
    best_fitness: Float[Array, ""]
    last_x: Float[Array, "K M D"]  # the last generation's samples (normalised), for tell


@dataclass(frozen=True)
class Portfolio:
    """evolution.portfolio.* over the CMA-ES settings of ``cma`` (lambda per run, sigma0,
    penalty, separable; its restarts are not used: halving replaces them)."""

    cma: CMAES
    instances: int = 4
    halve_at: tuple[float, ...] = (0.5, 0.75)  # shares of the budget
    budget: int = 640_000  # evaluations of the run (places the halving steps)
    # at a halving the survivors' lambda grows so that a generation keeps its size (a batch's
    # wall time is set by its slowest trajectory, so smaller batches cost nearly as much); the
    # evosax state is kept and the learning rates follow the new lambda
    regrow: bool = False
    # renew the covariance decompositions every decomposition_gap() generations (full CMA-ES
    # only), not in every ask
    lazy_decomposition: bool = False

    generational = False

    def describe(self) -> str:
        """The settings, for the start line of a run."""
        halves = ", ".join(f"{f:g}" for f in self.halve_at)
        dropped = f"the worse half dropped at {halves} of the budget" if halves else "none dropped"
        what = f"{self.instances} CMA-ES runs of lambda {self.cma.popsize}, {dropped}"
        if self.regrow:
            batch = self.instances * self.cma.popsize
            what += f", the survivors' lambda grown to keep {batch} samples per generation"
        if self.lazy_decomposition and not self.cma.separable:
            gap = self.decomposition_gap()
            what += f", covariances decomposed every {gap} generations at lambda {self.cma.popsize}"
        return what

    def decomposition_gap(self, runs: int | None = None) -> int:
        """Generations between two decompositions of a run's covariance while ``runs`` survive
        (1 = every ask): purecma's lazy gap of 0.5 * lambda / ((c_1 + c_mu) * D) evaluations,
        in whole generations of lambda, with evosax's learning rates of that lambda."""
        if not self.lazy_decomposition or self.cma.separable:
            return 1
        return _lazy_gap(self, self.instances if runs is None else runs)

    @property
    def spec(self) -> GenomeSpec:
        return self.cma.spec

    @property
    def generation_rows(self) -> int:
        """Genomes per generation, at most (the first generation's: K * lambda)."""
        return self.instances * self.cma.popsize

    def popsize_at(self, runs: int) -> int:
        """lambda of each run while ``runs`` survive: the configured one, or (regrow) grown so
        that a generation stays ``instances * popsize`` samples."""
        if not self.regrow:
            return self.cma.popsize
        return (self.cma.popsize * self.instances) // runs

    def _evosax(self, runs: int | None = None):
        lam = self.popsize_at(self.instances if runs is None else runs)
        return evosax_cma(lam, self.cma.dims, self.cma.separable)

    def initial(self, state: PortfolioState) -> jax.Array:
        return jnp.zeros((0, self.cma.dims))

    def init(
        self,
        key: jax.Array,
        warm: jax.Array | None = None,
        release: float = 0.0,
        spec: GenomeSpec | None = None,
    ) -> PortfolioState:
        """K runs, run k's mean uniform in the box (|x| <= 1); with ``warm``, run 0 starts there
        at a tenth of sigma0 (the others stay random)."""
        es = self._evosax()
        params = self.cma.params_of(es)
        key = jnp.asarray(key, dtype=jnp.uint32).reshape(2)
        ids = jnp.arange(self.instances, dtype=jnp.int32)
        k_mean = jax.random.fold_in(jax.random.fold_in(key, MEAN_STREAM), 0)
        means = jax.vmap(
            lambda i: jax.random.uniform(
                jax.random.fold_in(k_mean, i), (self.cma.dims,), minval=-1.0, maxval=1.0
            )
        )(ids)
        k_init = jax.vmap(jax.random.fold_in, in_axes=(None, 0))(
            jax.random.fold_in(key, RESTART_STREAM), ids
        )
        states = _init(es, k_init, means, params)
        if warm is not None:
            states = states.replace(
                mean=states.mean.at[0].set(self.cma.encode(warm)),
                std=jnp.broadcast_to(jnp.asarray(self.cma.sigma0, jnp.float64), (self.instances,))
                .at[0]
                .set(self.cma.sigma0 / 10.0),
            )
        return PortfolioState(
            es=states,
            es_params=params,
            key=key,
            generation=jnp.asarray(0, dtype=jnp.int32),
            evaluations=jnp.asarray(0, dtype=jnp.int64),
            halvings=jnp.asarray(0, dtype=jnp.int32),
            ids=ids,
            run_best=jnp.full(self.instances, -jnp.inf, dtype=jnp.float64),
            best_genome=self.cma.decode(means[:1], release, spec)[0],
            best_fitness=jnp.asarray(-jnp.inf, dtype=jnp.float64),
            last_x=jnp.zeros((self.instances, self.cma.popsize, self.cma.dims)),
        )

    def ask(
        self, state: PortfolioState, spec: GenomeSpec, hyper: Hyper
    ) -> tuple[jax.Array, PortfolioState]:
        """The surviving runs' samples, repaired, run after run: (K * lambda, L)."""
        K = len(state.ids)
        es = self._evosax(K)
        g = int(state.generation) + 1
        ask = _ask if (g - 1) % self.decomposition_gap(K) == 0 else _ask_lazy
        x, states = ask(es, state.key, state.ids, g, state.es, state.es_params)
        genomes = self.cma.decode(x.reshape(-1, self.cma.dims), hyper.release, spec)
        return genomes, state._replace(es=states, last_x=x)

    def tell(self, state: PortfolioState, genomes: jax.Array, fitness: jax.Array) -> PortfolioState:
        """Each run learns from its own samples; then the halving step that is due, if any."""
        es = self._evosax(len(state.ids))
        K, M, _ = state.last_x.shape
        fit = finite_fitness(fitness).reshape(K, M)
        x = np.asarray(state.last_x)
        g_rows = np.asarray(genomes).reshape(K, M, -1)
        rank = np.stack([self.cma.ranks(x[k], g_rows[k], fit[k]) for k in range(K)])
        g = state.generation + 1
        states = _tell(es, state.key, state.ids, g, x, rank, state.es, state.es_params)
        run_best = np.maximum(np.asarray(state.run_best), fit.max(axis=1))
        state = state._replace(
            es=states,
            generation=jnp.asarray(g, dtype=jnp.int32),
            evaluations=jnp.asarray(int(state.evaluations) + K * M, dtype=jnp.int64),
            run_best=jnp.asarray(run_best, dtype=jnp.float64),
        )
        state = keep_best(state, np.asarray(genomes), fit.reshape(-1))
        due = sum(int(state.evaluations) >= f * self.budget for f in self.halve_at)
        while int(state.halvings) < due and len(state.ids) > 1:
            state = self.halve(state)
        return state

    def halve(self, state: PortfolioState, keep: int | None = None) -> PortfolioState:
        """:func:`halve`, with the survivors' lambda and evosax params regrown (``regrow``)."""
        state = halve(state, keep)
        if not self.regrow:
            return state
        K = len(state.ids)
        es = self._evosax(K)
        return state._replace(
            es_params=self.cma.params_of(es),
            last_x=jnp.zeros((K, self.popsize_at(K), self.cma.dims)),
        )

    def rebase(self, state: PortfolioState, spec: GenomeSpec, release: float) -> PortfolioState:
        """A continuation step: the bests so far belong to the wider band and are forgotten."""
        del spec, release
        return state._replace(
            best_fitness=jnp.asarray(-jnp.inf, dtype=jnp.float64),
            run_best=jnp.full(len(state.ids), -jnp.inf, dtype=jnp.float64),
        )

    def population(self, state: PortfolioState) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(state.best_genome)[None], np.asarray(state.best_fitness)[None]

    def inject(
        self, state: PortfolioState, genomes: jax.Array, fitness: jax.Array
    ) -> PortfolioState:
        """Genomes evaluated outside the runs (a memetic polish): kept as the best when better."""
        return keep_best(state, genomes, fitness)

    def to_arrays(self, state: PortfolioState) -> dict[str, np.ndarray]:
        return state_arrays(state)

    def from_arrays(self, arrays: dict[str, np.ndarray]) -> PortfolioState:
        """The state ``to_arrays`` saved (bitwise); KeyError / ValueError for a foreign one."""
        k = int(np.shape(arrays[".ids"])[0])
        template = self.init(jnp.zeros(2, dtype=jnp.uint32))
        template = self.halve(template, keep=k) if k < self.instances else template
        return state_from_arrays(template, arrays)


@lru_cache(maxsize=64)
def _lazy_gap(p: Portfolio, runs: int) -> int:
    """:meth:`Portfolio.decomposition_gap` (cached: evosax's default params cost ~2 ms of eager
    operations, and every ask asks)."""
    params = p._evosax(runs).default_params
    rate = (float(params.c_1) + float(params.c_mu)) * p.cma.dims
    return max(1, int(0.5 / rate))


def _run_keys(key: jax.Array, stream: int, g, ids: jax.Array) -> jax.Array:
    """Run ids[k]'s key of generation g in ``stream``: fold_in(fold_in(fold_in(key, stream), g),
    ids[k])."""
    k = jax.random.fold_in(jax.random.fold_in(key, stream), g)
    return jax.vmap(jax.random.fold_in, in_axes=(None, 0))(k, ids)


@partial(jax.jit, static_argnums=0)
def _ask(es, key, ids, g, states, params):
    """Every surviving run's evosax ask of generation g, its keys drawn inside the one program
    (per generation this is one dispatch instead of the eager key folds)."""
    keys = _run_keys(key, ASK_STREAM, g, ids)
    return jax.vmap(es.ask, in_axes=(0, 0, None))(keys, states, params)


@partial(jax.jit, static_argnums=0)
def _ask_lazy(es, key, ids, g, states, params):
    """:func:`_ask` from each run's last decomposition (its state's B and D) instead of a new one:
    z ~ N(0, I), the samples mean + sigma * B diag(D) z, on the same keys; the state unchanged."""
    keys = _run_keys(key, ASK_STREAM, g, ids)

    def one(k, st):
        z = jax.random.normal(k, (es.population_size, es.num_dims))
        return st.mean + st.std * ((z * st.D) @ st.B.T)

    return jax.vmap(one)(keys, states), states


@partial(jax.jit, static_argnums=0)
def _tell(es, key, ids, g, x, rank, states, params):
    """Every surviving run's evosax tell of generation g (its samples x, their ranks)."""
    keys = _run_keys(key, TELL_STREAM, g, ids)
    return jax.vmap(es.tell, in_axes=(0, 0, 0, 0, None))(keys, x, rank, states, params)[0]


@partial(jax.jit, static_argnums=0)
def _init(es, keys, means, params):
    """evosax's init of every run (its key, its mean; the params are shared)."""
    return jax.vmap(es.init, in_axes=(0, 0, None))(keys, means, params)


def halve(state: PortfolioState, keep: int | None = None) -> PortfolioState:
    """Keep the better ceil(K / 2) (or ``keep``) runs by their best J (ties: the earlier run)."""
    K = len(state.ids)
    keep = (K + 1) // 2 if keep is None else keep
    best = np.asarray(state.run_best)
    order = np.lexsort((np.asarray(state.ids), -best))[:keep]
    rows = np.sort(order)  # survivors stay in their order
    return state._replace(
        es=jax.tree.map(lambda a: a[rows], state.es),  # every leaf has the run axis
        ids=state.ids[rows],
        run_best=state.run_best[rows],
        last_x=state.last_x[rows],
        halvings=state.halvings + 1,
    )


__all__ = ["Portfolio", "PortfolioState", "halve"]
