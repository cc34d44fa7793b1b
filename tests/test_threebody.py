"""The patched-conic Jupiter flyby of mission.dynamics=3d against the same flight in the gravity
of the Sun and Jupiter (benchmarks/threebody_check.py): that check's own conic formulas and
ephemeris, a coasting flyby built backwards from its periapsis (fast), and the whole check on
the 2037-10-11 genome flown in 3D (slow).

The bound asserted on the patched conic is the one its finite sphere of influence sets (the
check's docstring): the turn is applied at the SOI entry, so the outgoing leg starts offset by
about 2 r_SOI sin(delta / 2) at Jupiter's distance r_J from the Sun, which changes the
heliocentric energy by up to GM_sun |offset| / r_J^2: |dv_inf| <= GM_sun 2 r_SOI sin(delta / 2)
/ (r_J^2 v_inf) and the asymptote's direction by up to that over v_inf. Measured, the errors are
0.06-0.7 of it (the offset is not all radial), and they shrink with r_SOI in proportion.
"""

from __future__ import annotations

import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest
from conftest import load_benchmark

from sombrero_jax import load_config
from sombrero_jax.app.adapters import sky_params_of
from sombrero_jax.model import sky
from sombrero_jax.model.constants import AU, GM_JUPITER, GM_SUN, R_JUPITER, V_EARTH
from sombrero_jax.model.ephemeris import iso_to_jd_tdb
from sombrero_jax.model.flyby import patched_conic_3d, turn_angle

ROOT = Path(__file__).resolve().parents[1]
DAY = 86400.0
JD_FLYBY = iso_to_jd_tdb("2040-11-01T08:50")  # the 2037-10-11 genome's flown periapsis
V_INF_IN_KMS = (-35.9, -0.7, 0.7)  # its approach about Jupiter (ecliptic J2000)


def _check_module():
    return load_benchmark("threebody_check")


tb = _check_module()


@pytest.fixture(scope="module")
def sky_params():
    cfg = load_config(
        "jga", ["mode=simulate", "mission.sky=real", "initial.launch_date=2037-10-11"]
    )
    return sky_params_of(cfg)


def finite_soi_bound_ms(r_soi_AU: float, turn_deg: float, r_sun_AU: float, v_inf_ms: float):
    """|dv_inf| bound (m/s) of a patched conic turning at the SOI entry (the module docstring)."""
    offset = 2.0 * r_soi_AU * AU * math.sin(math.radians(turn_deg) / 2.0)
    return GM_SUN * offset / (r_sun_AU * AU) ** 2 / v_inf_ms


def periapsis_state(v_inf_in, r_p: float, bplane_rad: float, mu: float = GM_JUPITER):
    """Jovicentric position and velocity (SI) at the periapsis of the hyperbola of incoming
    v_inf_in (m/s), periapsis r_p (m) and B-plane angle bplane_rad (model/flyby.py: the aim
    point along B_hat = cos T + sin R, angular momentum along B_hat x S), built from its
    geometry: P = cos(a) S - sin(a) h_hat x S, Q = h_hat x P, cos(a) = 1 / e."""
    v_in = np.asarray(v_inf_in, dtype=np.float64)
    v2 = float(v_in @ v_in)
    s = v_in / math.sqrt(v2)
    t = np.cross(s, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    h_hat = np.cross(math.cos(bplane_rad) * t + math.sin(bplane_rad) * np.cross(s, t), s)
    e = 1.0 + r_p * v2 / mu
    p_hat = s / e - math.sqrt(e * e - 1.0) / e * np.cross(h_hat, s)
    return r_p * p_hat, math.sqrt(v2 + 2.0 * mu / r_p) * np.cross(h_hat, p_hat)


def synthetic_flyby(sky_params, v_inf_in_kms, rp_RJ, bplane_rad, r_soi_AU=0.32) -> dict:
    """A coasting flyby with periapsis at JD_FLYBY, flown back from it (Sun and Jupiter) to 2 AU
    from Jupiter, then forwards past Jupiter to 2 AU (the flown answer) and, Sun only, to the SOI
    entry, where the model's patched conic gives the model's answer (and the turn at Jupiter
    itself, point_patch, a comparison)."""
    lead = 250.0 * DAY
    jup = tb.Jupiter(JD_FLYBY - lead / DAY, 2.0 * lead / DAY)
    flight = tb.Flight(jup, tb.ThrustHistory(np.arange(4.0), np.zeros((4, 3))), 1.0, t_cut=-1.0)
    r, v = periapsis_state(np.asarray(v_inf_in_kms) * 1e3, rp_RJ * R_JUPITER, bplane_rad)
    pj, vj = jup.state(lead)
    y_p = np.concatenate([np.asarray(pj) + r, np.asarray(vj) + v, [1000.0]])
    back = tb._event(lambda t, y: flight.distance(t, y) - tb.R_INNER_M, 1.0)
    t, y, _ = flight.run(lead, y_p, 0.0, (back,), max_step=tb.INNER_MAX_STEP_S)
    back = tb._event(lambda t, y: flight.distance(t, y) - 2.0 * AU, 1.0)
    t0, y0, k = flight.run(t, y, 0.0, (back,))
    assert k is not None
    fb = tb.fly_past(flight, t0, y0, 2.0 * AU, 2.0 * lead)
    geo = tb.flyby_geometry(flight, fb.t_peri, fb.y_peri)
    ent = tb.soi_entry(flight, r_soi_AU * AU, t0, y0, 2.0 * lead)
    args = (sky_params, jup.jd0 + ent[0] / DAY, ent[1][:3], ent[1][3:6], rp_RJ, bplane_rad)
    patched, point = tb.patched_conic_exit(*args), tb.point_patch(*args)
    flown = tb.exit_of(fb.y_end[:3], fb.y_end[3:6])
    u = np.asarray(flown["u"])
    return dict(
        geo=geo,
        peri_time_error_s=fb.t_peri - lead,
        patched=patched,
        flown=flown,
        direction_deg=tb.angle_deg(np.asarray(patched["u"]), u),
        dv_inf_ms=(patched["v_inf_kms"] - flown["v_inf_kms"]) * 1e3,
        point_direction_deg=tb.angle_deg(np.asarray(point["u"]), u),
        point_dv_inf_ms=(point["v_inf_kms"] - flown["v_inf_kms"]) * 1e3,
        r_sun_AU=float(np.linalg.norm(y_p[:3])) / AU,
    )


# --- fast -----------------------------------------------------------------------------------


def _rotation(inc, node, argp):
    def rz(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    c, s = math.cos(inc), math.sin(inc)
    return rz(node) @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ rz(argp)


def test_conic_finds_the_asymptotes_and_b_vector_of_a_hyperbola_built_from_its_elements():
    """The check's own conic formulas on 25 hyperbolas from elements (a < 0, e > 1, i, node,
    argument of periapsis, true anomaly): the asymptotes are the perifocal directions at +-nu_inf
    rotated to the ecliptic, the periapsis a (1 - e), |B| the semi-minor axis |a| sqrt(e^2 - 1)
    perpendicular to the approach, v_inf sqrt(-mu / a)."""
    rng = np.random.default_rng(7)
    mu = GM_SUN
    for _ in range(25):
        e, r_p = rng.uniform(1.02, 6.0), rng.uniform(0.2, 6.0) * AU
        a = r_p / (1.0 - e)
        rot = _rotation(rng.uniform(0.0, math.pi), rng.uniform(0, 2 * math.pi), rng.uniform(-3, 3))
        nu_inf = math.acos(-1.0 / e)
        nu = rng.uniform(-0.95, 0.95) * nu_inf
        p = a * (1.0 - e * e)
        r = rot @ (p / (1.0 + e * math.cos(nu)) * np.array([math.cos(nu), math.sin(nu), 0.0]))
        v = rot @ (math.sqrt(mu / p) * np.array([-math.sin(nu), e + math.cos(nu), 0.0]))
        c = tb.conic(r, v, mu)
        np.testing.assert_allclose(
            c.u_out, rot @ [math.cos(nu_inf), math.sin(nu_inf), 0], atol=1e-12
        )
        np.testing.assert_allclose(
            c.u_in, rot @ [-math.cos(nu_inf), math.sin(nu_inf), 0], atol=1e-12
        )
        assert c.r_p == pytest.approx(r_p, rel=1e-11)
        assert c.v_inf == pytest.approx(math.sqrt(-mu / a), rel=1e-11)
        assert np.linalg.norm(c.b_vec) == pytest.approx(-a * math.sqrt(e * e - 1.0), rel=1e-11)
        assert abs(c.b_vec @ c.u_in) < 1e-9 * np.linalg.norm(c.b_vec)
    assert math.isnan(tb.conic(np.array([AU, 0, 0]), np.array([0, 29.8e3, 0]), mu).v_inf)


def test_the_b_plane_geometry_turns_v_inf_as_the_models_patched_conic():
    """A hyperbola built from (v_inf_in, r_p, B-plane angle) by its geometry (periapsis_state)
    has those numbers back through the check's conic and bplane_angle, and its outgoing v_inf
    is model/flyby.py patched_conic_3d's (the model's B-plane convention: theta_B = pi / 2 turns
    the approach northwards) and its turn angle turn_angle's."""
    rng = np.random.default_rng(11)
    for theta in (0.0, math.pi / 2, math.pi, -math.pi / 2, *rng.uniform(-math.pi, math.pi, 6)):
        v_in = rng.normal(size=3) * np.array([20e3, 20e3, 5e3])
        r_p = rng.uniform(1.1, 30.0) * R_JUPITER
        c = tb.conic(*periapsis_state(v_in, r_p, theta), GM_JUPITER)
        np.testing.assert_allclose(c.u_in * c.v_inf, v_in, rtol=1e-11, atol=1e-7)
        assert c.r_p == pytest.approx(r_p, rel=1e-11)
        wrap = (tb.bplane_angle(c.u_in, c.b_vec) - theta + math.pi) % (2 * math.pi) - math.pi
        assert abs(wrap) < 1e-10
        fb = patched_conic_3d(jnp.asarray(v_in), jnp.zeros(3), jnp.asarray(r_p), theta)
        np.testing.assert_allclose(c.u_out * c.v_inf, np.asarray(fb.v_inf_out), atol=1e-6)
        assert tb.angle_deg(c.u_in, c.u_out) == pytest.approx(
            math.degrees(float(turn_angle(jnp.asarray(v_in @ v_in), jnp.asarray(r_p)))), abs=1e-9
        )
        if theta == math.pi / 2:
            assert c.u_out[2] > c.u_in[2]


def test_jupiter_table_is_de421_and_the_models_ephemeris(sky_params):
    """Jupiter's table (DE421 by jplephem, Hermite every 6 h) within 1 m and 1e-7 m/s of the
    model's ephemeris (the same DE421 coefficients, model/sky.py body_state_3d) over 400 days."""
    jd0 = JD_FLYBY - 200.0
    jup = tb.Jupiter(jd0, 400.0)
    if tb.de421_bsp() is None:
        pytest.skip("no jplephem / de421.bsp: the table is the model's ephemeris itself")
    assert jup.source.startswith("DE421 read by jplephem")
    t = np.random.default_rng(3).uniform(0.0, 400.0 * DAY, 100)
    table = np.array([np.concatenate(jup.state(x)) for x in t])
    pm, vm = sky.body_state_3d(sky_params, "jupiter", jnp.asarray(jd0 + t / DAY))
    assert np.max(np.abs(table[:, :3] - np.asarray(pm) * AU)) < 1.0
    assert np.max(np.abs(table[:, 3:] - np.asarray(vm) * V_EARTH)) < 1e-7
    assert 0.11 * AU < table[0, 2] < 0.13 * AU  # 0.12 AU north of the ecliptic


@pytest.mark.parametrize(
    ("v_inf_in_kms", "rp_RJ", "bplane_deg"),
    [
        (V_INF_IN_KMS, 1.35, 0.0),
        (V_INF_IN_KMS, 1.35, 90.0),
        (V_INF_IN_KMS, 1.35, 180.0),
        (V_INF_IN_KMS, 5.0, -115.0),
        ((-20.0, 10.0, -2.0), 2.0, 30.0),
    ],
)
def test_coasting_flyby_agrees_with_the_patched_conic_within_the_finite_soi_bound(
    sky_params, v_inf_in_kms, rp_RJ, bplane_deg
):
    """A thrust-free flyby flown back from its periapsis and forwards again recovers r_p, the
    B-plane angle and the periapsis time (1e-8, 1e-6 deg, 1 ms); the model's patched conic from
    its Sun-only SOI entry differs from the flown asymptote by less than the finite-SOI bound
    (measured 0.13-0.58 deg and 37-411 m/s, 0.06-0.69 of the bound), and the turn placed at
    Jupiter itself by less than Jupiter's pull outside the SOI, 2 GM_J / (r_SOI v_inf_J)
    (measured 8-28 m/s of 147-236)."""
    res = synthetic_flyby(sky_params, v_inf_in_kms, rp_RJ, math.radians(bplane_deg))
    geo, p, f = res["geo"], res["patched"], res["flown"]
    assert geo["r_p_RJ"] == pytest.approx(rp_RJ, rel=1e-8)
    assert abs((geo["bplane_deg"] - bplane_deg + 180.0) % 360.0 - 180.0) < 1e-6
    assert abs(res["peri_time_error_s"]) < 1e-3
    bound = finite_soi_bound_ms(0.32, p["turn_deg"], res["r_sun_AU"], f["v_inf_kms"] * 1e3)
    assert abs(res["dv_inf_ms"]) < bound
    assert math.radians(res["direction_deg"]) < bound / (f["v_inf_kms"] * 1e3)
    pull = 2.0 * GM_JUPITER / (0.32 * AU * geo["v_inf_kms"] * 1e3)
    assert abs(res["point_dv_inf_ms"]) < pull
    assert math.radians(res["point_direction_deg"]) < pull / (f["v_inf_kms"] * 1e3)


# --- slow: the whole check -------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_check():
    return tb.run_check(log=lambda *a: None)


@pytest.mark.slow
def test_the_2037_genome_in_3d_misses_jupiter_and_aimed_agrees_with_its_patched_conic(
    default_check,
):
    """The 2037-10-11 genome in 3D: the Sun-only flight with the model's thrust history is the
    model's thrust phase (61 km, 0.002 m/s, 0.2 g after 3 yr) and its exit (3e-6 deg), and the
    model's Metrics are the check's patched conic; flown as it is the craft passes 365 R_J from
    Jupiter (the gene: 1.35); aimed, the flown flyby has the gene's r_p and B-plane angle, and
    the patched conic is within the finite-SOI bound of the flown asymptote (measured 0.137 deg,
    -81 m/s: 0.44 and 0.35 of it), while the turn at Jupiter itself is within 0.3 of that."""
    res = default_check
    rep, genes, f, d = res["reproduction"], res["genes"], res["flown"], res["difference"]
    assert rep["dr_km_at_thrust_end"] < 300.0 and rep["dv_ms_at_thrust_end"] < 0.01
    assert abs(rep["dm_kg_at_thrust_end"]) < 0.002 and rep["exit_angle_deg"] < 5e-5
    m, model = res["metrics"], res["model"]
    assert "error" not in m, m
    assert m["lon_deg"] == pytest.approx(model["lon_deg"], abs=1e-6)
    assert m["lat_deg"] == pytest.approx(model["lat_deg"], abs=1e-6)
    assert m["v_inf_kms"] == pytest.approx(model["v_inf_kms"], abs=1e-6)
    assert res["as_is"]["r_p_RJ"] > 100.0
    assert f["r_p_RJ"] == pytest.approx(genes["r_p_RJ"], rel=1e-5)
    assert abs((f["bplane_deg"] - genes["bplane_deg"] + 180.0) % 360.0 - 180.0) < 1e-3
    v_inf = f["exit"]["v_inf_kms"] * 1e3
    bound = finite_soi_bound_ms(0.32, res["patched"]["turn_deg"], f["r_sun_AU"], v_inf)
    assert abs(d["v_inf_kms"] * 1e3) < bound
    assert math.radians(d["direction_deg"]) < bound / v_inf
    assert d["point_direction_deg"] < 0.3 * d["direction_deg"]
    assert abs(d["point_v_inf_kms"]) < 0.3 * abs(d["v_inf_kms"])
    assert f["far_change_deg"] < 0.02  # the flown asymptote is settled at 2 AU from Jupiter


@pytest.mark.slow
def test_the_patched_conic_error_shrinks_with_the_sphere_of_influence(default_check):
    """The same check with mission.r_soi_AU = 0.1: the direction and v_inf errors fall with
    r_SOI (0.1 / 0.32 = 0.31; measured 0.31 and 0.39), so they are the finite SOI's."""
    small = tb.run_check(overrides=("mission.r_soi_AU=0.1",), metrics=False, log=lambda *a: None)
    big, small = default_check["difference"], small["difference"]
    assert 0.2 < small["direction_deg"] / big["direction_deg"] < 0.45
    assert 0.2 < small["v_inf_kms"] / big["v_inf_kms"] < 0.5
