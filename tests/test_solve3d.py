"""The 3D dynamics through the population evaluator (mission.dynamics=3d): the lane pool and the
published diffrax path on 11-state trajectories, the 3D encounter, flyby, exit and launch
asymptote, and the fitness stages that read them."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax.app.adapters import make_params, static_of
from sombrero_jax.app.files import load_genome
from sombrero_jax.app.schema import CONF_DIR, load_config
from sombrero_jax.model.constants import G0
from sombrero_jax.model.ephemeris import OBLIQUITY_J2000
from sombrero_jax.model.genome import embed_planar_genome, split_layers
from sombrero_jax.model.space import dla_rla_deg
from sombrero_jax.solve.batch import evaluate_batch

NOSE = CONF_DIR / "genomes" / "nose_jga_2037-10-11.json"
REAL = [
    "mission.sky=real",
    "initial.launch_date=2037-10-11",
    "mission.exit_longitude_deg=255.8",
    "mission.exit_cone_deg=20",
]


def _flat(ch):
    """A Chebyshev segment whose ecliptic z is 0 (equatorial coefficients projected)."""
    c, s = np.cos(OBLIQUITY_J2000), np.sin(OBLIQUITY_J2000)
    to_ecl = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    proj = to_ecl.T @ np.diag([1.0, 1.0, 0.0]) @ to_ecl
    return ch._replace(coef=jnp.einsum("ij,njk->nik", proj, ch.coef))


def _flatten_sky(params):
    """The params with every body of the ephemeris in the ecliptic plane (Jupiter's z = 0)."""
    eph = params.sky.eph
    eph = eph._replace(sun=_flat(eph.sun), emb=_flat(eph.emb), jupiter=_flat(eph.jupiter))
    return params._replace(sky=params.sky._replace(eph=eph))


@pytest.fixture(scope="module")
def jga_real():
    """(planar static, params, genome), (3D static, params, embedded genome): the nose-window JGA
    genome at its launch date."""
    cfg = load_config("jga", REAL)
    cfg3 = load_config("jga", REAL + ["mission.dynamics=3d"])
    st, st3 = static_of(cfg), static_of(cfg3)
    g, _ = load_genome(NOSE, st.layout)
    return (st, make_params(cfg), g), (st3, make_params(cfg3), embed_planar_genome(st.layout, g))


def _one(static, params, genome):
    m = evaluate_batch(static, params, jnp.asarray(np.atleast_2d(genome)))
    return {k: np.asarray(v)[0] for k, v in m._asdict().items()}


def _tilted(static, genome, beta_bias=0.4, dec_rad=0.05):
    """The genome with its beta neuron's bias set (out-of-plane thrust) and a launch
    declination."""
    g = np.array(genome, dtype=np.float64)
    layout = static.layout
    off = layout.layer_offsets[-1]
    g[off + layout.n_outputs - 1] = beta_bias  # the output layer's biases come first
    g[layout.dec_gene] = dec_rad
    return g


def test_3d_in_the_plane_reproduces_the_planar_payload_and_flyby_date_with_jupiter_flat(jga_real):
    """Out-of-plane outputs zero, the ephemeris flattened into the ecliptic: the 3D lane pool's
    payload, flyby date and time to 200 AU are the planar ones (1e-6 relative)."""
    (st, p, g), (st3, p3, g3) = jga_real
    m, m3 = _one(st, _flatten_sky(p), g), _one(st3, _flatten_sky(p3), g3)
    assert m["fitness"] > 7.5  # the feasible nose-window trajectory
    np.testing.assert_allclose(m3["payload_kg"], m["payload_kg"], rtol=1e-6)
    np.testing.assert_allclose(m3["flyby_jd"], m["flyby_jd"], atol=1e-5)  # days
    np.testing.assert_allclose(m3["t_200AU_yr"], m["t_200AU_yr"], rtol=1e-6)
    np.testing.assert_allclose(m3["exit_longitude_deg"], m["exit_longitude_deg"], atol=1e-5)
    assert abs(m3["exit_latitude_deg"]) < 1e-9 and m3["z_max_AU"] < 1e-12


def test_3d_sees_jupiter_out_of_the_ecliptic(jga_real):
    """With the real ephemeris the planar genome flown in 3D meets Jupiter 0.124 AU north of the
    ecliptic (its 2040-11 aphelion), inside the 0.32 AU SOI, and its exit leaves the plane."""
    _, (st3, p3, g3) = jga_real
    m3 = _one(st3, p3, g3)
    assert m3["jupiter_encounter"]
    np.testing.assert_allclose(m3["jupiter_z_at_flyby_AU"], 0.124, atol=0.002)
    assert m3["bplane_angle_deg"] == 0.0
    # the approach aims some 0.12 AU (Jupiter's height, ~260 R_J) from the genes' aim point:
    # the targeting the patched conic leaves to a navigation correction
    assert 150.0 < m3["aim_miss_RJ"] < 2000.0
    assert 1e-3 < abs(m3["exit_latitude_deg"]) < 1.0
    assert m3["payload_kg"] > 3500.0


def test_3d_fast_path_matches_the_published_diffrax_path_out_of_the_plane(jga_real):
    """A tilted genome (beta bias, launch declination): the lane pool and vmap(diffeqsolve) of the
    same 3D model agree on payload, exit direction and flyby date."""
    _, (st3, p3, g3) = jga_real
    g = _tilted(st3, g3)
    fast = _one(st3, p3, g)
    slow = _one(dataclasses.replace(st3, fast=False), p3, g)
    assert fast["z_max_AU"] > 0.05
    np.testing.assert_allclose(fast["payload_kg"], slow["payload_kg"], rtol=1e-6)
    np.testing.assert_allclose(fast["exit_latitude_deg"], slow["exit_latitude_deg"], atol=1e-4)
    np.testing.assert_allclose(fast["exit_longitude_deg"], slow["exit_longitude_deg"], atol=1e-4)
    np.testing.assert_allclose(fast["flyby_jd"], slow["flyby_jd"], atol=1e-4)


def test_out_of_plane_thrust_keeps_the_mass_and_delta_v_bookkeeping(jga_real):
    """Under out-of-plane thrust: payload + propellant + structure + EPS = m0, the EP delta-v is
    the rocket equation's, and the launch excess leaves the plane by the declination gene."""
    _, (st3, p3, g3) = jga_real
    m = _one(st3, p3, _tilted(st3, g3))
    total = m["payload_kg"] + m["propellant_kg"] + m["structure_mass_kg"] + m["eps_mass_kg"]
    np.testing.assert_allclose(total, m["launch_mass_kg"], rtol=1e-12)
    isp = float(p3.isp)
    np.testing.assert_allclose(
        m["dv_ep_ms"], G0 * isp * np.log(m["launch_mass_kg"] / m["final_mass_kg"]), rtol=1e-6
    )
    np.testing.assert_allclose(m["launch_dec_deg"], np.degrees(0.05), rtol=1e-12)
    assert m["inclination_deg"] > 0.1


def test_direct_3d_energy_gain_is_the_work_of_the_thrust():
    """Without a flyby the specific orbital energy gained equals the integrated thrust power per
    unit mass (a_T . v): the out-of-plane thrust does work through its in-plane part only."""
    cfg = load_config("direct", ["mission.dynamics=3d"])
    st = static_of(cfg)
    g, _ = load_genome(CONF_DIR / "genomes" / "genome_direct.json", st.layout)
    m = _one(st, make_params(cfg), _tilted(st, g, beta_bias=0.3, dec_rad=0.0))
    assert m["z_max_AU"] > 0.01  # out of the plane
    np.testing.assert_allclose(
        m["energy_gain_analytic_J_per_kg"], m["energy_gain_ep_J_per_kg"], rtol=1e-6
    )


def test_a_nan_genome_scores_zero_in_3d_and_leaves_the_others_alone(jga_real):
    _, (st3, p3, g3) = jga_real
    bad = np.array(g3)
    bad[10] = np.nan
    m = evaluate_batch(st3, p3, jnp.asarray(np.stack([g3, bad, g3])))
    fit = np.asarray(m.fitness)
    assert fit[1] == 0.0
    assert fit[0] == fit[2] == _one(st3, p3, g3)["fitness"] > 7.5


def test_dla_is_the_declination_of_the_launch_asymptote_in_earths_equator():
    """Ecliptic directions: the equinox has DLA 0, RLA 0; longitude 90 deg lies the obliquity
    north of the equator; the ecliptic pole lies 90 deg - obliquity up, at RA 270 deg."""
    eps = np.degrees(OBLIQUITY_J2000)
    dla, rla = (np.asarray(a) for a in dla_rla_deg(jnp.eye(3)))
    np.testing.assert_allclose(dla, [0.0, eps, 90.0 - eps], atol=1e-12)
    np.testing.assert_allclose(rla, [0.0, 90.0, 270.0], atol=1e-9)


def test_the_dla_limit_and_the_3d_exit_cone_enter_the_staged_fitness(jga_real):
    """The nose genome launches at DLA 22.2 deg and exits 5.6 deg from the nose (255.8, +5.2):
    a 10 deg DLA limit or a 3 deg exit cone makes it infeasible (J < 4, no payload term); the
    reported DLA is that of v(0) - v_Earth."""
    _, (st3, p3, g3) = jga_real
    ok = _one(st3, p3, g3)
    np.testing.assert_allclose(ok["launch_dla_deg"], 22.18, atol=0.05)
    np.testing.assert_allclose(ok["exit_offset_deg"], ok["angle_to_nose_deg"], atol=1e-9)
    assert ok["in_dla_limit"] and ok["in_exit_cone"] and ok["fitness"] > 7.5
    dla_cut = p3._replace(
        space=p3.space._replace(dla_max_rad=jnp.asarray(np.radians(10.0), jnp.float64))
    )
    m = _one(st3, dla_cut, g3)
    assert not m["in_dla_limit"] and m["fitness"] < 4.0 and m["fitness_stages"][4] == 0.0
    cone_cut = p3._replace(
        sky=p3.sky._replace(exit_cone_rad=jnp.asarray(np.radians(3.0), jnp.float64))
    )
    m = _one(st3, cone_cut, g3)
    assert not m["in_exit_cone"] and m["fitness"] < 4.0 and m["fitness_stages"][4] == 0.0


def test_the_embedded_genome_keeps_the_planar_controller(jga_real):
    (st, _, g), (st3, _, g3) = jga_real
    for (b, w), (b3, w3) in zip(split_layers(st.layout, g), split_layers(st3.layout, g3)):
        np.testing.assert_array_equal(b3[: b.shape[0]], b)
        np.testing.assert_array_equal(w3[: w.shape[0], : w.shape[1]], w)


def test_one_3d_program_serves_every_population_size_and_model_number(jga_real):
    """Populations of 1, 5 and 1,100 genomes (two buckets) and other traced numbers (a DLA limit,
    a launch window start) reuse the 3D evaluator compiled for the first call."""
    _, (st3, p3, g3) = jga_real
    _one(st3, p3, g3)  # compiled (or already, by the tests above)
    before = evaluate_batch._cache_size()
    other = p3._replace(space=p3.space._replace(dla_max_rad=jnp.asarray(0.5, jnp.float64)))
    for n, params in ((1, p3), (5, other), (1100, p3)):
        m = evaluate_batch(st3, params, jnp.asarray(np.tile(g3, (n, 1))))
        assert m.payload_kg.shape == (n,)
    assert evaluate_batch._cache_size() == before


def test_a_step_that_crosses_5p2_au_and_then_enters_the_soi_stops_at_5p2_au(jga_real):
    """A coast step at the screening tolerance crosses 5.2 AU and enters Jupiter's SOI: the
    thrust phase ends at the earlier crossing, 5.2 AU (then the coast misses the SOI at 0.337
    AU), as diffrax_path's one event (the maximum of the terms) does. The lane pool used to let
    the SOI entry win and kept thrusting past 5.2 AU into the SOI: the optimiser found that
    genome (3,649 kg, "feasible" at rtol 1e-7, not at 1e-9)."""
    _, (st3, _, _) = jga_real
    over = REAL[1:] + ["mission.sky=real", "mission.dynamics=3d"]
    cfg = load_config("jga", [o.replace("2037-10-11", "2037-10-27") for o in over])
    g, _ = load_genome(
        Path(__file__).parent / "data" / "jga_3d_2037-10-27_soi_after_5p2.json", st3.layout
    )
    p = make_params(cfg, rtol=1e-7, atol=1e-7)
    fast = _one(st3, p, g)
    slow = _one(dataclasses.replace(st3, fast=False), p, g)
    for m in (fast, slow):
        assert not m["jupiter_encounter"] and m["fitness"] < 4.0
        np.testing.assert_allclose(m["r_final_AU"], 5.2, rtol=1e-9)
        np.testing.assert_allclose(m["closest_approach_jupiter_AU"], 0.3367, atol=5e-4)
    np.testing.assert_allclose(fast["payload_kg"], slow["payload_kg"], rtol=1e-8)
