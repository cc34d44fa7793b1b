"""The 3D dynamics (model/dynamics3d.py, solve/diffrax_path3d.py): the ephemeris' z components,
the planar model recovered in the ecliptic plane, conservation on a coast, the mass flow and the
sign of the out-of-plane thrust."""

from __future__ import annotations

import dataclasses
import math
import os

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax import load_config
from sombrero_jax.app.adapters import make_params, static_of
from sombrero_jax.app.files import load_genome
from sombrero_jax.app.schema import published_genome_path
from sombrero_jax.model import dynamics3d as d3
from sombrero_jax.model import sky
from sombrero_jax.model.constants import G0, MU_SCALED, TU
from sombrero_jax.model.controller import Controller
from sombrero_jax.model.dynamics import lane_net, make_craft, rhs, rhs_lanes
from sombrero_jax.model.ephemeris import AU_KM, iso_to_jd_tdb
from sombrero_jax.model.genome import (
    Layout,
    Layout3D,
    embed_planar_genome,
    layout_3d_of,
    split_layers,
)
from sombrero_jax.solve.diffrax_path import solve_thrust_phase
from sombrero_jax.solve.diffrax_path3d import planar_rms_norm, solve_outcome_3d
from sombrero_jax.solve.static import Static

YEAR_S = 365.25 * 86400.0


@pytest.fixture(scope="module")
def direct():
    """(config, static, params, planar genome, 3D static, embedded 3D genome)."""
    cfg = load_config("direct")
    static, params = static_of(cfg), make_params(cfg)
    g = load_genome(published_genome_path("direct"))[0]
    s3 = dataclasses.replace(static, layout=layout_3d_of(static.layout))
    return (
        cfg,
        static,
        params,
        jnp.asarray(g),
        s3,
        jnp.asarray(embed_planar_genome(static.layout, g)),
    )


def _with_output_row(layout: Layout3D, genome, row: int, bias: float):
    """The genome with output neuron ``row`` zeroed except its bias (e.g. row 1, bias 0:
    throttle 0; row 2, bias b: sin beta = tanh(b) everywhere)."""
    g = np.array(genome, dtype=np.float64)
    (n_in, n_out), off = layout.layer_sizes[-1], layout.layer_offsets[-1]
    g[off + row] = bias
    g[off + n_out + row * n_in : off + n_out + (row + 1) * n_in] = 0.0
    return jnp.asarray(g)


def _inclination(y):
    h = jnp.cross(y[d3.POS], y[d3.VEL])
    return jnp.arccos(h[2] / jnp.linalg.norm(h))


# --- layout ---------------------------------------------------------------------------------


def test_3d_layout_adds_two_inputs_and_a_beta_output_and_leaves_the_planar_layout_alone():
    planar = Layout()
    assert planar.length == 145 and planar.dynamics == "planar"  # MODEL.md section 3
    spatial = layout_3d_of(planar)
    assert spatial == Layout3D() and spatial != planar and hash(spatial) != hash(planar)
    assert spatial.dynamics == "3d" and spatial.inputs == "published"
    assert spatial.layer_sizes == ((6, 20), (20, 3))
    # the launch-declination gene after the network
    assert spatial.length == 3 + (20 + 120) + (3 + 60) + 1
    assert spatial.dec_gene == spatial.network_end == spatial.mission_start - 1
    real = layout_3d_of(Layout(n_mission=3))
    assert real.length == spatial.length + 3 and real.mission_start == real.dec_gene + 1
    phasing = layout_3d_of(Layout(n_inputs=6, n_mission=3))
    # phasing: z / r, v_z / |v| and Jupiter's phase in its inclination cycle
    assert phasing.inputs == "phasing" and phasing.n_inputs == 9 and phasing.n_planar_inputs == 6
    Static(layout=spatial)  # a valid jit key (sky=ideal)
    rng = np.random.default_rng(3)
    g = rng.normal(size=planar.length)
    g3 = embed_planar_genome(planar, g)
    for (b, w), (b3, w3) in zip(split_layers(planar, g), split_layers(spatial, g3)):
        np.testing.assert_array_equal(b3[: b.shape[0]], b)
        np.testing.assert_array_equal(w3[: w.shape[0], : w.shape[1]], w)
        assert not np.any(w3[w.shape[0] :]) and not np.any(w3[:, w.shape[1] :])
    assert g3[spatial.dec_gene] == 0.0
    # sky=real: the mission genes follow the declination, the side gene becomes the B-plane angle
    gr = np.concatenate([g, [12.0, 1.5, -0.3]])
    gr3 = embed_planar_genome(Layout(n_mission=3), gr)
    np.testing.assert_array_equal(gr3[real.mission_start :], [12.0, 1.5, np.pi])
    assert gr3[real.dec_gene] == 0.0


# --- ephemeris ------------------------------------------------------------------------------


def test_ephemeris_keeps_jupiters_height_above_the_ecliptic():
    """Jupiter at its 2040-11-16 aphelion is 0.124 AU north of the ecliptic of J2000 (its orbit's
    1.30 deg inclination): the 3D state against DE421 read by jplephem (Sun-relative, ICRF rotated
    by the J2000 obliquity 84381.448"); its x, y are the planar body_state's bit for bit."""
    spk = pytest.importorskip("jplephem.spk")
    skyfield_data = pytest.importorskip("skyfield_data")
    bsp = os.path.join(os.path.dirname(skyfield_data.__file__), "data", "de421.bsp")
    if not os.path.isfile(bsp):
        pytest.skip("no de421.bsp")
    sp = make_params(load_config("jga", ["mission.sky=real", "initial.launch_date=2039-12-27"])).sky
    jd = iso_to_jd_tdb("2040-11-16")
    kernel = spk.SPK.open(bsp)
    try:
        r_sun, v_sun = kernel[0, 10].compute_and_differentiate(jd)
        r_j, v_j = kernel[0, 5].compute_and_differentiate(jd)
    finally:
        kernel.close()
    eps = math.radians(84381.448 / 3600.0)
    rot = np.array(
        [[1, 0, 0], [0, math.cos(eps), math.sin(eps)], [0, -math.sin(eps), math.cos(eps)]]
    )
    ref_r = rot @ (r_j - r_sun) / AU_KM  # AU (IAU)
    ref_v = rot @ (v_j - v_sun) * 1e3 / 86400.0  # m/s
    pos, vel = sky.body_state_3d(sp, "jupiter", jnp.asarray(jd))  # model units
    pos_au = np.asarray(pos) * (1.496e11 / (AU_KM * 1e3))
    vel_ms = np.asarray(vel) * 29.78e3
    assert np.max(np.abs(pos_au - ref_r)) < 1e-9  # AU: the excerpt is DE421's coefficients
    assert np.max(np.abs(vel_ms - ref_v)) < 1e-4  # m/s
    assert pos_au[2] == pytest.approx(0.1237, abs=5e-4)
    assert math.degrees(math.asin(pos_au[2] / np.linalg.norm(pos_au))) == pytest.approx(
        1.30, abs=0.01
    )
    p2, v2 = sky.body_state(sp, "jupiter", jnp.asarray(jd))
    np.testing.assert_array_equal(np.asarray(pos)[:2], np.asarray(p2))
    np.testing.assert_array_equal(np.asarray(vel)[:2], np.asarray(v2))
    # and the SOI gap in 3D sees the height: a craft at Jupiter's x, y in the ecliptic is 0.12 AU
    # away, outside a 0.1 AU sphere; the planar gap puts it at the centre
    at = jnp.asarray([pos[0], pos[1], 0.0])
    t = (jd - 2451545.0) * 86400.0 / TU
    gap_3d = float(sky.soi_gap_3d(sp._replace(r_soi_AU=jnp.asarray(0.1)), 2451545.0, t, at))
    assert gap_3d == pytest.approx(0.1 - float(pos[2]), rel=1e-9)


# --- the planar model in the plane ----------------------------------------------------------


def test_in_plane_rhs_is_the_planar_rhs_bit_for_bit(direct):
    _, static, params, g, s3, g3 = direct
    craft, y0 = make_craft(params, g)
    craft3, y03 = d3.make_craft3d(params, g3)
    np.testing.assert_array_equal(y03, d3.embed_state(y0))
    ctrl, ctrl3 = Controller.from_genome(static.layout, g), Controller.from_genome(s3.layout, g3)
    net, net3 = lane_net(static.layout, g), lane_net(s3.layout, g3)
    rng = np.random.default_rng(7)
    for k in range(6):
        y = np.r_[
            rng.uniform(-4, 4, 2),
            rng.uniform(-1.5, 1.5, 2),
            rng.uniform(0.5, 1),
            [0.3, 2.0 * k, 0.1, 3.0],
        ]
        y, y3 = jnp.asarray(y), d3.embed_state(jnp.asarray(y))
        f3 = np.asarray(d3.rhs3d(1.0, y3, (craft3, ctrl3)))
        np.testing.assert_array_equal(f3[list(d3.PLANAR_INDEX)], rhs(1.0, y, (craft, ctrl)))
        assert f3[2] == 0.0 and f3[5] == 0.0  # stays in the plane
        fl3 = np.asarray(jnp.stack(d3.rhs3d_lanes(y3, craft3, net3)))
        np.testing.assert_array_equal(
            fl3[list(d3.PLANAR_INDEX)], jnp.stack(rhs_lanes(y, craft, net))
        )


def _final(ts, ys):
    last = int(jnp.sum(jnp.isfinite(ts))) - 1
    return float(ts[last]), np.asarray(ys[last])


def test_in_plane_trajectory_reproduces_the_planar_solver(direct):
    """The published direct genome, embedded with beta = 0, flies the planar trajectory: over
    the first 1.5 yr (aphelion raise) final time, mass and r agree to 1e-10; to the 5.2 AU event
    (through the 0.3 AU solar pass) to 1e-6, the level at which the planar solver reproduces itself
    with its own fast right-hand side (last-bit differences of the right-hand side change the step
    sizes: the error estimate is a difference of nearly equal stage sums)."""
    _, static, params, g, s3, g3 = direct
    planar = jax.jit(solve_thrust_phase, static_argnums=0)
    spatial = jax.jit(solve_outcome_3d, static_argnums=0)
    for t_thrust_yr, tol in ((1.5, 1e-10), (4.5, 1e-6)):
        p = params._replace(t_thrust=jnp.asarray(t_thrust_yr * YEAR_S))
        t2, y2 = _final(*planar(static, p, g)[2:4])
        _, _, ts3, ys3, out3 = spatial(s3, p, g3)
        t3, y3 = _final(ts3, ys3)
        assert bool(out3.ok)
        assert y3[2] == 0.0 and y3[5] == 0.0  # never left the plane
        assert t3 == pytest.approx(t2, rel=tol)
        assert y3[d3.I_M] == pytest.approx(y2[4], rel=tol)
        assert np.linalg.norm(y3[d3.POS]) == pytest.approx(np.hypot(y2[0], y2[1]), rel=tol)
    assert bool(out3.event_out) and np.linalg.norm(y3[d3.POS]) == pytest.approx(5.2, rel=1e-9)


# --- conservation and bookkeeping -----------------------------------------------------------


def test_coast_conserves_energy_and_the_angular_momentum_vector(direct):
    """Throttle 0 on an inclined ellipse (i = 20 deg, e = 0.4): energy and h = r x v conserved to
    the integrator tolerance over 3 yr; the accumulated angle is the true anomaly swept."""
    _, _, params, _, s3, g3 = direct
    g_coast = _with_output_row(s3.layout, g3, row=1, bias=0.0)  # u_raw = 0
    craft, _ = d3.make_craft3d(params, g_coast)
    ctrl = Controller.from_genome(s3.layout, g_coast)
    inc, rp, e = math.radians(20.0), 0.8, 0.4
    vp = math.sqrt(MU_SCALED * (1 + e) / rp)
    y0 = jnp.asarray([rp, 0, 0, 0, vp * math.cos(inc), vp * math.sin(inc), 1, 0, 0, 0, 0], float)
    t1 = 3.0 * YEAR_S / TU
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(d3.rhs3d),
        diffrax.Dopri5(),
        0.0,
        t1,
        1e-3,
        y0,
        args=(craft, ctrl),
        saveat=diffrax.SaveAt(ts=jnp.linspace(0, t1, 40)),
        stepsize_controller=diffrax.PIDController(rtol=1e-11, atol=1e-11, norm=planar_rms_norm),
        max_steps=20000,
    )
    ys = np.asarray(sol.ys)
    energy = 0.5 * np.sum(ys[:, 3:6] ** 2, 1) - MU_SCALED / np.linalg.norm(ys[:, 0:3], axis=1)
    h = np.cross(ys[:, 0:3], ys[:, 3:6])
    assert np.max(np.abs(energy / energy[0] - 1)) < 1e-8
    assert np.max(np.linalg.norm(h - h[0], axis=1)) / np.linalg.norm(h[0]) < 1e-8
    assert math.degrees(math.acos(h[0, 2] / np.linalg.norm(h[0]))) == pytest.approx(20.0, abs=1e-9)
    np.testing.assert_array_equal(ys[:, d3.I_M], 1.0)  # no thrust, no mass flow
    # the swept angle: the true anomaly from the eccentricity vector, unwrapped over the orbits
    r, v = ys[:, 0:3], ys[:, 3:6]
    rn = np.linalg.norm(r, axis=1)
    e_vec = np.cross(v, h) / MU_SCALED - r / rn[:, None]
    p_hat = np.cross(h[0] / np.linalg.norm(h[0]), e_vec[0] / np.linalg.norm(e_vec[0]))
    nu = np.unwrap(np.arctan2(r @ p_hat, r @ (e_vec[0] / np.linalg.norm(e_vec[0]))))
    np.testing.assert_allclose(ys[:, d3.I_ANG], nu - nu[0], atol=1e-8)


def test_mass_flow_is_thrust_over_exhaust_speed_out_of_the_plane(direct):
    """beta = asin(tanh(0.6)) = 32.6 deg at inclined states: dm/dt = -T / (g0 Isp), |thrust
    acceleration| = T / m = d(dv)/dt, its angle to the orbit normal 90 deg - beta, and the EP
    energy rate is the thrust acceleration dotted with the velocity."""
    _, _, params, _, s3, g3 = direct
    g_beta = _with_output_row(s3.layout, g3, row=2, bias=0.6)
    g_beta = _with_output_row(s3.layout, g_beta, row=1, bias=3.0)  # full throttle
    craft, _ = d3.make_craft3d(params, g_beta)
    ctrl = Controller.from_genome(s3.layout, g_beta)
    rng = np.random.default_rng(11)
    beta = math.asin(math.tanh(0.6))
    n_on = 0
    for _ in range(8):
        y = jnp.asarray(
            np.r_[rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3), rng.uniform(0.6, 1), 0, 0, 0, 0]
        )
        f = np.asarray(d3.rhs3d(0.5, y, (craft, ctrl)))
        th = d3.thrust3d(y, craft, ctrl, 0.5)
        m_kg = float(y[d3.I_M] * craft.m0)
        mdot_kg_s = f[d3.I_M] * float(craft.m0) / TU
        assert mdot_kg_s == pytest.approx(-float(th.thrust_N) / (G0 * float(params.isp)), rel=1e-12)
        acc_si = (
            (f[3:6] + MU_SCALED * np.asarray(y[0:3]) / np.linalg.norm(y[0:3]) ** 3) * 29.78e3 / TU
        )
        assert np.linalg.norm(acc_si) == pytest.approx(
            float(th.thrust_N) / m_kg, rel=1e-9, abs=1e-15
        )
        assert f[d3.I_DV] * 29.78e3 / TU == pytest.approx(float(th.thrust_N) / m_kg, rel=1e-12)
        assert f[d3.I_EP] == pytest.approx(
            float(
                np.dot(
                    f[3:6] + MU_SCALED * np.asarray(y[0:3]) / np.linalg.norm(y[0:3]) ** 3, y[3:6]
                )
            ),
            rel=1e-9,
            abs=1e-15,
        )
        assert float(th.beta) == pytest.approx(beta, rel=1e-12)
        h = np.cross(np.asarray(y[0:3]), np.asarray(y[3:6]))
        k = h * np.sign(h[2]) / np.linalg.norm(h)
        assert float(np.dot(th.direction, k)) == pytest.approx(math.sin(beta), rel=1e-12)
        assert float(np.linalg.norm(th.direction)) == pytest.approx(1.0, rel=1e-14)
        n_on += float(th.throttle) > 0
    assert n_on >= 4  # the checks saw thrust


def test_normal_thrust_raises_the_inclination_at_the_ascending_node(direct):
    """beta -> +90 deg (sin beta = tanh(30) = 1): from the plane the craft climbs north (z, v_z >
    0, i > 0); on an inclined orbit di/dt > 0 at the ascending node and < 0 at the descending
    node (Gauss: di/dt = r cos(u) F_n / h)."""
    _, _, params, _, s3, g3 = direct
    g_up = _with_output_row(s3.layout, g3, row=2, bias=30.0)
    g_up = _with_output_row(s3.layout, g_up, row=1, bias=3.0)  # full throttle
    craft, y0 = d3.make_craft3d(params, g_up)
    ctrl = Controller.from_genome(s3.layout, g_up)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(d3.rhs3d),
        diffrax.Dopri5(),
        0.0,
        0.5,
        1e-3,
        y0,
        args=(craft, ctrl),
        stepsize_controller=diffrax.PIDController(rtol=1e-10, atol=1e-10, norm=planar_rms_norm),
    )
    y1 = sol.ys[-1]
    assert float(y1[2]) > 0.0 and float(y1[5]) > 0.0 and float(_inclination(y1)) > 1e-4
    inc = math.radians(5.0)
    v = math.sqrt(MU_SCALED)
    for sign in (1.0, -1.0):  # ascending node at +x moving north; descending at -x moving south
        y = jnp.asarray(
            [sign, 0, 0, 0, sign * v * math.cos(inc), sign * v * math.sin(inc), 1, 0, 0, 0, 0]
        )
        # moving along -y at -x: the same prograde orbit, half a revolution on
        _, di_dt = jax.jvp(_inclination, (y,), (d3.rhs3d(0.0, y, (craft, ctrl)),))
        assert float(di_dt) * sign > 0.0
