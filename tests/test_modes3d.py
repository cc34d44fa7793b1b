"""Every mode under mission.dynamics=3d: each optimiser strategy evolves 3D genomes (the
out-of-plane genes included) and resumes bitwise; a window map runs and resumes bitwise; refine's
gradients flow through the 3D events (slow)."""

from __future__ import annotations

import csv
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import interrupted_at_call

from sombrero_jax import evaluate_population, load_config, load_genome
from sombrero_jax.app.adapters import layout_of, make_params, refine_problem_of, static_of
from sombrero_jax.app.files import read_csv
from sombrero_jax.app.modes import optimize, window
from sombrero_jax.model.genome import Layout3D
from sombrero_jax.search.refine import refine_genomes

D3 = ["mission.dynamics=3d"]
SMALL = {
    "ga": ["evolution/strategy=ga", "evolution.population_size=16", "evolution.generations=8"],
    "cmaes": [
        "evolution/strategy=cmaes",
        "evolution.cmaes.popsize=8",
        "evolution.budget_evals=64",
        "evolution.generations=8",
    ],
    "portfolio": [
        "evolution/strategy=portfolio",
        "evolution.cmaes.popsize=4",
        "evolution.portfolio.instances=2",
        "evolution.portfolio.halve_at=[0.5]",
        "evolution.budget_evals=64",
        "evolution.generations=8",
    ],
    "portfolio_wide": [
        "evolution/strategy=portfolio_wide",
        "evolution.cmaes.popsize=4",
        "evolution.portfolio.instances=2",
        "evolution.portfolio.halve_at=[0.5]",
        "evolution.budget_evals=64",
        "evolution.generations=8",
    ],
    "islands": [
        "evolution/strategy=islands",
        "evolution.population_size=16",
        "evolution.islands.n_islands=2",
        "evolution.islands.migrate_every=2",
        "evolution.generations=6",
    ],
}
# warm-started from the shipped planar genome (embedded in 3D on load: zero out-of-plane genes)
COMMON = D3 + [
    "evolution.report=false",
    "checkpoint_every=2",
    "seed=5",
    "init.genome=free_direct.json",
]


@pytest.fixture(scope="module")
def runs_3d(tmp_path_factory):
    out = {}
    for name, ov in SMALL.items():
        d = tmp_path_factory.mktemp(f"run3d_{name}")
        out[name] = (d, optimize.main(load_config("direct", ov + COMMON), d))
    return out


@pytest.mark.parametrize("name", sorted(SMALL))
def test_each_strategy_evolves_3d_genomes_with_their_out_of_plane_genes(runs_3d, name):
    d, out = runs_3d[name]
    layout = layout_of(load_config("direct", D3))
    assert isinstance(layout, Layout3D)
    genome, meta = load_genome(d / "best_genome.json", layout)
    assert genome.shape == (layout.length,) and meta["dynamics"] == "3d"
    hist = read_csv(d / "history.csv")
    assert out["evaluations"] == int(hist["evaluations"][-1])
    assert np.all(np.isfinite(hist["best_rank"]))
    # the best genome, re-evaluated under the 3D config, is the run's result
    cfg = load_config("direct", SMALL[name] + COMMON)
    m = evaluate_population(
        cfg, genome[None], rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol
    )
    np.testing.assert_allclose(m.fitness[0], out["fitness_screen"], rtol=1e-9)
    assert out["fitness_screen"] > 4.0  # feasible: the planar warm start flies in 3D


# the resume logic of each strategy is tested in test_strategies.py; here one GA-state and one
# evosax-state strategy carry 3D genomes through a checkpoint
@pytest.mark.parametrize("name", ["islands", "portfolio"])
def test_a_3d_run_resumes_bitwise_after_ctrl_c(runs_3d, name, tmp_path):
    d0, _ = runs_3d[name]
    cfg = load_config("direct", SMALL[name] + COMMON)
    out = optimize.main(cfg, tmp_path, evaluate=interrupted_at_call(5))
    assert out["interrupted"]
    optimize.main(load_config("direct", [f"resume={tmp_path}"]), tmp_path / "unused")
    assert (tmp_path / "best_genome.json").read_bytes() == (d0 / "best_genome.json").read_bytes()


MAP3 = D3 + [
    "mode=window",
    "mission.sky=real",
    "mission.launch_window=[2037-09-21,2037-10-11]",
    "mission.exit_longitude_deg=255.8",
    "mission.exit_cone_deg=20",
    "window.step_days=10",
    "window.population=16",
    "window.generations=4",
    "window.migrate_every=2",
    "window.ideal_payload_kg=3521.9",
    "checkpoint_every=1",
    "seed=0",
]


def test_a_3d_window_map_reports_latitude_and_resumes_bitwise(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    window.main(load_config("jga", MAP3), a)
    assert json.loads((a / "window_summary.json").read_text())["dynamics"] == "3d"
    with open(a / "window.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["launch_date"][:10] for r in rows] == ["2037-09-21", "2037-10-01", "2037-10-11"]
    feasible = [r for r in rows if r["feasible"] == "1"]
    assert feasible  # the 2037 nose window opens at these dates from the cold-start genome
    best = max(feasible, key=lambda r: float(r["payload_kg"]))
    assert float(best["payload_kg"]) > 3000.0  # the 2037 nose window, flown in 3D
    # the exit cone is the 3D angle to (255.8, +5.2) deg: within it, and reported
    assert float(best["exit_offset_deg"]) <= 20.0
    assert np.isfinite(float(best["exit_latitude_deg"]))
    interrupted = window.main(load_config("jga", MAP3), b, evaluate=interrupted_at_call(2 + 2))
    assert interrupted["interrupted"]
    window.main(load_config("jga", MAP3 + [f"resume={b}"]), b / "unused")
    assert (b / "window.csv").read_bytes() == (a / "window.csv").read_bytes()
    for name in sorted(p.name for p in (a / window.GENOMES_DIR).iterdir()):
        ga = json.loads((a / window.GENOMES_DIR / name).read_text())["genome"]
        gb = json.loads((b / window.GENOMES_DIR / name).read_text())["genome"]
        assert ga == gb


@pytest.mark.slow
def test_refine_gradients_flow_through_the_3d_events_and_never_lose_payload():
    """The smoothed 3D objective's gradient w.r.t. the beta neuron's bias is finite and
    nonzero (the out-of-plane steering reaches the payload through the 3D SOI event and flyby),
    and refine never returns a worse genome."""
    over = D3 + [
        "mission.sky=real",
        "initial.launch_date=2037-10-11",
        "refine.steps=2",
        "refine.n_starts=1",
        "refine.optimizer=adam",
        "refine.learning_rate=1e-5",
        "refine.rtol=1e-7",
        "refine.atol=1e-7",
        "refine.progress_every=0",
    ]
    cfg = load_config("jga", over)
    layout = layout_of(cfg)
    g, _ = load_genome("conf/genomes/nose_jga_2037-10-11.json", layout)
    problem, p_refine, p_final = refine_problem_of(cfg)
    refined, hist = refine_genomes(problem, g[None], p_refine, p_final)
    fin = hist["final"]
    assert fin["after"]["payload_kg"][0] >= fin["before"]["payload_kg"][0] - 1e-9
    assert refined.shape == (1, layout.length)
    # the gradient itself, of the exact model's payload (published diffrax path)
    from sombrero_jax.solve.diffrax_path3d import evaluate_one_3d

    static = static_of(cfg)
    params = make_params(cfg)
    beta_bias = layout.layer_offsets[-1] + layout.n_outputs - 1

    def payload(x):
        return evaluate_one_3d(static, params, jnp.asarray(g).at[beta_bias].set(x)).payload_kg

    d = float(jax.jit(jax.grad(payload))(0.0))
    assert np.isfinite(d) and d != 0.0
