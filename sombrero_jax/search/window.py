"""Launch-date islands: one GA population per launch date, all evaluated in one batched call.

:class:`DateIslands` is the island GA of search/islands.py with two changes that make an island a
launch date (mode=window, sky=real):

- island k's launch-day gene (``day_gene``, days after the launch window's start) is pinned to
  ``days[k]`` after every operator (init, ask, rebase), so mutation and crossover never move a
  genome off its date;
- migration runs along the line of dates, not a ring: every ``migrate_every`` generations the
  best genome of each neighbour (k - 1 and k + 1) takes the place of one of island k's offspring,
  re-pinned to date k, and is evaluated there with the other offspring (a neighbour's fitness
  belongs to another date, so nothing is copied without a new evaluation). This is the warm start
  from neighbouring dates: a good steering law found at one date spreads date by date.

Each generation asks K * n / 2 genomes (K dates), which the caller evaluates in one call; the
PRNG streams are those of Islands (island k from ``fold_in(key, k)``, generation g from
``fold_in(., g)``), so the same seed gives the same map and a resumed run the same draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from . import ga
from .ga import GAState, GenomeSpec, Hyper
from .islands import Islands, IslandState


def _best(islands: GAState) -> tuple[jax.Array, jax.Array]:
    """(genome, ranking value) of the best island's best."""
    k = jnp.argmax(islands.best_fitness)
    return islands.best_genome[k], islands.best_fitness[k]


def pin_days(
    genomes: Float[Array, "K n L"], days: Float[Array, " K"], day_gene: int
) -> Float[Array, "K n L"]:
    """Genomes of island k with their launch-day gene set to days[k] (days after the window's
    start)."""
    return genomes.at[:, :, day_gene].set(jnp.broadcast_to(days[:, None], genomes.shape[:2]))


def neighbour_migrants(
    offspring: Float[Array, "K m L"],
    best: Float[Array, "K L"],
    days: Float[Array, " K"],
    day_gene: int,
) -> Float[Array, "K m L"]:
    """Offspring with island k's last slot replaced by the best genome of date k - 1 and the slot
    before it by that of date k + 1 (where those dates exist), both re-pinned to date k."""
    K = offspring.shape[0]
    k = jnp.arange(K)
    from_prev = best[jnp.maximum(k - 1, 0)].at[:, day_gene].set(days)
    from_next = best[jnp.minimum(k + 1, K - 1)].at[:, day_gene].set(days)
    last = jnp.where((k > 0)[:, None], from_prev, offspring[:, -1])
    second = jnp.where((k < K - 1)[:, None], from_next, offspring[:, -2])
    return offspring.at[:, -1].set(last).at[:, -2].set(second)


@dataclass(frozen=True)
class DateIslands(Islands):
    """One GA island of ``island_size`` genomes per launch day in ``days`` (days after the
    window's start; ``n_islands`` = len(days)); ``migrate_every`` = 0: no migration."""

    days: tuple[float, ...] = ()
    day_gene: int = -1  # index of the launch-day gene (Layout.mission_start)

    def __post_init__(self) -> None:
        if len(self.days) != self.n_islands or self.island_size < 4:
            raise ValueError(
                f"{len(self.days)} launch days for {self.n_islands} islands of {self.island_size} "
                "(one day per island, >= 4 genomes each: two offspring slots take migrants)"
            )

    @property
    def days_array(self) -> jax.Array:
        return jnp.asarray(self.days, dtype=jnp.float64)

    def _pinned(self, islands: GAState) -> GAState:
        d = self.days_array
        return islands._replace(
            population=pin_days(islands.population, d, self.day_gene),
            best_genome=islands.best_genome.at[:, self.day_gene].set(d),
        )

    def init(
        self,
        key: jax.Array,
        warm: jax.Array | None = None,
        release: float | jax.Array = 0.0,
        spec: GenomeSpec | None = None,
    ) -> IslandState:
        state = super().init(key, warm, release, spec)
        islands = self._pinned(state.islands)
        g, f = _best(islands)
        return state._replace(islands=islands, best_genome=g, best_fitness=f)

    def ask(
        self, state: IslandState, spec: GenomeSpec, hyper: Hyper
    ) -> tuple[jax.Array, IslandState]:
        off, pending = jax.vmap(ga.ask, in_axes=(0, None, None))(state.islands, spec, hyper)
        d = self.days_array
        off = pin_days(off, d, self.day_gene)
        gen = int(state.generation) + 1
        if self.migrate_every > 0 and gen % self.migrate_every == 0:
            off = neighbour_migrants(off, state.islands.best_genome, d, self.day_gene)
        m = off.shape[1]
        pop = pending.population.at[:, -m:].set(off)
        return off.reshape(-1, self.spec.length), state._replace(
            islands=pending._replace(population=pop), generation=state.generation + 1
        )

    def tell(self, state: IslandState, genomes: jax.Array, fitness: jax.Array) -> IslandState:
        """Each island's share of the evaluated genomes (no ring migration: it is in ask)."""
        K = self.n_islands
        g = jnp.asarray(genomes).reshape(K, -1, self.spec.length)
        f = jnp.asarray(fitness, dtype=jnp.float64).reshape(K, -1)
        islands = jax.vmap(ga.tell)(state.islands, g, f)
        best_g, best_f = _best(islands)
        return state._replace(islands=islands, best_genome=best_g, best_fitness=best_f)

    def rebase(
        self, state: IslandState, spec: GenomeSpec, release: float | jax.Array
    ) -> IslandState:
        state = super().rebase(state, spec, release)
        islands = self._pinned(state.islands)
        g, f = _best(islands)
        return state._replace(islands=islands, best_genome=g, best_fitness=f)

    def inject(self, state: IslandState, genomes: jax.Array, fitness: jax.Array) -> IslandState:
        raise NotImplementedError(
            "DateIslands: a polished genome would leave its launch date (no memetic polish)"
        )

    def per_date_best(self, state: IslandState) -> tuple[jax.Array, jax.Array]:
        """(best genome (K, L), its ranking value (K,)) of every date."""
        return state.islands.best_genome, state.islands.best_fitness


__all__ = ["DateIslands", "neighbour_migrants", "pin_days"]
