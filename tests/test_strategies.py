"""The strategies beside the published GA (search/cmaes.py, search/islands.py), their shared
interface, and optimize mode driving each of them: budgets, launch hold, checkpoints and resume.

Synthetic fitness (no ODE) for the strategy unit tests; the optimize-mode tests use the real
evaluator on small populations."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import interrupted_at_call

from sombrero_jax import evaluate_population, load_config, load_genome
from sombrero_jax.app import schema
from sombrero_jax.app.adapters import hold_spec_of, spec_of, strategy_of
from sombrero_jax.app.files import read_csv
from sombrero_jax.app.modes import optimize
from sombrero_jax.app.schema import ConfigError
from sombrero_jax.model.genome import Layout
from sombrero_jax.search import ga as ev
from sombrero_jax.search.cmaes import CMAES, sigma_of
from sombrero_jax.search.islands import Islands, migrate
from sombrero_jax.search.portfolio import Portfolio, halve

LAYOUT = Layout(hidden_width=3)
SPEC = ev.GenomeSpec(LAYOUT, fixed=(True, True, False), fixed_value=(0.0, 0.0, 0.0))
HYPER = ev.Hyper(jnp.float64(0.1), jnp.float64(0.1), jnp.asarray(True), jnp.float64(0.0))
TARGET = np.random.default_rng(3).uniform(-0.3, 0.3, LAYOUT.length)
TARGET[:3] = (0.0, 0.0, 0.55)


def bump(genomes) -> np.ndarray:
    """A smooth maximum at TARGET; exactly 0 (a 'failure', tied) far from it."""
    d2 = np.sum((np.asarray(genomes) - TARGET) ** 2, axis=-1) / 0.05
    return np.where(d2 < 40.0, 40.0 - d2, 0.0)


def _run_cma(s: CMAES, generations: int, key=0, fitness=bump):
    st = s.init(jax.random.PRNGKey(key))
    best = []
    for _ in range(generations):
        g, st = s.ask(st, SPEC, HYPER)
        st = s.tell(st, g, fitness(g))
        best.append(float(st.best_fitness))
    return st, best


def _assert_round_trips(strategy, state):
    """The state comes back bitwise from its checkpoint arrays and asks for the same genomes."""
    back = strategy.from_arrays(strategy.to_arrays(state))
    for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(back)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    g1, _ = strategy.ask(state, SPEC, HYPER)
    g2, _ = strategy.ask(back, SPEC, HYPER)
    np.testing.assert_array_equal(np.asarray(g1), np.asarray(g2))
    return back


# --- CMA-ES ------------------------------------------------------------------------------


def test_cmaes_climbs_a_bump_whose_rim_is_a_plateau_of_ties():
    """Most of the first samples score exactly 0 (one tied value): with distinct ranks CMA-ES
    still moves, and it ends near the maximum; the best never decreases."""
    s = CMAES(SPEC, popsize=16, sigma0=0.5, restarts="none")
    st, best = _run_cma(s, 150)
    assert np.all(np.diff(best) >= 0.0)
    assert best[-1] > 39.0
    assert bump(st.best_genome[None])[0] == pytest.approx(best[-1])


def test_cmaes_samples_are_repaired_into_the_bounds_and_pulled_back_inside():
    """An objective that wants mu_pp above its bound and C3 (fixed) elsewhere: every asked genome
    is in bounds, fixed genes are exactly their value, and the penalty keeps the distribution's
    mean near the bound instead of drifting away."""
    spec = ev.GenomeSpec(LAYOUT, fixed=(True, False, False), mu_pp_max=0.7)
    s = CMAES(spec, popsize=16, sigma0=0.5, restarts="none")

    def wants_out(g):
        g = np.asarray(g)
        return 10.0 + g[:, 2] - np.sum(g[:, 3:] ** 2, axis=1)

    st = s.init(jax.random.PRNGKey(1))
    for _ in range(120):
        g, st = s.ask(st, spec, HYPER)
        g = np.asarray(g)
        assert np.all(g[:, 0] == 0.0)
        assert np.all((g[:, 2] > 0.0) & (g[:, 2] < 0.7))
        assert np.all((g[:, 1] >= -np.pi) & (g[:, 1] < np.pi))
        st = s.tell(st, g, wants_out(g))
    centre, scale = s.frame
    mean_mu_pp = centre[2] + scale[2] * float(st.es.mean[2])
    assert 0.6 < mean_mu_pp < 0.8  # at the bound 0.7, not far beyond it
    assert float(st.best_genome[2]) > 0.69


def test_ipop_restart_doubles_the_population_after_a_stall():
    s = CMAES(SPEC, popsize=8, sigma0=0.3, restarts="ipop", stall_generations=5, stall_tol=1e9)
    st, _ = _run_cma(s, 12)
    assert s.popsize_of(st) >= 16 and int(st.restart.restart_counter) >= 1
    g, _ = s.ask(st, SPEC, HYPER)
    assert g.shape == (s.popsize_of(st), LAYOUT.length)


def test_random_init_mean_starts_each_seed_and_each_restart_somewhere_new_in_the_box():
    """init_mean=random: the first mean and the mean after a restart are fresh uniform draws in
    the box (|x| <= 1), different per seed and per restart; centre starts every run at x = 0, and
    the same seed draws the same means."""
    kw = dict(popsize=8, sigma0=0.3, restarts="ipop", stall_generations=4, stall_tol=1e9)
    s = CMAES(SPEC, init_mean="random", **kw)
    m1, m2 = (np.asarray(s.init(jax.random.PRNGKey(k)).es.mean) for k in (1, 2))
    assert np.all(np.abs(m1) <= 1.0) and np.abs(m1 - m2).min() > 0.0
    assert np.abs(m1).mean() == pytest.approx(0.5, abs=0.1)  # uniform on [-1, 1]
    np.testing.assert_array_equal(m1, np.asarray(s.init(jax.random.PRNGKey(1)).es.mean))
    assert np.all(np.asarray(CMAES(SPEC, **kw).init(jax.random.PRNGKey(1)).es.mean) == 0.0)
    st = s.init(jax.random.PRNGKey(1))
    for _ in range(6):  # the stall test restarts after 4 generations
        before = int(st.restart.restart_counter)
        g, st = s.ask(st, SPEC, HYPER)
        st = s.tell(st, g, bump(g))
        if int(st.restart.restart_counter) > before:
            break
    assert int(st.restart.restart_counter) == 1
    restarted = np.asarray(st.es.mean)
    assert np.all(np.abs(restarted) <= 1.0) and np.abs(restarted - m1).min() > 0.0


def test_bipop_restarts_alternate_population_regimes():
    s = CMAES(SPEC, popsize=8, sigma0=0.3, restarts="bipop", stall_generations=3, stall_tol=1e9)
    st = s.init(jax.random.PRNGKey(2))
    sizes = []
    for _ in range(40):
        g, st = s.ask(st, SPEC, HYPER)
        st = s.tell(st, g, bump(g))
        sizes.append(s.popsize_of(st))
    assert int(st.restart.restart_counter) >= 3
    assert max(sizes) > 8  # a large regime ran


def test_cmaes_state_round_trips_through_arrays_bitwise_after_a_restart():
    s = CMAES(SPEC, popsize=8, sigma0=0.3, restarts="ipop", stall_generations=4, stall_tol=1e9)
    st, _ = _run_cma(s, 7)
    assert s.popsize_of(st) > 8
    back = _assert_round_trips(s, st)
    assert sigma_of(back) == sigma_of(st)


# --- portfolio ----------------------------------------------------------------------------


def smooth(genomes) -> np.ndarray:
    """A smooth maximum of 100 at TARGET with no plateau (reachable from anywhere in the box)."""
    return 100.0 - np.sum((np.asarray(genomes) - TARGET) ** 2, axis=-1)


def _run_portfolio(p: Portfolio, generations: int, key=0, fitness=smooth):
    st = p.init(jax.random.PRNGKey(key))
    for _ in range(generations):
        g, st = p.ask(st, SPEC, HYPER)
        st = p.tell(st, g, fitness(g))
    return st


def test_portfolio_halves_at_its_budget_shares_keeping_the_runs_that_found_most():
    """4 runs of lambda 8 over a 640-evaluation budget halved at 0.25 and 0.5: 4 runs until 160
    evaluations, then the 2 whose best J is highest, then 1; the portfolio's best never
    decreases and ends near the maximum."""
    cma = CMAES(SPEC, popsize=8, sigma0=0.3, restarts="none")
    p = Portfolio(cma, instances=4, halve_at=(0.25, 0.5), budget=640)
    st = p.init(jax.random.PRNGKey(3))
    sizes, best, steps = [], [], 0
    while int(st.evaluations) < 640:
        ids, run_best = np.asarray(st.ids), np.asarray(st.run_best)
        g, st = p.ask(st, SPEC, HYPER)
        assert g.shape == (8 * len(ids), LAYOUT.length)
        f = smooth(g)
        st = p.tell(st, g, f)
        sizes.append(len(st.ids))
        best.append(float(st.best_fitness))
        if len(st.ids) < len(ids):  # the better half by the bests this generation included
            steps += 1
            now = np.maximum(run_best, f.reshape(len(ids), 8).max(axis=1))
            want = np.sort(ids[np.argsort(-now)[: (len(ids) + 1) // 2]])
            np.testing.assert_array_equal(np.asarray(st.ids), want)
    assert sizes[:4] == [4] * 4 and sizes[5:9] == [2] * 4 and sizes[-1] == 1
    assert steps == int(st.halvings) == 2 and int(st.evaluations) == 160 + 160 + 320
    assert np.all(np.diff(best) >= 0.0) and best[-1] > 99.0


@pytest.mark.parametrize(
    "instances, popsize, halve_at, runs",
    [
        (4, 8, (0.25, 0.5), [4] * 5 + [2] * 5 + [1] * 10),  # portfolio.yaml's shape
        (8, 4, (0.25, 0.5, 0.75), [8] * 5 + [4] * 5 + [2] * 5 + [1] * 5),  # portfolio_wide.yaml's
    ],
)
def test_regrow_keeps_the_generation_size_and_round_trips_bitwise(
    instances, popsize, halve_at, runs
):
    """regrow: K runs of lambda, then K / 2 of 2 lambda, ... down to one run of K lambda, each
    still improving its own best; the state after each halving comes back bitwise from its
    arrays."""
    cma = CMAES(SPEC, popsize=popsize, sigma0=0.3, restarts="none")
    p = Portfolio(cma, instances=instances, halve_at=halve_at, budget=640, regrow=True)
    st = p.init(jax.random.PRNGKey(3))
    shapes = []
    while int(st.evaluations) < 640:
        g, st = p.ask(st, SPEC, HYPER)
        shapes.append((len(st.ids), g.shape[0]))
        st = p.tell(st, g, smooth(g))
        if len(shapes) % 5 == 3 and len(st.ids) > 1:
            _assert_round_trips(p, st)
    assert {n for _, n in shapes} == {instances * popsize}
    assert [k for k, _ in shapes] == runs
    assert float(st.best_fitness) > 99.0


def test_a_surviving_run_draws_the_samples_it_would_draw_alone():
    """Run k's random stream depends on its index only: after run 0 is dropped, run 1's samples
    are those it draws in a portfolio that keeps everyone."""
    cma = CMAES(SPEC, popsize=6, sigma0=0.3, restarts="none")
    p = Portfolio(cma, instances=3, halve_at=(), budget=10**6)
    st = _run_portfolio(p, 3)
    dropped = halve(st._replace(run_best=jnp.asarray([0.0, 2.0, 1.0])))
    np.testing.assert_array_equal(np.asarray(dropped.ids), [1, 2])
    g_all, _ = p.ask(st, SPEC, HYPER)
    g_two, _ = p.ask(dropped, SPEC, HYPER)
    np.testing.assert_array_equal(np.asarray(g_two), np.asarray(g_all)[6:])


def test_a_portfolio_generation_is_each_runs_own_evosax_step_on_its_documented_stream():
    """ask and tell (one compiled program each per generation) against evosax with the keys
    search/portfolio.py documents, fold_in(fold_in(fold_in(key, stream), g), id): the samples
    and genomes of evosax's ask run by run, bitwise; the states of evosax's tell batched over
    the runs (as the portfolio always ran it), bitwise, and run by run to rounding."""
    from sombrero_jax.search.cmaes import ASK_STREAM, TELL_STREAM, evosax_cma

    cma = CMAES(SPEC, popsize=6, sigma0=0.3, restarts="none")
    p = Portfolio(cma, instances=3, halve_at=(), budget=10**6)
    st = halve(_run_portfolio(p, 2)._replace(run_best=jnp.asarray([0.0, 2.0, 1.0])))
    es = evosax_cma(6, cma.dims, False)
    g = int(st.generation) + 1

    def key(stream, run):
        return jax.random.fold_in(jax.random.fold_in(jax.random.fold_in(st.key, stream), g), run)

    genomes, asked = p.ask(st, SPEC, HYPER)
    fit = smooth(genomes)
    told = p.tell(asked, genomes, fit)
    ranks, afters, keys = [], [], []
    for row, run in enumerate(np.asarray(st.ids)):
        one = jax.tree.map(lambda a, r=row: a[r], st.es)
        x, after_ask = es.ask(key(ASK_STREAM, run), one, st.es_params)
        rows = slice(6 * row, 6 * row + 6)
        np.testing.assert_array_equal(np.asarray(asked.last_x[row]), np.asarray(x))
        np.testing.assert_array_equal(
            np.asarray(genomes[rows]), np.asarray(cma.decode(x, 0.0, SPEC))
        )
        ranks.append(cma.ranks(np.asarray(x), np.asarray(genomes[rows]), np.asarray(fit)[rows]))
        afters.append(after_ask)
        keys.append(key(TELL_STREAM, run))
        ref, _ = es.tell(keys[-1], x, jnp.asarray(ranks[-1]), after_ask, st.es_params)
        for a, b in zip(jax.tree.leaves(ref), jax.tree.leaves(told.es)):
            np.testing.assert_allclose(np.asarray(b[row]), np.asarray(a), rtol=1e-12, atol=1e-15)
    batched = jax.jit(jax.vmap(es.tell, in_axes=(0, 0, 0, 0, None)))
    stacked = jax.tree.map(lambda *a: jnp.stack(a), *afters)
    ref, _ = batched(
        jnp.stack(keys), asked.last_x, jnp.asarray(np.stack(ranks)), stacked, st.es_params
    )
    for a, b in zip(jax.tree.leaves(ref), jax.tree.leaves(told.es)):
        np.testing.assert_array_equal(np.asarray(b), np.asarray(a))


def test_the_host_side_encoding_of_the_ranking_is_xlas_bit_for_bit():
    """The tell ranks its samples against genomes encoded in numpy (``encode_np``); XLA on CPU
    divides by the scale as a multiplication by its reciprocal, and so must the numpy copy, or
    the ranks (and a run's path) change in the last bit. A JAX upgrade that divides otherwise
    fails here."""
    cma = CMAES(SPEC, popsize=6, sigma0=0.3, restarts="none")
    g = np.random.default_rng(5).uniform(-8.0, 8.0, (512, cma.dims))
    np.testing.assert_array_equal(cma.encode_np(g), np.asarray(cma.encode(g)))
    centre, scale = cma.frame
    assert np.any((g - centre) / scale != cma.encode_np(g))  # the division itself differs


def test_a_lazy_portfolio_decomposes_each_covariance_every_gap_generations_and_samples_from_it():
    """lazy_decomposition: the gap is purecma's 0.5 / ((c_1 + c_mu) * D) generations with
    evosax's rates (4 here); a generation that decomposes asks exactly what evosax asks; one
    between keeps B, D and C as they were and draws its samples as evosax does from the last
    decomposition (its key, its z, mean + sigma B diag(D) z); and the runs still climb
    the smooth bump about as far as with a decomposition in every ask."""
    from sombrero_jax.search.cmaes import ASK_STREAM, evosax_cma

    cma = CMAES(SPEC, popsize=6, sigma0=0.3, restarts="none")
    lazy = Portfolio(cma, instances=3, halve_at=(), budget=10**6, lazy_decomposition=True)
    eager = Portfolio(cma, instances=3, halve_at=(), budget=10**6)
    es = evosax_cma(6, cma.dims, False)
    rates = float(es.default_params.c_1) + float(es.default_params.c_mu)
    assert lazy.decomposition_gap() == int(0.5 / (rates * cma.dims)) == 4
    assert eager.decomposition_gap() == 1
    st = lazy.init(jax.random.PRNGKey(1))
    for g in range(1, 7):  # generations 1 and 5 decompose
        genomes, asked = lazy.ask(st, SPEC, HYPER)
        ref_genomes, ref = eager.ask(st, SPEC, HYPER)
        if g in (1, 5):
            np.testing.assert_array_equal(np.asarray(genomes), np.asarray(ref_genomes))
            for a, b in zip(jax.tree.leaves(asked.es), jax.tree.leaves(ref.es)):
                np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        else:
            assert np.any(np.asarray(genomes) != np.asarray(ref_genomes))
            for name in ("B", "D", "C"):
                np.testing.assert_array_equal(getattr(asked.es, name), getattr(st.es, name))
            k = jax.random.fold_in(jax.random.fold_in(st.key, ASK_STREAM), g)
            for row in range(3):  # evosax's sampling (Eqs. 38-40) with the stored B and D
                one = jax.tree.map(lambda a, r=row: np.asarray(a[r]), st.es)
                z = np.asarray(jax.random.normal(jax.random.fold_in(k, row), (6, cma.dims)))
                x = one.mean + one.std * (z @ np.diag(one.D).T) @ one.B.T
                np.testing.assert_allclose(asked.last_x[row], x, rtol=1e-12, atol=1e-12)
        st = lazy.tell(asked, genomes, smooth(genomes))
    best_lazy = float(_run_portfolio(lazy, 60).best_fitness)
    best_eager = float(_run_portfolio(eager, 60).best_fitness)
    assert best_lazy > 99.0 and abs(best_lazy - best_eager) < 0.5


def test_portfolio_runs_start_from_different_means_inside_the_box_and_a_seed_repeats():
    p = Portfolio(CMAES(SPEC, popsize=4, restarts="none"), instances=4)
    m = np.asarray(p.init(jax.random.PRNGKey(1)).es.mean)
    assert m.shape == (4, LAYOUT.length) and np.all(np.abs(m) <= 1.0)
    assert np.abs(m[0] - m[1]).min() > 0.0
    np.testing.assert_array_equal(m, np.asarray(p.init(jax.random.PRNGKey(1)).es.mean))
    assert np.abs(m - np.asarray(p.init(jax.random.PRNGKey(2)).es.mean)).min() > 0.0


def test_portfolio_state_round_trips_through_arrays_bitwise_after_a_halving():
    cma = CMAES(SPEC, popsize=4, sigma0=0.3, restarts="none")
    p = Portfolio(cma, instances=4, halve_at=(0.3,), budget=100)
    st = _run_portfolio(p, 4)
    assert len(st.ids) == 2
    _assert_round_trips(p, st)


# --- islands ------------------------------------------------------------------------------


def test_an_island_evolves_exactly_as_a_lone_ga_with_its_key():
    """Without migration, island k is the published GA seeded with fold_in(key, k)."""
    isl = Islands(SPEC, n_islands=3, island_size=8, migrate_every=0)
    st = isl.init(jax.random.PRNGKey(5))
    g0 = isl.initial(st)
    st = isl.tell(st, g0, bump(g0))
    lone = ev.init(jax.random.fold_in(jax.random.PRNGKey(5), 2), SPEC, 8)
    lone = ev.tell(lone, lone.population, jnp.asarray(bump(lone.population)))
    for _ in range(4):
        off, st = isl.ask(st, SPEC, HYPER)
        st = isl.tell(st, off, bump(off))
        o, lone = ev.ask(lone, SPEC, HYPER)
        lone = ev.tell(lone, o, jnp.asarray(bump(o)))
    np.testing.assert_array_equal(np.asarray(st.islands.population[2]), np.asarray(lone.population))
    assert float(st.best_fitness) == float(jnp.max(st.islands.best_fitness))


def test_ring_migration_sends_each_best_to_the_next_islands_worst():
    isl = Islands(SPEC, n_islands=3, island_size=4, migrate_every=1)
    st = isl.init(jax.random.PRNGKey(0))
    g0 = isl.initial(st)
    fit = np.arange(12, dtype=np.float64)  # island k holds 4k..4k+3; its best is its last row
    st = st._replace(islands=st.islands._replace(fitness=jnp.asarray(fit.reshape(3, 4))))
    moved = migrate(st.islands, 1)
    pop, f = np.asarray(moved.population), np.asarray(moved.fitness)
    for k in range(3):
        src = (k - 1) % 3
        assert f[k, 0] == 4 * src + 3  # the worst row (row 0) now holds island k-1's best
        np.testing.assert_array_equal(pop[k, 0], np.asarray(g0).reshape(3, 4, -1)[src, 3])
    assert float(jnp.max(moved.best_fitness)) >= 11.0


# --- config -------------------------------------------------------------------------------


def test_each_case_defaults_to_the_strategy_that_won_its_benchmark_and_the_cli_overrides_it():
    """direct: the CMA-ES portfolio (16 runs of lambda 16, four halvings, lazy decompositions, the
    launch hold 10 %) at 640,000 evaluations; jga: the wide portfolio (8 runs of lambda 32, three
    halvings, a decomposition in every ask, the launch hold 30 %) at the same budget
    (docs/optimiser.md); a strategy group or name on the command line still wins over the case's
    choice."""
    direct, jga = load_config("direct", []).evolution, load_config("jga", []).evolution
    assert (direct.strategy, direct.budget_evals) == ("portfolio", 640_000)
    assert (direct.cmaes.popsize, direct.portfolio.instances) == (16, 16)
    assert list(direct.portfolio.halve_at) == [0.2, 0.4, 0.6, 0.8] and direct.portfolio.regrow
    assert direct.portfolio.lazy_decomposition and not jga.portfolio.lazy_decomposition
    assert direct.launch_hold_fraction == 0.1  # the free launch genes released early
    assert (jga.strategy, jga.budget_evals, jga.launch_hold_fraction) == ("portfolio", 640_000, 0.3)
    assert (jga.cmaes.popsize, jga.portfolio.instances) == (32, 8)
    assert list(jga.portfolio.halve_at) == [0.25, 0.5, 0.75] and jga.portfolio.regrow
    ga = load_config("jga", ["evolution/strategy=ga"]).evolution
    assert (ga.strategy, ga.population_size, ga.generations) == ("ga", 512, 5000)
    assert load_config("jga", ["evolution/strategy=cmaes"]).evolution.budget_evals == 640_000
    assert load_config("jga", ["evolution.strategy=islands"]).evolution.strategy == "islands"


def test_strategy_settings_are_checked_before_anything_compiles():
    with pytest.raises(ConfigError, match=r"^evolution\.strategy='de' is invalid: allowed"):
        load_config("direct", ["evolution.strategy=de"])
    with pytest.raises(ConfigError, match=r"evolution\.population_size=100 .*multiple of 2 \* "):
        load_config("direct", ["evolution/strategy=islands", "evolution.population_size=100"])
    with pytest.raises(ConfigError, match=r"evolution\.cmaes\.restarts='lpop'"):
        load_config("direct", ["evolution.cmaes.restarts=lpop"])
    with pytest.raises(
        ConfigError, match=r"evolution\.portfolio\.halve_at=\[0\.75, 0\.5\] .*increasing"
    ):
        load_config("direct", ["evolution.portfolio.halve_at=[0.75,0.5]"])
    with pytest.raises(ConfigError, match=r"evolution\.portfolio\.halve_at.*1\.5"):
        load_config("direct", ["evolution.portfolio.halve_at=[0.5,1.5]"])
    with pytest.raises(ConfigError, match=r"evolution\.portfolio\.instances=1 "):
        load_config("direct", ["evolution.portfolio.instances=1"])


def test_strategy_groups_set_their_measured_budgets():
    cma = load_config("direct", ["evolution/strategy=cmaes"])
    assert cma.evolution.strategy == "cmaes" and cma.evolution.budget_evals == 640_000
    assert cma.evolution.cmaes.popsize == 128
    ga = load_config("direct", ["evolution/strategy=ga"])
    assert (ga.evolution.population_size, ga.evolution.generations) == (512, 5000)
    assert ga.evolution.budget_evals == 0 and ga.evolution.continuation_fraction == 0.5
    assert isinstance(strategy_of(ga, spec_of(ga)), ev.GA)


def test_start_line_describes_each_strategys_settings():
    """The run's first line names what the config built (strategy.describe())."""
    texts = {}
    kept = ["evolution.portfolio.halve_at=[]", "evolution.portfolio.regrow=false"]
    for name, group, extra in (
        ("ga", "ga", []),
        ("islands", "islands", []),
        ("cmaes", "cmaes", ["evolution.cmaes.restarts=none"]),
        ("portfolio", "portfolio", []),
        ("portfolio_wide", "portfolio_wide", []),
        ("portfolio_kept", "portfolio", kept),
    ):
        cfg = load_config("direct", [f"evolution/strategy={group}", *extra])
        texts[name] = strategy_of(cfg, spec_of(cfg)).describe()
    assert texts["ga"] == "population 512"
    assert texts["islands"].startswith("4 islands of 128")
    assert texts["cmaes"] == "lambda 128 (no restarts)"
    assert texts["portfolio"] == (
        "16 CMA-ES runs of lambda 16, the worse half dropped at 0.2, 0.4, 0.6, 0.8 of the budget, "
        "the survivors' lambda grown to keep 256 samples per generation, covariances decomposed "
        "every 9 generations at lambda 16"
    )
    assert texts["portfolio_wide"] == (
        "8 CMA-ES runs of lambda 32, the worse half dropped at 0.25, 0.5, 0.75 of the budget, "
        "the survivors' lambda grown to keep 256 samples per generation"
    )
    assert texts["portfolio_kept"] == (
        "16 CMA-ES runs of lambda 16, none dropped, covariances decomposed every 9 generations at "
        "lambda 16"
    )


def test_launch_hold_fixes_free_c3_and_angle_at_zero_only():
    free = load_config("direct", [])
    held = hold_spec_of(free, spec_of(free))
    assert held.fixed == (True, True, False) and held.fixed_value[:2] == (0.0, 0.0)
    fixed = load_config("direct", ["initial.c3=0", "initial.launch_angle=0"])
    assert hold_spec_of(fixed, spec_of(fixed)) is None
    off = load_config("direct", ["evolution.launch_hold_fraction=0"])
    assert hold_spec_of(off, spec_of(off)) is None


# --- optimize mode with each strategy -------------------------------------------------------

SMALL = {
    "cmaes": [
        "evolution/strategy=cmaes",
        "evolution.cmaes.popsize=8",
        "evolution.budget_evals=96",
        "evolution.generations=12",
    ],
    "portfolio": [
        "evolution/strategy=portfolio",
        "evolution.cmaes.popsize=4",
        "evolution.portfolio.instances=2",
        "evolution.portfolio.halve_at=[0.5]",
        "evolution.budget_evals=96",
        "evolution.generations=12",
    ],
    "islands": [
        "evolution/strategy=islands",
        "evolution.population_size=16",
        "evolution.islands.n_islands=2",
        "evolution.islands.migrate_every=2",
        "evolution.generations=10",
    ],
}
COMMON = ["evolution.report=false", "checkpoint_every=2", "seed=4"]


@pytest.fixture(scope="module")
def strategy_runs(tmp_path_factory):
    """One uninterrupted small run of each strategy (launch genes free, held at first)."""
    out = {}
    for name, ov in SMALL.items():
        d = tmp_path_factory.mktemp(f"run_{name}")
        out[name] = (d, optimize.main(load_config("direct", ov + COMMON), d))
    return out


@pytest.mark.parametrize("name", sorted(SMALL))
def test_each_strategy_counts_its_evaluations_and_never_loses_the_best(strategy_runs, name):
    d, out = strategy_runs[name]
    hist = read_csv(d / "history.csv")
    assert np.all(np.diff(hist["evaluations"]) > 0)
    assert out["evaluations"] == int(hist["evaluations"][-1])
    if name == "cmaes":
        assert out["evaluations"] == 96  # 12 generations of lambda = 8, nothing before
    elif name == "portfolio":  # 6 generations of 2 runs of 4, then 6 of the better one at 8
        assert out["evaluations"] == 96 and len(hist["evaluations"]) == 6 + 6
    else:
        assert out["evaluations"] == 16 + 10 * 8
    # with launch genes free the launch hold runs first: C3 = angle = 0 in its best genomes
    genome, meta = load_genome(d / "best_genome.json")
    assert meta["strategy"] == name and meta["evaluations"] == out["evaluations"]
    after_hold = hist["best_rank"][np.argmax(hist["evaluations"] >= 0.3 * out["evaluations"]) :]
    assert np.all(np.diff(after_hold) >= 0.0)
    assert genome.shape == (spec_of(load_config("direct")).length,)


@pytest.mark.parametrize("name", ["cmaes", "portfolio"])
def test_a_warm_started_evosax_run_never_ends_below_its_start(name, tmp_path):
    """cmaes / portfolio sample around a warm start without evaluating it; the run evaluates it
    once (counted) and keeps it, so a few generations at the warm start's small step cannot end
    below the best single run they start from (free_direct.json, 2,449.1 kg)."""
    ov = [o for o in SMALL[name] if not o.startswith("evolution.budget_evals")]
    cfg = load_config(
        "direct", [*ov, "evolution.budget_evals=16", "init.genome=free_direct.json", *COMMON]
    )
    out = optimize.main(cfg, tmp_path)
    assert out["evaluations"] == 16 + 1
    genome = load_genome(schema.best_genome_path("direct"))[0][None]
    rtol = cfg.evolution.screen_rtol
    warm = evaluate_population(cfg, genome, rtol=rtol, atol=cfg.evolution.screen_atol)
    assert out["payload_screen_kg"] >= float(warm.payload_kg[0]) - 1e-6
    assert out["payload_screen_kg"] > 2440.0


@pytest.mark.parametrize("name", sorted(SMALL))
def test_each_strategy_resumes_bitwise_after_ctrl_c(strategy_runs, name, tmp_path):
    d0, _ = strategy_runs[name]
    cfg = load_config("direct", SMALL[name] + COMMON)
    out = optimize.main(cfg, tmp_path, evaluate=interrupted_at_call(6))
    assert out["interrupted"]
    optimize.main(load_config("direct", [f"resume={tmp_path}"]), tmp_path / "unused")
    assert (tmp_path / "best_genome.json").read_bytes() == (d0 / "best_genome.json").read_bytes()
    np.testing.assert_array_equal(
        read_csv(tmp_path / "history.csv")["best_rank"], read_csv(d0 / "history.csv")["best_rank"]
    )


@pytest.mark.parametrize("name", ["cmaes", "portfolio"])
def test_evosax_strategies_resume_bitwise_after_sigkill(strategy_runs, name, tmp_path):
    """(The GA's SIGKILL test is in test_optimize.py; islands share its state code.)"""
    d0, _ = strategy_runs[name]
    env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(tmp_path / "jax_cache"))
    killed = tmp_path / "killed"
    args = SMALL[name] + COMMON + [f"hydra.run.dir={killed}"]
    cmd = [sys.executable, "-m", "sombrero_jax.run", "+case=direct", *args]
    with open(tmp_path / "killed.log", "w") as log:
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + 240
    ckpt = killed / optimize.CHECKPOINT
    try:
        while True:
            assert proc.poll() is None, (tmp_path / "killed.log").read_text()
            assert time.monotonic() < deadline
            if ckpt.is_file():
                with np.load(ckpt) as z:
                    if int(z["generation"]) >= 2:
                        break
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert not (killed / "best_genome.json").exists()
    cmd = [sys.executable, "-m", "sombrero_jax.run", "+case=direct", f"resume={killed}"]
    cmd.append(f"hydra.run.dir={tmp_path / 'resumed'}")
    with open(tmp_path / "resumed.log", "w") as log:
        rc = subprocess.call(cmd, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT, env=env)
    assert rc == 0, (tmp_path / "resumed.log").read_text()
    assert (killed / "best_genome.json").read_bytes() == (d0 / "best_genome.json").read_bytes()
    summary = json.loads((killed / "best_genome.json").read_text())
    assert summary["evaluations"] == 96


def test_memetic_polish_is_charged_to_the_budget_and_never_loses_the_best(tmp_path, capsys):
    """A warm-started GA with a polish every 24 evaluations: the polish line appears, each one
    charges top_k * steps * step_cost_evals + 3 evaluations, and the best never decreases."""
    cfg = load_config(
        "direct",
        [
            "evolution/strategy=ga",
            "evolution.population_size=16",
            "evolution.generations=4",
            "evolution.report=false",
            "initial.c3=0",
            "initial.launch_angle=0",
            f"init.genome={schema.published_genome_path('direct')}",
            "evolution.memetic.every_evals=24",
            "evolution.memetic.steps=2",
            "evolution.memetic.step_cost_evals=5",
        ],
    )
    out = optimize.main(cfg, tmp_path)
    log = capsys.readouterr().out
    polishes = log.count("memetic polish of the top 1 (2 steps, 13 evaluations charged)")
    assert polishes >= 1
    assert out["evaluations"] == 16 + 4 * 8 + 13 * polishes
    hist = read_csv(tmp_path / "history.csv")
    assert np.all(np.diff(hist["best_rank"]) >= 0.0) and out["fitness_screen"] >= 5.5
