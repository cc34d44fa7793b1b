"""The solar arrays' temperature limit (issue 13): r(T) by radiative equilibrium, the hard and tilt
limits on the published direct genome, the config's checks, and the collector's thermal curves."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from omegaconf import OmegaConf

from sombrero_jax import evaluate_population, load_config
from sombrero_jax.app.adapters import array_of, band_of, make_params, r_SOM_of
from sombrero_jax.app.collect import collect
from sombrero_jax.app.collect import main as collect_main
from sombrero_jax.app.report import format_summary, summarize
from sombrero_jax.app.schema import ConfigError
from sombrero_jax.app.sweep import distance, point_of, scales_of
from sombrero_jax.model.thermal import T_of_r, kelvin, r_limit_AU, r_of_T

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
    50 degC): tilt beats hard at 300-400 degC (by up to 1,100 kg at 300 degC, where hard counts 0
    kg)."""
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
    assert table[0]["feasible_hard"] == "False" and float(table[2]["payload_hard_kg"]) == 1000.0
    assert "direct, one-sided, hard" in out and "+100.0 kg" in out and "+0.0 kg" in out
    assert "tilt beats hard at T_max = 300-400 degC (by up to 1100.0 kg at 300 degC)" in out
    rows, files = collect(root, plots=False)
    assert {f.name for f in files} == {"sweep.csv", "thermal.csv"}
    assert all(
        r["closed_form_payload_kg"] is None for r in rows
    )  # the closed form ignores the limit
    assert not math.isnan(rows[0]["spacecraft.array.T_max_C"])


def test_sweep_distance_without_a_limit_is_the_distance_over_the_other_coordinates():
    """The warm-start distance gains a term only where r(T_max) lies outside r_SOM."""
    a, b = load_config("direct"), load_config("direct", ["mission.r_SOM=0.4"])
    assert distance(point_of(a), point_of(b), scales_of(a)) == pytest.approx(2.0, rel=1e-12)
    hot = load_config("direct", ["spacecraft.array.T_max_C=300", "spacecraft.array.limit=tilt"])
    r_T = array_of(hot).r_T_AU  # 0.3335 AU, outside r_SOM = 0.3
    assert distance(point_of(a), point_of(hot), scales_of(a)) == pytest.approx((r_T - 0.3) / 0.05)
