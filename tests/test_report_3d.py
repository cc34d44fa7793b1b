"""What mode=simulate reports of a mission.dynamics=3d run: the dense trajectory (its 3D columns,
and the planar trajectory of an embedded planar genome), the OEM and SPK with the true z and v_z
(the thrust phase, the 3D flyby about Jupiter's DE421 velocity, the 3D two-body coast), the
summary's 3D fields and the out-of-plane plot panel.

The planar genomes are embedded with model/genome.py embed_planar_genome (beta neuron 0, launch
declination 0, the flyby side as its B-plane angle); a bias on the beta neuron gives a constant
out-of-plane thrust angle beta = asin(tanh(bias)) (model/dynamics3d.py beta_law).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sombrero_jax import load_config
from sombrero_jax.app import export as E
from sombrero_jax.app import plots as P
from sombrero_jax.app.adapters import layout_of, sky_params_of
from sombrero_jax.app.evaluate import dense_trajectory, thrust_phase_at
from sombrero_jax.app.files import load_genome, read_csv
from sombrero_jax.app.report import SPACE_KEYS, format_summary, summarize, write_report
from sombrero_jax.app.schema import published_genome_path
from sombrero_jax.model.constants import AU, GM_SUN, TU, V_EARTH
from sombrero_jax.model.ephemeris import iso_to_jd_tdb
from sombrero_jax.model.genome import embed_planar_genome
from sombrero_jax.model.sky import body_state_3d

spiceypy = pytest.importorskip("spiceypy")
oem = pytest.importorskip("oem")

LAUNCH = "2039-12-27T14:24:00"  # tests/test_export.py's date: the JGA genome meets Jupiter
REAL = ["mission.sky=real", f"initial.launch_date={LAUNCH}"]
BETA_BIAS = 0.3  # beta = asin(tanh(0.3)) = 16.9 deg towards the north-oriented orbit normal
KM_TOL = 1.0  # the files within 1 km of the model (tests/test_export.py)


def _genomes(case: str, *extra: str, beta_bias: float = 0.0):
    """(planar config, planar genome, 3d config, embedded genome) of a published genome."""
    cfg = load_config(case, list(extra))
    layout = layout_of(cfg)
    pad = (0.0, 1.34, 1.0) if layout.n_mission else None
    genome, _ = load_genome(published_genome_path(case), layout, pad_mission=pad)
    cfg3 = load_config(case, [*extra, "mission.dynamics=3d"])
    g3 = embed_planar_genome(layout, genome)
    g3[layout_of(cfg3).layer_offsets[-1] + 2] = beta_bias  # the bias of the beta neuron
    return cfg, genome, cfg3, g3


FIGURES: list = []  # the figures made while a test records them (_Recorded)


class _Recorded(P.Figure):
    """A Figure that records itself (the plots' figures are saved, not returned)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        FIGURES.append(self)


@pytest.fixture(scope="module")
def ideal_pair():
    """The published direct genome and its embedding under sky=ideal: their dense trajectories."""
    cfg, genome, cfg3, g3 = _genomes("direct")
    return dense_trajectory(cfg, genome), dense_trajectory(cfg3, g3)


def test_embedded_planar_genome_stays_in_the_ecliptic_on_the_planar_trajectory(ideal_pair):
    planar, spatial = ideal_pair
    # the planar columns keep their names and order; the 3D ones follow
    assert list(spatial)[: len(planar)] == list(planar)
    assert not {"z_AU", "beta_rad", "latitude_deg"} & set(planar)
    for key in ("z_AU", "vz_kms", "latitude_deg", "beta_rad", "thrust_dir_z", "in_z_over_r"):
        assert np.all(spatial[key] == 0.0), key  # exactly: nothing leaves the plane
    assert np.array_equal(spatial["t_yr"][:-1], planar["t_yr"][:-1])  # one save grid
    # the 3D solver takes the planar steps: to 1e-9 before the solar pass (design doc: 1e-10);
    # through the 0.3 AU pass to the 5.2 AU event the planar path's own sensitivity (its fast
    # and library right-hand sides differ by 2e-7 in mass) bounds the agreement
    for t_max, tol in ((1.5, 1e-9), (np.inf, 1e-7)):
        m = planar["t_yr"] < t_max
        for key in ("x_AU", "y_AU", "r_AU"):
            np.testing.assert_allclose(spatial[key][m], planar[key][m], rtol=0, atol=tol)
        np.testing.assert_allclose(spatial["mass_kg"][m], planar["mass_kg"][m], rtol=tol)
    assert spatial["r_AU"][-1] == pytest.approx(5.2, rel=1e-9)  # the same event


def test_a_beta_bias_lifts_the_trajectory_out_of_the_ecliptic():
    _, _, cfg3, g3 = _genomes("direct", beta_bias=BETA_BIAS)
    t = dense_trajectory(cfg3, g3)
    beta = np.arcsin(np.tanh(BETA_BIAS))
    np.testing.assert_allclose(t["beta_rad"], beta, rtol=1e-15)  # zero weights: a constant
    # at the launch the orbit normal is the ecliptic pole: the thrust's z is sin(beta)
    assert t["thrust_dir_z"][0] == pytest.approx(np.sin(beta), rel=1e-12)
    u = np.stack([t["thrust_dir_x"], t["thrust_dir_y"], t["thrust_dir_z"]])
    np.testing.assert_allclose(np.linalg.norm(u, axis=0), 1.0, rtol=1e-14)
    # thrust towards the north normal: the craft rises, z and v_z > 0 while the first arc thrusts
    early = (t["t_yr"] > 0.0) & (t["t_yr"] < 0.25)
    assert np.all(t["z_AU"][early] > 0.0) and np.all(t["vz_kms"][early] > 0.0)
    assert t["z_AU"].max() > 0.1  # AU: a tenth of an AU above the ecliptic on the way out
    r3 = np.sqrt(t["x_AU"] ** 2 + t["y_AU"] ** 2 + t["z_AU"] ** 2)
    np.testing.assert_allclose(t["r_AU"], r3, rtol=1e-15)  # the 3D radius, not the projected one
    assert np.max(r3 - np.hypot(t["x_AU"], t["y_AU"])) > 1e-3
    np.testing.assert_allclose(
        t["latitude_deg"], np.degrees(np.arcsin(t["z_AU"] / t["r_AU"])), atol=1e-12
    )
    np.testing.assert_allclose(t["in_z_over_r"], t["z_AU"] / t["r_AU"], atol=1e-15)
    np.testing.assert_allclose(t["in_vz_over_v"], t["vz_kms"] / t["v_kms"], atol=1e-15)
    assert t["r_AU"][-1] == pytest.approx(5.2, rel=1e-9)  # the outward event on the 3D radius


@pytest.fixture(scope="module")
def exported_direct(tmp_path_factory):
    """The direct genome with the beta bias exported under sky=real, 3d."""
    _, _, cfg3, g3 = _genomes("direct", *REAL, beta_bias=BETA_BIAS)
    d = tmp_path_factory.mktemp("direct3d")
    return cfg3, g3, d, E.export(cfg3, g3, d)


def test_3d_oem_and_spk_carry_the_true_z_of_the_dense_states(exported_direct):
    cfg3, g3, run_dir, res = exported_direct
    plan = res["plan"]
    assert plan.dynamics == "3d" and len(res["segments"]) == 1  # no flyby in the direct case
    msg = oem.OrbitEphemerisMessage.open(run_dir / E.OEM_FILE)
    (seg,) = msg.segments
    et, x = res["segments"][0]
    pos = np.array([s.position for s in seg.states])
    vel = np.array([s.velocity for s in seg.states])
    np.testing.assert_allclose(pos, x[:, :3], rtol=0, atol=1e-3)  # km, as written
    np.testing.assert_allclose(vel, x[:, 3:], rtol=0, atol=1e-9)  # km/s
    # the thrust phase's nodes against the published solver's dense output itself
    thrust = et <= plan.et0 + plan.t_end_thrust * TU
    ph = thrust_phase_at(cfg3, g3, (et[thrust] - plan.et0) / TU)
    np.testing.assert_allclose(pos[thrust], ph.pos * AU / 1e3, rtol=0, atol=1e-3)
    np.testing.assert_allclose(vel[thrust], ph.vel * V_EARTH / 1e3, rtol=0, atol=1e-9)
    assert np.abs(pos[thrust, 2]).max() > 0.1 * AU / 1e3  # km: well out of the ecliptic
    assert np.abs(vel[:, 2]).max() > 1.0  # km/s
    # SPICE reads the same z back, at and between the nodes
    spiceypy.furnsh(str(res["spk"]))
    try:
        mid = 0.5 * (et[1:] + et[:-1])
        got = np.array([spiceypy.spkgps(E.NAIF_ID, float(e), E.FRAME, E.SUN_ID)[0] for e in mid])
    finally:
        spiceypy.unload(str(res["spk"]))
    want = E.km_states(E.states_at(plan, 0, (mid - plan.et0) / TU))[:, :3]
    assert np.linalg.norm(got - want, axis=1).max() < KM_TOL
    assert res["residual_km"] < KM_TOL


def test_3d_coast_is_two_body_motion_keeping_the_angular_momentum_vector(exported_direct):
    _, _, _, res = exported_direct
    plan = res["plan"]
    et, x = res["segments"][-1]
    coast = et >= plan.et0 + plan.t_end_thrust * TU
    r_m, v_ms = x[coast, :3] * 1e3, x[coast, 3:] * 1e3
    energy = 0.5 * np.sum(v_ms**2, axis=1) - GM_SUN / np.linalg.norm(r_m, axis=1)
    h = np.cross(r_m, v_ms)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    np.testing.assert_allclose(h, np.broadcast_to(h[0], h.shape), rtol=0, atol=1e-9 * h[0, 2])
    incl = np.degrees(np.arctan2(np.hypot(h[0, 0], h[0, 1]), h[0, 2]))
    assert incl > 1.0  # deg: an inclined hyperbola, not the planar one
    # to mission.r_target_AU on the 3D radius (the coast's time of flight on its own plane)
    assert plan.reaches_target
    assert np.linalg.norm(r_m[-1]) == pytest.approx(200.0 * AU, abs=1e3)


@pytest.fixture(scope="module")
def jga_3d(tmp_path_factory):
    """The embedded JGA genome under sky=real, 3d: export() and write_report() (with the
    figures recorded)."""
    _, _, cfg3, g3 = _genomes("jga", *REAL)
    d = tmp_path_factory.mktemp("jga3d")
    with pytest.MonkeyPatch.context() as mp:
        FIGURES.clear()
        mp.setattr(P, "Figure", _Recorded)
        summary = write_report(cfg3, g3, d)
        figures = list(FIGURES)
    return summary, figures, d, E.export(cfg3, g3, d)


def test_3d_jga_files_split_at_the_3d_soi_entry_with_v_inf_kept_about_jupiter(jga_3d):
    summary, _, _, res = jga_3d
    (et1, x1), (et2, x2) = res["segments"]
    pre, post = x1[-1], x2[0]
    assert et1[-1] == et2[0] and np.array_equal(pre[:3], post[:3])
    # Jupiter's 3D state there (DE421 in the model's units; tests/test_dynamics3d.py checks it
    # against jplephem), km and km/s
    jd = 2451545.0 + et2[0] / 86400.0
    pj, vj = body_state_3d(sky_params_of(res["plan"].cfg), "jupiter", jd)
    jup = np.concatenate([np.asarray(pj) * AU, np.asarray(vj) * V_EARTH]) / 1e3
    # on the SOI (0.32 AU) in 3D: Jupiter's z counts, the projected distance differs
    d3 = np.linalg.norm(pre[:3] - jup[:3])
    assert d3 == pytest.approx(0.32 * AU / 1e3, abs=1.0)
    assert abs(np.linalg.norm(pre[:2] - jup[:2]) - d3) > 1e4  # km
    # the 3D patched conic keeps |v_inf| about Jupiter's 3D velocity
    v_in, v_out = (np.linalg.norm(v[3:] - jup[3:]) for v in (pre, post))
    assert v_out == pytest.approx(v_in, rel=1e-9)
    assert np.linalg.norm(post[3:] - pre[3:]) > 5.0  # km/s
    assert post[5] != 0.0  # Jupiter's v_z tilts the outgoing orbit
    # the summary's flyby (model/metrics.py, the fast solver) is the files' split, to seconds
    assert summary["dynamics"] == "3d" and summary["bplane_angle_deg"] == 0.0
    assert iso_to_jd_tdb(summary["flyby_date"]) == pytest.approx(jd, abs=5.0 / 86400.0)
    assert summary["jupiter_z_at_flyby_AU"] == pytest.approx(jup[2] * 1e3 / AU, abs=1e-6)


def test_3d_trajectory_plot_has_the_out_of_plane_panel_with_jupiter_at_the_flyby(jga_3d):
    summary, figures, run_dir, _ = jga_3d
    traj_fig, ctrl_fig = figures
    panels = [a for a in traj_fig.axes if a.get_label() != "<colorbar>"]
    side = panels[-1]  # after the ecliptic view, the near-Sun pass and the encounter
    assert len(panels) == 4 and side.get_xlabel().startswith("heliocentric distance r")
    csv = read_csv(run_dir / "trajectory.csv")
    segs = side.collections[0].get_segments()
    np.testing.assert_allclose(segs[0][0], [csv["r_AU"][0], csv["z_AU"][0]], rtol=1e-9)
    (jup,) = [ln for ln in side.lines if ln.get_label().startswith("Jupiter at the flyby")]
    z_j = summary["jupiter_z_at_flyby_AU"]
    assert jup.get_ydata()[0] == pytest.approx(z_j, abs=1e-6)
    assert jup.get_xdata()[0] == pytest.approx(5.0, abs=0.5)  # AU: Jupiter's 3D distance
    # the controller plot's angle panel has beta beside theta
    labels = [ln.get_label() for a in ctrl_fig.axes for ln in a.lines]
    assert any(lb.startswith("beta") for lb in labels)


def test_3d_summary_adds_the_space_fields_and_a_planar_summary_has_none(tmp_path):
    cfg, genome, cfg3, g3 = _genomes("direct")
    planar, spatial = summarize(cfg, genome), summarize(cfg3, g3)
    assert not (set(SPACE_KEYS) | {"dynamics", "dla_max_deg"}) & set(planar)
    assert set(spatial) == set(planar) | set(SPACE_KEYS) | {"dynamics", "dla_max_deg"}
    assert spatial["dynamics"] == "3d"
    # the embedded genome flies in the ecliptic: no inclination, no height, no declination
    for key in ("inclination_deg", "z_max_AU", "launch_dec_deg", "exit_latitude_deg"):
        assert spatial[key] == 0.0, key
    assert spatial["payload_kg"] == pytest.approx(planar["payload_kg"], rel=1e-6)
    assert spatial["exit_longitude_deg"] == pytest.approx(planar["exit_longitude_deg"], abs=1e-4)
    assert "3d: inclination 0.000 deg" in format_summary(spatial, "direct")
    assert "3d:" not in format_summary(planar, "direct")
    json.dumps(spatial, allow_nan=False)  # summary.json: no NaN (null where it does not apply)
