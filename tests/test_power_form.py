"""Static.power_form: the fast path's P(r) as r^-1.5 alone where the config's kappa is 1.5.

The "kappa=1.5" form drops the exp / log branch that a select evaluates anyway; it must give
the general form's numbers bit for bit at kappa = 1.5, and never a silently wrong power for
another kappa.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax import load_config, load_genome
from sombrero_jax.app.adapters import make_params, static_of
from sombrero_jax.app.schema import published_genome_path
from sombrero_jax.model import dynamics3d as d3
from sombrero_jax.model.dynamics import (
    lane_net,
    make_craft,
    power_rel,
    rhs_lanes,
    thrust_lanes,
)
from sombrero_jax.model.genome import embed_planar_genome, layout_3d_of
from sombrero_jax.solve.batch import evaluate_batch
from sombrero_jax.solve.static import Static

FORM = "kappa=1.5"


@pytest.fixture(scope="module")
def lanes():
    """(planar craft, net, 3D craft, net, 64 planar lane states (9, 64), the same lifted into 3D
    (11, 64)), lanes of the published direct genome."""
    cfg = load_config("direct")
    static, params = static_of(cfg), make_params(cfg)
    g = load_genome(published_genome_path("direct"))[0]
    layout3 = layout_3d_of(static.layout)
    g3 = jnp.asarray(embed_planar_genome(static.layout, g))
    w = 64
    rng = np.random.default_rng(3)
    r = rng.uniform(0.2, 6.0, w)  # inside and outside r_cut, through the power cap
    ang = rng.uniform(-np.pi, np.pi, w)
    y = np.stack(
        [
            r * np.cos(ang),
            r * np.sin(ang),
            rng.uniform(-1.5, 1.5, w),
            rng.uniform(-1.5, 1.5, w),
            rng.uniform(0.3, 1.0, w),
            np.zeros(w),
            rng.uniform(0.0, 20.0, w),
            np.zeros(w),
            np.zeros(w),
        ]
    )

    def spread(tree):
        return jax.tree.map(lambda a: jnp.broadcast_to(a, jnp.shape(a) + (w,)), tree)

    craft, _ = make_craft(params, jnp.asarray(g))
    craft3, _ = d3.make_craft3d(params, g3)
    net = lane_net(static.layout, jnp.broadcast_to(jnp.asarray(g)[:, None], (g.shape[0], w)))
    net3 = lane_net(layout3, jnp.broadcast_to(g3[:, None], (g3.shape[0], w)))
    y3 = jax.vmap(d3.embed_state, in_axes=1, out_axes=1)(jnp.asarray(y))
    return spread(craft), net, spread(craft3), net3, jnp.asarray(y), y3


def test_the_kappa_1_5_form_is_the_general_form_bit_for_bit(lanes):
    craft, net, craft3, net3, y, y3 = lanes
    t = jnp.linspace(0.0, 10.0, y.shape[1])
    for form_fn, args in (
        (rhs_lanes, (y, craft, net, t)),
        (d3.rhs3d_lanes, (y3, craft3, net3, t)),
    ):
        general, fast = (
            np.asarray(jax.jit(lambda *a, f=form, fn=form_fn: jnp.stack(fn(*a, f)))(*args))
            for form in ("general", FORM)
        )
        assert np.all(np.isfinite(general))
        np.testing.assert_array_equal(fast, general)
    th_g, th_f = (
        jax.jit(lambda *a, f=form: thrust_lanes(*a, f))(y, craft, net, t)
        for form in ("general", FORM)
    )
    np.testing.assert_array_equal(np.asarray(th_f.thrust_N), np.asarray(th_g.thrust_N))
    assert np.ptp(np.asarray(th_g.power_W)) > 0.0  # the states span a range of powers


def test_another_kappa_is_the_general_power_law_and_nan_in_the_kappa_1_5_form(lanes):
    craft, net, _, _, y, _ = lanes
    craft = craft._replace(kappa=jnp.full_like(craft.kappa, 1.4), cap_rel=jnp.inf + craft.kappa)
    th = jax.jit(lambda *a: thrust_lanes(*a, None, "general"))(y, craft, net)
    r = np.hypot(np.asarray(y[0]), np.asarray(y[1]))
    np.testing.assert_allclose(np.asarray(th.power_W), np.asarray(craft.P0) * r**-1.4, rtol=1e-14)
    fast = np.asarray(jax.jit(lambda *a: jnp.stack(rhs_lanes(*a, None, FORM)))(y, craft, net))
    assert np.isnan(fast[2:6]).all()  # the thrust terms: the evaluation fails, it is not wrong
    with pytest.raises(ValueError, match="power form"):
        power_rel(jnp.ones(2), craft, "r15")


def test_static_of_picks_the_form_from_spacecraft_kappa():
    assert static_of(load_config("direct")).power_form == FORM
    assert static_of(load_config("jga")).power_form == FORM
    other = load_config("direct", overrides=["spacecraft.kappa=1.4"])
    assert static_of(other).power_form == "general"
    with pytest.raises(ValueError, match="power_form"):
        Static(power_form="r15")


def test_a_kappa_the_program_cannot_evaluate_is_refused_before_any_compile():
    cfg = load_config("direct")
    static = static_of(cfg)
    params = make_params(cfg)._replace(kappa=jnp.float64(1.4))
    before = evaluate_batch._cache_size()
    with pytest.raises(ValueError, match=r"kappa = 1\.4"):
        evaluate_batch(static, params, jnp.zeros((2, static.layout.length)))
    assert evaluate_batch._cache_size() == before
