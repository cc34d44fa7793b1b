"""Closed-form sensitivity (MODEL.md section 8): hand calculation, published thresholds, exactness
against a re-simulation, and mode=sensitivity's files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sombrero_jax import evaluate_population, load_config
from sombrero_jax.app.files import read_csv
from sombrero_jax.app.modes.sensitivity import main
from sombrero_jax.app.schema import ConfigError, published_genome_path
from sombrero_jax.search.sensitivity import (
    PUBLISHED_THRESHOLDS,
    Reference,
    alpha_threshold,
    closed_form_payload,
    paper_reference,
    reference_from_summary,
    thresholds,
)
from sombrero_jax.solve.batch import evaluate_batch

HAND = Reference(
    m0_kg=10_000.0, propellant_kg=4_000.0, eps_mass_kg=2_000.0, alpha_EPS=100.0, mu_s=0.30
)


def test_closed_form_matches_hand_calculation():
    # P0 = 100 W/kg * 2000 kg = 200 kW; mu_p = 0.4
    # SIM300 takes HAND.P0_W for a constant (HAND is a module-level name); it is the tested value
    assert HAND.P0_W == pytest.approx(2.0e5)  # noqa: SIM300
    # at the reference point: m0 - structure - EPS - propellant = 10000 - 3000 - 2000 - 4000
    assert HAND.payload_kg == pytest.approx(1000.0)
    # alpha = 200 W/kg halves the EPS (1000 kg), mu_s = 0.25 frees 500 kg of structure
    assert closed_form_payload(HAND, 200.0, 0.25) == pytest.approx(2500.0)
    # broadcasting over a grid: (mu_s, alpha)
    grid = closed_form_payload(HAND, np.array([[50.0, 100.0, 400.0]]), np.array([[0.2], [0.3]]))
    assert grid.shape == (2, 3)
    np.testing.assert_allclose(grid, [[0, 2000, 3500], [-1000, 1000, 2500]], atol=1e-9)


def test_threshold_is_the_inverse_of_the_closed_form():
    # 100 kg at mu_s = 0.30: 200 kW / (3000 kg - 100 kg)
    a = alpha_threshold(HAND, 100.0, 0.30)
    assert a == pytest.approx(2.0e5 / 2900.0)
    assert closed_form_payload(HAND, a, 0.30) == pytest.approx(100.0)
    # no alpha_EPS carries 3000 kg of payload when only 3000 kg are left for EPS + payload
    assert alpha_threshold(HAND, 3000.0, 0.30) == float("inf")
    assert list(thresholds(HAND, [100, 1000], 0.3)) == [
        "alpha_threshold_100kg_W_per_kg",
        "alpha_threshold_1000kg_W_per_kg",
    ]


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_published_table_reproduces_published_thresholds(case):
    ref = paper_reference(case)
    for m, published in PUBLISHED_THRESHOLDS[case].items():
        assert alpha_threshold(ref, m, 0.30) == pytest.approx(published, rel=5e-3)


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_converged_trajectory_thresholds(case, published_results):
    """This model's converged trajectories: direct reproduces the published values; the JGA
    trajectory uses 27 kg less propellant than the paper's coarse one, which lowers its
    thresholds."""
    r = published_results[case]
    ref = reference_from_summary(r, alpha_EPS=200.0, mu_s=0.30)
    assert ref.payload_kg == pytest.approx(float(r["payload_kg"]), abs=1e-6)
    t = {m: alpha_threshold(ref, m, 0.30) for m in (100.0, 1000.0)}
    pub = PUBLISHED_THRESHOLDS[case]
    if case == "direct":
        for m in t:
            assert t[m] == pytest.approx(pub[m], rel=5e-3)
    else:
        for m in t:
            assert 0.97 * pub[m] < t[m] < pub[m]
        assert t[100.0] == pytest.approx(71.39, abs=0.02) and t[1000.0] == pytest.approx(
            88.38, abs=0.02
        )


def test_closed_form_is_exact_for_a_rescaled_craft(
    cfg_direct, published_genomes, published_results
):
    """A craft with another alpha_EPS and mu_s but the same P0 and m0 flies the same trajectory:
    its simulated payload is the closed form's. Also: changing these numbers does not recompile."""
    ref = reference_from_summary(published_results["direct"], alpha_EPS=200.0, mu_s=0.30)
    alpha, mu_s = 150.0, 0.27
    mu_eps = ref.P0_W / (alpha * ref.m0_kg)  # same P0
    cfg = load_config(
        "direct",
        [
            f"spacecraft.alpha_EPS={alpha}",
            f"spacecraft.mu_s={mu_s}",
            f"initial.mu_pp={1.0 - mu_s - mu_eps!r}",
            "initial.c3=0",
            "initial.launch_angle=0",
            # the floors would otherwise cut the thrust of a lighter payload
            "cutoffs.m_min_frac=0",
            "cutoffs.m_min_kg=0",
        ],
    )
    n_compiled = evaluate_batch._cache_size()
    res = evaluate_population(cfg, published_genomes["direct"][None, :])
    assert evaluate_batch._cache_size() == n_compiled
    assert float(res.propellant_kg[0]) == pytest.approx(ref.propellant_kg, rel=1e-6)
    assert float(res.payload_kg[0]) == pytest.approx(
        float(closed_form_payload(ref, alpha, mu_s)), abs=0.05
    )


@pytest.fixture(scope="module")
def sensitivity_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sens")
    cfg = load_config("jga", ["mode=sensitivity", "sensitivity.n_alpha=26", "sensitivity.n_mu_s=7"])
    return d, main(cfg, d)


def test_sensitivity_mode_writes_map_csv_and_json(sensitivity_run):
    d, out = sensitivity_run
    for name in ("sensitivity_map.png", "sensitivity_grid.csv", "sensitivity.json"):
        assert (d / name).is_file()
    assert (d / "sensitivity_map.png").stat().st_size > 30_000
    js = json.loads((d / "sensitivity.json").read_text())
    a100, a1000 = js["alpha_threshold_100kg_W_per_kg"], js["alpha_threshold_1000kg_W_per_kg"]
    # default reference: the evaluated (converged) trajectory; the paper variant alongside
    assert js["reference_kind"] == "trajectory"
    assert a100 == pytest.approx(71.39, abs=0.02) and a1000 == pytest.approx(88.38, abs=0.02)
    paper = js["variants"]["paper"]
    assert paper["alpha_threshold_100kg_W_per_kg"] == pytest.approx(71.80, rel=5e-3)
    assert paper["alpha_threshold_1000kg_W_per_kg"] == pytest.approx(89.02, rel=5e-3)
    assert abs(paper["rel_error_vs_published"]["alpha_threshold_1000kg_W_per_kg"]) < 5e-3
    # the grid: every (alpha, mu_s) point once, payload = closed form of the reference
    g = read_csv(d / "sensitivity_grid.csv")
    assert g["payload_kg"].size == 26 * 7
    assert g["alpha_EPS_W_per_kg"].min() == 50.0 and g["alpha_EPS_W_per_kg"].max() == 300.0
    ref = Reference(
        *(
            js["reference"][k]
            for k in ("m0_kg", "propellant_kg", "eps_mass_kg", "alpha_EPS_W_per_kg", "mu_s")
        )
    )
    np.testing.assert_allclose(
        g["payload_kg"],
        closed_form_payload(ref, g["alpha_EPS_W_per_kg"], g["mu_s"]),
        rtol=1e-9,
        atol=1e-6,
    )
    assert out["alpha_threshold_100kg_W_per_kg"] == a100


def test_paper_reference_needs_the_published_genome(tmp_path):
    other = tmp_path / "best_genome.json"
    other.write_text(published_genome_path("direct").read_text())
    cfg = load_config(
        "direct", ["mode=sensitivity", "sensitivity.reference=paper", f"genome={other}"]
    )
    with pytest.raises(ConfigError, match=r"sensitivity\.reference='paper'"):
        main(cfg, tmp_path / "run")


@pytest.mark.parametrize(
    "override, needle",
    [
        ("sensitivity.reference=table", "sensitivity.reference='table' is invalid"),
        ("sensitivity.alpha_max=20", "sensitivity.alpha_max=20.0 is invalid"),
        ("sensitivity.n_mu_s=1", "sensitivity.n_mu_s=1 is invalid"),
        ("sensitivity.thresholds_kg=[100,-5]", "sensitivity.thresholds_kg[1]=-5.0 is invalid"),
    ],
)
def test_bad_sensitivity_config_is_named(override, needle):
    with pytest.raises(ConfigError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        load_config("direct", ["mode=sensitivity", override])
