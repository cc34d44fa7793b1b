"""Gradient refinement: smoothed right-hand side, penalties,
jax gradients vs finite differences."""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax import ConfigError, evaluate_population, load_config
from sombrero_jax.app.adapters import layout_of, make_params, refine_problem_of, static_of
from sombrero_jax.model.controller import Controller
from sombrero_jax.model.dynamics import make_craft, rhs
from sombrero_jax.model.metrics import Metrics
from sombrero_jax.search.refine import (
    SmoothController,
    Smoothing,
    Spec,
    penalised_objective,
    refine_genomes,
    smooth_vector_field,
    soft_min_one,
)
from sombrero_jax.solve.diffrax_path import evaluate_one

GRAD_RTOL = 1e-10  # FD noise of the payload ~ tol / h: small enough here for a 2 % check
FD_STEP = 5e-4
CHECK_GENES = (2, 40, 130)  # mu_pp and two sensitive network weights
KEYS = ("payload_kg", "t_200AU_yr", "r_min_AU")


def free_genes(cfg):
    """The free gene indices of the refinement problem of `cfg`, as an array."""
    return np.asarray(refine_problem_of(cfg)[0].free)


def _random_states(rng, n):
    r = rng.uniform(0.3, 5.1, n)
    a = rng.uniform(0, 2 * np.pi, n)
    v = rng.uniform(0.3, 1.8, n)
    b = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack(
        [
            r * np.cos(a),
            r * np.sin(a),
            v * np.cos(b),
            v * np.sin(b),
            rng.uniform(0.6, 1.0, n),
            rng.uniform(0, 1, n),
            rng.uniform(0, 15, n),
            rng.uniform(0, 1, n),
            rng.uniform(0, 10, n),
        ]
    )


def test_soft_min_is_close_and_smooth():
    a = jnp.linspace(0.0, 1.25, 2001)
    w = 0.01
    s = soft_min_one(a, w)
    assert float(jnp.max(jnp.abs(s - jnp.minimum(a, 1.0)))) <= w * np.log(2.0) + 1e-12
    assert float(jnp.max(s)) <= 1.0 + 1e-12
    d = jax.vmap(jax.grad(lambda x: soft_min_one(x, w)))(a)
    assert float(jnp.max(jnp.abs(jnp.diff(d)))) < 0.05  # no kink
    np.testing.assert_array_equal(np.asarray(soft_min_one(a, 0.0)), np.asarray(jnp.minimum(a, 1.0)))


def test_unsmoothed_field_is_the_exact_rhs(cfg_direct, published_genomes, rng):
    g = jnp.asarray(published_genomes["direct"])
    p = make_params(cfg_direct)
    craft, _ = make_craft(p, g)
    ctrl = Controller.from_genome(layout_of(cfg_direct), g)
    ys = jnp.asarray(_random_states(rng, 64))
    exact = jax.vmap(lambda y: rhs(0.0, y, (craft, ctrl)))(ys)
    for sm in (Smoothing(0.0, 0.0, drop_r_cut=False), Smoothing(0.0, 0.0, drop_r_cut=True)):
        # B023: the lambda runs in this iteration, with this iteration's sm
        got = jax.vmap(lambda y: smooth_vector_field(sm)(0.0, y, (craft, ctrl)))(ys)  # noqa: B023
        np.testing.assert_allclose(np.asarray(got), np.asarray(exact), rtol=1e-14, atol=1e-14)
    sc = SmoothController(ctrl, jnp.asarray(1.0), 0.0)
    for y in ys[:8]:
        x = jnp.asarray([jnp.hypot(y[0], y[1]), y[6] / (2 * np.pi), 0.3, jnp.hypot(y[2], y[3])])
        np.testing.assert_allclose(
            np.asarray(jnp.stack(sc(x))), np.asarray(jnp.stack(ctrl(x))), rtol=1e-15
        )


def test_smoothed_field_switches_thrust_at_the_mass_floor(cfg_direct, published_genomes, rng):
    g = jnp.asarray(published_genomes["direct"])
    craft, _ = make_craft(make_params(cfg_direct), g)
    ctrl = Controller.from_genome(layout_of(cfg_direct), g)
    vf = smooth_vector_field(Smoothing(0.01, 1e-4))
    y = jnp.asarray(_random_states(rng, 1)[0]).at[0].set(0.5).at[1].set(0.0)
    above = vf(0.0, y.at[4].set(craft.m_floor + 2e-3), (craft, ctrl))
    below = vf(0.0, y.at[4].set(craft.m_floor - 2e-3), (craft, ctrl))
    exact_above = rhs(0.0, y.at[4].set(craft.m_floor + 2e-3), (craft, ctrl))
    assert abs(float(below[4])) < 1e-6 * abs(float(exact_above[4])) + 1e-300
    # away from the floor only the throttle's soft saturation differs (<= width ln 2)
    assert abs(float(above[4] / exact_above[4]) - 1.0) < 0.01 * np.log(2.0) / 0.5 + 1e-9


def test_penalties_vanish_when_feasible_and_grow_outside(cfg_direct, published_results):
    p = make_params(cfg_direct)
    m = Metrics(**{k: jnp.asarray(v) for k, v in published_results["direct"].items()})
    spec = Spec(penalty_weight=100.0, t_margin_yr=0.005, r_min_margin_AU=0.001)
    score, parts = penalised_objective(m, p, spec)
    assert float(parts["penalty"]) == 0.0
    assert float(score) == pytest.approx(float(m.payload_kg) / 1000.0)
    late = m._replace(t_200AU_yr=jnp.asarray(25.1))
    low = m._replace(r_min_AU=jnp.asarray(0.24))
    bound = m._replace(
        t_200AU_yr=jnp.asarray(jnp.inf),
        speed_end_thrust_ms=m.v_esc_final_ms * 0.9,
        hyperbolic=jnp.asarray(False),
    )
    for bad in (late, low, bound):
        s, parts = penalised_objective(bad, p, spec)
        assert np.isfinite(float(s)) and float(parts["penalty"]) > 0.1
    # the fitness objective adds j1, which rewards r_min near r_SOM
    s_fit, _ = penalised_objective(m, p, Spec(objective="fitness"))
    assert float(s_fit) - float(score) == pytest.approx(float(m.fitness_stages[0]), rel=1e-6)


def test_free_genes_follow_the_config(cfg_direct):
    L = layout_of(cfg_direct).length
    idx = free_genes(cfg_direct)
    assert 0 not in idx and 1 not in idx and 2 in idx and idx.size == L - 2
    fixed = load_config("direct", ["initial.mu_pp=0.56"])
    assert 2 not in free_genes(fixed)
    launch = load_config("direct", ["refine.free_launch=true", "initial.c3=0"])
    assert 0 not in free_genes(launch) and 1 in free_genes(launch)


@pytest.mark.parametrize(
    "override",
    [
        "refine.optimizer=sgd",
        "refine.steps=0",
        "refine.objective=j",
        "refine.throttle_width=-1",
        "refine.rtol=1",
    ],
)
def test_bad_refine_settings_are_rejected(override):
    with pytest.raises(ConfigError, match=override.split("=")[0]):
        load_config("direct", ["mode=refine", override])


@pytest.fixture(scope="module")
def exact_jacobian(cfg_direct, published_genomes):
    """jax Jacobian of (payload, t_200AU, r_min) w.r.t. the genome, exact model (no smoothing)."""
    static = static_of(cfg_direct)
    params = make_params(cfg_direct, rtol=GRAD_RTOL, atol=GRAD_RTOL)
    vf = smooth_vector_field(Smoothing(0.0, 0.0, drop_r_cut=True))
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=1024)

    def f(g):
        m = evaluate_one(static, params, g, vector_field=vf, adjoint=adjoint)
        return jnp.stack([getattr(m, k) for k in KEYS])

    g = jnp.asarray(published_genomes["direct"])
    return np.asarray(jax.jit(jax.jacrev(f))(g))


def test_gradients_match_central_differences_of_the_exact_model(
    cfg_direct, published_genomes, exact_jacobian, rng
):
    g0 = np.asarray(published_genomes["direct"])
    dirs = [np.eye(g0.size)[i] for i in CHECK_GENES]
    rnd = np.zeros(g0.size)
    rnd[3:] = rng.standard_normal(g0.size - 3)
    dirs.append(rnd / np.linalg.norm(rnd))
    dirs = np.asarray(dirs)
    pool = np.concatenate([g0 + FD_STEP * dirs, g0 - FD_STEP * dirs])
    res = evaluate_population(cfg_direct, pool, rtol=GRAD_RTOL, atol=GRAD_RTOL)
    n = len(dirs)
    assert np.all(res.fitness >= 4.0)  # a smooth, feasible neighbourhood
    for j, k in enumerate(KEYS):
        fd = (getattr(res, k)[:n] - getattr(res, k)[n:]) / (2 * FD_STEP)
        ad = dirs[:, 2:] @ exact_jacobian[j, 2:]  # the C3 column is NaN at C3 = 0 (sqrt)
        scale = np.max(np.abs(fd))
        np.testing.assert_allclose(ad, fd, rtol=0.02, atol=0.01 * scale, err_msg=k)
    # mu_pp and the network (C3 = 0 sits on the kink of sqrt(C3): refine never moves it there)
    assert np.all(np.isfinite(exact_jacobian[:, 2:]))


def test_refinement_never_returns_a_worse_genome(cfg_direct, published_genomes, published_results):
    cfg = load_config(
        "direct",
        [
            "refine.steps=3",
            "refine.n_starts=2",
            "refine.optimizer=adam",
            "refine.learning_rate=1e-4",
            "refine.rtol=1e-7",
            "refine.atol=1e-7",
            "refine.progress_every=0",
        ],
    )
    g = published_genomes["direct"][None, :]
    problem, p_refine, p_final = refine_problem_of(cfg)
    refined, hist = refine_genomes(problem, g, p_refine, p_final)
    assert refined.shape == g.shape
    assert np.all(refined[:, :2] == g[:, :2])  # C3 and launch angle stay fixed
    fin = hist["final"]
    after = fin["after"]
    assert after["payload_kg"][0] >= published_results["direct"]["payload_kg"] - 1e-9
    assert after["t_200AU_yr"][0] <= cfg.mission.t_target_yr
    assert 0.25 < after["r_min_AU"][0] < 0.7
    n_rows = (3 + 1) * 2
    assert all(len(v) == n_rows for k, v in hist.items() if k != "final")
    assert set(np.unique(hist["start"])) == {0.0, 1.0}
