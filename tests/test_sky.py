"""mission.sky=real (model/sky.py): launch from Earth's ephemeris state, the Jupiter encounter
at its real position, the patched-conic flyby about its real velocity, the exit direction; both
solver paths; config, genome files and the summary.

The published genome at its favourable 2039-12-27 launch and a thrust-off Earth-Jupiter transfer
share two compiled evaluators (fast and published path) through module fixtures.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax import load_config
from sombrero_jax.app.adapters import layout_of, make_params, spec_of, static_of
from sombrero_jax.app.files import load_genome, save_genome
from sombrero_jax.app.report import summarize
from sombrero_jax.app.schema import ConfigError, published_genome_path
from sombrero_jax.model import sky
from sombrero_jax.model.constants import (
    AU,
    GM_JUPITER,
    GM_SUN,
    MU_SCALED,
    R_JUPITER,
    TU,
    V_EARTH,
    V_JUPITER,
    YEAR,
)
from sombrero_jax.model.controller import Controller
from sombrero_jax.model.dynamics import lane_net, make_craft, phasing_inputs, thrust, thrust_lanes
from sombrero_jax.model.ephemeris import iso_to_jd_tdb, jd_tdb_to_iso
from sombrero_jax.model.flyby import jupiter_flyby, patched_conic
from sombrero_jax.model.genome import N_MISSION, GenomeError, Layout
from sombrero_jax.search import ga
from sombrero_jax.solve.batch import evaluate_batch

WINDOW = ["2028-01-01", "2040-01-01"]
# the published JGA genome meets Jupiter when launched 4378.6 days after the window's start
# (2039-12-27T14:24 TDB); 4374.29 d grazes the SOI, 4400 d (clipped to the window's end) misses
FAVOURABLE_DAY = 4378.6
MISS_DAY = 4400.0
C3_TRANSFER = 90.0  # km^2/s^2: a ballistic Earth-Jupiter transfer of ~2 yr
SCREEN = 1e-7  # evolution.screen_rtol: step sequences of the two paths agree (at 1e-9 a
# near-threshold accept / reject can flip, as under sky=ideal)


def _real(case: str, *extra: str):
    return load_config(
        case, ["mission.sky=real", f"mission.launch_window=[{WINDOW[0]},{WINDOW[1]}]", *extra]
    )


@pytest.fixture(scope="module")
def cfg_real_jga():
    return _real("jga")


@pytest.fixture(scope="module")
def real_params(cfg_real_jga):
    return make_params(cfg_real_jga, rtol=SCREEN, atol=SCREEN)


def _with_mission(genome, day, rp=1.34, side=1.0):
    return np.concatenate([genome, [day, rp, side]])


@pytest.fixture(scope="module")
def transfer_day(real_params):
    """A launch day of the window whose thrust-off C3 = 90 transfer enters Jupiter's SOI inside
    5.2 AU (the middle of a run of such days, so not a grazing entry), found with the closed-form
    coast."""
    sp = real_params.sky
    days = jnp.arange(0.0, float(sp.window_days), 1.0)
    jd0 = sp.jd_window_start + days

    def found(jd):
        y0 = sky.launch_state(sp, jd, C3_TRANSFER, 0.0)
        enc = sky.coast_encounter(sp, jd, 0.0, y0[:2], y0[2:])
        # inside 5.2 AU (Jupiter near its perihelion): the thrust phase's ODE event, not the coast
        outbound = jnp.dot(enc.pos, enc.vel) > 0.0
        return enc.found & outbound & (jnp.linalg.norm(enc.pos) < 5.1) & (enc.t * TU < 4.4 * YEAR)

    hit = np.asarray(jax.jit(jax.vmap(found))(jd0))
    runs = np.flatnonzero(hit)
    assert runs.size >= 3, "no Earth-Jupiter window in 12 years"
    first_run = runs[: np.argmax(np.diff(runs) > 1) or runs.size]
    return float(days[first_run[len(first_run) // 2]])


@pytest.fixture(scope="module")
def batch(published_genomes, transfer_day):
    """Rows: the published JGA genome at the favourable day, at a miss, with the other turn side;
    the unpowered transfer; a craft whose network never thrusts (no event in the thrust phase)."""
    g = published_genomes["jga"]
    unpowered = g.copy()
    unpowered[:3] = [C3_TRANSFER, 0.0, 0.75]  # mu_pp > 1 - mu_s: no power, thrust off
    idle = g.copy()
    idle[3:] = 0.0  # both raw outputs 0: throttle 0, the craft stays on Earth's orbit
    rows = [
        _with_mission(g, FAVOURABLE_DAY),
        _with_mission(g, MISS_DAY),
        _with_mission(g, FAVOURABLE_DAY, rp=3.0, side=-1.0),
        _with_mission(unpowered, transfer_day),
        _with_mission(idle, FAVOURABLE_DAY),
    ]
    return np.stack(rows)


@pytest.fixture(scope="module")
def both_paths(cfg_real_jga, real_params, batch):
    """(fast, published) metrics of the batch under sky=real."""
    static = static_of(cfg_real_jga)
    assert static.fast and static.sky == "real" and static.layout.n_mission == N_MISSION
    slow = dataclasses.replace(static, fast=False)
    g = jnp.asarray(batch)
    return tuple(
        {k: np.asarray(v) for k, v in evaluate_batch(s, real_params, g)._asdict().items()}
        for s in (static, slow)
    )


# --- the model's pure functions ------------------------------------------------------------------


def test_flyby_keeps_v_inf_and_turns_by_the_patched_conic_angle(rng):
    for _ in range(20):
        v_in = rng.normal(size=2) * 8e3
        v_jup = rng.normal(size=2) * 13e3
        rp = rng.uniform(1.1, 20.0) * R_JUPITER
        side = rng.choice([-1.0, 1.0])
        fb = patched_conic(jnp.asarray(v_in + v_jup), jnp.asarray(v_jup), rp, side)
        a, b = np.asarray(fb.v_inf_in), np.asarray(fb.v_inf_out)
        assert np.linalg.norm(b) == pytest.approx(np.linalg.norm(a), rel=1e-14)
        turned = math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)
        expect = 2.0 * math.asin(1.0 / (1.0 + rp * (a @ a) / GM_JUPITER))
        assert turned == pytest.approx(side * expect, rel=1e-12)
        # heliocentric energy bookkeeping: dE = v_J . (v_inf_out - v_inf_in)
        v0, v1 = v_in + v_jup, np.asarray(fb.vel_out)
        assert 0.5 * (v1 @ v1 - v0 @ v0) == pytest.approx(v_jup @ (b - a), rel=1e-10)


def test_ideal_flyby_is_the_counter_clockwise_patched_conic_about_the_circular_jupiter():
    pos = jnp.asarray([3.0, 4.0]) / 5.0 * 5.2 * AU
    vel = jnp.asarray([-12e3, 35e3])
    v_jup = V_JUPITER * jnp.stack([-pos[1], pos[0]]) / jnp.linalg.norm(pos)
    fb = patched_conic(vel, v_jup, 1.34 * R_JUPITER, 1.0)
    np.testing.assert_allclose(fb.vel_out, jupiter_flyby(pos, vel, 1.34 * R_JUPITER), rtol=1e-13)


def test_launch_state_is_earths_plus_the_excess(real_params):
    sp = real_params.sky
    jd = iso_to_jd_tdb("2031-03-01")
    pos_e, vel_e = sky.body_state(sp, "emb", jd)
    for c3, angle in ((0.0, 0.3), (25.0, 0.0), (25.0, -0.5), (100.0, 2.0)):
        s = np.asarray(sky.launch_state(sp, jd, c3, angle))
        np.testing.assert_array_equal(s[:2], pos_e)
        excess = (s[2:] - np.asarray(vel_e)) * V_EARTH
        assert np.linalg.norm(excess) == pytest.approx(math.sqrt(c3) * 1e3, rel=1e-12, abs=1e-9)
        if c3 > 0:
            u = np.asarray(vel_e)
            ang = math.atan2(u[0] * excess[1] - u[1] * excess[0], u @ excess)
            assert ang == pytest.approx(angle, abs=1e-12)
    # Earth near 1 AU at ~29.8 km/s, in the ecliptic J2000 frame of the ephemeris
    assert float(jnp.linalg.norm(pos_e)) == pytest.approx(1.0, abs=0.02)
    assert float(jnp.linalg.norm(vel_e)) * V_EARTH == pytest.approx(29.8e3, rel=0.03)


@pytest.mark.parametrize("speed", [0.8, 1.0, 1.3, 1.6])  # elliptic ... hyperbolic (v_esc = 1.414)
def test_closed_form_coast_matches_the_two_body_ode(speed):
    pos0 = jnp.asarray([0.3, 0.9])
    vel0 = speed * jnp.asarray([-0.9, 0.45]) / math.hypot(0.9, 0.45)
    ts = jnp.linspace(0.0, 60.0, 7)  # TU, ~9.5 yr

    def kepler(t, y, args):
        r3 = jnp.sum(y[:2] ** 2) ** 1.5
        return jnp.concatenate([y[2:], -MU_SCALED * y[:2] / r3])

    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(kepler),
        diffrax.Dopri5(),
        0.0,
        60.0,
        1e-3,
        jnp.concatenate([pos0, vel0]),
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.PIDController(rtol=1e-12, atol=1e-12),
        max_steps=100000,
    )
    p, v = sky.kepler_propagate(pos0, vel0, ts)
    np.testing.assert_allclose(p, sol.ys[:, :2], atol=1e-8)
    np.testing.assert_allclose(v, sol.ys[:, 2:], atol=1e-8)


def test_exit_longitude_is_the_direction_of_the_outgoing_asymptote():
    pos0 = jnp.asarray([4.0, -2.0])
    vel0 = jnp.asarray([0.9, 0.8])  # hyperbolic (v^2 > 2 mu / r)
    lon = float(sky.exit_longitude(pos0, vel0, MU_SCALED))
    _, v_far = sky.kepler_propagate(pos0, vel0, 1e6)  # the velocity far out: along the asymptote
    far = math.atan2(float(v_far[1]), float(v_far[0])) % (2 * math.pi)
    assert lon == pytest.approx(far, abs=1e-5)
    # and the same in SI units (the metrics' call)
    assert float(sky.exit_longitude(pos0 * AU, vel0 * V_EARTH, GM_SUN)) == pytest.approx(lon)
    assert math.isnan(float(sky.exit_longitude(pos0, 0.3 * vel0, MU_SCALED)))  # bound


def test_angle_to_nose_of_the_heliosphere():
    assert math.degrees(float(sky.angle_to_nose(math.radians(255.8)))) == pytest.approx(5.2)
    assert math.degrees(float(sky.angle_to_nose(math.radians(75.8)))) == pytest.approx(174.8)


# --- the solver paths -----------------------------------------------------------------------------


def test_fast_and_published_paths_agree_under_real_sky(both_paths):
    fast, slow = both_paths
    for key in ("jupiter_encounter", "hyperbolic", "som_candidate", "sun_dive", "solver_ok"):
        np.testing.assert_array_equal(fast[key], slow[key], err_msg=key)
    np.testing.assert_array_equal(fast["n_steps"], slow["n_steps"])
    for key in (
        "fitness",
        "payload_kg",
        "t_200AU_yr",
        "flyby_jd",
        "closest_approach_jupiter_AU",
        "turn_angle_deg",
        "v_inf_jupiter_ms",
        "exit_longitude_deg",
    ):
        np.testing.assert_allclose(fast[key], slow[key], rtol=1e-6, atol=1e-9, err_msg=key)


def test_a_batch_mixing_events_and_none_solves_on_both_paths(both_paths):
    """Row 4 never thrusts, so no event fires in its thrust phase, beside rows that end on one:
    under vmap the published path root-finds for it too (this raised before the fix)."""
    for m in both_paths:
        assert m["solver_ok"].all()
        assert not m["sun_dive"][4] and m["fitness"][4] == 0.0
        assert 0.98 < m["r_final_AU"][4] < 1.02  # still at Earth's distance after t_thrust
        assert m["propellant_kg"][4] == 0.0
    np.testing.assert_allclose(both_paths[0]["r_final_AU"][4], both_paths[1]["r_final_AU"][4])


def test_published_jga_genome_meets_the_real_jupiter_at_a_favourable_date(both_paths):
    m = {k: v[0] for k, v in both_paths[0].items()}
    assert m["jupiter_encounter"] and m["fitness"] > 7.0
    assert jd_tdb_to_iso(m["launch_jd"]) == "2039-12-27T14:24:00"
    jup = m["jupiter_position_at_flyby_AU"]
    # the flyby happens on the SOI around Jupiter's real position (4.951 ... 5.454 AU from the Sun)
    assert m["closest_approach_jupiter_AU"] == pytest.approx(0.32, rel=1e-9)
    assert 4.951 <= np.hypot(*jup) <= 5.454
    assert abs(m["r_flyby_AU"] - np.hypot(*jup)) <= 0.32
    v_inf = m["v_inf_jupiter_ms"]
    expect = 2 * math.asin(1 / (1 + 1.34 * R_JUPITER * v_inf**2 / GM_JUPITER))
    assert math.radians(m["turn_angle_deg"]) == pytest.approx(expect, rel=1e-12)
    assert m["dv_jga_ms"] > 5e3 and m["t_200AU_yr"] <= 25.0


def test_the_other_side_and_a_wider_periapsis_turn_less_and_the_other_way(both_paths):
    fast = both_paths[0]
    assert fast["turn_angle_deg"][2] < 0.0 < fast["turn_angle_deg"][0]
    assert abs(fast["turn_angle_deg"][2]) < fast["turn_angle_deg"][0]
    assert fast["v_inf_jupiter_ms"][2] == pytest.approx(fast["v_inf_jupiter_ms"][0], rel=1e-12)


def test_a_miss_scores_the_closest_approach_in_stage_two(both_paths, real_params):
    m = {k: v[1] for k, v in both_paths[0].items()}
    assert not m["jupiter_encounter"] and m["closest_approach_jupiter_AU"] > 0.32
    assert math.isnan(m["flyby_jd"]) and math.isnan(m["r_p_RJ"])
    assert m["fitness_stages"][1] == pytest.approx(0.32 / m["closest_approach_jupiter_AU"])
    assert m["fitness_stages"][2] == 0.0 and m["fitness"] < 2.0
    # the thrust phase ended at 5.2 AU (MODEL.md's), the closed-form coast missed Jupiter
    assert m["r_final_AU"] == pytest.approx(float(real_params.r_jupiter_AU), rel=1e-9)


def test_thrust_off_transfer_conserves_energy_and_meets_the_closed_form_encounter(
    both_paths, cfg_real_jga, real_params, batch
):
    """The unpowered C3 = 90 transfer: the ODE's SOI event (both paths) at the encounter the
    closed-form coast predicts, and the heliocentric energy unchanged from the launch to it."""
    tight = real_params._replace(rtol=jnp.asarray(1e-11), atol=jnp.asarray(1e-11))
    static = static_of(cfg_real_jga)
    ode = []
    for s in (static, dataclasses.replace(static, fast=False)):
        m = {
            k: np.asarray(v)[0]
            for k, v in evaluate_batch(s, tight, jnp.asarray(batch[3:4]))._asdict().items()
        }
        assert m["P0_kW"] < 0.0 and m["jupiter_encounter"]
        assert m["t_flyby_yr"] < 4.5  # inside the thrust phase: the ODE's event
        e_pre_minus_launch = m["energy_gain_analytic_J_per_kg"] - m["energy_gain_jga_J_per_kg"]
        e_launch = 0.5 * (29.8e3**2 + 90e6) - GM_SUN / AU  # order of magnitude of |E|
        assert abs(e_pre_minus_launch) < 1e-8 * abs(e_launch)
        ode.append(m)
    assert ode[0]["flyby_jd"] == pytest.approx(ode[1]["flyby_jd"], abs=1e-6)  # days
    # the same trajectory with a 0.5 yr "thrust phase": the encounter is the closed-form coast's
    short = make_params(
        load_config(
            "jga",
            [
                "mission.sky=real",
                f"mission.launch_window=[{WINDOW[0]},{WINDOW[1]}]",
                "mission.t_thrust=15778800",
            ],
        ),
        rtol=1e-11,
        atol=1e-11,
    )
    coast = evaluate_batch(static_of(cfg_real_jga), short, jnp.asarray(batch[3:4]))
    assert bool(coast.jupiter_encounter[0])
    assert float(coast.t_end_thrust_yr[0]) == pytest.approx(0.5)
    assert float(coast.flyby_jd[0]) == pytest.approx(ode[1]["flyby_jd"], abs=1e-6)
    assert float(coast.v_inf_jupiter_ms[0]) == pytest.approx(ode[1]["v_inf_jupiter_ms"], rel=1e-8)
    assert float(coast.t_200AU_yr[0]) == pytest.approx(ode[1]["t_200AU_yr"], rel=1e-8)


def test_exit_cone_outside_scores_below_every_feasible_trajectory(cfg_real_jga, batch, both_paths):
    lon = float(both_paths[0]["exit_longitude_deg"][0])
    g = jnp.asarray(batch[:1])
    static = static_of(cfg_real_jga)
    inside = _real("jga", f"mission.exit_longitude_deg={(lon + 10.0) % 360.0}")
    outside = _real("jga", f"mission.exit_longitude_deg={(lon + 90.0) % 360.0}")
    m_in = evaluate_batch(static, make_params(inside, rtol=SCREEN, atol=SCREEN), g)
    m_out = evaluate_batch(static, make_params(outside, rtol=SCREEN, atol=SCREEN), g)
    assert bool(m_in.in_exit_cone[0]) and not bool(m_out.in_exit_cone[0])
    assert float(m_in.fitness[0]) == pytest.approx(float(both_paths[0]["fitness"][0]), rel=1e-12)
    assert 3.0 < float(m_out.fitness[0]) < 4.0


def test_summary_of_a_real_sky_flyby(cfg_real_jga, batch):
    s = summarize(cfg_real_jga, batch[0])
    iso = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d$")
    assert iso.match(s["launch_date"]) and iso.match(s["flyby_date"])
    assert s["launch_date"] == "2039-12-27T14:24:00" and s["sky"] == "real"
    for key in (
        "earth_position_at_launch_AU",
        "jupiter_position_at_flyby_AU",
        "closest_approach_jupiter_AU",
        "r_p_RJ",
        "v_inf_jupiter_ms",
        "turn_angle_deg",
        "exit_longitude_deg",
        "angle_to_nose_deg",
    ):
        assert s[key] is not None, key
    assert len(s["earth_position_at_launch_AU"]) == 2 and s["r_p_RJ"] == pytest.approx(1.34)
    json.dumps(s)


# --- config, genome files, search ---------------------------------------------------------------


DATED = ("mission.sky=real", "initial.launch_date=2031-03-01")


@pytest.mark.parametrize(
    ("overrides", "field", "text"),
    [
        (["mission.sky=real"], "initial.launch_date", "launch_window"),
        (
            ["mission.sky=real", "initial.launch_date=2060-01-01"],
            "initial.launch_date",
            "2019-12-31",
        ),
        (["mission.sky=real", "initial.launch_date=2050-06-01"], "initial.launch_date", "horizon"),
        (["mission.sky=real", "initial.launch_date=31/03/2031"], "initial.launch_date", "ISO"),
        (["initial.launch_date=2031-03-01"], "initial.launch_date", "sky=real"),
        (["mission.exit_longitude_deg=255.8"], "mission.exit_longitude_deg", "sky=real"),
        (["controller.inputs=phasing"], "controller.inputs", "mission.sky=real"),
        (["controller.inputs=jupiter"], "controller.inputs", "published, phasing"),
        (
            ["mission.sky=real", "mission.launch_window=[2032-01-01,2031-01-01]"],
            "mission.launch_window",
            "end >= start",
        ),
        (
            ["mission.sky=real", "initial.launch_date=2031-03-01", "mission.flyby_rp_min_RJ=1.0"],
            "mission.flyby_rp_min_RJ",
            "1.1",
        ),
        (["initial.flyby_rp_RJ=2.0"], "initial.flyby_rp_RJ", "sky=real"),
        ([*DATED, "initial.flyby_rp_RJ=1.2"], "initial.flyby_rp_RJ", "1.34"),
        ([*DATED, "initial.flyby_side=2"], "initial.flyby_side", "-1"),
        ([*DATED, "initial.flyby_side=0"], "initial.flyby_side", "-1 (clockwise)"),
        (
            ["mission.sky=real", "initial.launch_date=2031-03-01", "mission.t_encounter_max_yr=3"],
            "mission.t_encounter_max_yr",
            "t_thrust",
        ),
    ],
)
def test_real_sky_config_errors_name_the_field(overrides, field, text):
    with pytest.raises(ConfigError, match=re.escape(field)) as err:
        load_config("jga", overrides)
    assert text in str(err.value)


def test_the_config_fixes_the_flyby_periapsis_and_side(cfg_real_jga, batch, both_paths):
    """initial.flyby_rp_RJ / flyby_side override the genes: row 0 (r_p 1.34, side +1) flown with
    r_p 3 and side -1 fixed is row 2; the search boxes shrink to the fixed values."""
    fixed = _real("jga", "initial.flyby_rp_RJ=3.0", "initial.flyby_side=-1")
    m = evaluate_batch(
        static_of(fixed), make_params(fixed, rtol=SCREEN, atol=SCREEN), jnp.asarray(batch[:1])
    )
    for key in ("r_p_RJ", "turn_angle_deg", "payload_kg", "t_200AU_yr"):
        assert float(getattr(m, key)[0]) == pytest.approx(both_paths[0][key][2], rel=1e-12), key
    rp_box, side_box = spec_of(fixed).mission[1:]
    assert (rp_box.lo, rp_box.hi, side_box.lo, side_box.hi) == (3.0, 3.0, -1.0, -1.0)
    with pytest.raises(ConfigError, match=re.escape("initial.flyby_side")):
        load_config(
            "direct", ["mission.sky=real", "initial.launch_date=2031-03-01", "initial.flyby_side=1"]
        )


def test_a_launch_date_fixes_the_launch_gene(published_genomes):
    cfg = load_config("jga", ["mission.sky=real", "initial.launch_date=2031-03-01T12:00"])
    p = make_params(cfg)
    g = jnp.asarray(_with_mission(published_genomes["jga"], 500.0))
    assert float(sky.mission_genes(p.sky, g).launch_jd) == iso_to_jd_tdb("2031-03-01T12:00")
    box = spec_of(cfg).mission[0]
    assert (box.lo, box.hi) == (0.0, 0.0)


def _round_trip(path, genome, layout):
    """Save a genome file and load it back unchanged: (path, its metadata)."""
    save_genome(path, genome, layout, case="jga", note="test")
    g, meta = load_genome(path, layout)
    np.testing.assert_array_equal(g, genome)
    return path, meta


def test_genome_files_record_the_sky_and_refuse_the_other(cfg_real_jga, tmp_path, batch):
    layout = layout_of(cfg_real_jga)
    path, meta = _round_trip(tmp_path / "real.json", batch[0], layout)
    assert meta["sky"] == "real" and meta["layout"]["n_mission"] == N_MISSION
    ideal = layout_of(load_config("jga"))
    with pytest.raises(GenomeError, match="sky=real genome"):
        load_genome(path, ideal)
    ideal_path = tmp_path / "ideal.json"
    save_genome(ideal_path, batch[0][:-N_MISSION], ideal, case="jga", note="test")
    with pytest.raises(GenomeError, match=r"mission\.sky=real"):
        load_genome(ideal_path, layout)
    padded, _ = load_genome(ideal_path, layout, pad_mission=(3.0, 1.34, 1.0))
    np.testing.assert_array_equal(padded[-N_MISSION:], [3.0, 1.34, 1.0])


def test_search_keeps_mission_genes_in_their_boxes_and_out_of_the_network(cfg_real_jga):
    spec = spec_of(cfg_real_jga)
    assert len(spec.mission) == N_MISSION
    assert np.all(spec.gene_group[-N_MISSION:] == 0)  # not a network node
    key = jax.random.PRNGKey(0)
    pop = ga.random_genomes(key, spec, 256)
    mutated = ga.mutate(jax.random.PRNGKey(1), spec, pop * 3.0, 1.0, 2.0)
    for genomes in (pop, mutated):
        tail = np.asarray(genomes[:, -N_MISSION:])
        for j, b in enumerate(spec.mission):
            assert np.all((tail[:, j] >= b.lo) & (tail[:, j] <= b.hi))
    days = np.asarray(pop[:, -N_MISSION])
    assert days.min() < 0.1 * spec.mission[0].hi and days.max() > 0.9 * spec.mission[0].hi


# --- controller.inputs=phasing ------------------------------------------------------------------


@pytest.fixture(scope="module")
def cfg_phasing():
    return _real("jga", "controller.inputs=phasing")


def _widen(genome, extra):
    """A published-input network (L,) with the input-layer weights ``extra`` (20, 2) of the two
    phasing inputs inserted: (L + 40,), the same network where extra = 0."""
    (n_in, n_out), off = Layout().layer_sizes[0], Layout().layer_offsets[0]
    w = genome[off + n_out : off + n_out + n_out * n_in].reshape(n_out, n_in)
    w6 = np.concatenate([w, extra], axis=1).ravel()
    return np.concatenate([genome[: off + n_out], w6, genome[off + n_out + n_out * n_in :]])


@pytest.fixture(scope="module")
def phasing_batch(cfg_phasing, published_genomes):
    """The published JGA network with phasing weights N(0, 0.3^2) (they steer) at the published
    favourable day and at a miss."""
    g = _widen(published_genomes["jga"], 0.3 * np.random.default_rng(3).standard_normal((20, 2)))
    return np.stack([_with_mission(g, d) for d in (FAVOURABLE_DAY, MISS_DAY)])


def test_phasing_inputs_are_jupiters_longitude_relative_to_the_craft(cfg_phasing, phasing_batch):
    p = make_params(cfg_phasing)
    layout = layout_of(cfg_phasing)
    assert layout.n_inputs == 6 and layout.length == layout_of(_real("jga")).length + 40
    g = jnp.asarray(phasing_batch[0])
    craft, y0 = make_craft(p, g)
    ctrl = Controller.from_genome(layout, g)
    # at the launch the craft is at the Earth-Moon barycentre: the angle is lon_J - lon_E
    pj, _ = sky.body_state(p.sky, "jupiter", craft.launch_jd)
    pe, _ = sky.body_state(p.sky, "emb", craft.launch_jd)
    s, c = (float(v) for v in thrust(y0, craft, ctrl, 0.0).inputs[4:])
    assert s * s + c * c == pytest.approx(1.0, abs=1e-14)
    expect = math.atan2(pj[1], pj[0]) - math.atan2(pe[1], pe[0])
    assert float(sky.angular_distance(math.atan2(s, c), expect)) < 1e-12
    # later in the thrust phase the longitude is the linear model's: within twice Jupiter's
    # equation of centre (2 x 2e = 11 deg) of DE421's
    for t_yr in (1.0, 2.5, 4.5):
        t = t_yr * YEAR / TU
        pj, _ = sky.body_state(p.sky, "jupiter", sky.jd_at(craft.launch_jd, t))
        a = 0.7  # the craft at polar angle 0.7 rad, 2 AU
        s, c = phasing_inputs(t, 2.0 * math.cos(a), 2.0 * math.sin(a), 2.0, craft)
        lon_model = math.atan2(float(s), float(c)) + a
        assert math.degrees(float(sky.angular_distance(lon_model, math.atan2(pj[1], pj[0])))) < 11.1
    # the fast right-hand side's inputs at random states and times (both paths' code)
    rng = np.random.default_rng(5)
    ys = np.tile(np.asarray(y0), (64, 1))
    ys[:, :4] = rng.normal(0.0, 2.0, (64, 4))
    ts = rng.uniform(0.0, 30.0, 64)
    slow = jax.vmap(lambda t, y: thrust(y, craft, ctrl, t).inputs)(ts, jnp.asarray(ys))
    crafts = jax.tree.map(lambda a: jnp.full(64, a), craft)
    fast = thrust_lanes(ys.T, crafts, lane_net(layout, jnp.tile(g[:, None], (1, 64))), ts).inputs
    np.testing.assert_allclose(np.asarray(fast).T, slow, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(np.sum(np.asarray(slow)[:, 4:] ** 2, axis=1), 1.0, rtol=1e-14)


def test_fast_and_published_paths_agree_with_phasing_inputs(cfg_phasing, phasing_batch):
    static = static_of(cfg_phasing)
    params = make_params(cfg_phasing, rtol=SCREEN, atol=SCREEN)
    g = jnp.asarray(phasing_batch)
    fast = evaluate_batch(static, params, g)
    slow = evaluate_batch(dataclasses.replace(static, fast=False), params, g)
    np.testing.assert_array_equal(fast.n_steps, slow.n_steps)
    for key in ("jupiter_encounter", "hyperbolic", "solver_ok"):
        np.testing.assert_array_equal(getattr(fast, key), getattr(slow, key), err_msg=key)
    for key in ("fitness", "payload_kg", "max_thrust_N", "flyby_jd", "closest_approach_jupiter_AU"):
        np.testing.assert_allclose(
            getattr(fast, key), getattr(slow, key), rtol=1e-6, atol=1e-9, err_msg=key
        )


def test_genome_files_refuse_the_other_input_set(cfg_phasing, phasing_batch, tmp_path):
    layout = layout_of(cfg_phasing)
    path, meta = _round_trip(tmp_path / "phasing.json", phasing_batch[0], layout)
    assert meta["layout"]["n_inputs"] == 6
    with pytest.raises(
        GenomeError, match=r"controller\.inputs=phasing.*controller\.inputs=published"
    ):
        load_genome(path, layout_of(_real("jga")))
    # the published (sky=ideal, 4-input) genome under phasing, even where mission genes are padded
    with pytest.raises(
        GenomeError, match=r"controller\.inputs=published.*controller\.inputs=phasing"
    ):
        load_genome(published_genome_path("jga"), layout, pad_mission=(0.0, 1.34, 1.0))
