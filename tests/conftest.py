"""Shared fixtures: configs and published-genome results are built once per test run
so that the (slow) JAX compiles are shared across tests."""

from __future__ import annotations

import gc
import importlib.util
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

from sombrero_jax import configure_cpu_devices, evaluate_population, load_config, load_genome
from sombrero_jax.app.schema import published_genome_path
from sombrero_jax.solve.batch import evaluate_batch

# as the CLI does: one XLA CPU device per core, before the backend starts
configure_cpu_devices()

# Every compiled XLA CPU program maps each of its kernels into memory (three regions a kernel),
# and the jit caches keep every program of the run: the whole suite in one process had 36,000
# mappings at 80 % of its tests, and one run crashed in a compile at 97 % (a segfault inside
# XLA), as a process does at the kernel's limit of 65,530 (vm.max_map_count). Past this many,
# a finished test module's cached programs are released (they compile again where needed).
MAPPINGS_RELEASE_AT = 40_000


def _mappings() -> int:
    maps = Path("/proc/self/maps")
    return sum(1 for _ in maps.open()) if maps.exists() else 0


@pytest.fixture(autouse=True, scope="module")
def _release_programs_near_the_mapping_limit():
    yield
    if _mappings() > MAPPINGS_RELEASE_AT:
        jax.clear_caches()
        gc.collect()


@pytest.fixture(scope="session")
def cfg_direct():
    return load_config("direct")


@pytest.fixture(scope="session")
def cfg_jga():
    return load_config("jga")


@pytest.fixture(scope="session")
def published_genomes():
    """{'direct': (L,), 'jga': (L,)} published genomes."""
    return {c: load_genome(published_genome_path(c))[0] for c in ("direct", "jga")}


@pytest.fixture(scope="session")
def published_results(cfg_direct, cfg_jga, published_genomes):
    """Converged-tolerance results of the two published genomes: {'direct': {...}, 'jga': {...}}."""
    out = {}
    for case, cfg in (("direct", cfg_direct), ("jga", cfg_jga)):
        res = evaluate_population(cfg, published_genomes[case][None, :])
        out[case] = {k: v[0] for k, v in res._asdict().items()}
    return out


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(12345)


def interrupted_at_call(n: int):
    """The real evaluator, except that its n-th call raises KeyboardInterrupt (a Ctrl-C)."""
    calls = {"n": 0}

    def evaluate(static, params, genomes):
        calls["n"] += 1
        if calls["n"] == n:
            raise KeyboardInterrupt
        return evaluate_batch(static, params, genomes)

    return evaluate


def load_benchmark(name: str):
    """The module benchmarks/NAME.py (the benchmarks are scripts, not a package)."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, mod)  # dataclasses look their module up there
    spec.loader.exec_module(sys.modules[spec.name])
    return sys.modules[spec.name]
