"""sky=real vs sky=ideal evaluator throughput on the fast path (the goal: real >= 70 % of ideal),
and under sky=real mission.dynamics=3d vs planar (the goal: 3d >= 70 % of planar).

N mutants of the published JGA genome (exploration mutation, seed 0), evaluated at the screening
tolerance; under sky=real each gets a random launch day in a 12-year window (so most miss Jupiter
and coast to the horizon in closed form, a few meet it). Prints trajectories per second after a
compile: the two evaluators are timed in alternation, ROUNDS times each (this machine's speed
drifts by up to 2x from one second to the next, so a single best-of-three is not a ratio), and the
median and best of each are shown, with the ratio of the medians and the median of the per-round
ratios. The 3d population is the sky=real one embedded in 3D (model/genome.py
embed_planar_genome) with its out-of-plane genes drawn at random (the new first-layer weights and
the beta neuron ~ N(0, 0.3^2), the launch declination ~ N(0, 0.05^2) rad, the B-plane angle 0 or
pi as the side), so that its trajectories leave the ecliptic.
Usage: python benchmarks/sky_throughput.py [N] [ROUNDS]
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import sombrero_jax
from sombrero_jax import load_config, load_genome
from sombrero_jax.app.adapters import make_params, spec_of, static_of
from sombrero_jax.app.schema import published_genome_path
from sombrero_jax.model.genome import embed_planar_genome, layout_3d_of
from sombrero_jax.search import ga
from sombrero_jax.solve.batch import evaluate_batch


def evaluator(cfg, genomes: np.ndarray):
    """A compiled evaluation of the population under cfg: a function returning its seconds."""
    static = static_of(cfg)
    params = make_params(cfg, rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol)
    g = jnp.asarray(genomes)
    jax.block_until_ready(evaluate_batch(static, params, g))  # compile

    def seconds() -> float:
        t = time.perf_counter()
        jax.block_until_ready(evaluate_batch(static, params, g))
        return time.perf_counter() - t

    return seconds


def spatial_population(planar, pop: np.ndarray, rng) -> np.ndarray:
    """The planar population embedded in 3D with random out-of-plane genes (see the docstring)."""
    spatial = layout_3d_of(planar)
    g3 = embed_planar_genome(planar, pop)
    new = np.ones(spatial.length, bool)
    new[embed_planar_genome(planar, np.ones(planar.length)) != 0.0] = False  # the copied genes
    new[spatial.mission_start :] = False
    new[spatial.dec_gene] = False
    g3[:, new] = rng.normal(0.0, 0.3, (pop.shape[0], int(new.sum())))
    g3[:, spatial.dec_gene] = rng.normal(0.0, 0.05, pop.shape[0])
    return g3


def main(n: int = 1024, rounds: int = 9) -> None:
    sombrero_jax.configure_cpu_devices()
    ideal = load_config("jga")
    window = ["mission.sky=real", "mission.launch_window=[2028-01-01,2040-01-01]"]
    real = load_config("jga", window)
    base = load_genome(published_genome_path("jga"))[0]
    spec = spec_of(ideal)
    pop = np.asarray(ga.mutate(jax.random.PRNGKey(0), spec, jnp.tile(base, (n, 1)), 0.1, 0.1))
    rng = np.random.default_rng(0)
    mission = np.column_stack(
        [rng.uniform(0.0, 4383.0, n), np.full(n, 1.34), rng.choice([-1.0, 1.0], n)]
    )
    pop_real = np.concatenate([pop, mission], axis=1)
    real3 = load_config(
        "jga",
        [
            "mission.sky=real",
            "mission.launch_window=[2028-01-01,2040-01-01]",
            "mission.dynamics=3d",
        ],
    )
    runs = {
        "sky=ideal": evaluator(ideal, pop),
        "sky=real": evaluator(real, pop_real),
        "real 3d": evaluator(real3, spatial_population(static_of(real).layout, pop_real, rng)),
    }
    rates = {k: [] for k in runs}
    for _ in range(rounds):
        for k, seconds in runs.items():
            rates[k].append(n / seconds())
    print(f"N = {n}, {jax.device_count()} CPU devices, {rounds} alternating rounds")
    for k, r in rates.items():
        print(f"{k:10s} median {np.median(r):8.0f}  best {np.max(r):8.0f} trajectories/s")
    medians = {k: float(np.median(r)) for k, r in rates.items()}
    for num, den in (("sky=real", "sky=ideal"), ("real 3d", "sky=real")):
        ratio = np.asarray(rates[num]) / np.asarray(rates[den])
        print(
            f"{num} / {den}: {100 * medians[num] / medians[den]:.0f} %"
            f" (medians); per round {100 * np.median(ratio):.0f} % median,"
            f" {100 * ratio.min():.0f}-{100 * ratio.max():.0f} %"
        )


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
