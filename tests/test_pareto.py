"""mode=pareto: the front is feasible, non-dominated and reproducible; the archive keeps every
non-dominated point; the constraints; config errors; bitwise resume; replay through
load_genome; three objectives."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import moocore
import numpy as np
import pytest
from conftest import interrupted_at_call

from sombrero_jax import evaluate_population, load_config, load_genome
from sombrero_jax.app import pareto_thermal as pt
from sombrero_jax.app import schema_modes
from sombrero_jax.app.adapters import layout_of, make_params, spec_of, static_of
from sombrero_jax.app.files import read_csv
from sombrero_jax.app.modes import pareto
from sombrero_jax.app.schema import ConfigError, best_genome_path, published_genome_path
from sombrero_jax.model.genome import N_INITIAL, GenomeError
from sombrero_jax.model.metrics import Metrics
from sombrero_jax.model.thermal import ALPHA_NET_DEFAULT, EPS_DEFAULT, T_of_r, celsius
from sombrero_jax.search import pareto as pa
from sombrero_jax.search.ga import random_genomes
from sombrero_jax.solve.batch import evaluate_batch

# one small run shared by the tests: 16 genomes (4 jittered copies of free_direct.json), then
# 5 generations of 16
RUN = [
    "mode=pareto",
    "pareto.population_size=16",
    "pareto.budget_evals=96",
    "checkpoint_every=2",
    "seed=3",
    "pareto.progress=false",
]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("pareto_a")
    out = pareto.main(load_config("direct", RUN), run_dir)
    return run_dir, out


def _front(run_dir):
    with np.load(run_dir / pareto.FRONT_NPZ) as z:
        return {k: z[k] for k in z.files}


def _screen_params(cfg):
    p = make_params(
        cfg, rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol, screen=True
    )
    # float64, not weakly typed: the run's own parameters (the compiled evaluator is reused)
    return p._replace(t_target_yr=jnp.asarray(float(cfg.pareto.t_range_yr[1]), dtype=jnp.float64))


def test_objective_and_algorithm_names_agree_with_the_search_layer():
    assert tuple(pa.OBJECTIVES) == schema_modes.PARETO_OBJECTIVES
    assert pa.ALGORITHMS == schema_modes.PARETO_ALGORITHMS
    assert pa.MANY_OBJECTIVE == schema_modes.PARETO_MANY_OBJECTIVE
    assert pa.MUTATIONS == schema_modes.PARETO_MUTATIONS


def test_front_is_feasible_non_dominated_and_reevaluates_to_its_objectives(small_run):
    run_dir, out = small_run
    for name in (
        "pareto.csv", "pareto_genomes.npz", "pareto.png", "hypervolume.png", "history.csv",
        pareto.CHECKPOINT, pareto.CONFIG_FILE,
    ):  # fmt: skip
        assert (run_dir / name).is_file(), name
    z = _front(run_dir)
    cols = list(z["columns"])
    v = z["values"]
    pay_s, t_s = v[:, cols.index("payload_screen_kg")], v[:, cols.index("t_200AU_screen_yr")]
    assert len(pay_s) == out["front_size"] >= 3
    # mutually non-dominated in (max payload, min t), and sorted by t
    assert moocore.is_nondominated(np.column_stack([-pay_s, t_s])).all()
    assert np.all(np.diff(t_s) > 0) and np.all(np.diff(pay_s) > 0)
    # re-evaluated at the screening tolerance: bitwise the stored objectives, every constraint met
    cfg = load_config("direct", RUN)
    p = _screen_params(cfg)
    m = Metrics(
        *(np.asarray(x) for x in evaluate_batch(static_of(cfg), p, jnp.asarray(z["genomes"])))
    )
    _, G, _ = pa.objectives_and_constraints(m, p, ("payload_kg", "t_200AU_yr"), (15.0, 40.0))
    np.testing.assert_array_equal(m.payload_kg, pay_s)
    np.testing.assert_array_equal(m.t_200AU_yr, t_s)
    assert pa.feasible(G).all()
    assert np.all((t_s >= 15.0) & (t_s <= 40.0)) and np.all(pay_s >= 0.0)
    # the seed (free_direct.json, 2,449 kg at 24.99 yr) is on or under the front: seeding works
    assert pa.attainment(t_s, pay_s, 25.0) >= 2449.0


def test_archive_hypervolume_never_decreases_over_the_run(small_run):
    run_dir, _ = small_run
    hist = read_csv(run_dir / "history.csv")
    np.testing.assert_array_equal(hist["generation"], np.arange(6))
    np.testing.assert_array_equal(hist["evaluations"], 16 * np.arange(1, 7))
    assert hist["hypervolume"][0] > 0.0
    assert np.all(np.diff(hist["hypervolume"]) >= 0.0)
    assert np.all(np.diff(hist["min_t_200AU_yr"]) <= 0.0)
    assert np.all(np.diff(hist["best_payload_kg"]) >= 0.0)


def test_archive_update_never_loses_a_non_dominated_point():
    """Random batches of feasible and infeasible points: after every update each point of the
    previous front is weakly dominated by one of the new front, the front is mutually
    non-dominated, and no infeasible point ever enters it."""
    rng = np.random.default_rng(7)
    arc = pa.Archive.empty(3, 2)
    ref = np.array([0.0, 40.0])
    hv = 0.0
    for k in range(30):
        F = np.column_stack([-rng.uniform(0, 5, 40), rng.uniform(15, 40, 40)])
        ok = rng.uniform(size=40) < 0.6
        F[~ok] -= 10.0  # infeasible points that would dominate everything
        genomes = rng.normal(size=(40, 3))
        new = pa.update_archive(arc, genomes, F, np.zeros((40, len(pa.VALUE_FIELDS))), ok, 40 * k)
        for f in arc.F:
            assert np.any(np.all(f >= new.F, axis=1)), f
        assert moocore.is_nondominated(new.F).all()
        assert np.all(new.F[:, 0] >= -5.0) and np.all(new.F[:, 1] >= 15.0)  # no infeasible
        h = pa.hypervolume(new.F, ref)
        assert h >= hv
        arc, hv = new, h


def test_constraints_fail_in_stage_order_on_the_best_direct_genome(cfg_direct):
    """free_direct.json (2,449 kg, t_200AU 24.99 yr, r_min 0.298 AU) is feasible for t_200AU in
    [15, 40] yr; a range ending at 24 yr fails the time constraint (by its 1 yr, / 24 yr) and
    counts the payload stage after it as failed; a stage-1 window above its perihelion fails
    that stage, and every later one counts 1."""
    genome = load_genome(best_genome_path("direct"))[0][None]
    p = make_params(cfg_direct)
    m = Metrics(
        *(np.asarray(x) for x in evaluate_batch(static_of(cfg_direct), p, jnp.asarray(genome)))
    )
    names = ("payload_kg", "t_200AU_yr")
    F, G, values = pa.objectives_and_constraints(m, p, names, (15.0, 40.0))
    assert pa.feasible(G).all() and F[0, 0] == pytest.approx(-2.4491, abs=1e-4)
    assert values[0, pa.VALUE_FIELDS.index("t_200AU_yr")] == pytest.approx(24.987, abs=1e-3)
    _, G, _ = pa.objectives_and_constraints(m, p, names, (15.0, 24.0))
    t_col = pa.CONSTRAINTS.index("t_range")
    assert np.flatnonzero(G[0] > 0).tolist() == [t_col, t_col + 1]  # the payload stage after it
    assert G[0, t_col] == pytest.approx((24.987 - 24.0) / 24.0, abs=1e-4) and G[0, -1] == 1.0
    high = p._replace(r_min_lo_AU=jnp.asarray(0.35), r_min_hi_AU=jnp.asarray(0.7))
    _, G, _ = pa.objectives_and_constraints(m, high, names, (15.0, 40.0))
    band = pa.CONSTRAINTS.index("perihelion_band")
    assert G[0, :band].tolist() == [0.0] * band
    assert G[0, band] == pytest.approx((0.35 - 0.2980) / pa.R_SCALE_AU, abs=1e-3)
    assert np.all(G[0, band + 1 :] == 1.0)
    # the sum of violations orders stages: this one violates more than a late trajectory
    _, G_late, _ = pa.objectives_and_constraints(m, p, names, (15.0, 24.0))
    assert G.sum() > G_late.sum()


@pytest.mark.parametrize(
    "override, needle",
    [
        ("pareto.objectives=[payload_kg,speed]", "pareto.objectives[1]='speed' is invalid"),
        ("pareto.objectives=[payload_kg]", "pareto.objectives=['payload_kg'] is invalid"),
        (
            "pareto.objectives=[payload_kg,t_200AU_yr,T_array_max_C]",
            "pareto.algorithm='nsga2' is invalid: allowed one of smsemoa, nsga3 with 3",
        ),
        (
            "pareto.t_range_yr=[40,15]",
            "pareto.t_range_yr=[40.0, 15.0] is invalid: allowed [lo, hi]",
        ),
        ("pareto.t_range_yr=[-1,15]", "pareto.t_range_yr[0]=-1.0 is invalid: allowed (0.0, inf)"),
        (
            "pareto.population_size=4",
            "pareto.population_size=4 is invalid: allowed an integer in [8",
        ),
        ("pareto.budget_evals=2000000", "pareto.budget_evals=2000000 is invalid"),
        (
            "pareto.budget_evals=100",
            "pareto.population_size=256 is invalid: allowed <= pareto.budget_evals = 100",
        ),
        (
            "pareto.reference_point=[0]",
            "pareto.reference_point=[0.0] is invalid: allowed null or 2",
        ),
        ("pareto.algorithm=moead", "pareto.algorithm='moead' is invalid"),
    ],
)
def test_config_errors_name_the_field_and_the_allowed_range(override, needle):
    with pytest.raises(ConfigError) as exc:
        load_config("direct", ["mode=pareto", override])
    assert needle in str(exc.value)


def test_pareto_settings_are_not_checked_by_other_modes():
    load_config("direct", ["mode=simulate", "pareto.objectives=[payload_kg]"])
    with pytest.raises(ConfigError, match=r"pareto\.index=-1 is invalid"):
        load_config("direct", ["mode=simulate", "pareto.index=-1"])


def test_a_seed_genome_file_that_does_not_exist_names_the_field(tmp_path):
    cfg = load_config("direct", RUN + ["pareto.seed_genomes=[/nonexistent.json]"])
    with pytest.raises(ConfigError, match=r"pareto.seed_genomes\[0\]='/nonexistent.json'"):
        pareto.main(cfg, tmp_path)


def _assert_same_front(a, b):
    za, zb = _front(a), _front(b)
    for k in ("genomes", "values"):
        assert za[k].tobytes() == zb[k].tobytes(), k
    assert (a / "pareto.csv").read_bytes() == (b / "pareto.csv").read_bytes()


def test_ctrl_c_checkpoints_and_resume_gives_bitwise_the_same_front(small_run, tmp_path):
    run_dir_a, _ = small_run
    # one call per generation: interrupted while evaluating generation 3
    out = pareto.main(load_config("direct", RUN), tmp_path, evaluate=interrupted_at_call(4))
    assert out["interrupted"] and out["generation"] == 2
    out = pareto.main(load_config("direct", RUN + [f"resume={tmp_path}"]), tmp_path / "unused")
    assert not out["interrupted"] and out["generation"] == 5 and out["evaluations"] == 96
    _assert_same_front(tmp_path, run_dir_a)


def test_resume_after_a_crash_continues_bitwise_from_the_last_checkpoint(small_run, tmp_path):
    """A run that dies in generation 4 without writing anything (as a SIGKILL) resumes from the
    checkpoint of generation 2 and ends with the uninterrupted run's front."""
    run_dir_a, _ = small_run
    calls = {"n": 0}

    def dies(static, params, genomes):
        calls["n"] += 1
        if calls["n"] == 5:
            raise RuntimeError("killed")
        return evaluate_batch(static, params, genomes)

    with pytest.raises(RuntimeError, match="killed"):
        pareto.main(load_config("direct", RUN), tmp_path, evaluate=dies)
    assert not (tmp_path / pareto.FRONT_CSV).exists()
    st = pareto.load_checkpoint(tmp_path / pareto.CHECKPOINT)
    assert st.generation == 2 and st.evals == 48
    pareto.main(load_config("direct", RUN + [f"resume={tmp_path}"]), tmp_path / "unused")
    _assert_same_front(tmp_path, run_dir_a)


def test_replay_of_a_front_point_gives_its_stored_payload(small_run):
    run_dir, _ = small_run
    cfg = load_config("direct", ["mode=simulate", "pareto.index=1"])
    path = run_dir / pareto.FRONT_NPZ
    genome, meta = load_genome(path, layout_of(cfg), index=cfg.pareto.index)
    csv = read_csv(run_dir / "pareto.csv")
    assert meta["sky"] == "ideal" and meta["pareto_index"] == 1 and csv["index"][1] == 1
    np.testing.assert_array_equal(genome, _front(run_dir)["genomes"][1])
    m = evaluate_population(cfg, genome[None])  # solver.rtol, as mode=simulate
    assert m.payload_kg[0] == meta["payload_kg"]
    assert m.payload_kg[0] == pytest.approx(csv["payload_kg"][1], rel=1e-9)
    assert m.t_200AU_yr[0] == pytest.approx(csv["t_200AU_yr"][1], rel=1e-9)
    with pytest.raises(
        GenomeError, match=r"choose one with pareto\.index .* allowed pareto\.index=0"
    ):
        load_genome(path, layout_of(cfg))
    with pytest.raises(GenomeError, match=r"drop pareto\.index"):
        load_genome(published_genome_path("direct"), layout_of(cfg), index=0)


def test_simulate_mode_replays_a_front_point_from_the_npz(small_run, tmp_path, capsys):
    """``mode=simulate genome=RUN_DIR/pareto_genomes.npz pareto.index=K``: the report of point K
    carries its pareto.csv payload and flight time (solver.rtol)."""
    from sombrero_jax.app.modes import simulate

    run_dir, _ = small_run
    npz = run_dir / pareto.FRONT_NPZ
    cfg = load_config("direct", ["mode=simulate", f"genome={npz}", "pareto.index=1"])
    summary = simulate.main(cfg, tmp_path)
    csv = read_csv(run_dir / "pareto.csv")
    assert summary["payload_kg"] == pytest.approx(csv["payload_kg"][1], rel=1e-9)
    assert summary["t_200AU_yr"] == pytest.approx(csv["t_200AU_yr"][1], rel=1e-9)
    assert (tmp_path / "summary.json").is_file()
    assert "pareto_genomes.npz" in capsys.readouterr().out


@pytest.mark.parametrize("algorithm", ["nsga3", "smsemoa"])
def test_three_objectives_give_a_three_column_front(algorithm, tmp_path):
    names = ["payload_kg", "t_200AU_yr", "T_array_max_C"]
    cfg = load_config(
        "direct",
        [
            "mode=pareto",
            f"pareto.objectives=[{','.join(names)}]",
            f"pareto.algorithm={algorithm}",
            "pareto.population_size=12",
            "pareto.budget_evals=36",
            "pareto.progress=false",
        ],
    )
    out = pareto.main(cfg, tmp_path)
    z = _front(tmp_path)
    assert str(z["text_objectives"]).split(",") == names
    cols = list(z["columns"])
    F = np.column_stack(
        [
            -z["values"][:, cols.index("payload_screen_kg")],
            z["values"][:, cols.index("t_200AU_screen_yr")],
            z["values"][:, cols.index("T_array_max_screen_C")],
        ]
    )
    assert out["front_size"] == len(F) >= 1 and moocore.is_nondominated(F).all()
    assert out["hypervolume_unit"] == "t x yr x 100 degC" and out["hypervolume"] > 0.0
    # the peak temperature (radiative equilibrium at the closest approach) of perihelia inside
    # the stage-1 window 0.25-0.70 AU: T(0.70 AU) = 122 degC .. T(0.25 AU) = 389 degC
    T_at = lambda r: float(celsius(T_of_r(r, ALPHA_NET_DEFAULT, EPS_DEFAULT, EPS_DEFAULT)))  # noqa: E731
    assert np.all((F[:, 2] >= T_at(0.70)) & (F[:, 2] <= T_at(0.25)))
    assert (tmp_path / "pareto.png").is_file()
    # what a hotter array buys: each entry of pareto_thermal.csv is the best feasible front point
    # (at the report's tolerance, pareto.csv) within its flight time and allowed temperature
    front = read_csv(tmp_path / pareto.FRONT_CSV)
    table = read_csv(tmp_path / pareto.THERMAL_CSV)
    ok = front["feasible"] > 0.5
    for t in pt.THERMAL_TIMES_YR:
        for T, got in zip(table["T_allowed_C"], table[pt.column_of(t)]):
            sel = ok & (front["t_200AU_yr"] <= t) & (front["T_array_max_C"] <= T)
            want = front["payload_kg"][sel].max() if sel.any() else np.nan
            np.testing.assert_equal(got, want)
    assert (tmp_path / pareto.THERMAL_PNG).is_file()
    assert set(out["thermal"]["marginal_kg_per_50C"]) == {f"{t:g}" for t in pt.THERMAL_TIMES_YR}


def test_payload_vs_allowed_temperature_is_monotone_and_its_slope_is_the_sweeps_rule():
    # a synthetic front: payload = 10 kg per degC above 300 degC, times 20 .. 30 yr
    T = np.array([300.0, 350.0, 400.0, 450.0, 500.0])
    t200 = np.array([24.0, 24.0, 24.0, 24.0, 29.0])
    pay = 10.0 * (T - 300.0)
    table = pt.attainment_table(t200, T, pay)
    p25 = table[pt.column_of(25.0)]
    assert np.isnan(p25[0])  # nothing at or below 200 degC
    assert np.all(np.diff(p25[~np.isnan(p25)]) >= 0.0)  # a hotter limit never loses payload
    assert np.isnan(table[pt.column_of(20.0)]).all()
    # the least-squares slope within +-50 degC of 400 degC of the staircase 500, 500, 1000, 1000,
    # 1500 kg (350 ... 450 degC): 10 kg per degC, i.e. 500 kg per 50 degC
    marg = pt.marginals(table)
    assert marg[20.0] is None
    assert marg[25.0] == pytest.approx(500.0)
    # a longer flight time never carries less; only the 30-yr curve reaches the 29-yr point
    p30 = table[pt.column_of(30.0)]
    assert np.all(p30[~np.isnan(p25)] >= p25[~np.isnan(p25)])
    assert (p25[-1], p30[-1]) == (1500.0, 2000.0)
    # the sweep's stated slope (docs/thermal.md, collector: +104.8 kg from unrounded payloads)
    sweep = pt.sweep_of("direct", pt.emission_of(0.9, 0.9, 0.9))
    assert pt.sweep_marginal(sweep) == pytest.approx(104.8, abs=0.5)
    assert pt.emission_of(0.9, 0.9, 0.0) == "one-sided" and pt.emission_of(0.8, 0.9, 0.9) is None


@pytest.mark.slow
def test_resume_after_sigkill_gives_bitwise_the_same_front(small_run, tmp_path):
    run_dir_a, _ = small_run
    env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(tmp_path / "jax_cache"))
    killed = tmp_path / "killed"
    cmd = [sys.executable, "-m", "sombrero_jax.run", "+case=direct", *RUN]
    with open(tmp_path / "killed.log", "w") as log:
        proc = subprocess.Popen(
            cmd + [f"hydra.run.dir={killed}"], cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
            env=env,
        )  # fmt: skip
    deadline = time.monotonic() + 240
    try:
        while True:
            assert proc.poll() is None, (tmp_path / "killed.log").read_text()
            assert time.monotonic() < deadline
            ckpt = killed / pareto.CHECKPOINT
            if ckpt.is_file() and pareto.load_checkpoint(ckpt).generation >= 2:
                break
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    assert not (killed / pareto.FRONT_CSV).exists()
    cmd = [sys.executable, "-m", "sombrero_jax.run", "+case=direct", "mode=pareto"]
    cmd.append(f"resume={killed}")
    rc = subprocess.call(cmd + [f"hydra.run.dir={tmp_path / 'r'}"], cwd=tmp_path, env=env)
    assert rc == 0
    _assert_same_front(killed, run_dir_a)


@pytest.mark.slow
@pytest.mark.parametrize(
    "case, overrides",
    [
        ("jga", ["mission.sky=real", "initial.launch_date=2031-03-01"]),
        (
            "direct",
            ["mission.sky=real", "initial.launch_date=2030-06-01", "spacecraft.array.T_max_C=400"],
        ),
        ("direct", ["initial.c3=0", "initial.launch_angle=0", "spacecraft.array.T_max_C=400"]),
    ],
)
def test_real_sky_thermal_limit_and_fixed_launch_genes_give_a_feasible_front(
    case, overrides, tmp_path
):
    cfg = load_config(
        case,
        overrides + ["mode=pareto", "pareto.population_size=32", "pareto.budget_evals=160",
                     "pareto.progress=false"],
    )  # fmt: skip
    out = pareto.main(cfg, tmp_path)
    assert out["front_size"] >= 1
    csv = read_csv(tmp_path / "pareto.csv")
    assert np.all((csv["t_200AU_screen_yr"] >= 15.0) & (csv["t_200AU_screen_yr"] <= 40.0))
    if "spacecraft.array.T_max_C=400" in overrides:  # hard limit: outside r(400 degC) = 0.242 AU
        assert np.all(csv["r_min_screen_AU"] > 0.242)
    if "initial.c3=0" in overrides:
        assert np.all(csv["c3_km2_s2"] == 0.0)


def test_annealed_mutation_falls_geometrically_from_sigma_m_to_its_final_value():
    frame = pa.Frame.of(spec_of(load_config("direct", ["mode=pareto"])))
    mut = pa.GeneMutation(frame, p_m=0.1, sigma_m=0.2, sigma_final=0.05)
    sigmas = []
    for frac in (-0.5, 0.0, 0.5, 1.0, 2.0):
        mut.set_progress(frac)
        sigmas.append(mut.sigma)
    assert sigmas[0] == sigmas[1] == 0.2  # before the start: clipped
    assert sigmas[2] == pytest.approx(0.1)  # the geometric mean of 0.2 and 0.05
    assert sigmas[3] == sigmas[4] == pytest.approx(0.05)
    constant = pa.GeneMutation(frame, p_m=0.1, sigma_m=0.2)
    constant.set_progress(0.9)
    assert constant.sigma == 0.2
    # the mutation's spread follows sigma: the relative change of the mutated genes
    genomes = np.asarray(random_genomes(jax.random.PRNGKey(0), frame.spec, 64))
    x = frame.encode(genomes)
    spread = {}
    for frac in (0.0, 1.0):
        mut.set_progress(frac)
        y = mut._do(None, x, random_state=np.random.default_rng(5))
        g = frame.decode(y)
        net = slice(N_INITIAL, frame.spec.layout.network_end)
        rel = np.abs(g[:, net] / genomes[:, net] - 1.0)
        spread[frac] = float(np.median(rel[rel > 1e-12]))
    assert spread[1.0] < 0.5 * spread[0.0]
