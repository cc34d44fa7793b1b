"""The fixed-size evaluation bucket (solve/batch.py): one compiled program for every population
size, padding that changes no genome's numbers, failures that stay local, and the split of a
bucket over two CPU devices.

A small layout keeps it fast: 64 save points and a bucket of 128 genomes (64 per device on two
devices: the lane pool's production width; padding costs no integration, so a big bucket is cheap),
and populations of 3, 40, 128 and 133: partly filled, exactly one bucket, one and a bit.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax.app.adapters import make_params, spec_of, static_of
from sombrero_jax.search import ga as ev
from sombrero_jax.solve import batch
from sombrero_jax.solve.batch import evaluate_batch, evaluate_batch_stats, evaluate_core

BUCKET = 128
SIZES = (3, 40, BUCKET, BUCKET + 5)
SCREEN = 1e-7  # evolution.screen_rtol default
NAN_ROW = 7


def _np(m) -> dict[str, np.ndarray]:
    return {k: np.asarray(v) for k, v in m._asdict().items()}


def _assert_rows_equal(a: dict, b: dict, rows_a, rows_b) -> None:
    """Bitwise equal (NaN where NaN) in every field."""
    for k in a:
        np.testing.assert_array_equal(a[k][rows_a], b[k][rows_b], err_msg=k)


@pytest.fixture(scope="module")
def setup(cfg_direct, published_genomes):
    """(static, params, population of max(SIZES)): the published genomes, random genomes, mutants
    of both published ones, and a NaN genome at NAN_ROW (in the first bucket)."""
    static = dataclasses.replace(static_of(cfg_direct), n_save=64, bucket=BUCKET)
    params = make_params(cfg_direct, rtol=SCREEN, atol=SCREEN)
    spec = spec_of(cfg_direct)
    k_rand, k_mut = jax.random.split(jax.random.PRNGKey(7))
    base = np.stack([published_genomes["direct"], published_genomes["jga"]] * 33)
    pop = np.concatenate(
        [
            base[:2],
            np.asarray(ev.random_genomes(k_rand, spec, max(SIZES) - 2 - len(base))),
            np.asarray(ev.mutate(k_mut, spec, jnp.asarray(base), 0.1, 0.1)),
        ]
    )
    pop[NAN_ROW] = np.nan
    assert pop.shape[0] == max(SIZES)
    return static, params, pop


@pytest.fixture(scope="module")
def by_size(setup):
    """{N: metrics of pop[:N]} for every N in SIZES, the traces of the evaluator and the jit
    cache growth while evaluating them (the bucket layout is used by no other test)."""
    static, params, pop = setup
    traces = []
    real = batch._evaluate

    def counting(*args):
        traces.append(args[2].shape)  # runs while tracing only
        return real(*args)

    before = evaluate_core._cache_size()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(batch, "_evaluate", counting)
        out = {n: _np(evaluate_batch(static, params, jnp.asarray(pop[:n]))) for n in SIZES}
    return out, traces, evaluate_core._cache_size() - before


def test_every_population_size_runs_one_compiled_bucket(by_size, setup):
    out, traces, compiled = by_size
    assert traces == [(BUCKET, setup[2].shape[1])]  # traced once, at the bucket's shape
    assert compiled == 1
    assert evaluate_batch._cache_size() == evaluate_core._cache_size()  # the count callers read
    for n in SIZES:
        assert all(v.shape[0] == n for v in out[n].values())


def test_padded_results_equal_those_in_other_population_sizes(by_size, setup):
    out, _, _ = by_size
    full = out[max(SIZES)]
    for n in SIZES:
        _assert_rows_equal(out[n], full, slice(None), slice(0, n))
    # shifted by one: every genome sits at another bucket position and on the other device
    static, params, pop = setup
    shifted = _np(evaluate_batch(static, params, jnp.asarray(pop[1:])))
    _assert_rows_equal(shifted, full, slice(None), slice(1, None))


def test_padding_changes_nothing_but_rounding(by_size, setup):
    """Against one unpadded program over the whole population (what evaluate_batch compiled
    per population size before the bucket): the same steps, the same NaN / inf, the same numbers
    up to rounding."""
    static, params, pop = setup
    out, _, _ = by_size
    padded = out[max(SIZES)]
    whole = _np(evaluate_core(static, params, jnp.asarray(pop), np.int32(len(pop)))[0])
    for k, v in padded.items():
        np.testing.assert_array_equal(np.isfinite(v), np.isfinite(whole[k]), err_msg=k)
        if v.dtype.kind == "f":
            fin = np.isfinite(v)
            np.testing.assert_allclose(v[fin], whole[k][fin], rtol=1e-7, atol=1e-9, err_msg=k)
        else:
            np.testing.assert_array_equal(v, whole[k], err_msg=k)
    assert padded["solver_ok"].sum() == len(pop) - 1  # all but the NaN genome


def test_failed_genome_scores_zero_and_leaves_the_others_alone(by_size, setup):
    static, params, pop = setup
    out, _, _ = by_size
    for n in SIZES:
        if n > NAN_ROW:
            m = out[n]
            assert m["fitness"][NAN_ROW] == 0.0 and not m["solver_ok"][NAN_ROW]
            assert m["n_steps"][NAN_ROW] < 100
    healed = pop[:BUCKET].copy()
    healed[NAN_ROW] = pop[0]
    fixed = _np(evaluate_batch(static, params, jnp.asarray(healed)))
    others = np.arange(BUCKET) != NAN_ROW
    _assert_rows_equal(fixed, out[BUCKET], others, others)
    assert fixed["fitness"][NAN_ROW] == out[BUCKET]["fitness"][0]


def test_padding_rows_cost_no_lane_steps(by_size, setup):
    static, params, pop = setup
    _, ls_one = evaluate_batch_stats(static, params, jnp.asarray(pop[:1]))
    _, ls_none = evaluate_core(static, params, jnp.asarray(pop[:BUCKET]), np.int32(0))
    assert np.sum(np.asarray(ls_none)) == 0
    n_steps = by_size[0][max(SIZES)]["n_steps"][0]
    assert 0 < np.sum(np.asarray(ls_one)) <= n_steps * batch.pool_width(static, BUCKET)


def test_bucket_is_split_over_two_devices(by_size, setup):
    """Device d holds genomes d, d + 2, ...: a last bucket with one genome leaves device 1 idle,
    and the lane-steps of a population are those of its buckets."""
    if len(batch.host_devices(setup[0], BUCKET)) < 2:
        pytest.skip("one CPU device (the test run configures one per core)")
    static, params, pop = setup
    n = BUCKET + 1
    _, ls = evaluate_batch_stats(static, params, jnp.asarray(pop[:n]))
    _, ls_first = evaluate_batch_stats(static, params, jnp.asarray(pop[:BUCKET]))
    _, ls_last = evaluate_batch_stats(static, params, jnp.asarray(pop[BUCKET:n]))
    ls, ls_first, ls_last = (np.asarray(x) for x in (ls, ls_first, ls_last))
    assert ls.shape == (2,) and ls_last[0] > 0 and ls_last[1] == 0
    np.testing.assert_array_equal(ls, ls_first + ls_last)
    assert np.all(ls_first > 0)


def test_wrapper_traces_inside_a_callers_jit(setup):
    """A caller may trace through evaluate_batch (here jax.eval_shape: no compile)."""
    static, params, pop = setup
    shapes = jax.eval_shape(
        lambda p, g: evaluate_batch(static, p, g),
        params,
        jax.ShapeDtypeStruct((BUCKET + 5, pop.shape[1]), jnp.float64),
    )
    assert shapes.fitness.shape == (BUCKET + 5,) and shapes.fitness_stages.shape == (BUCKET + 5, 5)


def test_pool_without_save_grid_takes_the_same_steps(setup):
    """save_grid=False (benchmarks/lane_step.py's 'no save' column) changes only the grid: the
    same steps, final states and grid-point counts, and no point written."""
    from sombrero_jax.solve.lane_pool import integrate_population

    static, params, pop = setup
    genomes = jnp.asarray(pop[:12])
    outs = [
        jax.jit(
            lambda p, g, s=save: integrate_population(
                static.layout, static.n_save, static.max_steps, p, g, width=8, save_grid=s
            )[0]
        )(params, genomes)
        for save in (True, False)
    ]
    with_grid, without = (jax.tree.map(np.asarray, o) for o in outs)
    for field in ("n_grid", "t_final", "y_final", "event_mask", "ok", "n_steps", "n_accepted"):
        np.testing.assert_array_equal(getattr(with_grid, field), getattr(without, field))
    assert np.all(np.isinf(without.grid))
    written = np.arange(static.n_save)[None, :] < with_grid.n_grid[:, None]
    assert written.sum() > 100 and np.all(np.isfinite(with_grid.grid[written]))


def test_an_optimisers_generation_size_sets_the_auto_bucket_and_an_explicit_one_stays(
    cfg_direct,
):
    """solver.bucket=auto with a caller's rows per call (a portfolio's generation): the
    platform's 1024, or the rows rounded up to a multiple of the devices, whichever is smaller;
    an explicit solver.bucket is kept. The optimiser builds its evaluator from its strategy's
    generation size (portfolio: instances x lambda; the GA declares none)."""
    from sombrero_jax import load_config
    from sombrero_jax.app.adapters import strategy_of
    from sombrero_jax.solve.devices import backend

    k = backend()[1]
    assert static_of(cfg_direct).bucket == 1024
    assert static_of(cfg_direct, rows=256).bucket == 256
    assert static_of(cfg_direct, rows=255).bucket == -(-255 // k) * k
    assert static_of(cfg_direct, rows=5000).bucket == 1024
    pinned = load_config("direct", ["solver.bucket=512"])
    assert static_of(pinned, rows=256).bucket == 512
    spec = spec_of(cfg_direct)
    assert strategy_of(cfg_direct, spec).generation_rows == 4 * 64  # the direct default
    jga = load_config("jga")
    assert strategy_of(jga, spec_of(jga)).generation_rows == 8 * 32  # portfolio_wide
    ga = load_config("direct", ["evolution/strategy=ga"])
    assert not hasattr(strategy_of(ga, spec), "generation_rows")
