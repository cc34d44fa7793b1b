"""Core model: published hot starts, conservation checks, batching and failure isolation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sombrero_jax import evaluate_population, load_genome
from sombrero_jax.app.files import jsonable
from sombrero_jax.model.constants import G0
from sombrero_jax.model.reference import CONVERGED


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_hot_start_reproduces_converged_values(published_results, case):
    r, ref = published_results[case], CONVERGED[case]
    assert r["payload_kg"] == pytest.approx(ref["payload_kg"], rel=3e-3)
    assert abs(r["t_200AU_yr"] - ref["t_200AU_yr"]) < 0.02
    assert abs(r["r_min_AU"] - ref["r_min_AU"]) < 0.001
    assert abs(r["fitness"] - ref["fitness"]) < 0.01
    assert r["P0_kW"] == pytest.approx(ref["P0_kW"], rel=1e-4)
    assert r["propellant_kg"] == pytest.approx(ref["propellant_kg"], rel=1e-3)
    assert r["max_thrust_N"] == pytest.approx(ref["max_thrust_N"], rel=5e-3)
    assert r["P_at_rmin_kW"] == pytest.approx(ref["P_at_rmin_kW"], rel=2e-3)
    assert r["v_inf_AU_per_yr"] == pytest.approx(ref["v_inf_AU_per_yr"], rel=1e-3)
    assert r["energy_gain_ep_J_per_kg"] == pytest.approx(ref["energy_gain_ep_J_per_kg"], rel=1e-3)
    assert bool(r["reached_5p2AU"]) and bool(r["som_candidate"])
    # fully feasible: J = 4 + payload / 1000
    assert r["fitness"] == pytest.approx(
        3.0 + r["fitness_stages"][0] + r["payload_kg"] / 1000.0, rel=1e-12
    )


def test_jga_flyby_values(published_results):
    r, ref = published_results["jga"], CONVERGED["jga"]
    assert r["speed_after_flyby_ms"] == pytest.approx(ref["speed_after_flyby_ms"], rel=1e-3)
    assert r["dv_jga_ms"] == pytest.approx(ref["dv_jga_ms"], rel=1e-3)
    assert r["energy_gain_jga_J_per_kg"] == pytest.approx(ref["energy_gain_jga_J_per_kg"], rel=1e-3)


def test_direct_oberth_leverage(published_results):
    assert published_results["direct"]["oberth_leverage"] == pytest.approx(2.94, abs=0.01)


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_delta_v_integral_equals_tsiolkovsky(published_results, case):
    r = published_results[case]
    assert r["dv_ep_ms"] == pytest.approx(r["dv_tsiolkovsky_ms"], rel=5e-4)
    # and independently from the masses
    tsi = G0 * 6000.0 * math.log(r["launch_mass_kg"] / (r["launch_mass_kg"] - r["propellant_kg"]))
    assert r["dv_ep_ms"] == pytest.approx(tsi, rel=5e-4)


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_energy_gain_equals_change_of_orbital_energy(published_results, case):
    r = published_results[case]
    jga = r["energy_gain_jga_J_per_kg"]
    total = r["energy_gain_ep_J_per_kg"] + (0.0 if np.isnan(jga) else jga)
    assert total == pytest.approx(r["energy_gain_analytic_J_per_kg"], rel=1e-3)


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_mass_budget_closes(published_results, case):
    r = published_results[case]
    m0 = r["launch_mass_kg"]
    parts = r["payload_kg"] + r["propellant_kg"] + r["eps_mass_kg"] + r["structure_mass_kg"]
    assert parts == pytest.approx(m0, rel=1e-6)
    assert r["payload_kg"] + r["propellant_kg"] == pytest.approx(r["mu_pp"] * m0, rel=1e-6)
    assert r["eps_mass_kg"] == pytest.approx((1 - 0.30 - r["mu_pp"]) * m0, rel=1e-6)
    assert r["P0_kW"] * 1e3 == pytest.approx(200.0 * r["eps_mass_kg"], rel=1e-9)


def test_payload_converged_in_tolerance(cfg_direct, published_genomes, published_results):
    """Halving the tolerance exponent again changes the payload by far less than 0.1 %."""
    tight = evaluate_population(
        cfg_direct, published_genomes["direct"][None], rtol=1e-11, atol=1e-11
    )._asdict()
    assert tight["payload_kg"][0] == pytest.approx(
        published_results["direct"]["payload_kg"], rel=2e-5
    )
    assert tight["n_accepted"][0] > published_results["direct"]["n_accepted"]


def _random_genomes(n, length, rng):
    g = rng.uniform(-1.0, 1.0, size=(n, length)) / 2.0
    g[:, 0] = 0.0
    g[:, 1] = 0.0
    g[:, 2] = rng.uniform(0.5, 0.6, size=n)
    return g


@pytest.fixture(scope="module")
def mixed_batch(cfg_direct, published_genomes):
    """256 genomes: random ones, the two published genomes, a NaN genome and a sun diver."""
    rng = np.random.default_rng(7)
    L = published_genomes["direct"].size
    g = _random_genomes(256, L, rng)
    g[17] = published_genomes["direct"]
    g[200] = published_genomes["jga"]
    g[5] = np.nan
    diver = np.zeros(L)
    diver[:3] = [
        400.0,
        math.pi,
        0.55,
    ]  # launched retrograde at 20 km/s: perihelion far inside 0.15 AU
    g[9] = diver
    return g


@pytest.fixture(scope="module")
def mixed_results(cfg_direct, mixed_batch):
    return evaluate_population(cfg_direct, mixed_batch, rtol=1e-8, atol=1e-8)._asdict()


def test_batched_equals_unbatched(cfg_direct, mixed_batch, mixed_results):
    alone = evaluate_population(cfg_direct, mixed_batch[[17, 200]], rtol=1e-8, atol=1e-8)._asdict()
    for key in ("payload_kg", "t_200AU_yr", "r_min_AU", "fitness", "dv_ep_ms", "max_thrust_N"):
        np.testing.assert_allclose(
            mixed_results[key][[17, 200]], alone[key], rtol=1e-9, err_msg=key
        )
    assert mixed_results["fitness"][17] == pytest.approx(5.5506, abs=0.01)


def test_failed_individuals_get_zero_and_do_not_poison(mixed_results):
    f = mixed_results["fitness"]
    assert f.shape == (256,)
    assert np.all(np.isfinite(f))
    assert f[5] == 0.0  # NaN genome
    assert f[9] == 0.0 and bool(mixed_results["sun_dive"][9])
    assert np.all(f >= 0.0)
    assert f[17] > 5.0


def test_nonexistent_quantities_are_nan_or_inf(published_results, mixed_results):
    d = published_results["direct"]
    assert np.isnan(d["dv_jga_ms"]) and np.isnan(d["speed_after_flyby_ms"])
    bound = ~mixed_results["hyperbolic"]
    assert bound.any()
    assert np.all(np.isinf(mixed_results["t_200AU_yr"][bound]))
    assert np.all(np.isnan(mixed_results["v_inf_AU_per_yr"][bound]))
    never = ~mixed_results["reached_5p2AU"]
    assert never.any()
    assert json.loads(json.dumps(jsonable({"t": float("inf"), "v": float("nan")}))) == {
        "t": None,
        "v": None,
    }


def test_fixed_initial_conditions_override_genome(published_genomes):
    from sombrero_jax import load_config

    g = published_genomes["direct"].copy()
    g[2] = 0.4  # would be a very different craft
    cfg = load_config("direct", ["initial.mu_pp=0.5604", "initial.c3=0", "initial.launch_angle=0"])
    r = evaluate_population(cfg, g[None])._asdict()
    assert r["payload_kg"][0] == pytest.approx(1551.3, rel=3e-3)
    assert r["mu_pp"][0] == 0.5604


def test_craft_gradient_is_finite_without_a_power_cap(cfg_direct, published_genomes):
    """No cap is p_cap = inf: the craft numbers must still have finite derivatives (refinement)."""
    import jax
    import jax.numpy as jnp

    from sombrero_jax.app.adapters import make_params
    from sombrero_jax.model.dynamics import make_craft

    params = make_params(cfg_direct)
    g = jnp.asarray(published_genomes["direct"])

    def power_at_half_au(x):
        craft = make_craft(params, x)[0]
        return craft.P0 * jnp.minimum(0.5 ** (-craft.kappa), craft.cap_rel)

    grad = jax.grad(power_at_half_au)(g)
    assert bool(jnp.all(jnp.isfinite(grad))) and float(jnp.abs(grad[2])) > 0


@pytest.mark.parametrize("case, payload", [("direct", 2183.61), ("jga", 3521.93)])
def test_cold_start_genomes_beat_the_published_ones_under_the_published_setting(
    case, payload, cfg_direct, cfg_jga
):
    """conf/genomes/cold_*.json (the README's cold-start GA optima): C3 = 0 and angle = 0 in the
    genome, feasible at the converged tolerance with the payload the README reports, above the
    published genome's."""
    from sombrero_jax.app.schema import resolve_genome_path

    cfg = {"direct": cfg_direct, "jga": cfg_jga}[case]
    g, _ = load_genome(resolve_genome_path(cfg, f"cold_{case}.json"))
    assert g[0] == 0.0 and g[1] == 0.0
    r = {k: v[0] for k, v in evaluate_population(cfg, g[None, :])._asdict().items()}
    assert r["fitness"] >= 4.0 and r["t_200AU_yr"] <= 25.0 and 0.25 < r["r_min_AU"] < 0.7
    assert r["payload_kg"] == pytest.approx(payload, abs=0.05)
    assert r["payload_kg"] > CONVERGED[case]["payload_kg"]
    assert r["dv_ep_ms"] == pytest.approx(r["dv_tsiolkovsky_ms"], rel=1e-6)


def test_the_main_commands_best_genome_beats_the_constrained_optimum(cfg_direct):
    """conf/genomes/free_direct.json (the best benchmark run of the main command, the portfolio's
    seed 10): launch genes free (C3 > 0), feasible at the converged tolerance with the payload
    docs/optimiser.md reports, above the C3 = 0 cold-start optimum (cold_direct.json)."""
    from sombrero_jax.app.schema import resolve_genome_path

    g, _ = load_genome(resolve_genome_path(cfg_direct, "free_direct.json"))
    assert 2.0 < g[0] < 2.6 and g[2] == pytest.approx(0.566, abs=1e-3)
    r = {k: v[0] for k, v in evaluate_population(cfg_direct, g[None, :])._asdict().items()}
    assert r["fitness"] >= 4.0 and r["t_200AU_yr"] <= 25.0 and 0.25 < r["r_min_AU"] < 0.7
    assert r["payload_kg"] == pytest.approx(2449.1, abs=0.05)
    assert r["dv_ep_ms"] == pytest.approx(r["dv_tsiolkovsky_ms"], rel=1e-6)


def test_the_jga_portfolios_best_genome_beats_the_refined_best_known(cfg_jga):
    """conf/genomes/portfolio_jga.json (the best benchmark run of +case=jga's default, the wide
    portfolio, under the published setting): C3 = 0 and angle = 0 in the genome, feasible at the
    converged tolerance with the payload docs/optimiser.md reports, above the gradient-refined
    cold-start GA genome (3,537.5 kg) and the published genome."""
    from sombrero_jax.app.schema import resolve_genome_path

    g, _ = load_genome(resolve_genome_path(cfg_jga, "portfolio_jga.json"))
    assert g[0] == 0.0 and g[1] == 0.0
    r = {k: v[0] for k, v in evaluate_population(cfg_jga, g[None, :])._asdict().items()}
    assert r["fitness"] >= 4.0 and r["t_200AU_yr"] <= 25.0 and 0.25 < r["r_min_AU"] < 0.7
    assert r["payload_kg"] == pytest.approx(3699.2, abs=0.05) and r["payload_kg"] > 3537.5
    assert r["payload_kg"] > CONVERGED["jga"]["payload_kg"]
    assert r["dv_ep_ms"] == pytest.approx(r["dv_tsiolkovsky_ms"], rel=1e-6)


def test_string_keys_of_the_old_dict_results_still_work_with_a_warning(
    published_results, cfg_direct, published_genomes
):
    res = evaluate_population(cfg_direct, published_genomes["direct"][None])
    with pytest.warns(DeprecationWarning, match="payload_kg"):
        old = res["payload_kg"]
    np.testing.assert_array_equal(old, res.payload_kg)
    assert res[0] is res.payload_kg  # positions, as any tuple
