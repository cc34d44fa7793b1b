"""The GA operators and strategy of sombrero_jax.search.ga
(pure functions; synthetic fitness, no ODE)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax.app.adapters import schedule_of, spec_of
from sombrero_jax.app.schema import load_config
from sombrero_jax.model.genome import N_INITIAL, Layout
from sombrero_jax.search import ga as ev

LAYOUT = Layout()
SPEC = ev.GenomeSpec(LAYOUT)
TARGET = (
    jnp.asarray(np.random.default_rng(7).uniform(-0.3, 0.3, LAYOUT.length))
    .at[:3]
    .set(jnp.asarray([20.0, -0.1, 0.55]))
)


def synthetic_fitness(genomes):
    """A smooth bump (no ODE); 0 far from TARGET so that re-initialisation is exercised too."""
    d2 = jnp.sum(
        ((genomes - TARGET) / jnp.asarray(SPEC.init_bounds[1] - SPEC.init_bounds[0])) ** 2, axis=-1
    )
    return jnp.where(d2 < 60.0, 60.0 - d2, 0.0)


def _schedule(p_m=0.1, sigma_m=0.1, switch=5):
    f = jnp.float64
    return ev.Schedule(
        ev.Hyper(f(p_m), f(sigma_m), jnp.asarray(True)),
        ev.Hyper(f(0.05), f(0.05), jnp.asarray(True)),
        jnp.int32(switch),
    )


def _evaluated(seed, n=32, spec=SPEC):
    s = ev.init(jax.random.PRNGKey(seed), spec, n)
    return ev.tell(s, s.population, synthetic_fitness(s.population))


def _node_rows():
    """Gene indices of every crossover node: the launch node, then Layout.node_index rows."""
    rows = [np.arange(N_INITIAL)]
    rows += [r[r >= 0] for r in LAYOUT.node_index]
    return rows


# --- genes -------------------------------------------------------------------


def test_spec_of_config_fixes_initial_conditions():
    cfg = load_config("direct", ["initial.c3=0", "initial.launch_angle=0", "spacecraft.mu_s=0.35"])
    spec = spec_of(cfg)
    assert spec.fixed == (True, True, False) and spec.fixed_value[:2] == (0.0, 0.0)
    assert spec.mu_pp_max == pytest.approx(0.65)
    g = np.asarray(ev.random_genomes(jax.random.PRNGKey(0), spec, 500))
    assert np.all(g[:, 0] == 0.0) and np.all(g[:, 1] == 0.0)
    assert np.all((g[:, 2] >= 0.5) & (g[:, 2] <= 0.6))


def test_random_genomes_follow_the_published_initialisation():
    g = np.asarray(ev.random_genomes(jax.random.PRNGKey(1), SPEC, 4000))
    assert g.shape == (4000, LAYOUT.length)
    assert g[:, 0].min() >= 10.0 and g[:, 0].max() <= 40.0
    assert g[:, 1].min() >= -np.radians(10.0) and g[:, 1].max() <= 0.0
    assert g[:, 2].min() >= 0.5 and g[:, 2].max() <= 0.6
    lim = 1.0 / np.sqrt(LAYOUT.fan_in[N_INITIAL:])
    net = g[:, N_INITIAL:]
    assert np.all(np.abs(net) <= lim)
    # uniform on (-lim, lim): the extremes are reached
    assert np.all(np.abs(net).max(axis=0) > 0.98 * lim)


def test_constrain_enforces_bounds_of_free_initial_conditions():
    spec = ev.GenomeSpec(LAYOUT, mu_pp_max=0.7)
    g = np.zeros((4, LAYOUT.length))
    g[:, 0] = [-5.0, 0.0, 12.0, 1e3]
    g[:, 1] = [-4.0, 0.0, 3.5, -0.2]
    g[:, 2] = [-0.1, 0.0, 0.9, 0.55]
    c = np.asarray(ev.constrain(spec, jnp.asarray(g)))
    assert np.all(c[:, 0] >= 0.0) and c[0, 0] == 0.0 and c[2, 0] == 12.0
    assert np.all((c[:, 1] >= -np.pi) & (c[:, 1] < np.pi))
    np.testing.assert_allclose(
        np.cos(c[:, 1]), np.cos(g[:, 1]), atol=1e-12
    )  # wrapping keeps the angle
    assert np.all((c[:, 2] > 0.0) & (c[:, 2] < 0.7)) and c[3, 2] == 0.55
    fixed = ev.GenomeSpec(LAYOUT, fixed=(True, False, True), fixed_value=(3.0, 0.0, 0.5))
    c = np.asarray(ev.constrain(fixed, jnp.asarray(g)))
    assert np.all(c[:, 0] == 3.0) and np.all(c[:, 2] == 0.5)
    np.testing.assert_array_equal(c[:, N_INITIAL:], g[:, N_INITIAL:])


# --- crossover ---------------------------------------------------------------


_children = jax.jit(jax.vmap(ev.crossover, in_axes=(0, None, 0, 0)), static_argnums=1)
_kinds = jax.jit(jax.vmap(ev.crossover_weights, in_axes=(0, None)), static_argnums=1)
N_KIDS = 2000


def test_node_crossovers_move_whole_neurons():
    w = np.linspace(1.0, 2.0, LAYOUT.length)
    loser = np.linspace(-2.0, -1.0, LAYOUT.length)
    w[:3], loser[:3] = [20.0, -0.1, 0.55], [30.0, -0.05, 0.52]
    keys = jax.random.split(jax.random.PRNGKey(3), N_KIDS)
    kinds = np.asarray(_kinds(keys, SPEC)[0])
    kids = np.asarray(
        _children(
            keys,
            SPEC,
            jnp.asarray(np.tile(w, (N_KIDS, 1))),
            jnp.asarray(np.tile(loser, (N_KIDS, 1))),
        )
    )
    assert kids.shape == (N_KIDS, LAYOUT.length)
    # the four crossovers are drawn with equal probability
    np.testing.assert_allclose(np.bincount(kinds, minlength=4) / N_KIDS, 0.25, atol=0.04)
    share = (kids - loser) / (w - loser)  # 1 = the winner's gene, 0 = the loser's
    rows = _node_rows()
    node_share = np.stack([share[:, r[0]] for r in rows], axis=1)  # (kids, nodes)
    for k, r in enumerate(rows):  # one share per node: a node moves as a whole
        np.testing.assert_allclose(
            share[:, r], node_share[:, k : k + 1] * np.ones(len(r)), atol=1e-9
        )
    arith = kinds == ev.ARITHMETIC
    assert np.all((node_share[arith] >= 0.0) & (node_share[arith] <= 1.0))
    discrete = kids[~arith]
    assert np.all((discrete == w) | (discrete == loser))  # whole genes copied bit for bit
    from_w = node_share == 1.0
    for fw in from_w[
        kinds == ev.ONE_POINT
    ]:  # a prefix of nodes from the winner, the rest from the loser
        cut = int(fw.sum())
        assert 1 <= cut < SPEC.n_groups and fw[:cut].all()
    for fw in from_w[kinds == ev.NODE_RANGE]:  # one contiguous, non-empty range from the loser
        idx = np.flatnonzero(~fw)
        assert idx.size >= 1 and np.all(np.diff(idx) == 1)
    uni = from_w[kinds == ev.UNIFORM]
    assert uni.mean() == pytest.approx(0.5, abs=0.02)


def test_arithmetic_crossover_stays_inside_the_bounds():
    """A convex blend of two valid genomes keeps C3 >= 0 and mu_pp in (0, 1 - mu_s)."""
    keys = jax.random.split(jax.random.PRNGKey(4), N_KIDS)
    pop = ev.random_genomes(jax.random.PRNGKey(5), SPEC, 2 * N_KIDS)
    kids = np.asarray(_children(keys, SPEC, pop[:N_KIDS], pop[N_KIDS:]))
    assert np.all(kids[:, 0] >= 10.0) and np.all((kids[:, 2] >= 0.5) & (kids[:, 2] <= 0.6))


# --- mutation ----------------------------------------------------------------


def test_mutation_statistics_match_p_m_and_sigma_m():
    n, p_m, sigma = 4000, 0.1, 0.1
    g = np.full((n, LAYOUT.length), 0.4)
    g[:, 0], g[:, 1], g[:, 2] = 25.0, -0.5, 0.5  # launch genes above their floors
    new = np.asarray(ev.mutate(jax.random.PRNGKey(11), SPEC, jnp.asarray(g), p_m, sigma))
    assert new.shape == g.shape
    rel = new / g - 1.0
    hit = rel != 0.0
    assert hit.mean() == pytest.approx(p_m, abs=0.003)
    net, ic = rel[:, N_INITIAL:][hit[:, N_INITIAL:]], rel[:, :N_INITIAL][hit[:, :N_INITIAL]]
    assert net.mean() == pytest.approx(0.0, abs=0.002)
    assert net.std() == pytest.approx(sigma, rel=0.02)
    assert ic.std() == pytest.approx(sigma / 10, rel=0.06)  # launch genes use sigma_m / 10
    # Gaussian: about 68 % within one sigma
    assert np.mean(np.abs(net) < sigma) == pytest.approx(0.6827, abs=0.01)


def test_mutation_moves_zero_launch_genes_but_not_fixed_ones():
    g = np.zeros((4000, LAYOUT.length))
    g[:, 2] = 0.55
    new = np.asarray(ev.mutate(jax.random.PRNGKey(12), SPEC, jnp.asarray(g), 1.0, 0.1))
    assert np.mean(new[:, 0] > 0.0) == pytest.approx(
        0.5, abs=0.05
    )  # C3 = 0 moves up (or stays at its bound)
    assert np.all(new[:, 0] >= 0.0)
    assert new[:, 1].std() == pytest.approx(0.01 * ev.IC_FLOOR[1], rel=0.1)
    assert np.all(new[:, N_INITIAL:] == 0.0)  # network genes are purely multiplicative
    fixed = ev.GenomeSpec(LAYOUT, fixed=(True, True, False), fixed_value=(0.0, 0.0, 0.0))
    new = np.asarray(ev.mutate(jax.random.PRNGKey(12), fixed, jnp.asarray(g), 1.0, 0.1))
    assert np.all(new[:, :2] == 0.0) and np.all(new[:, 2] != 0.55)


# --- strategy ----------------------------------------------------------------


def test_ask_keeps_the_best_and_copies_every_winner():
    s = _evaluated(0)
    n = s.population.shape[0]
    offspring, nxt = ev.ask(s, SPEC, ev.hyper_at(_schedule(), 1))
    assert offspring.shape == (n // 2, LAYOUT.length)
    assert int(nxt.generation) == 1
    pop, fit = np.asarray(s.population), np.asarray(s.fitness)
    # row 0 is the best (it entered the first tournament and won it)
    np.testing.assert_array_equal(np.asarray(nxt.population[0]), pop[np.argmax(fit)])
    # winners are exact copies with their known fitness; offspring are pending
    winners = np.asarray(nxt.population[: n // 2])
    for row, f in zip(winners, np.asarray(nxt.fitness[: n // 2])):
        j = np.flatnonzero((pop == row).all(axis=1))
        assert j.size >= 1 and fit[j[0]] == f
    assert np.all(np.isnan(np.asarray(nxt.fitness[n // 2 :])))
    np.testing.assert_array_equal(np.asarray(nxt.population[n // 2 :]), np.asarray(offspring))


def test_pairs_of_failures_get_fresh_random_individuals():
    s = ev.init(jax.random.PRNGKey(1), SPEC, 32)
    s = ev.tell(s, s.population, jnp.zeros(32).at[5].set(1.0))  # one alive individual
    hyper = ev.hyper_at(_schedule(p_m=0.0), 1)
    offspring, nxt = ev.ask(s, SPEC, hyper)
    children, _ = ev.ask(s, SPEC, hyper._replace(reinit_failed=jnp.asarray(False)))
    off, children = np.asarray(offspring), np.asarray(children)
    dead = np.asarray(nxt.fitness[:16]) == 0.0
    assert dead.sum() == 15  # every pair but the one of the alive individual
    lo, hi = SPEC.init_bounds
    # the same draws, except that pairs of failures get a fresh random individual, not their child
    np.testing.assert_array_equal(off[~dead], children[~dead])
    assert np.all(np.any(off[dead] != children[dead], axis=1))
    assert np.all((off[dead] >= lo) & (off[dead] <= hi))
    old = np.asarray(s.population)
    assert not any((old == row).all(axis=1).any() for row in off[dead])


SCAN = 4  # generations per ev.run call in these tests (one compile)


def _loop(s, sch, n):
    for _ in range(n):
        genomes, s = ev.ask(s, SPEC, ev.hyper_at(sch, s.generation + 1))
        s = ev.tell(s, genomes, synthetic_fitness(genomes))
    return s


def _assert_same_state(a, b):
    for x, y in zip(a, b):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_elitism_best_never_decreases_and_scan_equals_ask_tell():
    s0 = _evaluated(2)
    sch = _schedule(switch=6)
    s, best = s0, []
    for _ in range(4):
        s, b = ev.run(s, SPEC, sch, synthetic_fitness, SCAN)
        best += list(np.asarray(b))
    assert np.all(np.diff(best) >= 0.0) and best[-1] > float(s0.best_fitness)
    assert float(s.best_fitness) == best[-1] == np.max(np.asarray(s.fitness))
    assert int(s.generation) == 4 * SCAN
    _assert_same_state(_loop(s0, sch, 4 * SCAN), s)


def test_same_seed_same_result_other_seed_differs():
    sch = _schedule()
    a, _ = ev.run(_evaluated(5), SPEC, sch, synthetic_fitness, SCAN)
    b, _ = ev.run(_evaluated(5), SPEC, sch, synthetic_fitness, SCAN)
    c, _ = ev.run(_evaluated(6), SPEC, sch, synthetic_fitness, SCAN)
    _assert_same_state(a, b)
    assert not np.array_equal(np.asarray(a.population), np.asarray(c.population))


def test_generations_depend_only_on_seed_and_generation():
    """Stopping after any generation and continuing from that state gives the same run (resume)."""
    sch = _schedule(switch=3)
    full, _ = ev.run(_evaluated(9), SPEC, sch, synthetic_fitness, SCAN)
    full, _ = ev.run(full, SPEC, sch, synthetic_fitness, SCAN)
    part = _loop(_evaluated(9), sch, 3)
    part = ev.GAState(*(jnp.asarray(np.asarray(x)) for x in part))  # a round trip through numpy
    rest = _loop(part, sch, 1)
    rest, _ = ev.run(rest, SPEC, sch, synthetic_fitness, SCAN)
    _assert_same_state(rest, full)


def test_warm_start_exact_copy_jittered_copies_and_random_rest():
    warm = np.asarray(TARGET)
    s = ev.init(jax.random.PRNGKey(0), SPEC, 32, jnp.asarray(warm), 0.25, 0.05)
    pop = np.asarray(s.population)
    np.testing.assert_array_equal(pop[0], warm)
    rel = pop[1:8] / warm - 1.0
    assert np.all(np.abs(rel) < 0.5) and np.all(rel[:, N_INITIAL:] != 0.0)
    assert rel[:, N_INITIAL:].std() == pytest.approx(0.05, rel=0.2)
    lim = 1.0 / np.sqrt(LAYOUT.fan_in[N_INITIAL:])
    assert np.all(np.abs(pop[8:, N_INITIAL:]) <= lim) and np.all(pop[8:, 0] >= 10.0)
    assert np.all(np.isnan(np.asarray(s.fitness)))


def test_schedule_switches_from_exploration_to_exploitation():
    sch = _schedule(p_m=0.1, sigma_m=0.2, switch=4)
    assert float(ev.hyper_at(sch, 4).sigma_m) == 0.2 and float(ev.hyper_at(sch, 5).sigma_m) == 0.05
    cfg = load_config("direct", ["evolution.generations=10", "evolution.explore_fraction=0.3"])
    sch = schedule_of(cfg.evolution)
    assert int(sch.switch) == 3
    assert float(ev.hyper_at(sch, 3).p_m) == cfg.evolution.p_m
    assert float(ev.hyper_at(sch, 4).p_m) == cfg.evolution.exploit_p_m


# --- continuation of fixed launch genes ---------------------------------------


def test_continuation_band_narrows_in_steps_to_the_fixed_value():
    cfg = load_config(
        "direct",
        [
            "evolution.generations=100",
            "evolution.continuation_fraction=0.4",
            "evolution.continuation_steps=4",
            "initial.c3=0",
            "initial.launch_angle=0",
        ],
    )
    sch = schedule_of(cfg.evolution)
    w = np.array([float(ev.release_at(sch, g)) for g in range(101)])
    assert w[0] == 1.0 and w[9] == 1.0 and w[10] == 0.75 and w[30] == 0.25 and w[39] == 0.25
    assert np.all(w[40:] == 0.0) and np.all(np.diff(w) <= 0.0)
    assert float(ev.hyper_at(sch, 25).release) == 0.5
    # off (the published GA, or a warm start): always 0
    for off in (
        schedule_of(load_config("direct", ["evolution.continuation_fraction=0"]).evolution),
        schedule_of(cfg.evolution, continuation=False),
    ):
        assert float(ev.release_at(off, 0)) == 0.0 and float(ev.hyper_at(off, 1).release) == 0.0


def test_constrain_keeps_released_genes_in_the_band_and_free_genes_untouched():
    spec = ev.GenomeSpec(LAYOUT, fixed=(True, True, False), fixed_value=(0.0, 0.0, 0.0))
    g = np.asarray(
        ev.random_genomes(jax.random.PRNGKey(3), SPEC, 400)
    )  # C3 in (10, 40), angle in (-10 deg, 0)
    for w in (1.0, 0.5, 0.1):
        c = np.asarray(ev.constrain(spec, jnp.asarray(g), w))
        assert np.all(
            (c[:, 0] >= 0.0) & (c[:, 0] <= 40.0 * w**2 + 1e-12)
        )  # C3 narrows with w^2 (v_inf with w)
        assert np.all(np.abs(c[:, 1]) <= np.radians(10.0) * w + 1e-12)
        np.testing.assert_array_equal(c[:, 2:], g[:, 2:])
        inside = g[:, 0] <= 40.0 * w**2
        np.testing.assert_array_equal(c[inside, 0], g[inside, 0])
    c = np.asarray(ev.constrain(spec, jnp.asarray(g), 0.0))
    assert np.all(c[:, :2] == 0.0)
    # mutation and fresh individuals respect the band too
    m = np.asarray(ev.mutate(jax.random.PRNGKey(4), spec, jnp.asarray(g), 1.0, 0.5, 0.5))
    assert np.all((m[:, 0] >= 0.0) & (m[:, 0] <= 10.0)) and np.all(
        np.abs(m[:, 1]) <= np.radians(5.0) + 1e-12
    )
    r = np.asarray(ev.random_genomes(jax.random.PRNGKey(5), spec, 200, 0.5))
    assert np.all(r[:, 0] <= 10.0) and r[:, 0].std() > 0.0


def test_rebase_forgets_fitness_and_best_of_the_wider_band():
    spec = ev.GenomeSpec(LAYOUT, fixed=(True, False, False), fixed_value=(0.0, 0.0, 0.0))
    s = ev.init(jax.random.PRNGKey(0), spec, 16, release=1.0)
    s = ev.tell(s, s.population, synthetic_fitness(s.population) + 1.0)
    assert float(s.best_fitness) > 0.0
    r = ev.rebase(s, spec, 0.25)
    assert np.all(np.isnan(np.asarray(r.fitness))) and float(r.best_fitness) == -np.inf
    assert np.all(np.asarray(r.population)[:, 0] <= 40.0 * 0.25**2)
    np.testing.assert_array_equal(np.asarray(r.population)[:, 1:], np.asarray(s.population)[:, 1:])
    assert int(r.generation) == int(s.generation)


def test_scan_run_with_continuation_equals_the_host_loop_and_ends_fixed():
    spec = ev.GenomeSpec(LAYOUT, fixed=(True, True, False), fixed_value=(0.0, 0.0, 0.0))
    f = jnp.float64
    sch = ev.Schedule(
        ev.Hyper(f(0.1), f(0.1), jnp.asarray(True)),
        ev.Hyper(f(0.05), f(0.05), jnp.asarray(True)),
        jnp.int32(6),
        release_until=jnp.int32(6),
        release_steps=jnp.int32(3),
    )
    s0 = ev.init(jax.random.PRNGKey(9), spec, 32, release=ev.release_at(sch, 0))
    s0 = ev.tell(s0, s0.population, synthetic_fitness(s0.population))
    assert np.asarray(s0.population)[:, 0].max() > 10.0  # released: C3 up to 40 km^2/s^2
    s, best = ev.run(s0, spec, sch, synthetic_fitness, 8)
    h = s0
    for _ in range(8):
        g = int(h.generation) + 1
        if float(ev.release_at(sch, g)) < float(ev.release_at(sch, g - 1)):
            h = ev.rebase(h, spec, ev.release_at(sch, g))
            h = ev.tell(h, h.population, synthetic_fitness(h.population))
        genomes, h = ev.ask(h, spec, ev.hyper_at(sch, g))
        h = ev.tell(h, genomes, synthetic_fitness(genomes))
    _assert_same_state(h, s)
    assert np.all(np.asarray(s.population)[:, :2] == 0.0) and np.all(
        np.diff(np.asarray(best)[6:]) >= 0.0
    )
