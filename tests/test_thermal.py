"""The solar arrays' temperature limit: r(T) by radiative equilibrium, the hard and tilt limits on
the published direct genome, the config's checks, the screening margin on the hard limit
(evolution.screen_r_margin_AU) and the report's feasibility, and the collector's thermal curves."""

from __future__ import annotations

import csv
import json
import math
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from omegaconf import OmegaConf

from sombrero_jax import evaluate_population, load_config, load_genome
from sombrero_jax.app.adapters import (
    array_of,
    band_of,
    make_params,
    r_SOM_of,
    refine_problem_of,
    screen_floor_AU,
)
from sombrero_jax.app.cli import dispatch
from sombrero_jax.app.collect import collect
from sombrero_jax.app.collect import main as collect_main
from sombrero_jax.app.modes import optimize
from sombrero_jax.app.report import format_summary, summarize
from sombrero_jax.app.schema import ConfigError, published_genome_path
from sombrero_jax.app.sweep import distance, point_of, scales_of
from sombrero_jax.model.thermal import T_of_r, celsius, kelvin, r_limit_AU, r_of_T
from sombrero_jax.solve.batch import evaluate_batch

SYMMETRIC = (0.9, 0.9, 0.9)  # alpha_net, eps_front, eps_rear (the defaults)
ONE_SIDED = (0.9, 0.9, 0.0)
NEW_FIELDS = (
    "r_T_max_AU",
    "T_array_rmin_C",
    "T_array_max_C",
    "below_thermal_limit",
    "r_closest_AU",
)
# the published direct genome's perihelion is 0.3036 AU:
# T(r_min) = 327.6 degC with two emitting sides
COOL_C, HOT_C = 300.0, 400.0  # r(T) = 0.3335 AU (outside the perihelion) and 0.2418 AU (inside)


def _metrics(cfg, genome, **kw) -> dict:
    res = evaluate_population(cfg, np.asarray(genome)[None, :], **kw)
    return {k: np.asarray(v)[0] for k, v in res._asdict().items()}


def _direct(*overrides: str):
    return load_config("direct", list(overrides))


# --- r(T) ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("optics, r_AU", [(SYMMETRIC, 0.242), (ONE_SIDED, 0.342)])
def test_r_of_400_degC(optics, r_AU):
    assert r_of_T(kelvin(400.0), *optics) == pytest.approx(r_AU, rel=5e-3)
    cfg = _direct("spacecraft.array.T_max_C=400", f"spacecraft.array.eps_rear={optics[2]}")
    assert array_of(cfg).r_T_AU == pytest.approx(r_AU, rel=5e-3)
    assert float(r_limit_AU(make_params(cfg))) == pytest.approx(array_of(cfg).r_T_AU, rel=1e-12)


def test_r_scales_as_T_to_the_minus_2_and_inverts_T_of_r():
    T = np.array([300.0, 450.0, 600.0, 900.0])
    r = r_of_T(T, *SYMMETRIC)
    np.testing.assert_allclose(r * T**2, r[0] * T[0] ** 2, rtol=1e-14)
    np.testing.assert_allclose(T_of_r(r, *SYMMETRIC), T, rtol=1e-14)
    # only the ratio alpha_net / (eps_front + eps_rear) enters
    assert r_of_T(700.0, 0.5, 0.5, 0.5) == pytest.approx(r_of_T(700.0, *SYMMETRIC), rel=1e-15)


# --- configuration ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "overrides, field",
    [
        (["spacecraft.array.T_max_C=-273.15"], "spacecraft.array.T_max_C"),  # 0 K
        (
            ["spacecraft.array.T_max_C=-300", "spacecraft.array.limit=tilt"],
            "spacecraft.array.T_max_C",
        ),
        (
            ["spacecraft.array.T_max_C=-273.15", "spacecraft.array.limit=tilt"],
            "spacecraft.array.T_max_C",
        ),
        (["spacecraft.array.eps_front=0"], "spacecraft.array.eps_front"),
        (["spacecraft.array.eps_front=1.01"], "spacecraft.array.eps_front"),
        (["spacecraft.array.eps_rear=-0.01"], "spacecraft.array.eps_rear"),
        (["spacecraft.array.eps_rear=1.01"], "spacecraft.array.eps_rear"),
        (["spacecraft.array.alpha_net=0"], "spacecraft.array.alpha_net"),
        (["spacecraft.array.alpha_net=1.01"], "spacecraft.array.alpha_net"),
        (["spacecraft.array.limit=melt"], "spacecraft.array.limit"),
        # hard: r(T_max) is the target perihelion, so inside the sun-dive radius is no target
        (["spacecraft.array.T_max_C=900"], "spacecraft.array.T_max_C"),
        # hard with mission.r_SOM_from_T=false: the target mission.r_SOM must lie outside r(T_max)
        (
            ["spacecraft.array.T_max_C=300", "mission.r_SOM_from_T=false"],
            "spacecraft.array.T_max_C",
        ),
        # hard with mission.r_SOM set explicitly: it is the target, so it must lie outside r(T_max)
        (["spacecraft.array.T_max_C=400", "mission.r_SOM=0.2"], "spacecraft.array.T_max_C"),
    ],
)
def test_bad_array_inputs_name_the_field(overrides, field):
    with pytest.raises(ConfigError) as exc:
        _direct(*overrides)
    assert str(exc.value).startswith(f"{field}=") and "allowed" in str(exc.value)


def test_edges_of_the_array_inputs_are_accepted():
    _direct("spacecraft.array.T_max_C=-273.0", "spacecraft.array.limit=tilt")
    _direct(
        "spacecraft.array.eps_rear=0",
        "spacecraft.array.eps_front=1",
        "spacecraft.array.alpha_net=1",
    )
    _direct("spacecraft.array.T_max_C=300", "mission.r_SOM_from_T=false", "mission.r_SOM=0.35")
    _direct("spacecraft.array.T_max_C=400", "spacecraft.array.limit=tilt", "mission.r_SOM=0.35")


def test_hard_limit_sets_r_SOM_and_the_band_tilt_does_not():
    hard = _direct("spacecraft.array.T_max_C=400")
    r_T = array_of(hard).r_T_AU
    assert r_SOM_of(hard) == r_T and band_of(hard)[0] == r_T
    assert float(make_params(hard).r_SOM) == r_T and float(make_params(hard).r_min_lo_AU) == r_T
    kept = _direct(
        "spacecraft.array.T_max_C=300", "mission.r_SOM_from_T=false", "mission.r_SOM=0.4"
    )
    assert r_SOM_of(kept) == 0.4 and band_of(kept)[0] == pytest.approx(array_of(kept).r_T_AU)
    explicit = _direct("spacecraft.array.T_max_C=400", "mission.r_SOM=0.35")  # set: the target
    assert r_SOM_of(explicit) == 0.35 and band_of(explicit)[0] == max(
        0.25, array_of(explicit).r_T_AU
    )
    tilt = _direct("spacecraft.array.T_max_C=400", "spacecraft.array.limit=tilt")
    assert r_SOM_of(tilt) == 0.3 and band_of(tilt) == band_of(_direct())


# --- the model on the published direct genome ---------------------------------------------------


def test_without_a_limit_every_number_is_unchanged(
    cfg_direct, published_genomes, published_results
):
    g = published_genomes["direct"]
    ref = published_results["direct"]
    assert np.isnan(ref["r_T_max_AU"]) and not ref["below_thermal_limit"]
    assert ref["T_array_max_C"] == pytest.approx(327.6, abs=0.1)  # at r_min = 0.3036 AU
    # a config without the spacecraft.array group (an older run's): bitwise the same Metrics
    bare = OmegaConf.create(OmegaConf.to_container(cfg_direct))
    del bare.spacecraft["array"]
    got = _metrics(bare, g)
    assert set(got) == set(ref)
    for k in ref:
        np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
    # other optics and limit but T_max_C null: only the reported temperatures move
    other = _direct("spacecraft.array.limit=tilt", "spacecraft.array.eps_rear=0")
    got = _metrics(other, g)
    for k in ref:
        if k not in ("T_array_rmin_C", "T_array_max_C"):
            np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
    assert got["T_array_max_C"] > ref["T_array_max_C"] + 50.0  # one emitting side runs hotter


def test_tilt_equals_the_power_cap_of_the_same_value(published_genomes, published_results):
    """Tilted arrays at T_max = 300 degC (r(T) = 0.3335 AU, outside the perihelion) fly as
    spacecraft.p_cap = P0 r(T)^-kappa: the cap the tilt derives from T_max for this genome's P0."""
    g, ref = published_genomes["direct"], published_results["direct"]
    tilt_cfg = _direct(f"spacecraft.array.T_max_C={COOL_C}", "spacecraft.array.limit=tilt")
    r_T = array_of(tilt_cfg).r_T_AU
    p_cap_W = float(ref["P0_kW"]) * 1e3 * r_T**-1.5
    tilt = _metrics(tilt_cfg, g)
    cap = _metrics(_direct(f"spacecraft.p_cap={p_cap_W!r}"), g)
    for k in (
        "payload_kg",
        "t_200AU_yr",
        "r_min_AU",
        "P_at_rmin_kW",
        "max_thrust_N",
        "dv_ep_ms",
        "fitness",
        "n_accepted",
    ):
        assert tilt[k] == pytest.approx(cap[k], rel=1e-7), (
            k
        )  # the solver at rtol 1e-9: ulps of cap_rel
    assert tilt["P_at_rmin_kW"] == pytest.approx(p_cap_W / 1e3, rel=1e-9)
    assert tilt["P_at_rmin_kW"] < 0.9 * ref["P_at_rmin_kW"]  # (0.3036 / 0.3335)^1.5 = 0.87
    assert tilt["payload_kg"] != ref["payload_kg"]  # the cap acts
    assert tilt["r_T_max_AU"] == pytest.approx(r_T) and not tilt["below_thermal_limit"]
    assert tilt["r_closest_AU"] < r_T and tilt["T_array_max_C"] == pytest.approx(COOL_C, abs=1e-9)


def test_fast_and_diffrax_paths_agree_with_a_limit(published_genomes):
    g = np.stack([published_genomes["direct"], published_genomes["jga"]])
    for limit in ("tilt", "hard"):
        base = [f"spacecraft.array.T_max_C={COOL_C}", f"spacecraft.array.limit={limit}"]
        fast = _metrics_batch(_direct(*base), g)
        slow = _metrics_batch(_direct(*base, "solver.fast=false"), g)
        np.testing.assert_array_equal(fast["below_thermal_limit"], slow["below_thermal_limit"])
        for k in (
            "payload_kg",
            "t_200AU_yr",
            "r_min_AU",
            "fitness",
            "T_array_max_C",
            "P_at_rmin_kW",
        ):
            np.testing.assert_allclose(fast[k], slow[k], rtol=1e-6, err_msg=f"{limit}: {k}")
    assert np.all(fast["below_thermal_limit"]) and np.all(fast["fitness"] == 0.0)


def _metrics_batch(cfg, genomes) -> dict:
    res = evaluate_population(cfg, genomes, rtol=1e-7, atol=1e-7)
    return {k: np.asarray(v) for k, v in res._asdict().items()}


def test_hard_limit_inside_the_perihelion_changes_nothing(published_genomes, published_results):
    g, ref = published_genomes["direct"], published_results["direct"]
    # the same target r_SOM = 0.3 AU: every number as without a limit, plus r(T_max)
    kept = _metrics(_direct(f"spacecraft.array.T_max_C={HOT_C}", "mission.r_SOM_from_T=false"), g)
    for k in ref:
        if k != "r_T_max_AU":
            np.testing.assert_array_equal(kept[k], ref[k], err_msg=k)
    assert kept["r_T_max_AU"] == pytest.approx(0.2418, abs=1e-4)
    # r_SOM = r(T_max) = 0.242 AU: the same trajectory, another stage-1 score, still feasible
    moved = _metrics(_direct(f"spacecraft.array.T_max_C={HOT_C}"), g)
    for k in ("payload_kg", "t_200AU_yr", "r_min_AU", "max_thrust_N"):
        assert moved[k] == ref[k], k
    assert moved["fitness"] >= 4.0 and not moved["below_thermal_limit"]
    assert moved["fitness"] < ref["fitness"]  # r_min = 0.3036 AU is now 0.06 AU off the target


def test_hard_limit_outside_the_perihelion_is_infeasible_with_the_reason(published_genomes):
    cfg = _direct(f"spacecraft.array.T_max_C={COOL_C}")
    s = summarize(cfg, published_genomes["direct"])
    assert s["below_thermal_limit"] is True and s["fitness"] == 0.0 and s["feasible"] is False
    assert s["r_SOM_AU"] == pytest.approx(0.3335, abs=1e-4) and s["T_max_C"] == COOL_C
    assert s["infeasible_reason"] == (
        "perihelion 0.3036 AU below the array temperature limit r(T_max = 300 degC) "
        "= 0.3335 AU (spacecraft.array.limit=hard)"
    )
    assert s["T_array_max_C"] == pytest.approx(327.6, abs=0.1)
    text = format_summary(s, "direct", reference=False)
    assert "r(T_max) array limit" in text and "not feasible: perihelion 0.3036 AU below" in text


# --- the screening margin on the hard limit (evolution.screen_r_margin_AU) ---------------------


def _leaves_equal(a, b, skip=()) -> None:
    for name in a._fields:
        if name not in skip:
            jax.tree.map(
                lambda x, y, n=name: np.testing.assert_array_equal(x, y, err_msg=n),
                getattr(a, name),
                getattr(b, name),
            )


def test_screening_margin_raises_the_hard_floor_by_exactly_the_margin():
    margin = 2e-3
    hard = _direct("spacecraft.array.T_max_C=400", f"evolution.screen_r_margin_AU={margin}")
    r_T = array_of(hard).r_T_AU
    lo, hi = band_of(hard)
    assert lo == r_T and screen_floor_AU(hard) == r_T + margin
    assert band_of(hard, screen=True) == (r_T + margin, hi)
    screen, report = make_params(hard, screen=True), make_params(hard)
    assert float(screen.r_min_lo_AU) == r_T + margin and float(report.r_min_lo_AU) == r_T
    # the reported parameters do not see the margin; r(T_max) itself (the infeasibility test)
    # and everything else are the same in both
    _leaves_equal(report, make_params(_direct("spacecraft.array.T_max_C=400")))
    _leaves_equal(screen, report, skip=("r_min_lo_AU",))
    assert float(r_limit_AU(screen)) == float(r_limit_AU(report)) == pytest.approx(r_T, rel=1e-12)
    # the memetic polish ranks in the screening band, the refinement stage in the reported one
    assert refine_problem_of(hard, screen=True)[0].spec.r_lo_AU == r_T + margin
    assert refine_problem_of(hard)[0].spec.r_lo_AU == r_T
    assert float(refine_problem_of(hard, screen=True)[1].r_min_lo_AU) == r_T + margin
    # margin 0: the floor is r(T_max)
    zero = _direct("spacecraft.array.T_max_C=400", "evolution.screen_r_margin_AU=0")
    assert float(make_params(zero, screen=True).r_min_lo_AU) == r_T
    # no limit, or tilted arrays: the screening parameters are the reported ones, bitwise
    for cfg in (_direct(), _direct("spacecraft.array.T_max_C=400", "spacecraft.array.limit=tilt")):
        assert math.isnan(screen_floor_AU(cfg)) and band_of(cfg, screen=True) == band_of(cfg)
        _leaves_equal(make_params(cfg, screen=True), make_params(cfg))


def test_a_perihelion_inside_the_margin_ranks_infeasible_and_reports_feasible(
    published_genomes, published_results
):
    """r(T_max) half the margin inside the published genome's perihelion (0.3036 AU): at the
    screening tolerance the same trajectory fails stage 1 against the floor r(T_max) + margin, and
    passes against r(T_max) itself; at solver.rtol it is feasible and outside its limit."""
    g = published_genomes["direct"]
    r_min = float(published_results["direct"]["r_min_AU"])
    margin = 2e-3
    T_C = float(celsius(T_of_r(r_min - margin / 2, *SYMMETRIC)))
    cfg = _direct(f"spacecraft.array.T_max_C={T_C!r}", f"evolution.screen_r_margin_AU={margin}")
    r_T = array_of(cfg).r_T_AU
    assert r_T == pytest.approx(r_min - margin / 2, rel=1e-12)
    ranked = _metrics(cfg, g, params=make_params(cfg, rtol=1e-7, atol=1e-7, screen=True))
    plain = _metrics(cfg, g, params=make_params(cfg, rtol=1e-7, atol=1e-7))
    report = _metrics(cfg, g)
    assert ranked["r_min_AU"] == plain["r_min_AU"]  # one trajectory, two floors
    assert r_T < ranked["r_min_AU"] < r_T + margin
    assert ranked["fitness_stages"][1] == 0.0 and ranked["fitness"] < 1.0  # stage 1 failed
    assert plain["fitness"] >= 4.0 and not plain["below_thermal_limit"]
    assert report["fitness"] >= 4.0 and report["r_closest_AU"] > report["r_T_max_AU"]


def _never(static, params, genomes):
    raise AssertionError("evaluated (compiled) although the config should have been refused")


@pytest.mark.parametrize("value", ["-1e-4", "0.06"])
def test_a_bad_screening_margin_is_refused_naming_the_field_and_range(value, tmp_path, monkeypatch):
    with pytest.raises(ConfigError) as exc:
        _direct("spacecraft.array.T_max_C=400", f"evolution.screen_r_margin_AU={value}")
    assert str(exc.value) == (
        f"evolution.screen_r_margin_AU={float(value)} is invalid: allowed [0.0, 0.05]"
    )
    # the CLI's path: the composed config is checked before the optimiser evaluates anything
    cfg = _direct("spacecraft.array.T_max_C=400", "mode=optimize")
    OmegaConf.update(cfg, "evolution.screen_r_margin_AU", float(value))
    monkeypatch.setattr(optimize, "evaluate_batch", _never)
    with pytest.raises(
        ConfigError, match=r"^evolution\.screen_r_margin_AU=.* allowed \[0\.0, 0\.05\]"
    ):
        dispatch(cfg, tmp_path)


R_T_RUN_AU = 0.300  # r(T_max) of the optimize runs: just inside the published perihelion 0.3036 AU


def _hard_run_config(r_T_AU: float, *extra: str):
    """A small GA run from the published direct genome under a hard limit at r(T_max) = r_T_AU
    (two-sided arrays)."""
    T_C = float(celsius(T_of_r(r_T_AU, *SYMMETRIC)))
    return _direct(
        "mode=optimize",
        f"spacecraft.array.T_max_C={T_C!r}",
        "evolution/strategy=ga",
        "evolution.population_size=8",
        "evolution.generations=2",
        "evolution.progress=false",
        "seed=1",
        f"init.genome={published_genome_path('direct')}",
        *extra,
    )


class _Recorder:
    """The real evaluator, recording each call's tolerance, floor and metrics; ``fake(genomes,
    metrics)`` may return a row mask whose screening fitness becomes 9 (a ranking error)."""

    def __init__(self, fake=None):
        self.calls, self.faked, self.fake = [], [], fake

    def __call__(self, static, params, genomes):
        m = evaluate_batch(static, params, genomes)
        if float(params.rtol) > 1e-8 and self.fake is not None:  # the screening tolerance
            mask = np.asarray(self.fake(np.asarray(genomes), m), dtype=bool)
            if mask.any():
                self.faked.extend(np.asarray(genomes)[mask])
                m = m._replace(fitness=jnp.where(jnp.asarray(mask), 9.0, m.fitness))
        self.calls.append(
            dict(
                rtol=float(params.rtol),
                floor=float(params.r_min_lo_AU),
                r_min=np.asarray(m.r_min_AU),
                fitness=np.asarray(m.fitness),
            )
        )
        return m


@pytest.fixture(scope="module")
def hard_run(tmp_path_factory):
    cfg = _hard_run_config(R_T_RUN_AU)
    rec = _Recorder()
    run_dir = tmp_path_factory.mktemp("hard_run")
    return cfg, run_dir, optimize.main(cfg, run_dir, evaluate=rec), rec


def test_a_hard_limit_run_ranks_above_the_floor_and_reports_outside_r_T_max(hard_run):
    cfg, run_dir, out, rec = hard_run
    r_T = array_of(cfg).r_T_AU
    floor = r_T + float(cfg.evolution.screen_r_margin_AU)
    screening = [c for c in rec.calls if c["rtol"] == 1e-7]
    assert screening and all(c["floor"] == floor for c in screening)
    ranked_feasible = np.concatenate([c["r_min"][c["fitness"] >= 4.0] for c in screening])
    assert ranked_feasible.size and np.all(ranked_feasible > floor)
    s = out["summary"]
    assert s["rtol"] == 1e-9 and s["feasible"] and not s["below_thermal_limit"]
    assert s["r_closest_AU"] >= s["r_T_max_AU"] == pytest.approx(r_T, rel=1e-12)
    assert out["payload_kg"] == s["payload_kg"] > 0.0 and out["reported_fallback"] is False
    genome, _ = load_genome(run_dir / "best_genome.json")
    again = _metrics(cfg, genome)  # the genome file is the reported trajectory
    assert again["r_closest_AU"] == s["r_closest_AU"] and again["fitness"] == s["fitness"]


def test_a_best_genome_inside_its_limit_at_solver_rtol_gives_way_to_a_feasible_one(
    tmp_path, capsys
):
    """A ranking error (the first genome inside r(T_max) scored 9 at the screening tolerance)
    makes an infeasible best; the report is of the best archived genome feasible at solver.rtol."""
    cfg = _hard_run_config(R_T_RUN_AU, "evolution.screen_r_margin_AU=0")

    def first_inside(genomes, m):
        if rec.faked:  # that genome again (an elite re-evaluated)
            return [any(np.array_equal(g, f) for f in rec.faked) for g in genomes]
        below = np.asarray(m.below_thermal_limit)
        return below & (np.cumsum(below) == 1)

    rec = _Recorder(first_inside)
    out = optimize.main(cfg, tmp_path, evaluate=rec)
    assert len(rec.faked) >= 1
    inside = _metrics(cfg, rec.faked[0])
    assert inside["below_thermal_limit"] and inside["fitness"] == 0.0
    assert out["reported_fallback"] is True
    assert "reporting archived genome" in capsys.readouterr().out
    s = out["summary"]
    assert s["feasible"] and s["r_closest_AU"] >= s["r_T_max_AU"]
    genome, meta = load_genome(tmp_path / "best_genome.json")
    assert not np.array_equal(genome, rec.faked[0])
    why = meta["reported_fallback"]["best_infeasible_reason"]
    assert "below the array temperature limit" in why
    assert _metrics(cfg, genome)["payload_kg"] == s["payload_kg"] == out["payload_kg"]


@pytest.mark.parametrize("report", [True, False])
def test_a_best_genome_late_at_solver_rtol_gives_way_to_a_feasible_one_without_a_limit(
    report, tmp_path, capsys
):
    """No array limit: a screening error that hides a late arrival (the first late genome scored
    9 at the screening tolerance) makes an infeasible best; best_genome.json (and the report,
    when there is one) is of the best archived genome, which arrives in time at solver.rtol."""
    cfg = _direct(
        "mode=optimize",
        "evolution/strategy=ga",
        "evolution.population_size=8",
        "evolution.generations=2",
        "evolution.progress=false",
        f"evolution.report={str(report).lower()}",
        "seed=1",
        f"init.genome={published_genome_path('direct')}",
    )
    t_target = float(cfg.mission.t_target_yr)

    def first_late(genomes, m):
        if rec.faked:
            return [any(np.array_equal(g, f) for f in rec.faked) for g in genomes]
        late = np.isfinite(np.asarray(m.t_200AU_yr)) & (np.asarray(m.t_200AU_yr) > t_target)
        return late & (np.cumsum(late) == 1)

    rec = _Recorder(first_late)
    out = optimize.main(cfg, tmp_path, evaluate=rec)
    assert len(rec.faked) >= 1
    late = _metrics(cfg, rec.faked[0])
    assert late["t_200AU_yr"] > t_target and late["fitness"] < 4.0
    assert out["reported_fallback"] is True
    assert "reporting archived genome" in capsys.readouterr().out
    genome, meta = load_genome(tmp_path / "best_genome.json")
    assert not np.array_equal(genome, rec.faked[0])
    assert meta["reported_fallback"]["best_infeasible_reason"].startswith("late")
    again = _metrics(cfg, genome)
    assert again["fitness"] >= 4.0 and again["t_200AU_yr"] <= t_target
    assert (tmp_path / "summary.json").exists() == report
    if report:
        s = out["summary"]
        assert s["feasible"] and again["payload_kg"] == s["payload_kg"] == out["payload_kg"]


def test_the_archive_keeps_the_best_distinct_screening_feasible_genomes():
    """The report's fallback candidates: J >= 4 at the screening tolerance only, distinct, best
    first, at most archive_size; a batch with nothing feasible (an infeasible warm start) leaves
    the archive as it was."""
    ctx = SimpleNamespace(archive_size=3)
    g = np.arange(12.0).reshape(6, 2)
    rank = np.array([4.5, 0.0, 4.9, 3.99, 4.5, np.nan])
    extra = np.stack([1000.0 * (rank - 4.0), rank], axis=1)
    assert optimize._archived(ctx, None, g[[1, 3, 5]], rank[[1, 3, 5]], extra[[1, 3, 5]]) is None
    arc = optimize._archived(ctx, None, g, rank, extra)
    np.testing.assert_array_equal(arc.rank, [4.9, 4.5, 4.5])
    np.testing.assert_array_equal(arc.genomes, g[[2, 0, 4]])
    np.testing.assert_array_equal(arc.extra, extra[[2, 0, 4]])
    # the same genomes again plus a better one: no duplicates, the worst drops out
    more = np.vstack([g[[2, 0]], [[-1.0, -1.0]]])
    arc = optimize._archived(ctx, arc, more, np.array([4.9, 4.5, 5.2]), extra[[2, 0, 2]])
    np.testing.assert_array_equal(arc.genomes, [[-1.0, -1.0], g[2], g[0]])
    assert optimize._archived(ctx, arc, g[[1]], rank[[1]], extra[[1]]) is arc
    assert optimize._archived(SimpleNamespace(archive_size=0), None, g, rank, extra) is None


def test_with_no_candidate_feasible_at_solver_rtol_the_run_reports_no_payload(tmp_path, capsys):
    """r(T_max) = 0.40 AU, far outside the published perihelion: every genome scored 9 at the
    screening tolerance (a ranking error) ends inside its limit at solver.rtol."""
    cfg = _hard_run_config(0.40)
    rec = _Recorder(lambda genomes, m: np.asarray(m.below_thermal_limit))
    out = optimize.main(cfg, tmp_path, evaluate=rec)
    assert rec.faked and out["reported_fallback"] is False and out["payload_kg"] is None
    s = out["summary"]
    assert not s["feasible"] and s["below_thermal_limit"] and s["r_closest_AU"] < s["r_T_max_AU"]
    assert "no payload" in capsys.readouterr().out


# --- the collector ------------------------------------------------------------------------------


def _job(root, num, case, overrides: dict, summary: dict):
    job = root / str(num)
    ov = [f"+case={case}", "mode=optimize"] + [f"{k}={v}" for k, v in overrides.items()]
    (job / ".hydra").mkdir(parents=True)
    OmegaConf.save(load_config(case, ov[1:]), job / ".hydra" / "config.yaml")
    OmegaConf.save(OmegaConf.create(ov), job / ".hydra" / "overrides.yaml")
    (job / "summary.json").write_text(json.dumps(summary))


def _summary(payload, feasible=True):
    return {
        "case": "direct",
        "payload_kg": payload,
        "t_200AU_yr": 24.5,
        "r_min_AU": 0.3,
        "r_T_max_AU": 0.25,
        "T_array_max_C": 390.0,
        "fitness": 4.0 + payload / 1000.0 if feasible else 0.0,
        "feasible": feasible,
    }


def test_collector_thermal_curves_table_and_marginals(tmp_path, capsys):
    """Hard: 2 kg per degC (+100 kg per 50 degC), infeasible at 300 degC; tilt: 1,100 kg flat (0 per
    50 degC): tilt beats hard at 300-400 degC, by up to 200 kg at 350 degC among the T_max where
    both are feasible (at 300 degC hard counts 0 kg and carries no payload in thermal.csv)."""
    root = tmp_path / "thermal"
    n = 0
    for limit in ("hard", "tilt"):
        for T in (300.0, 350.0, 400.0, 450.0, 500.0):
            pay = 1000.0 + 2.0 * (T - 400.0) if limit == "hard" else 1100.0
            ov = {
                "spacecraft.array.T_max_C": T,
                "spacecraft.array.limit": limit,
                "spacecraft.array.eps_rear": 0.0,
            }
            _job(
                root, n, "direct", ov, _summary(pay, feasible=not (limit == "hard" and T == 300.0))
            )
            n += 1
    assert collect_main([str(root)]) == 0
    out = capsys.readouterr().out
    assert (root / "payload_vs_T_max.png").stat().st_size > 1000
    with open(root / "thermal.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [float(r["T_max_C"]) for r in table] == [300.0, 350.0, 400.0, 450.0, 500.0]
    assert {r["emission"] for r in table} == {"one-sided"}
    assert [float(r["tilt_minus_hard_kg"]) for r in table] == [1100.0, 200.0, 100.0, 0.0, -100.0]
    assert table[0]["feasible_hard"] == "False" and table[0]["payload_hard_kg"] == ""
    assert table[0]["infeasible_hard"] == "fitness < 4" and table[0]["infeasible_tilt"] == ""
    assert float(table[2]["payload_hard_kg"]) == 1000.0
    assert "direct, one-sided, hard" in out and "+100.0 kg" in out and "+0.0 kg" in out
    assert (
        "tilt beats hard at T_max = 300-400 degC (by up to 200.0 kg at 350 degC where both are "
        "feasible); hard infeasible (counted 0 kg) at 300 degC (fitness < 4)"
    ) in out
    rows, files = collect(root, plots=False)
    assert {f.name for f in files} == {"sweep.csv", "thermal.csv"}
    assert all(
        r["closed_form_payload_kg"] is None for r in rows
    )  # the closed form ignores the limit
    assert not math.isnan(rows[0]["spacecraft.array.T_max_C"])


def test_collector_counts_a_hard_job_inside_its_limit_as_infeasible_and_says_so(tmp_path, capsys):
    """Two-sided arrays, r(T_max) = 0.25 AU: the hard jobs at 225 degC (its summary flags it
    infeasible) and at 250 degC (an older summary that still says feasible) end 4.4e-5 AU inside
    r(T_max); each counts 0 kg, carries no payload in thermal.csv and is named in the tilt vs hard
    line, whose margin is over the T_max where both are feasible (300 kg at 275 degC), never
    against an infeasible hard job."""
    root = tmp_path / "inside"
    hard_kg = {225.0: 1812.0, 250.0: 1983.0, 275.0: 2160.0, 300.0: 2287.0}
    tilt_kg = {225.0: 2047.0, 250.0: 2188.0, 275.0: 2460.0, 300.0: 2379.0}
    n = 0
    for limit, pays in (("hard", hard_kg), ("tilt", tilt_kg)):
        for T, pay in pays.items():
            s = _summary(pay)
            if limit == "hard" and T in (225.0, 250.0):
                s.update(r_closest_AU=0.25 - 4.4e-5, r_min_AU=0.25 - 4.4e-5)
                if T == 225.0:
                    s.update(feasible=False, fitness=0.0, below_thermal_limit=True)
            ov = {"spacecraft.array.T_max_C": T, "spacecraft.array.limit": limit}
            _job(root, n, "direct", ov, s)
            n += 1
    assert collect_main([str(root)]) == 0
    out = capsys.readouterr().out
    with open(root / "thermal.csv", newline="") as fh:
        table = {float(r["T_max_C"]): r for r in csv.DictReader(fh)}
    inside = "ends 4.4e-05 AU inside r(T_max) at the reported tolerance"
    for T in (225.0, 250.0):
        row = table[T]
        assert row["feasible_hard"] == "False" and row["payload_hard_kg"] == ""
        assert row["infeasible_hard"] == inside
        assert float(row["tilt_minus_hard_kg"]) == tilt_kg[T]  # hard counts 0 kg
    assert float(table[275.0]["tilt_minus_hard_kg"]) == 300.0
    assert (
        "direct, two-sided: tilt beats hard at T_max = 225-300 degC (by up to 300.0 kg at 275 degC "
        f"where both are feasible); hard infeasible (counted 0 kg) at 225 degC ({inside}), "
        f"250 degC ({inside})"
    ) in out
    assert "2047.0 kg" not in out and "2188.0 kg" not in out


def test_sweep_distance_without_a_limit_is_the_distance_over_the_other_coordinates():
    """The warm-start distance gains a term only where r(T_max) lies outside r_SOM."""
    a, b = load_config("direct"), load_config("direct", ["mission.r_SOM=0.4"])
    assert distance(point_of(a), point_of(b), scales_of(a)) == pytest.approx(2.0, rel=1e-12)
    hot = load_config("direct", ["spacecraft.array.T_max_C=300", "spacecraft.array.limit=tilt"])
    r_T = array_of(hot).r_T_AU  # 0.3335 AU, outside r_SOM = 0.3
    assert distance(point_of(a), point_of(hot), scales_of(a)) == pytest.approx((r_T - 0.3) / 0.05)
