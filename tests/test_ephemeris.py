"""The DE421 excerpt ephemeris (model/ephemeris.py, app/ephemeris_data.py).

Checked against DE421 itself (read with jplephem from skyfield-data's de421.bsp) and against
facts of Jupiter's and the Earth's orbits over 2025-2053.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax.app.ephemeris_data import DEFAULT_PATH, load_ephemeris, load_ephemeris_metadata
from sombrero_jax.model import constants
from sombrero_jax.model.ephemeris import (
    AU_KM,
    AU_M,
    OBLIQUITY_J2000,
    au_per_day_to_m_per_s,
    heliocentric_ecliptic,
    iso_to_jd_tdb,
    jd_tdb_to_iso,
    planar,
    position_velocity,
    to_model_units,
    velocity_m_per_s,
)

JD_2025 = 2460676.5  # 2025-01-01T00:00 TDB
JD_2053 = 2470903.5  # 2053-01-01T00:00 TDB
M_PER_S_PER_AU_PER_DAY = AU_M / 86400.0

helio = jax.jit(heliocentric_ecliptic, static_argnums=1)


@pytest.fixture(scope="module")
def eph():
    return load_ephemeris()


@pytest.fixture(scope="module")
def daily(eph):
    """Daily heliocentric ecliptic positions 2025-01-01 .. 2053-01-01: (days, r_jupiter, r_emb)."""
    days = np.arange(JD_2025, JD_2053 + 0.5, 1.0)
    rj = np.asarray(helio(eph, "jupiter", jnp.asarray(days))[0])
    re = np.asarray(helio(eph, "emb", jnp.asarray(days))[0])
    return days, rj, re


def _ecliptic(v):
    """Rotation to the ecliptic written independently of the module (a matrix about x)."""
    c, s = np.cos(np.radians(84381.448 / 3600.0)), np.sin(np.radians(84381.448 / 3600.0))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]]) @ v


def test_against_de421_read_by_jplephem(eph):
    spk_module = pytest.importorskip(
        "jplephem.spk", reason="jplephem not installed: no DE421 to compare with"
    )
    skyfield_data = pytest.importorskip(
        "skyfield_data", reason="skyfield-data not installed: no de421.bsp to compare with"
    )
    bsp = os.path.join(os.path.dirname(skyfield_data.__file__), "data", "de421.bsp")
    if not os.path.isfile(bsp):
        pytest.skip(f"skyfield-data ships no de421.bsp at {bsp}")
    rng = np.random.default_rng(421)
    jd = np.concatenate([np.linspace(JD_2025, JD_2053, 1000), rng.uniform(JD_2025, JD_2053, 1000)])
    kernel = spk_module.SPK.open(bsp)
    try:
        r_sun, v_sun = kernel[0, 10].compute_and_differentiate(jd)  # km, km/day, (3, N)
        errors = {}
        for body, target in (("emb", 3), ("jupiter", 5)):
            r_ref, v_ref = kernel[0, target].compute_and_differentiate(jd)
            r_ref = _ecliptic(r_ref - r_sun).T / AU_KM
            v_ref = _ecliptic(v_ref - v_sun).T * 1e3 / 86400.0  # m/s
            r, v = helio(eph, body, jnp.asarray(jd))
            dr = float(np.max(np.linalg.norm(np.asarray(r) - r_ref, axis=1)))
            dv = float(np.max(np.linalg.norm(np.asarray(au_per_day_to_m_per_s(v)) - v_ref, axis=1)))
            errors[body] = (dr, dv)
    finally:
        kernel.close()
    dr_j, dv_j = errors["jupiter"]
    dr_e, dv_e = errors["emb"]
    # the stated requirements ...
    assert dr_j < 0.002, errors
    assert dr_e * AU_KM < 10_000.0, errors
    assert dv_j < 20.0 and dv_e < 20.0, errors
    # ... and what an exact excerpt of the same polynomials really gives (about 1e-13 AU, 1e-8 m/s)
    assert dr_j < 1e-9 and dr_e < 1e-9, errors
    assert dv_j < 1e-4 and dv_e < 1e-4, errors


def test_jit_and_vmap_over_1000_dates(eph):
    jd = jnp.linspace(JD_2025, JD_2053, 1000)
    for body in ("emb", "jupiter"):
        r_v, v_v = jax.jit(jax.vmap(lambda t, b=body: heliocentric_ecliptic(eph, b, t)))(jd)
        r_b, v_b = helio(eph, body, jd)
        assert r_v.shape == v_v.shape == (1000, 3)
        np.testing.assert_allclose(r_v, r_b, rtol=0, atol=1e-14)
        np.testing.assert_allclose(v_v, v_b, rtol=0, atol=1e-16)
    r0, v0 = heliocentric_ecliptic(eph, "jupiter", float(jd[37]))  # a scalar date, no jit
    assert r0.shape == v0.shape == (3,)
    np.testing.assert_allclose(r0, r_b[37], rtol=0, atol=1e-14)


def test_gradient_in_time_is_the_velocity(eph):
    jd = jnp.linspace(JD_2025 + 0.3, JD_2053 - 0.3, 64)
    # jax.grad of Jupiter's x with respect to the date is its vx
    x_jupiter = lambda t: heliocentric_ecliptic(eph, "jupiter", t)[0][0]  # noqa: E731
    grad_x = jax.jit(jax.vmap(jax.grad(x_jupiter)))(jd)
    np.testing.assert_allclose(grad_x, helio(eph, "jupiter", jd)[1][:, 0], rtol=1e-9, atol=1e-15)
    # and forward mode, all three components of the EMB
    jac = jax.jit(jax.vmap(jax.jacfwd(lambda t: heliocentric_ecliptic(eph, "emb", t)[0])))(jd)
    np.testing.assert_allclose(jac, helio(eph, "emb", jd)[1], rtol=1e-9, atol=1e-15)


def test_velocity_is_the_derivative_of_the_position(eph):
    """Central differences of the position (1 h step) agree with the Clenshaw derivative."""
    jd = np.linspace(JD_2025 + 1, JD_2053 - 1, 200)
    h = 1.0 / 24.0
    for body in ("jupiter", "emb"):
        ahead = np.asarray(helio(eph, body, jnp.asarray(jd + h))[0])
        behind = np.asarray(helio(eph, body, jnp.asarray(jd - h))[0])
        fd = (ahead - behind) / (2 * h)
        v = np.asarray(helio(eph, body, jnp.asarray(jd))[1])
        assert np.max(np.abs(fd - v)) * M_PER_S_PER_AU_PER_DAY < 0.05  # m/s


def test_dates_outside_the_table_are_nan(eph):
    lo, hi = float(eph.jd_min), float(eph.jd_max)
    assert lo <= iso_to_jd_tdb("2020-01-01") and hi >= iso_to_jd_tdb("2053-01-01")
    jd = jnp.array([lo - 1.0, lo, 0.5 * (lo + hi), hi, hi + 1.0])
    for body in ("emb", "jupiter"):
        r, v = helio(eph, body, jd)
        inside = np.array([False, True, True, True, False])
        assert np.all(np.isfinite(r[inside])) and np.all(np.isfinite(v[inside]))
        assert np.all(np.isnan(r[~inside])) and np.all(np.isnan(v[~inside]))
    with pytest.raises(ValueError, match="body"):
        heliocentric_ecliptic(eph, "saturn", JD_2025)


def test_chebyshev_segment_is_continuous_across_intervals(eph):
    """Both sides of an interval boundary give the same state (DE fits are C1-continuous)."""
    seg = eph.jupiter
    edge = float(seg.init_jd) + 100 * float(seg.interval_days)
    r0, v0 = position_velocity(seg, jnp.array(edge - 1e-8))  # the end of interval 99
    r1, v1 = position_velocity(seg, jnp.array(edge))  # the start of interval 100
    assert float(jnp.max(jnp.abs(r1 - r0))) < 0.05  # km (13 km/s over 1e-8 day is 0.011 km)
    assert float(jnp.max(jnp.abs(v1 - v0))) < 1e-3  # km/day


def test_jupiter_orbit_facts(daily):
    days, rj, _ = daily
    dist = np.linalg.norm(rj, axis=1)
    assert 4.94 < dist.min() < 4.96 and 5.44 < dist.max() < 5.46
    peri = np.where((dist[1:-1] < dist[:-2]) & (dist[1:-1] < dist[2:]))[0] + 1
    aph = np.where((dist[1:-1] > dist[:-2]) & (dist[1:-1] > dist[2:]))[0] + 1
    peri_dates = [jd_tdb_to_iso(days[i])[:7] for i in peri]
    aph_dates = [jd_tdb_to_iso(days[i])[:7] for i in aph]
    assert peri_dates == ["2034-12", "2046-11"], peri_dates
    assert aph_dates[:2] == ["2028-12", "2040-11"], aph_dates  # (the third is 2052-10)
    # ecliptic latitude: the orbit's inclination to the ecliptic is 1.30 deg
    lat = np.degrees(np.arcsin(rj[:, 2] / dist))
    assert np.max(np.abs(lat)) < 1.31 and np.max(lat) > 1.28 and np.min(lat) < -1.28
    # mean motion from the sidereal period (the time to gain 360 deg of longitude)
    lon = np.unwrap(np.arctan2(rj[:, 1], rj[:, 0]))
    assert np.all(np.diff(lon) > 0)  # prograde all the way
    period = np.interp(lon[0] + 2 * np.pi, lon, days) - days[0]
    assert 360.0 / period * 365.25 == pytest.approx(30.35, abs=0.05)


def test_earth_moon_barycentre_distance(daily):
    _, _, re = daily
    dist = np.linalg.norm(re, axis=1)
    assert 0.982 < dist.min() < 0.984 and 1.016 < dist.max() < 1.018
    # the EMB stays near the ecliptic of J2000 (the ecliptic itself turns by 47"/century: 1.2e-4 AU
    # by 2053)
    assert np.max(np.abs(re[:, 2])) < 2e-4


def test_synodic_period_from_successive_oppositions(daily):
    days, rj, re = daily
    gap = np.angle(np.exp(1j * (np.arctan2(rj[:, 1], rj[:, 0]) - np.arctan2(re[:, 1], re[:, 0]))))
    i = np.where((gap[:-1] > 0) & (gap[1:] <= 0))[0]  # the Earth overtakes Jupiter: opposition
    t = days[i] + gap[i] / (gap[i] - gap[i + 1])
    assert jd_tdb_to_iso(t[0])[:10] == "2026-01-10"  # the 2026 opposition
    synodic = np.diff(t)
    assert len(synodic) >= 24
    assert np.mean(synodic) == pytest.approx(398.9, abs=1.0)
    assert np.all((synodic > 390.0) & (synodic < 408.0))


def test_planar_and_unit_helpers(eph):
    jd = jnp.array([JD_2025, JD_2025 + 1000.0])
    r, v = helio(eph, "jupiter", jd)
    xy, vxy = jax.jit(planar, static_argnums=1)(eph, "jupiter", jd)
    assert xy.shape == vxy.shape == (2, 2)
    np.testing.assert_array_equal(xy, r[:, :2])
    np.testing.assert_array_equal(vxy, v[:, :2])
    v_m_s = jax.jit(velocity_m_per_s, static_argnums=1)(eph, "jupiter", jd)
    np.testing.assert_allclose(v_m_s, v * M_PER_S_PER_AU_PER_DAY, rtol=1e-15)
    speed = np.linalg.norm(v_m_s, axis=-1)
    assert np.all((speed > 12.4e3) & (speed < 13.8e3))
    # the model's AU (1.496e11 m) is 1.4e-5 larger than the IAU AU the ephemeris uses
    pos_m, vel_m = to_model_units(r, v)
    np.testing.assert_allclose(pos_m, r * (AU_M / constants.AU), rtol=1e-15)
    assert float(1.0 - pos_m[0, 0] / r[0, 0]) == pytest.approx(1.4243e-5, rel=1e-3)
    np.testing.assert_allclose(vel_m, v * M_PER_S_PER_AU_PER_DAY / constants.V_EARTH, rtol=1e-15)
    assert pytest.approx(np.radians(23.4392911), abs=1e-9) == OBLIQUITY_J2000


def test_iso_dates_round_trip_to_the_second():
    assert iso_to_jd_tdb("2000-01-01T12:00:00") == 2451545.0
    assert iso_to_jd_tdb("2025-01-01") == JD_2025
    assert iso_to_jd_tdb("2053-01-01 00:00 TDB") == JD_2053
    assert iso_to_jd_tdb("2034-12-06T18:00") == 2464303.25
    assert jd_tdb_to_iso(2451545.0) == "2000-01-01T12:00:00"
    assert jd_tdb_to_iso(JD_2025) == "2025-01-01T00:00:00"
    rng = np.random.default_rng(7)
    for jd in rng.uniform(JD_2025 - 10000.0, JD_2053, 300):
        iso = jd_tdb_to_iso(jd)
        assert abs(iso_to_jd_tdb(iso) - jd) * 86400.0 <= 0.5 + 1e-4
        assert jd_tdb_to_iso(iso_to_jd_tdb(iso)) == iso
    for text in (
        "2031-07-04T23:59:59",
        "2052-12-31T00:00:01",
        "2024-02-29T06:07:08",
        "1999-12-31T23:59:59",
    ):
        assert jd_tdb_to_iso(iso_to_jd_tdb(text)) == text
    assert jd_tdb_to_iso(iso_to_jd_tdb("2030-06-30T23:59:59.6")) == "2030-07-01T00:00:00"
    with pytest.raises(ValueError):
        iso_to_jd_tdb("2030-06-30T12:00:00+02:00")
    with pytest.raises(ValueError):
        iso_to_jd_tdb("June 2030")


def test_packaged_file_and_metadata(eph):
    assert DEFAULT_PATH.is_file() and DEFAULT_PATH.stat().st_size < 1_000_000
    meta = load_ephemeris_metadata()
    assert "DE421" in meta["source"]
    assert "0->10" in meta["segments"] and "0->3" in meta["segments"] and "0->5" in meta["segments"]
    assert "equatorial" in meta["frame"]
    assert eph.emb.coef.shape[1:] == (3, 13) and eph.jupiter.coef.shape[1:] == (3, 8)
    assert float(eph.jupiter.interval_days) == 32.0 and float(eph.sun.interval_days) == 16.0
