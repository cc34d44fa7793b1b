"""The fast evaluator (lane pool + vectorised RHS) against MODEL.md's published-settings path.

Not a timing test: it checks that the two paths compute the same trajectories
(payload, feasibility, step counts), that the fast right-hand side equals the
reference one, and that an independent numpy/scipy implementation reproduces the
published payloads.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import load_benchmark

from sombrero_jax import load_config
from sombrero_jax.app.adapters import make_params, spec_of, static_of
from sombrero_jax.app.schema import ConfigError
from sombrero_jax.model import fastmath
from sombrero_jax.model.controller import Controller
from sombrero_jax.model.dynamics import make_craft, rhs, rhs_fast
from sombrero_jax.model.reference import CONVERGED
from sombrero_jax.search import ga as ev
from sombrero_jax.solve.batch import evaluate_batch

ROOT = Path(__file__).resolve().parents[1]
SCREEN = 1e-7  # evolution.screen_rtol default
N_MUTANTS = 16


def _scipy_baseline():
    return load_benchmark("scipy_baseline")


@pytest.fixture(scope="module")
def batch(cfg_direct, published_genomes):
    """The published genomes, seeded exploration mutants of both, an unpowered, a NaN genome,
    a sun diver."""
    spec = spec_of(cfg_direct)
    key = jax.random.PRNGKey(2024)
    base = np.stack([published_genomes["direct"], published_genomes["jga"]] * (N_MUTANTS // 2))
    mutants = np.asarray(ev.mutate(key, spec, jnp.asarray(base), 0.1, 0.1))
    unpowered = published_genomes["direct"].copy()
    unpowered[2] = 0.75  # mu_pp > 1 - mu_s: no EPS mass, no power
    bad = np.full_like(unpowered, np.nan)
    diver = np.zeros_like(unpowered)
    diver[:3] = [400.0, math.pi, 0.55]  # retrograde at 20 km/s: perihelion inside 0.15 AU
    # 21 genomes: an odd batch, padded for the second device
    return np.concatenate([base[:2], mutants, unpowered[None], bad[None], diver[None]])


@pytest.fixture(scope="module")
def both_paths(cfg_direct, cfg_jga, batch):
    """{case: (fast, published)} metrics of the batch at the screening tolerance."""
    static = static_of(cfg_direct)
    assert static.fast  # the default
    slow = dataclasses.replace(static, fast=False)
    out = {}
    for case, cfg in (("direct", cfg_direct), ("jga", cfg_jga)):
        p = make_params(cfg, rtol=SCREEN, atol=SCREEN)
        g = jnp.asarray(batch)
        out[case] = tuple(
            {k: np.asarray(v) for k, v in evaluate_batch(s, p, g)._asdict().items()}
            for s in (static, slow)
        )
    return out


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_published_genomes_agree_and_are_converged(both_paths, published_results, case):
    fast, slow = both_paths[case]
    i = 0 if case == "direct" else 1
    assert fast["payload_kg"][i] == pytest.approx(slow["payload_kg"][i], rel=1e-3)
    # at the screening tolerance, within 0.1 % of the converged payload (rtol 1e-9) and the paper's
    assert fast["payload_kg"][i] == pytest.approx(published_results[case]["payload_kg"], rel=1e-3)
    assert fast["payload_kg"][i] == pytest.approx(CONVERGED[case]["payload_kg"], rel=1e-3)
    for key in ("t_200AU_yr", "r_min_AU", "fitness", "max_thrust_N"):
        assert fast[key][i] == pytest.approx(slow[key][i], rel=1e-6), key


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_mutants_agree_on_feasibility_and_steps(both_paths, case):
    fast, slow = both_paths[case]
    feasible = slow["fitness"] >= 4.0
    assert feasible.sum() >= 2 and (~feasible).sum() >= 2  # the batch tests both outcomes
    np.testing.assert_array_equal(fast["fitness"] >= 4.0, feasible)
    np.testing.assert_array_equal(fast["som_candidate"], slow["som_candidate"])
    np.testing.assert_array_equal(fast["reached_5p2AU"], slow["reached_5p2AU"])
    np.testing.assert_allclose(fast["fitness"], slow["fitness"], rtol=1e-6, atol=1e-9)
    both = np.isfinite(slow["payload_kg"])
    np.testing.assert_allclose(fast["payload_kg"][both], slow["payload_kg"][both], rtol=1e-6)
    # the same Dopri5 steps (the NaN genome excepted: the fast path stops it early)
    ok = slow["solver_ok"]
    np.testing.assert_array_equal(fast["n_steps"][ok], slow["n_steps"][ok])
    assert set(fast) == set(slow)


def test_failures_are_cheap_and_zero(both_paths):
    fast, slow = both_paths["direct"]
    unpowered, bad, diver = -3, -2, -1
    assert fast["fitness"][diver] == 0.0 and fast["sun_dive"][diver] and slow["sun_dive"][diver]
    assert fast["fitness"][unpowered] == 0.0 and fast["P0_kW"][unpowered] < 0.0
    assert fast["n_steps"][unpowered] < 200  # ballistic, not a NaN thrust rejected up to max_steps
    assert fast["fitness"][bad] == 0.0 and not fast["solver_ok"][bad]
    assert fast["n_steps"][bad] < 100 < slow["n_steps"][bad]


def test_small_pool_refills_and_compacts(cfg_direct, batch, both_paths):
    """8 lanes for 11 genomes per device: lanes are refilled and the tail is compacted to 2."""
    static = dataclasses.replace(static_of(cfg_direct), lanes=8)
    p = make_params(cfg_direct, rtol=SCREEN, atol=SCREEN)
    res = {
        k: np.asarray(v) for k, v in evaluate_batch(static, p, jnp.asarray(batch))._asdict().items()
    }
    ref = both_paths["direct"][0]
    for key in ("payload_kg", "fitness", "t_200AU_yr", "r_min_AU", "n_steps"):
        np.testing.assert_allclose(res[key], ref[key], rtol=1e-12, err_msg=key)


def test_fast_rhs_equals_reference(cfg_direct, published_genomes, rng):
    p = make_params(cfg_direct)
    g = jnp.asarray(published_genomes["direct"])
    craft, _ = make_craft(p, g)
    ctrl = Controller.from_genome(static_of(cfg_direct).layout, g)
    n = 64
    y = np.column_stack(
        [
            rng.uniform(-5, 5, (n, 2)),
            rng.uniform(-2, 2, (n, 2)),
            rng.uniform(0.6, 1.0, n),
            rng.uniform(0, 1, n),
            rng.uniform(0, 20, n),
            rng.uniform(0, 1, (n, 2)),
        ]
    )
    a = jax.vmap(lambda s: rhs(0.0, s, (craft, ctrl)))(jnp.asarray(y))
    b = jax.vmap(lambda s: rhs_fast(0.0, s, (craft, ctrl)))(jnp.asarray(y))
    np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-11, atol=1e-13)


def test_fastmath_matches_numpy(rng):
    y, x = rng.normal(size=4096) * rng.choice([1e-6, 1.0, 1e6], 4096), rng.normal(size=4096)
    y[:4], x[:4] = [0.0, 0.0, 1.0, -1.0], [0.0, -1.0, 0.0, 0.0]
    np.testing.assert_allclose(
        np.asarray(fastmath.atan2(jnp.asarray(y), jnp.asarray(x))),
        np.arctan2(y, x),
        rtol=0,
        atol=1e-15,
    )
    a = rng.uniform(-math.pi, math.pi, 4096)
    s, c = fastmath.sincos(jnp.asarray(a))
    np.testing.assert_allclose(np.asarray(s), np.sin(a), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.asarray(c), np.cos(a), rtol=0, atol=1e-15)


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_scipy_baseline_reproduces_published_payload(published_genomes, case):
    sb = _scipy_baseline()
    r = sb.evaluate(published_genomes[case], sb.Mission(flyby=case == "jga"), rtol=1e-8, atol=1e-8)
    assert r["payload_kg"] == pytest.approx(CONVERGED[case]["payload_kg"], rel=2e-4)
    assert r["t_200AU_yr"] == pytest.approx(CONVERGED[case]["t_200AU_yr"], abs=0.01)
    assert r["reached_5p2AU"] and not r["sun_dive"]


def test_solver_config_is_validated():
    with pytest.raises(ConfigError, match=r"solver\.lanes"):
        load_config("direct", ["solver.lanes=0"])
    with pytest.raises(ConfigError, match=r"solver\.devices"):
        load_config("direct", ["solver.devices=-1"])
    assert not static_of(load_config("direct", ["solver.fast=false"])).fast


def test_bad_device_count_is_named(tmp_path):
    """The CLI sets the device count (importing the package does not) and names a bad one."""
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "sombrero_jax.run",
            "+case=direct",
            "mode=simulate",
            f"hydra.run.dir={tmp_path}",
        ],
        capture_output=True,
        text=True,
        env={"SOMBRERO_CPU_DEVICES": "two", "PATH": ""},
        cwd=ROOT,
    )
    assert res.returncode != 0 and "SOMBRERO_CPU_DEVICES" in res.stderr


def test_a_device_count_that_comes_too_late_is_warned_about():
    """Once evosax has started JAX's backend with one CPU device, asking for two warns (and names
    the cause) instead of silently running the population on one core."""
    code = (
        "import warnings, evosax.algorithms, jax\n"
        "from sombrero_jax import configure_cpu_devices\n"
        "with warnings.catch_warnings(record=True) as w:\n"
        "    warnings.simplefilter('always')\n"
        "    got = configure_cpu_devices()\n"
        "print(got, len(jax.devices()), [str(x.message) for x in w])\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_NUM_CPU_DEVICES", "XLA_FLAGS")}
    env["SOMBRERO_CPU_DEVICES"] = "2"
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("None 1 ")
    assert "already runs with 1 device(s)" in res.stdout and "evosax" in res.stdout
