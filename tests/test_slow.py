"""Long end-to-end checks (minutes each): `python -m pytest -m slow`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sombrero_jax import evaluate_population, load_config, load_genome
from sombrero_jax.app.adapters import refine_problem_of
from sombrero_jax.app.modes import optimize
from sombrero_jax.app.schema import published_genome_path
from sombrero_jax.search.refine import refine_genomes

pytestmark = pytest.mark.slow


def test_optimize_with_refinement_stage_never_loses_payload(tmp_path):
    """A warm-started optimisation (the GA, 32 x 4) that ends with refine.top_k=1: the refined
    genome is feasible and carries at least the GA's best payload under the exact model."""
    cfg = load_config(
        "direct",
        [
            "evolution/strategy=ga",
            f"init.genome={published_genome_path('direct')}",
            "evolution.population_size=32",
            "evolution.generations=4",
            "initial.c3=0",
            "initial.launch_angle=0",
            "refine.top_k=1",
            "refine.steps=5",
            "refine.n_starts=2",
        ],
    )
    out = optimize.main(cfg, tmp_path)
    ga = json.loads((tmp_path / "summary.json").read_text())
    refined = json.loads((tmp_path / "refined_summary.json").read_text())
    assert (tmp_path / "refined_genome.json").is_file() and (
        tmp_path / "refine_history.png"
    ).is_file()
    assert refined["feasible"] and refined["payload_kg"] >= ga["payload_kg"] - 1e-6
    g, _ = load_genome(tmp_path / "refined_genome.json")
    again = evaluate_population(cfg, g[None])
    assert again.payload_kg[0] == pytest.approx(refined["payload_kg"], rel=1e-9)
    assert out["refined"]["payload_kg"] == refined["payload_kg"]


def test_default_budget_reaches_a_feasible_trajectory(tmp_path):
    """The README's default run (+case=direct, seed 0: the portfolio, 640,000 evaluations, launch
    genes free and held at 0 for the first 10 %) reaches J >= 4 (about 4 minutes on 2 cores)."""
    cfg = load_config("direct", [])
    out = optimize.main(cfg, tmp_path)
    assert out["fitness"] >= 4.0
    assert np.isfinite(out["payload_kg"]) and out["payload_kg"] > 0


def test_cold_start_under_the_published_setting_beats_the_published_jga_genome(tmp_path):
    """The README's JGA cold start under the published setting (C3 = 0, angle = 0, seed 1, the
    default strategy and budget: the wide portfolio, 640,000 evaluations) ends feasible above
    the 3,500 kg goal and so above the published genome's 3,110 kg (10 of 10 benchmark seeds
    did, docs/optimiser.md; 5-6 minutes on 2 cores)."""
    cfg = load_config(
        "jga", ["initial.c3=0", "initial.launch_angle=0", "seed=1", "evolution.progress=false"]
    )
    out = optimize.main(cfg, tmp_path)
    genome, _ = load_genome(tmp_path / "best_genome.json")
    assert genome[0] == 0.0 and genome[1] == 0.0
    assert out["fitness"] >= 4.0 and out["payload_kg"] > 3500.0
    assert abs(out["payload_rel_diff_screen"]) < 1e-3  # the ranking tolerance is not fooling it


def test_refinement_under_the_real_sky_keeps_the_encounter_and_never_loses_payload():
    """Gradient refinement through the real-sky JGA (the SOI event's root in the published path):
    at a fixed launch date the refined genome still meets Jupiter, has finite gradients (its
    history) and at least the start's payload; the mission genes are not moved."""
    cfg = load_config(
        "jga",
        [
            "mission.sky=real",
            "initial.launch_date=2039-12-27T14:24:00",
            "refine.steps=3",
            "refine.n_starts=1",
            "refine.optimizer=adam",
            "refine.learning_rate=1e-4",
            "refine.progress_every=0",
        ],
    )
    g = np.concatenate([load_genome(published_genome_path("jga"))[0], [0.0, 1.34, 1.0]])[None]
    problem, p_refine, p_final = refine_problem_of(cfg)
    refined, hist = refine_genomes(problem, g, p_refine, p_final)
    np.testing.assert_array_equal(refined[:, -3:], g[:, -3:])
    before = evaluate_population(cfg, g)
    after = evaluate_population(cfg, refined)
    assert bool(before.jupiter_encounter[0]) and bool(after.jupiter_encounter[0])
    assert after.payload_kg[0] >= before.payload_kg[0] - 1e-6
    assert after.t_200AU_yr[0] <= cfg.mission.t_target_yr
    stepped = hist["step"] < 3  # the rows of the 3 gradient steps (the last row: evaluation only)
    assert np.isfinite(hist["grad_norm"][stepped]).all() and (hist["grad_norm"][stepped] > 0).all()
