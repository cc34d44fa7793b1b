"""An island model of the published GA: K populations, one batched evaluation, ring migration.

Each island is a :class:`.ga.GAState` (stacked: every leaf has a leading island axis) with its
own base key ``fold_in(key, k)``; ``ask`` / ``tell`` / ``rebase`` are the GA's, vmapped over the
islands, and the K * n / 2 offspring of a generation are evaluated in one call. Every
``migrate_every`` generations each island's best ``migrants`` individuals replace the worst of
the next island on the ring (k -> k + 1 mod K), fitness included (nothing is re-evaluated).
Islands keep basins apart for as long as migration lets them: a ring needs ~K / 2 migrations to
spread one island's best everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from . import ga
from .ga import GAState, GenomeSpec, Hyper


class IslandState(NamedTuple):
    islands: GAState  # leaves (K, ...)
    best_genome: Float[Array, " L"]
    best_fitness: Float[Array, ""]
    generation: Int[Array, ""]


def _best(islands: GAState) -> tuple[jax.Array, jax.Array]:
    k = jnp.argmax(islands.best_fitness)
    return islands.best_genome[k], islands.best_fitness[k]


@partial(jax.jit, static_argnames=("migrants",))
def migrate(islands: GAState, migrants: int = 1) -> GAState:
    """Ring migration: the best ``migrants`` of island k replace the worst of island k + 1."""
    m = int(migrants)
    order = jnp.argsort(-islands.fitness, axis=1)  # best first, per island
    src = jnp.take_along_axis(islands.population, order[:, :m, None], axis=1)
    src_f = jnp.take_along_axis(islands.fitness, order[:, :m], axis=1)
    src, src_f = jnp.roll(src, 1, axis=0), jnp.roll(src_f, 1, axis=0)  # island k gets k - 1's
    worst = order[:, ::-1][:, :m]
    rows = jnp.arange(islands.fitness.shape[0])[:, None]
    pop = islands.population.at[rows, worst].set(src)
    fit = islands.fitness.at[rows, worst].set(src_f)
    i = jnp.argmax(src_f, axis=1)
    in_best = src_f[jnp.arange(src_f.shape[0]), i]
    better = in_best > islands.best_fitness
    return islands._replace(
        population=pop,
        fitness=fit,
        best_genome=jnp.where(
            better[:, None], src[jnp.arange(src.shape[0]), i], islands.best_genome
        ),
        best_fitness=jnp.where(better, in_best, islands.best_fitness),
    )


@dataclass(frozen=True)
class Islands:
    """K = ``n_islands`` GA populations of ``island_size`` each (evolution.islands.*).
    ``first_island``: the index of island 0 among a larger set (a chunk of a window map), so that
    island k draws the stream of island first_island + k."""

    spec: GenomeSpec
    n_islands: int = 4
    island_size: int = 128
    migrate_every: int = 50
    migrants: int = 1
    copy_fraction: float = 0.5
    jitter_sigma: float = 0.05
    first_island: int = 0

    generational = True

    def describe(self) -> str:
        """The settings, for the start line of a run."""
        return (
            f"{self.n_islands} islands of {self.island_size}, {self.migrants} migrant(s) every "
            f"{self.migrate_every} generations"
        )

    def init(
        self,
        key: jax.Array,
        warm: jax.Array | None = None,
        release: float | jax.Array = 0.0,
        spec: GenomeSpec | None = None,
    ) -> IslandState:
        """Generation 0 of every island (island k from ``fold_in(key, first_island + k)``)."""
        key = jnp.asarray(key, dtype=jnp.uint32).reshape(2)
        index = self.first_island + jnp.arange(self.n_islands)
        keys = jax.vmap(jax.random.fold_in, in_axes=(None, 0))(key, index)
        spec = spec or self.spec
        one = lambda k: ga.init(  # noqa: E731
            k, spec, self.island_size, warm, self.copy_fraction, self.jitter_sigma, release
        )
        islands = jax.vmap(one)(keys)
        g, f = _best(islands)
        return IslandState(islands, g, f, jnp.asarray(0, dtype=jnp.int32))

    def initial(self, state: IslandState) -> jax.Array:
        return state.islands.population.reshape(-1, self.spec.length)

    def ask(
        self, state: IslandState, spec: GenomeSpec, hyper: Hyper
    ) -> tuple[jax.Array, IslandState]:
        off, pending = jax.vmap(ga.ask, in_axes=(0, None, None))(state.islands, spec, hyper)
        return off.reshape(-1, self.spec.length), state._replace(
            islands=pending, generation=state.generation + 1
        )

    def tell(self, state: IslandState, genomes: jax.Array, fitness: jax.Array) -> IslandState:
        K = self.n_islands
        g = jnp.asarray(genomes).reshape(K, -1, self.spec.length)
        f = jnp.asarray(fitness, dtype=jnp.float64).reshape(K, -1)
        islands = jax.vmap(ga.tell)(state.islands, g, f)
        gen = int(state.generation)
        if self.migrate_every > 0 and gen > 0 and gen % self.migrate_every == 0:
            islands = migrate(islands, self.migrants)
        best_g, best_f = _best(islands)
        return state._replace(islands=islands, best_genome=best_g, best_fitness=best_f)

    def rebase(
        self, state: IslandState, spec: GenomeSpec, release: float | jax.Array
    ) -> IslandState:
        islands = jax.vmap(ga.rebase, in_axes=(0, None, None))(state.islands, spec, release)
        g, f = _best(islands)
        return state._replace(islands=islands, best_genome=g, best_fitness=f)

    def population(self, state: IslandState) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.asarray(state.islands.population).reshape(-1, self.spec.length),
            np.asarray(state.islands.fitness).reshape(-1),
        )

    def inject(self, state: IslandState, genomes: jax.Array, fitness: jax.Array) -> IslandState:
        """Put evaluated genomes (a memetic polish) in place of the worst of the island that
        holds the best individual (migration spreads them)."""
        k = int(jnp.argmax(state.islands.best_fitness))
        one = jax.tree.map(lambda a: a[k], state.islands)
        one = ga.inject(one, jnp.asarray(genomes), jnp.asarray(fitness))
        islands = jax.tree.map(lambda a, b: a.at[k].set(b), state.islands, one)
        g, f = _best(islands)
        return state._replace(islands=islands, best_genome=g, best_fitness=f)

    def to_arrays(self, state: IslandState) -> dict[str, np.ndarray]:
        out = {f"islands.{f}": np.asarray(getattr(state.islands, f)) for f in GAState._fields}
        out.update({f: np.asarray(getattr(state, f)) for f in IslandState._fields[1:]})
        return out

    def from_arrays(self, arrays: dict[str, np.ndarray]) -> IslandState:
        islands = GAState(**{f: jnp.asarray(arrays[f"islands.{f}"]) for f in GAState._fields})
        want = (self.n_islands, self.island_size, self.spec.length)
        if islands.population.shape != want:
            raise ValueError(f"islands {islands.population.shape} are not {want}")
        rest = {f: jnp.asarray(arrays[f]) for f in IslandState._fields[1:]}
        return IslandState(islands=islands, **rest)


__all__ = ["IslandState", "Islands", "migrate"]
