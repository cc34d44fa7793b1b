"""sky=real vs sky=ideal evaluator throughput on the fast path (issue 12: real >= 70 % of ideal).

N mutants of the published JGA genome (exploration mutation, seed 0), evaluated at the screening
tolerance; under sky=real each gets a random launch day in a 12-year window (so most miss Jupiter
and coast to the horizon in closed form, a few meet it). Prints trajectories per second (best of
three after a compile). Usage: python benchmarks/sky_throughput.py [N]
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
from sombrero_jax.search import ga
from sombrero_jax.solve.batch import evaluate_batch


def rate(cfg, genomes: np.ndarray) -> float:
    static = static_of(cfg)
    params = make_params(cfg, rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol)
    g = jnp.asarray(genomes)
    jax.block_until_ready(evaluate_batch(static, params, g))  # compile
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(evaluate_batch(static, params, g))
        best = min(best, time.perf_counter() - t)
    return len(genomes) / best


def main(n: int) -> None:
    sombrero_jax.configure_cpu_devices()
    ideal = load_config("jga")
    real = load_config("jga", ["mission.sky=real", "mission.launch_window=[2028-01-01,2040-01-01]"])
    base = load_genome(published_genome_path("jga"))[0]
    spec = spec_of(ideal)
    pop = np.asarray(ga.mutate(jax.random.PRNGKey(0), spec, jnp.tile(base, (n, 1)), 0.1, 0.1))
    rng = np.random.default_rng(0)
    mission = np.column_stack(
        [rng.uniform(0.0, 4383.0, n), np.full(n, 1.34), rng.choice([-1.0, 1.0], n)]
    )
    r_ideal = rate(ideal, pop)
    r_real = rate(real, np.concatenate([pop, mission], axis=1))
    print(f"N = {n}, {jax.device_count()} CPU devices")
    print(f"sky=ideal: {r_ideal:8.0f} trajectories/s")
    print(f"sky=real:  {r_real:8.0f} trajectories/s  ({100 * r_real / r_ideal:.0f} % of ideal)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1024)
