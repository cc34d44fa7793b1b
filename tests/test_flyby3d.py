"""The 3D patched-conic Jupiter flyby (model/flyby.py patched_conic_3d) and the 3D exit asymptote
(model/sky.py exit_asymptote_3d, exit_direction_3d): the planar functions recovered in the
ecliptic plane, conservation, the B-plane convention and a hyperbola of chosen elements."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax.model import sky
from sombrero_jax.model.constants import (
    AU,
    GM_JUPITER,
    GM_SUN,
    MU_SCALED,
    NOSE_LAT_DEG,
    NOSE_LON_DEG,
    R_JUPITER,
    V_EARTH,
)
from sombrero_jax.model.flyby import (
    aim_miss,
    bplane_frame,
    patched_conic,
    patched_conic_3d,
    turn_angle,
)


@pytest.fixture
def rng():
    return np.random.default_rng(20261218)


def _angle(a, b):
    """Angle (rad) between the vectors a and b (atan2 of |a x b| and a . b)."""
    return math.atan2(np.linalg.norm(np.cross(a, b)), a @ b)


def _nose_unit():
    """The nose's unit vector from its longitude and latitude, written out here."""
    lam, beta = math.radians(NOSE_LON_DEG), math.radians(NOSE_LAT_DEG)
    return np.array(
        [math.cos(beta) * math.cos(lam), math.cos(beta) * math.sin(lam), math.sin(beta)]
    )


def _flyby_case(rng):
    """(heliocentric velocity, Jupiter's velocity (3,) m/s, r_p (m), theta_B (rad))."""
    v_inf = rng.normal(size=3) * 7e3
    v_jup = rng.normal(size=3) * np.array([13e3, 13e3, 0.3e3])
    return v_inf + v_jup, v_jup, rng.uniform(1.05, 30.0) * R_JUPITER, rng.uniform(-np.pi, np.pi)


# --- the flyby ---------------------------------------------------------------------------------


def test_3d_flyby_keeps_v_inf_and_turns_it_by_the_patched_conic_angle(rng):
    for _ in range(30):
        vel, v_jup, rp, theta_b = _flyby_case(rng)
        fb = patched_conic_3d(jnp.asarray(vel), jnp.asarray(v_jup), rp, theta_b)
        a, b = np.asarray(fb.v_inf_in), np.asarray(fb.v_inf_out)
        assert np.linalg.norm(b) == pytest.approx(np.linalg.norm(a), rel=1e-14)
        expect = 2.0 * math.asin(1.0 / (1.0 + rp * (a @ a) / GM_JUPITER))
        assert float(fb.delta) == pytest.approx(expect, rel=1e-14)
        assert _angle(a, b) == pytest.approx(expect, rel=1e-11)


def test_3d_flyby_heliocentric_energy_change_is_jupiters_velocity_times_the_v_inf_change(rng):
    for _ in range(30):
        vel, v_jup, rp, theta_b = _flyby_case(rng)
        fb = patched_conic_3d(jnp.asarray(vel), jnp.asarray(v_jup), rp, theta_b)
        v1 = np.asarray(fb.vel_out)
        dv_inf = np.asarray(fb.v_inf_out) - np.asarray(fb.v_inf_in)
        # |v_inf| is kept, so v_out^2 - v_in^2 = 2 V_J . (v_inf_out - v_inf_in)
        assert v1 @ v1 - vel @ vel == pytest.approx(2.0 * v_jup @ dv_inf, rel=1e-9, abs=1e-3)


def test_periapsis_recovered_from_the_3d_turn_is_the_genes(rng):
    for _ in range(30):
        vel, v_jup, rp, theta_b = _flyby_case(rng)
        fb = patched_conic_3d(jnp.asarray(vel), jnp.asarray(v_jup), rp, theta_b)
        a, b = np.asarray(fb.v_inf_in), np.asarray(fb.v_inf_out)
        delta = _angle(a, b)
        # sin(delta / 2) = 1 / (1 + r_p v_inf^2 / mu_J)
        rp_back = GM_JUPITER / (a @ a) * (1.0 / math.sin(0.5 * delta) - 1.0)
        assert rp_back == pytest.approx(rp, rel=1e-9)


def test_3d_flyby_in_the_ecliptic_at_theta_b_0_and_pi_is_the_planar_side_plus_and_minus(rng):
    for _ in range(30):
        v_in2 = rng.normal(size=2) * 8e3
        v_jup2 = rng.normal(size=2) * 13e3
        rp = rng.uniform(1.05, 30.0) * R_JUPITER
        for theta_b, side in ((0.0, 1.0), (math.pi, -1.0)):
            planar = patched_conic(jnp.asarray(v_in2 + v_jup2), jnp.asarray(v_jup2), rp, side)
            fb = patched_conic_3d(
                jnp.asarray(np.append(v_in2 + v_jup2, 0.0)),
                jnp.asarray(np.append(v_jup2, 0.0)),
                rp,
                theta_b,
            )
            out = np.asarray(fb.vel_out)
            scale = np.linalg.norm(np.asarray(planar.vel_out))
            np.testing.assert_allclose(out[:2], planar.vel_out, rtol=0, atol=1e-12 * scale)
            assert abs(out[2]) <= 1e-12 * scale
            assert float(fb.delta) == float(planar.delta)


def test_bplane_frame_and_the_direction_of_the_deflection(rng):
    """(S, T, R) is orthonormal and right-handed with T in the ecliptic; the velocity change
    points from the aim point towards Jupiter (-B_hat) and has no component along the flyby's
    angular momentum axis B_hat x S; the aim point south (theta_B = pi/2) turns v_inf north."""
    for _ in range(20):
        vel, v_jup, rp, theta_b = _flyby_case(rng)
        s, t, r = (np.asarray(q) for q in bplane_frame(jnp.asarray(vel - v_jup)))
        np.testing.assert_allclose(
            np.stack([s, t, r]) @ np.stack([s, t, r]).T, np.eye(3), atol=1e-15
        )
        np.testing.assert_allclose(np.cross(s, t), r, atol=1e-15)
        assert abs(t[2]) < 1e-15
        fb = patched_conic_3d(jnp.asarray(vel), jnp.asarray(v_jup), rp, theta_b)
        dv = np.asarray(fb.v_inf_out) - np.asarray(fb.v_inf_in)
        b_hat = math.cos(theta_b) * t + math.sin(theta_b) * r
        v_inf = np.linalg.norm(vel - v_jup)
        assert dv @ b_hat == pytest.approx(-v_inf * math.sin(float(fb.delta)), rel=1e-12)
        assert abs(dv @ np.cross(b_hat, s)) < 1e-11 * v_inf
    # an approach in the ecliptic: R is the south pole; theta_B = +-pi/2 turns north / south
    v_jup = np.array([-5e3, 12e3, 0.0])
    vel = v_jup + np.array([6e3, 2e3, 0.0])
    _, _, r = bplane_frame(jnp.asarray(vel - v_jup))
    np.testing.assert_allclose(r, [0.0, 0.0, -1.0], atol=1e-15)
    north = patched_conic_3d(jnp.asarray(vel), jnp.asarray(v_jup), 2.0 * R_JUPITER, math.pi / 2)
    south = patched_conic_3d(jnp.asarray(vel), jnp.asarray(v_jup), 2.0 * R_JUPITER, -math.pi / 2)
    v_inf = np.linalg.norm(vel - v_jup)
    d = float(north.delta)
    assert float(north.v_inf_out[2]) == pytest.approx(v_inf * math.sin(d), rel=1e-12)
    assert float(south.v_inf_out[2]) == pytest.approx(-v_inf * math.sin(d), rel=1e-12)


def test_3d_flyby_along_the_ecliptic_pole_and_batched(rng):
    """The polar fallback of the B-plane frame still gives a delta turn, and batched inputs
    give the single flybys."""
    polar = patched_conic_3d(jnp.asarray([0.0, 0.0, 9e3]), jnp.zeros(3), 3.0 * R_JUPITER, 0.4)
    out = np.asarray(polar.v_inf_out)
    assert np.all(np.isfinite(out))
    assert _angle(np.array([0.0, 0.0, 9e3]), out) == pytest.approx(
        float(turn_angle(81e6, 3.0 * R_JUPITER)), rel=1e-12
    )
    cases = [_flyby_case(rng) for _ in range(5)]
    vel, v_jup, rp, tb = (np.array([c[i] for c in cases]) for i in range(4))
    batch = patched_conic_3d(jnp.asarray(vel), jnp.asarray(v_jup), jnp.asarray(rp), jnp.asarray(tb))
    for k, c in enumerate(cases):
        one = patched_conic_3d(*(jnp.asarray(q) for q in c))
        np.testing.assert_allclose(batch.vel_out[k], one.vel_out, rtol=1e-15, atol=1e-11)


# --- the exit asymptote ------------------------------------------------------------------------


def _rot(i, raan, argp):
    """Perifocal -> ecliptic rotation R3(raan) R1(i) R3(argp)."""
    ci, si, co, so, cw, sw = (f(a) for a in (i, raan, argp) for f in (math.cos, math.sin))
    r3o = np.array([[co, -so, 0.0], [so, co, 0.0], [0.0, 0.0, 1.0]])
    r1 = np.array([[1.0, 0.0, 0.0], [0.0, ci, -si], [0.0, si, ci]])
    r3w = np.array([[cw, -sw, 0.0], [sw, cw, 0.0], [0.0, 0.0, 1.0]])
    return r3o @ r1 @ r3w


def _hyperbola(e, p, i, raan, argp, nu, mu=MU_SCALED):
    """State (pos, vel) at true anomaly nu of the conic of the elements, and the hand-computed
    asymptote longitude, latitude (deg): the argument of latitude u = argp + arccos(-1 / e)
    gives lat = asin(sin i sin u), lon = raan + atan2(cos i sin u, cos u)."""
    q = _rot(i, raan, argp)
    r = p / (1.0 + e * math.cos(nu))
    pos = q @ (r * np.array([math.cos(nu), math.sin(nu), 0.0]))
    vel = q @ (math.sqrt(mu / p) * np.array([-math.sin(nu), e + math.cos(nu), 0.0]))
    u = argp + math.acos(-1.0 / e)
    lat = math.degrees(math.asin(math.sin(i) * math.sin(u)))
    lon = math.degrees(raan + math.atan2(math.cos(i) * math.sin(u), math.cos(u))) % 360.0
    return pos, vel, lon, lat


@pytest.mark.parametrize(
    "elements",
    [
        # e, p (AU), i, raan, argp (deg), nu (deg)
        (1.5, 2.0, 30.0, 40.0, 60.0, 20.0),
        (3.2, 0.7, 12.0, 300.0, 200.0, -50.0),
        (1.05, 5.0, 75.0, 120.0, 10.0, 90.0),
        (2.0, 1.0, 160.0, 10.0, 250.0, 0.0),  # retrograde
    ],
)
def test_exit_asymptote_of_a_hyperbola_of_chosen_elements(elements):
    e, p, i, raan, argp, nu = elements
    pos, vel, lon, lat = _hyperbola(e, p, *(math.radians(a) for a in (i, raan, argp, nu)))
    ex = sky.exit_direction_3d(jnp.asarray(pos), jnp.asarray(vel), MU_SCALED)
    assert float(ex.longitude_deg) == pytest.approx(lon, abs=1e-10)
    assert float(ex.latitude_deg) == pytest.approx(lat, abs=1e-10)
    u = np.asarray(ex.direction)
    assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-14)
    # the velocity far out along the orbit points along the asymptote (closed-form Kepler)
    _, v_far = sky.kepler_propagate(jnp.asarray(pos), jnp.asarray(vel), 1e7)
    assert _angle(u, np.asarray(v_far)) < 1e-8
    # the nose angle is the angle between the unit vectors
    nose = _nose_unit()
    assert float(ex.angle_to_nose_deg) == pytest.approx(math.degrees(_angle(u, nose)), abs=1e-10)


def test_exit_asymptote_in_si_units_and_bound_orbits():
    pos, vel, lon, lat = _hyperbola(1.5, 2.0, *(math.radians(a) for a in (30.0, 40.0, 60.0, 20.0)))
    si = sky.exit_direction_3d(jnp.asarray(pos * AU), jnp.asarray(vel * V_EARTH), GM_SUN)
    assert float(si.longitude_deg) == pytest.approx(lon, abs=1e-10)
    assert float(si.latitude_deg) == pytest.approx(lat, abs=1e-10)
    bound = sky.exit_direction_3d(jnp.asarray(pos), jnp.asarray(0.5 * vel), MU_SCALED)
    assert all(math.isnan(float(q)) for q in (bound.longitude_deg, bound.latitude_deg))
    assert np.all(np.isnan(np.asarray(bound.direction)))


def test_exit_in_the_ecliptic_is_the_planar_exit_longitude_at_zero_latitude(rng):
    n = 0
    while n < 40:
        pos2 = rng.normal(size=2) * 3.0
        vel2 = rng.normal(size=2) * 1.2
        lon_planar = float(sky.exit_longitude(jnp.asarray(pos2), jnp.asarray(vel2), MU_SCALED))
        if math.isnan(lon_planar):
            continue
        n += 1
        ex = sky.exit_direction_3d(
            jnp.asarray(np.append(pos2, 0.0)), jnp.asarray(np.append(vel2, 0.0)), MU_SCALED
        )
        d_lon = (float(ex.longitude_deg) - math.degrees(lon_planar) + 180.0) % 360.0 - 180.0
        assert abs(d_lon) < 1e-10
        assert float(ex.latitude_deg) == 0.0
        assert float(ex.angle_to_nose_deg) >= NOSE_LAT_DEG
        planar_nose = math.degrees(float(sky.angle_to_nose(lon_planar)))
        assert float(ex.angle_to_nose_deg) == pytest.approx(planar_nose, abs=1e-9)


def test_angle_to_nose_3d_of_the_nose_and_its_antipode():
    nose = _nose_unit()
    lam = math.radians(NOSE_LON_DEG)
    assert float(sky.angle_to_nose_3d(jnp.asarray(nose))) == pytest.approx(0.0, abs=1e-15)
    assert float(sky.angle_to_nose_3d(jnp.asarray(-3.0 * nose))) == pytest.approx(math.pi)
    lon, lat = sky.lon_lat_deg(jnp.asarray(nose))
    assert float(lon) == pytest.approx(NOSE_LON_DEG) and float(lat) == pytest.approx(NOSE_LAT_DEG)
    # in the ecliptic plane the closest approach to the nose is its latitude, at its longitude
    ecl = np.array([math.cos(lam), math.sin(lam), 0.0])
    assert math.degrees(float(sky.angle_to_nose_3d(jnp.asarray(ecl)))) == pytest.approx(
        NOSE_LAT_DEG
    )


def test_aim_miss_is_zero_on_the_genes_asymptote_and_the_offset_off_it():
    """An approach on the straight line through the genes' aim point (impact parameter b of r_p)
    misses by 0 wherever it enters the SOI; shifted by d in the B-plane it misses by d; a shift
    along the approach does not count."""
    rng = np.random.default_rng(7)
    v_in = rng.normal(size=3) * 20e3
    rp, tb = 1.5 * R_JUPITER, 0.7
    s, t, r = (np.asarray(a) for a in bplane_frame(jnp.asarray(v_in)))
    b = rp * math.sqrt(1.0 + 2.0 * GM_JUPITER / (rp * (v_in @ v_in)))
    aim = b * (math.cos(tb) * t + math.sin(tb) * r)
    for far in (1e9, 4.8e10):  # m upstream
        on = aim - far * s
        assert float(aim_miss(jnp.asarray(on), jnp.asarray(v_in), rp, tb)) < 1e-6 * b
        off = on + 3e8 * t
        np.testing.assert_allclose(
            float(aim_miss(jnp.asarray(off), jnp.asarray(v_in), rp, tb)), 3e8
        )
