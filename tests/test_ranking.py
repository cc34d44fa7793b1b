"""The GA's ranking value (search.ranking.ranking_fitness): shaped where the published J is flat,
J elsewhere."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sombrero_jax.app.schema import ConfigError, load_config
from sombrero_jax.search.ranking import ranking_fitness

T = 25.0


def _res(J, stages, t200, hyperbolic):
    return SimpleNamespace(
        fitness=np.asarray(J, float),
        fitness_stages=np.asarray(stages, float),
        t_200AU_yr=np.asarray(t200, float),
        hyperbolic=np.asarray(hyperbolic, bool),
    )


def _j4(t):
    return 1.0 - np.tanh(0.5 * (t / T - 1.0))


def test_published_ranking_is_J():
    res = _res(
        [0.0, 2.9, 5.5],
        [[0] * 5, [1, 1, 0.9, 0, 0], [0.999, 1, 1, 1, 1.5]],
        [np.inf, np.inf, 24.3],
        [False, False, True],
    )
    np.testing.assert_array_equal(
        ranking_fitness(res, t_target_yr=T, kind="published"), res.fitness
    )


def test_shaped_ranking_replaces_the_flat_stage_4_and_keeps_the_order_of_on_time_trajectories():
    t = np.array([196.0, 100.0, 30.0, 24.0, 20.0, np.inf])
    j1 = np.array([0.999, 0.990, 0.995, 0.998, 0.997, 0.999])
    pay = np.array([0.0, 0.0, 0.0, 1.2, 1.6, 0.0])  # payload / 1000 kg, only on time
    j4 = np.where(t <= T, 1.0, np.where(np.isfinite(t), _j4(t), 0.0))
    stages = np.stack([j1, np.ones(6), np.ones(6), j4, pay], axis=1)
    J = stages.sum(axis=1)
    hyper = np.isfinite(t)
    rank = np.asarray(
        ranking_fitness(_res(J, stages, t, hyper), t_target_yr=T, time_bonus_kg_per_yr=2.0)
    )
    # late hyperbolic: t_target / t (the published j4 at 196 yr is ~0.002 and nearly flat)
    np.testing.assert_allclose(rank[:3], J[:3] - j4[:3] + T / t[:3], rtol=1e-12)
    assert rank[0] < rank[1] < rank[2]
    assert _j4(196.0) < 0.003 and T / 196.0 > 0.12
    # on time: J plus 2 kg of payload per year of margin
    np.testing.assert_allclose(rank[3:5], J[3:5] + 2.0 * (T - t[3:5]) / 1000.0, rtol=1e-12)
    assert rank[4] > rank[3] and rank[3] >= 4.0 > rank[2]
    # bound (never reaches 200 AU): stage 4 stays 0
    assert rank[5] == pytest.approx(J[5])


def test_failed_individuals_rank_zero():
    res = _res([0.0, 0.0], [[0] * 5, [0] * 5], [np.nan, 24.0], [False, True])
    np.testing.assert_array_equal(ranking_fitness(res, t_target_yr=T), [0.0, 0.0])


def test_ranking_config_is_validated():
    assert load_config("direct", []).evolution.ranking == "shaped"
    with pytest.raises(ConfigError, match=r"evolution\.ranking"):
        load_config("direct", ["evolution.ranking=best"])
    with pytest.raises(ConfigError, match=r"evolution\.time_bonus_kg_per_yr"):
        load_config("direct", ["evolution.time_bonus_kg_per_yr=-1"])


def test_the_ranking_is_the_eager_jax_arithmetic_of_its_formula_to_the_last_bit():
    """The optimiser's samples are ordered by these values, so their bits matter: the ranking is
    the formula in XLA's float64 arithmetic (as on the device arrays the evaluator returns),
    which differs from numpy's in the last bit of some quotients (XLA divides by a constant as a
    multiplication by its reciprocal: the time bonus's / 1000 differs in ~0.4 % of the values)."""
    import jax.numpy as jnp

    rng = np.random.default_rng(3)
    n = 4096
    t = np.where(
        rng.uniform(size=n) < 0.75, rng.uniform(15.0, 26.0, n), rng.uniform(26.0, 300.0, n)
    )
    stages = np.stack([rng.uniform(0.9, 1.0, n), np.ones(n), rng.uniform(0, 1, n)] * 2, 1)[:, :5]
    J = stages.sum(axis=1)
    hyper = rng.uniform(size=n) < 0.8
    got = ranking_fitness(_res(J, stages, t, hyper), t_target_yr=T, time_bonus_kg_per_yr=2.0)
    s, tt, h = jnp.asarray(stages), jnp.asarray(t), jnp.asarray(hyper)
    scored4 = (s[:, 2] > 0.0) & h & jnp.isfinite(tt) & (tt > 0.0)
    t_safe = jnp.where(scored4, tt, 1.0)
    j4 = jnp.where(scored4, jnp.minimum(T / t_safe, 1.0), 0.0)
    margin = jnp.clip(T - t_safe, 0.0, T)
    bonus = jnp.where(scored4 & (t_safe <= T), 2.0 * margin / 1000.0, 0.0)
    want = np.asarray(jnp.where(jnp.asarray(J) > 0.0, jnp.asarray(J) - s[:, 3] + j4 + bonus, 0.0))
    np.testing.assert_array_equal(got, want)
    assert isinstance(got, np.ndarray)
