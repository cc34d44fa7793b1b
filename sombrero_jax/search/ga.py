"""The genetic algorithm of MODEL.md section 7 as pure functions over an immutable state.

Usage (optax / evosax style; evaluation stays with the caller)::

    state = init(key, spec, n)                       # random (or warm-started) population
    state = tell(state, state.population, J_of(state.population))
    for g in range(1, generations + 1):
        genomes, state = ask(state, spec, hyper_at(schedule, g))
        state = tell(state, genomes, J_of(genomes))

or, for a pure-JAX fitness function, ``run(state, spec, schedule, fitness_fn, n)`` (a ``lax.scan``).

One generation: the population is split into random pairs, the best individual
always in the first pair; each pair's winner is copied, its loser replaced by a
child of (winner, loser) made by one of four node crossovers (equal odds), then
mutated. A pair of two failures (J = 0) gets a fresh random individual instead
of their child (its copied winner, a failure too, is replaced once it loses).
Winners keep their known fitness, so only the N/2 new genomes are evaluated:
the population is ``[winners; offspring]``.

Free launch genes are kept in bounds after every operator (C3 >= 0, mu_pp in
(0, 1 - mu_s), the angle wrapped to [-pi, pi)); fixed ones (``GenomeSpec.fixed``, from the
config's ``initial.*``) are overwritten with their value, so genes 0-2 are always the values used.

Genes are grouped into *nodes* for crossover: group 0 is the launch node (the
three initial-condition genes C3, launch angle, mu_pp, kept together because
they fix the launch mass and hence the power and thrust scale together), groups
1.. are the neurons of ``Layout.node_index`` (bias plus incoming weights).

Mutation is multiplicative, ``g *= 1 + N(0, sigma)``, except that a launch gene
smaller than its floor (C3: 10 km^2/s^2, launch angle: 10 deg) is moved
additively by ``floor * N(0, sigma)``: a purely multiplicative step could
never move C3 = 0 or angle = 0 (the published genomes' values). Network genes
stay purely multiplicative, as published (an exactly-zero weight has
probability zero under the random initialisation).

RNG: every random draw of generation g comes from ``fold_in(key, g)`` with the
constant base key kept in the state, so a run resumed from a checkpoint draws
exactly what an uninterrupted run draws.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int, UInt32

from ..model.genome import N_INITIAL, Layout, MissionBox

# launch genes: (C3 km^2/s^2, launch angle rad, mu_pp)
IC_INIT_LO = (10.0, -math.radians(10.0), 0.5)
IC_INIT_HI = (40.0, 0.0, 0.6)
IC_SIGMA_SCALE = 0.1  # the launch genes mutate with sigma_m / 10
IC_FLOOR = (
    10.0,
    math.radians(10.0),
    0.0,
)  # below this |gene| the mutation step is floor * N(0, sigma)
MU_PP_MARGIN = 1e-6  # keeps mu_pp strictly inside (0, 1 - mu_s)
# continuation: at release w a fixed launch gene may lie in [value + w * lo, value + w * hi]
# (w^2 for C3)
IC_RELEASE_LO = (0.0, -math.radians(10.0), -0.05)
IC_RELEASE_HI = (40.0, math.radians(10.0), 0.05)

N_CROSSOVERS = 4
ONE_POINT, UNIFORM, NODE_RANGE, ARITHMETIC = range(N_CROSSOVERS)

_INIT_STREAM, _GEN_STREAM = 0, 1


@dataclass(frozen=True)
class GenomeSpec:
    """Static description of the chromosome (hashable: a jit static argument).

    ``fixed[i]`` marks launch gene i (C3, launch angle, mu_pp) as fixed to ``fixed_value[i]``;
    ``mu_pp_max`` = 1 - mu_s bounds a free mu_pp.
    """

    layout: Layout
    fixed: tuple[bool, bool, bool] = (False, False, False)
    fixed_value: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mu_pp_max: float = 0.7
    # sky=real: the boxes of the mission genes after the network (model/genome.py MISSION_GENES)
    mission: tuple[MissionBox, ...] = ()

    @property
    def length(self) -> int:
        return self.layout.length

    @property
    def n_groups(self) -> int:
        """Crossover nodes: the launch node plus every neuron."""
        return 1 + self.layout.n_nodes

    @cached_property
    def gene_group(self) -> np.ndarray:
        """(L,) crossover node of every gene: 0 for the launch genes, 1 + neuron id otherwise."""
        return (self.layout.gene_node + 1).astype(np.int32)

    @cached_property
    def sigma_scale(self) -> np.ndarray:
        s = np.ones(self.length)
        s[:N_INITIAL] = IC_SIGMA_SCALE
        return s

    @cached_property
    def floor(self) -> np.ndarray:
        f = np.zeros(self.length)
        f[:N_INITIAL] = IC_FLOOR
        if self.mission:
            f[-len(self.mission) :] = [b.floor for b in self.mission]
        return f

    @cached_property
    def init_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of the uniform random initialisation of every gene."""
        lim = 1.0 / np.sqrt(np.maximum(self.layout.fan_in, 1))
        lo, hi = -lim, lim.copy()
        lo[:N_INITIAL], hi[:N_INITIAL] = IC_INIT_LO, IC_INIT_HI
        if (
            hi[2] >= self.mu_pp_max
        ):  # 1 - mu_s <= 0.6: the same band relative to the bound as at mu_s = 0.3
            lo[2], hi[2] = (
                IC_INIT_LO[2] / 0.7 * self.mu_pp_max,
                IC_INIT_HI[2] / 0.7 * self.mu_pp_max,
            )
        if self.mission:
            lo[-len(self.mission) :] = [b.init_lo for b in self.mission]
            hi[-len(self.mission) :] = [b.init_hi for b in self.mission]
        return lo, hi


class Hyper(NamedTuple):
    """Per-generation operator settings (traced: changing them does not recompile)."""

    p_m: Float[Array, ""]  # per-gene mutation probability
    sigma_m: Float[Array, ""]  # relative mutation size
    reinit_failed: Bool[Array, ""]  # a pair of two J = 0 individuals gets a fresh random one
    release: Float[Array, ""] = (
        0.0  # continuation: how far fixed launch genes may leave their value, in [0, 1]
    )


class Schedule(NamedTuple):
    """Generations 1..``switch`` use ``explore``, later ones ``exploit``.

    The population carries over at the switch (the best individual always survives and
    breeds); exploitation only narrows the mutation, it does not restart from the best.

    Continuation (``release_until`` > 0): fixed launch genes start released (w = 1: C3 may be
    up to 40 km^2/s^2 above its value, the angle 10 deg either side) and the band narrows in
    ``release_steps`` equal steps to w = 0 (the fixed value) at generation ``release_until``.
    A path from the easy, launcher-assisted problem to the constrained one.
    """

    explore: Hyper
    exploit: Hyper
    switch: Int[Array, ""]
    release_until: Int[Array, ""] = 0
    release_steps: Int[Array, ""] = 1


def release_at(schedule: Schedule, generation: int | Int[Array, ""]) -> Float[Array, ""]:
    """Continuation band w of generation ``generation`` (0 = the initial population): 1 - k / steps
    in step k, 0 from ``release_until`` on."""
    until = jnp.maximum(schedule.release_until, 1)
    k = jnp.floor(generation * schedule.release_steps / until)
    w = 1.0 - k / schedule.release_steps
    return jnp.where(generation < schedule.release_until, w, 0.0).astype(jnp.float64)


def narrows_at(schedule: Schedule, generation: int | Int[Array, ""]) -> Bool[Array, ""]:
    """Whether generation ``generation`` starts a continuation step
    (its band is narrower than the last)."""
    return release_at(schedule, generation) < release_at(schedule, generation - 1)


def hyper_at(schedule: Schedule, generation: int | Int[Array, ""]) -> Hyper:
    """Operator settings that produce generation ``generation`` (1 = the first offspring)."""
    exploring = generation <= schedule.switch
    h = jax.tree_util.tree_map(
        lambda a, b: jnp.where(exploring, a, b), schedule.explore, schedule.exploit
    )
    return h._replace(release=release_at(schedule, generation))


class GAState(NamedTuple):
    """Everything a generation needs; a checkpoint is this state saved as arrays."""

    population: Float[Array, "N L"]
    fitness: Float[Array, " N"]  # NaN = not evaluated yet
    best_genome: Float[Array, " L"]
    best_fitness: Float[Array, ""]  # -inf before the first evaluation
    key: UInt32[Array, " 2"]  # base key; generation g draws from fold_in(key, g)
    generation: Int[Array, ""]  # index of the current population (0 = initial)


# --- genes -------------------------------------------------------------------


def release_band(
    spec: GenomeSpec, release: float | Float[Array, ""]
) -> tuple[Float[Array, " 3"], Float[Array, " 3"]]:
    """(lo, hi) of the launch genes allowed at continuation band ``release`` = w (for the fixed
    ones).

    C3 scales with w^2, so that the launch v_inf = sqrt(C3) narrows linearly in w.
    """
    w = jnp.asarray(release, dtype=jnp.float64)
    scale = jnp.stack([w**2, w, w])
    value = jnp.asarray(spec.fixed_value)
    return value + scale * jnp.asarray(IC_RELEASE_LO), value + scale * jnp.asarray(IC_RELEASE_HI)


def constrain(
    spec: GenomeSpec, genomes: Float[Array, "... L"], release: float | Float[Array, ""] = 0.0
) -> Float[Array, "... L"]:
    """Bounds of free initial conditions (C3 >= 0, angle wrapped to [-pi, pi), mu_pp in (0, 1 -
    mu_s)); fixed ones set to their configured value, or, during a continuation (release w > 0),
    clipped to [value + w * IC_RELEASE_LO, value + w * IC_RELEASE_HI]."""
    c3 = jnp.maximum(genomes[..., 0], 0.0)
    a = genomes[..., 1]
    angle = jnp.where((a >= -jnp.pi) & (a < jnp.pi), a, jnp.mod(a + jnp.pi, 2.0 * jnp.pi) - jnp.pi)
    mu_pp = jnp.clip(genomes[..., 2], MU_PP_MARGIN, spec.mu_pp_max - MU_PP_MARGIN)
    ic = jnp.stack([c3, angle, mu_pp], axis=-1)
    value = jnp.asarray(spec.fixed_value)
    banded = jnp.clip(ic, *release_band(spec, release))
    banded = banded.at[..., 2].set(
        jnp.clip(banded[..., 2], MU_PP_MARGIN, spec.mu_pp_max - MU_PP_MARGIN)
    )
    ic = jnp.where(jnp.asarray(spec.fixed), jnp.where(release > 0.0, banded, value), ic)
    out = jnp.concatenate([ic, genomes[..., N_INITIAL:]], axis=-1)
    if spec.mission:  # sky=real: the mission genes stay inside their bounds
        k = len(spec.mission)
        lo = jnp.asarray([b.lo for b in spec.mission])
        hi = jnp.asarray([b.hi for b in spec.mission])
        out = out.at[..., -k:].set(jnp.clip(out[..., -k:], lo, hi))
    return out


def random_genomes(
    key: jax.Array, spec: GenomeSpec, n: int, release: float | Float[Array, ""] = 0.0
) -> Float[Array, "n L"]:
    """Fresh individuals (MODEL.md section 7): network genes ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)),
    C3 ~ U(10, 40) km^2/s^2, launch angle ~ U(-10 deg, 0), mu_pp ~ U(0.5, 0.6); fixed launch genes
    take their value, or during a continuation are uniform over the band (release_band)."""
    lo, hi = (jnp.asarray(x) for x in spec.init_bounds)
    b_lo, b_hi = release_band(spec, release)
    released = jnp.asarray(spec.fixed) & (jnp.asarray(release) > 0.0)
    lo = lo.at[:N_INITIAL].set(jnp.where(released, b_lo, lo[:N_INITIAL]))
    hi = hi.at[:N_INITIAL].set(jnp.where(released, b_hi, hi[:N_INITIAL]))
    u = jax.random.uniform(key, (n, spec.length), dtype=jnp.float64)
    return constrain(spec, lo + (hi - lo) * u, release)


def mutate(
    key: jax.Array,
    spec: GenomeSpec,
    genomes: Float[Array, "n L"],
    p_m: float | Float[Array, ""],
    sigma_m: float | Float[Array, ""],
    release: float | Float[Array, ""] = 0.0,
) -> Float[Array, "n L"]:
    """Each gene with probability p_m: g *= 1 + N(0, sigma) (sigma_m / 10 for the launch genes);
    launch genes below their floor move by floor * N(0, sigma) instead."""
    k_hit, k_z = jax.random.split(key)
    hit = jax.random.uniform(k_hit, genomes.shape, dtype=jnp.float64) < p_m
    step = (
        sigma_m
        * jnp.asarray(spec.sigma_scale)
        * jax.random.normal(k_z, genomes.shape, dtype=jnp.float64)
    )
    floor = jnp.asarray(spec.floor)
    moved = jnp.where(jnp.abs(genomes) >= floor, genomes * (1.0 + step), genomes + floor * step)
    return constrain(spec, jnp.where(hit, moved, genomes), release)


def crossover_weights(
    key: jax.Array, spec: GenomeSpec
) -> tuple[Int[Array, ""], Float[Array, " G"]]:
    """Draw one crossover: (kind, per-node share of the winner in [0, 1]).

    one-point: nodes before a cut (1..G-1) from the winner; uniform: each node from
    either parent; node range: a contiguous non-empty range of nodes from the loser;
    arithmetic: a*w + (1-a)*l per node, a ~ U(0, 1).
    """
    G = spec.n_groups
    k_kind, k_cut, k_uni, k_lo, k_hi, k_a = jax.random.split(key, 6)
    node = jnp.arange(G)
    kind = jax.random.randint(k_kind, (), 0, N_CROSSOVERS)
    cut = jax.random.randint(k_cut, (), 1, G)
    lo = jax.random.randint(k_lo, (), 0, G)
    hi = jax.random.randint(k_hi, (), lo + 1, G + 1)
    shares = jnp.stack(
        [
            (node < cut).astype(jnp.float64),
            jax.random.bernoulli(k_uni, 0.5, (G,)).astype(jnp.float64),
            ((node < lo) | (node >= hi)).astype(jnp.float64),
            jax.random.uniform(k_a, (G,), dtype=jnp.float64),
        ]
    )
    return kind, shares[kind]


def crossover(
    key: jax.Array, spec: GenomeSpec, winner: Float[Array, " L"], loser: Float[Array, " L"]
) -> Float[Array, " L"]:
    """A child of one pair; discrete crossovers copy whole nodes bit for bit."""
    kind, share = crossover_weights(key, spec)
    a = share[jnp.asarray(spec.gene_group)]
    blend = a * winner + (1.0 - a) * loser
    return jnp.where(kind == ARITHMETIC, blend, jnp.where(a > 0.5, winner, loser))


# --- strategy ----------------------------------------------------------------


def _stream(key, stream: int, generation=None):
    k = jax.random.fold_in(key, stream)
    return k if generation is None else jax.random.fold_in(k, generation)


@partial(jax.jit, static_argnames=("spec", "n"))
def init(
    key: UInt32[Array, " 2"],
    spec: GenomeSpec,
    n: int,
    warm: Float[Array, " L"] | None = None,
    copy_fraction: float = 0.5,
    jitter_sigma: float = 0.05,
    release: float | Float[Array, ""] = 0.0,
) -> GAState:
    """Generation 0, not yet evaluated. Cold start: n random individuals. Warm start from ``warm``:
    one exact copy, jittered copies (all genes mutated with sigma = jitter_sigma) up to
    ``copy_fraction`` of the population, the rest random. ``release``: the continuation band of
    generation 0 (see Schedule)."""
    k_rand, k_jit = jax.random.split(_stream(key, _INIT_STREAM))
    pop = random_genomes(k_rand, spec, n, release)
    if warm is not None:
        n_copy = jnp.clip(jnp.round(copy_fraction * n), 1, n)
        exact = constrain(spec, jnp.broadcast_to(warm, pop.shape), release)
        jittered = mutate(k_jit, spec, exact, 1.0, jitter_sigma, release)
        row = jnp.arange(n)[:, None]
        pop = jnp.where(row == 0, exact, jnp.where(row < n_copy, jittered, pop))
    return GAState(
        population=pop,
        fitness=jnp.full((n,), jnp.nan, dtype=jnp.float64),
        best_genome=pop[0],
        best_fitness=jnp.asarray(-jnp.inf, dtype=jnp.float64),
        key=jnp.asarray(key, dtype=jnp.uint32).reshape(2),
        generation=jnp.asarray(0, dtype=jnp.int32),
    )


@partial(jax.jit, static_argnames=("spec",))
def ask(state: GAState, spec: GenomeSpec, hyper: Hyper) -> tuple[Float[Array, "M L"], GAState]:
    """Tournaments of the evaluated population -> (N/2 offspring to evaluate, next state).

    The next state's population is ``[winners; offspring]`` with the offspring's fitness NaN
    until :func:`tell`.
    """
    pop, fit = state.population, state.fitness
    n = pop.shape[0]
    gen = state.generation + 1
    k_perm, k_xo, k_mut, k_new = jax.random.split(_stream(state.key, _GEN_STREAM, gen), 4)
    perm = jax.random.permutation(k_perm, n)
    best = jnp.argmax(fit)
    at = jnp.argmax(perm == best)
    perm = perm.at[at].set(perm[0]).at[0].set(best)  # the best enters the first tournament
    a, b = perm[0::2], perm[1::2]
    a_wins = fit[a] >= fit[b]
    win, lose = jnp.where(a_wins, a, b), jnp.where(a_wins, b, a)
    parents_w, parents_l = pop[win], pop[lose]
    m = n // 2
    children = jax.vmap(crossover, in_axes=(0, None, 0, 0))(
        jax.random.split(k_xo, m), spec, parents_w, parents_l
    )
    children = mutate(k_mut, spec, children, hyper.p_m, hyper.sigma_m, hyper.release)
    dead = hyper.reinit_failed & (fit[win] <= 0.0)
    offspring = jnp.where(dead[:, None], random_genomes(k_new, spec, m, hyper.release), children)
    nxt = state._replace(
        population=jnp.concatenate([parents_w, offspring]),
        fitness=jnp.concatenate([fit[win], jnp.full((m,), jnp.nan, dtype=jnp.float64)]),
        generation=gen,
    )
    return offspring, nxt


@partial(jax.jit, static_argnames=("spec",))
def rebase(state: GAState, spec: GenomeSpec, release: float | Float[Array, ""]) -> GAState:
    """A continuation step: clip the population's fixed launch genes to the narrower band
    ``release`` and forget every fitness and the best so far (they belong to the wider band);
    the caller evaluates the whole population next (``tell`` with all N rows)."""
    pop = constrain(spec, state.population, release)
    return state._replace(
        population=pop,
        fitness=jnp.full(state.fitness.shape, jnp.nan, dtype=jnp.float64),
        best_genome=pop[0],
        best_fitness=jnp.asarray(-jnp.inf, dtype=jnp.float64),
    )


@jax.jit
def tell(state: GAState, genomes: Float[Array, "M L"], fitness: Float[Array, " M"]) -> GAState:
    """Record the fitness of the last M rows (the genomes just evaluated); keep the best ever.

    Non-finite fitness counts as a failure (0).
    """
    m = genomes.shape[0]
    return _put(
        state, jnp.arange(state.fitness.shape[0] - m, state.fitness.shape[0]), genomes, fitness
    )


@jax.jit
def inject(state: GAState, genomes: Float[Array, "M L"], fitness: Float[Array, " M"]) -> GAState:
    """Replace the M worst individuals by evaluated genomes (M, L) with their fitness; keep the
    best ever."""
    worst = jnp.argsort(jnp.where(jnp.isnan(state.fitness), -jnp.inf, state.fitness))
    return _put(state, worst[: genomes.shape[0]], genomes, fitness)


def _put(state: GAState, rows: Int[Array, " M"], genomes, fitness) -> GAState:
    """Write evaluated genomes (M, L) and their fitness (non-finite = 0) into ``rows``; keep the
    best ever."""
    fitness = jnp.asarray(fitness, dtype=jnp.float64)
    fitness = jnp.where(jnp.isfinite(fitness), fitness, jnp.zeros_like(fitness))
    pop = state.population.at[rows].set(genomes)
    fit = state.fitness.at[rows].set(fitness)
    i = jnp.argmax(jnp.where(jnp.isnan(fit), -jnp.inf, fit))
    better = fit[i] > state.best_fitness
    return state._replace(
        population=pop,
        fitness=fit,
        best_genome=jnp.where(better, pop[i], state.best_genome),
        best_fitness=jnp.where(better, fit[i], state.best_fitness),
    )


def step(state: GAState, spec: GenomeSpec, hyper: Hyper, fitness_fn: Callable) -> GAState:
    """One generation with a pure-JAX ``fitness_fn((M, L)) -> (M,)``."""
    genomes, state = ask(state, spec, hyper)
    return tell(state, genomes, fitness_fn(genomes))


@partial(jax.jit, static_argnames=("spec", "fitness_fn", "n_generations"))
def run(
    state: GAState, spec: GenomeSpec, schedule: Schedule, fitness_fn: Callable, n_generations: int
) -> tuple[GAState, Float[Array, " n_generations"]]:
    """``n_generations`` generations in one ``lax.scan``; returns (state, best J after each).

    With a continuation in ``schedule``, a generation whose band is narrower than the last one
    first rebases the population and evaluates all of it (as optimize mode does).
    """

    def rebased(s, w):
        r = rebase(s, spec, w)
        return tell(r, r.population, fitness_fn(r.population))

    def body(s, _):
        g = s.generation + 1
        s = jax.lax.cond(
            narrows_at(schedule, g), rebased, lambda s, w: s, s, release_at(schedule, g)
        )
        s = step(s, spec, hyper_at(schedule, g), fitness_fn)
        return s, s.best_fitness

    return jax.lax.scan(body, state, None, length=n_generations)


# --- the strategy interface (shared with search/islands.py and search/cmaes.py) ----------------


@dataclass(frozen=True)
class GA:
    """The published GA as a strategy: population ``n``, warm start settings of :func:`init`."""

    spec: GenomeSpec
    n: int
    copy_fraction: float = 0.5
    jitter_sigma: float = 0.05

    generational = True  # the schedule runs on generations

    def describe(self) -> str:
        """The settings, for the start line of a run."""
        return f"population {self.n}"

    def init(
        self,
        key: jax.Array,
        warm: jax.Array | None = None,
        release: float | jax.Array = 0.0,
        spec: GenomeSpec | None = None,
    ) -> GAState:
        """Generation 0 (:func:`init`) in the bounds of ``spec`` (default: the strategy's)."""
        spec = spec or self.spec
        return init(key, spec, self.n, warm, self.copy_fraction, self.jitter_sigma, release)

    def initial(self, state: GAState) -> jax.Array:
        """Genomes to evaluate before the first generation: the whole population."""
        return state.population

    def ask(self, state: GAState, spec: GenomeSpec, hyper: Hyper) -> tuple[jax.Array, GAState]:
        return ask(state, spec, hyper)

    def tell(self, state: GAState, genomes: jax.Array, fitness: jax.Array) -> GAState:
        return tell(state, genomes, jnp.asarray(fitness))

    def rebase(self, state: GAState, spec: GenomeSpec, release: float | jax.Array) -> GAState:
        return rebase(state, spec, release)

    def population(self, state: GAState) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(state.population), np.asarray(state.fitness)

    def inject(self, state: GAState, genomes: jax.Array, fitness: jax.Array) -> GAState:
        """Put evaluated genomes (a memetic polish) in place of the worst individuals."""
        return inject(state, genomes, fitness)

    def to_arrays(self, state: GAState) -> dict[str, np.ndarray]:
        return {f: np.asarray(getattr(state, f)) for f in GAState._fields}

    def from_arrays(self, arrays: dict[str, np.ndarray]) -> GAState:
        state = GAState(**{f: jnp.asarray(arrays[f]) for f in GAState._fields})
        if state.population.shape != (self.n, self.spec.length):
            raise ValueError(
                f"population {state.population.shape} is not ({self.n}, {self.spec.length})"
            )
        return state


__all__ = [
    "GA",
    "GAState",
    "GenomeSpec",
    "Hyper",
    "Schedule",
    "ask",
    "constrain",
    "crossover",
    "crossover_weights",
    "hyper_at",
    "init",
    "inject",
    "mutate",
    "narrows_at",
    "random_genomes",
    "rebase",
    "release_at",
    "release_band",
    "run",
    "step",
    "tell",
]
