"""The trajectory files of mode=simulate (app/export.py): the OEM and SPK read back with the
`oem` package and SPICE against the model, the launch from Earth's DE421 state, the flyby
split, the two-body coast to 200 AU, and sky=ideal's history without a calendar.

The published genomes fly under mission.sky=real from 2039-12-27T14:24 TDB, where the JGA genome
meets Jupiter (tests/test_sky.py); direct and JGA share one compiled thrust-phase solver.
"""

from __future__ import annotations

import csv
import os

import numpy as np
import pytest
from astropy.time import Time

from sombrero_jax import load_config
from sombrero_jax.app import export as E
from sombrero_jax.app.adapters import layout_of
from sombrero_jax.app.files import load_genome, read_csv
from sombrero_jax.app.schema import published_genome_path
from sombrero_jax.model.constants import AU, G0, GM_SUN, TU, YEAR
from sombrero_jax.model.ephemeris import iso_to_jd_tdb
from sombrero_jax.model.reference import CONVERGED

spiceypy = pytest.importorskip("spiceypy")
oem = pytest.importorskip("oem")

LAUNCH = "2039-12-27T14:24:00"
# mode=simulate of the published JGA genome at LAUNCH (summary.json, the fast solver path)
JGA_FLYBY = "2044-01-15T12:19:04"
JGA_T_200AU_YR = 24.941269242763106
KM_TOL = 1.0  # the brief's budget: the files within 1 km of the model, at and between nodes


def _real(case, *extra):
    cfg = load_config(case, ["mission.sky=real", f"initial.launch_date={LAUNCH}", *extra])
    genome, _ = load_genome(published_genome_path(case), layout_of(cfg), pad_mission=(0, 1.34, 1))
    return cfg, genome


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """{case: (run dir, export()'s result)} of both published genomes under the real sky."""
    out = {}
    for case in ("direct", "jga"):
        cfg, genome = _real(case)
        d = tmp_path_factory.mktemp(case)
        out[case] = d, E.export(cfg, genome, d)
    return out


@pytest.fixture(scope="module")
def de421():
    """SPICE with DE421 (skyfield-data's de421.bsp) loaded: Earth (399) and the EMB (3)."""
    sd = pytest.importorskip("skyfield_data", reason="no de421.bsp to compare with")
    bsp = os.path.join(os.path.dirname(sd.__file__), "data", "de421.bsp")
    if not os.path.exists(bsp):
        pytest.skip(f"skyfield-data ships no de421.bsp at {bsp}")
    spiceypy.furnsh(bsp)
    yield
    spiceypy.unload(bsp)


def _spk_states(spk, et):
    spiceypy.furnsh(str(spk))
    try:
        return np.array(spiceypy.spkezr(str(E.NAIF_ID), list(et), E.FRAME, "NONE", "10")[0])
    finally:
        spiceypy.unload(str(spk))


def _model_km(res, segment, et):
    """The model's states (km, km/s) at ET in a segment."""
    plan = res["plan"]
    return E.km_states(E.states_at(plan, segment, (np.asarray(et) - plan.et0) / TU))


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_spk_read_back_with_spice_matches_the_model_at_and_between_nodes(exported, case):
    _, res = exported[case]
    segs = res["segments"]
    assert len(segs) == (2 if case == "jga" else 1)  # the flyby splits the JGA's files
    worst = 0.0
    for i, (et, x) in enumerate(segs):
        # the flyby epoch is the later segment's (post-flyby) in SPICE: asked for from segment 2
        nodes = et[:-1] if i + 1 < len(segs) else et
        mid = 0.5 * (et[1:] + et[:-1])
        for at in (nodes, mid):
            d = np.linalg.norm(
                _spk_states(res["spk"], at)[:, :3] - _model_km(res, i, at)[:, :3], axis=1
            )
            worst = max(worst, d.max())
        # node spacing: at most COAST_MAX_DAYS (THRUST_MAX_DAYS in the thrust phase)
        assert np.diff(et).max() <= E.COAST_MAX_DAYS * 86400.0 * (1 + 1e-9)
        assert np.all(x[:, 2] == 0.0) and np.all(x[:, 5] == 0.0)  # the planar model
    assert worst < KM_TOL
    assert worst == pytest.approx(res["residual_km"], rel=1e-6)  # what simulate prints
    cover = spiceypy.spkcov(str(res["spk"]), E.NAIF_ID)
    assert spiceypy.wnfetd(cover, 0) == pytest.approx((segs[0][0][0], segs[-1][0][-1]), abs=1e-6)


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_oem_read_back_with_the_oem_package_matches_the_model(exported, case):
    run_dir, res = exported[case]
    msg = oem.OrbitEphemerisMessage.open(run_dir / E.OEM_FILE)
    assert len(msg.segments) == len(res["segments"])
    j2000 = Time(2451545.0, format="jd", scale="tdb")
    for i, seg in enumerate(msg.segments):
        meta = seg.metadata
        assert (meta["CENTER_NAME"], meta["REF_FRAME"], meta["TIME_SYSTEM"]) == (
            "SUN",
            "ECLIPJ2000",
            "TDB",
        )
        states = list(seg.states)
        epochs = Time([s.epoch for s in states])
        et = (epochs - j2000).sec
        np.testing.assert_allclose(et, res["segments"][i][0], rtol=0, atol=1e-6)  # to the us
        pos = np.array([s.position for s in states])
        assert np.linalg.norm(pos - _model_km(res, i, et)[:, :3], axis=1).max() < 1e-3
        # the package's own Hermite interpolation between nodes, every 25th interval
        mids = epochs[:-1][::25] + (epochs[1:][::25] - epochs[:-1][::25]) / 2
        got = np.array([seg(m).position for m in mids])
        want = _model_km(res, i, (mids - j2000).sec)[:, :3]
        assert np.linalg.norm(got - want, axis=1).max() < KM_TOL


def test_craft_launches_from_the_earth_moon_barycentre_of_de421(exported, de421):
    """The model launches from the EMB's DE421 state projected on the ecliptic (C3 = 0 here:
    Earth's velocity), so Earth's centre is |EMB - Earth| (< 4,950 km) and the EMB's height above
    the ecliptic of J2000 away."""
    _, res = exported["direct"]
    et0 = res["segments"][0][0][0]
    assert et0 == pytest.approx((iso_to_jd_tdb(LAUNCH) - 2451545.0) * 86400.0, abs=1e-6)
    craft = _spk_states(res["spk"], [et0])[0]
    emb = np.array(spiceypy.spkezr("3", et0, "ECLIPJ2000", "NONE", "10")[0])
    earth = np.array(spiceypy.spkezr("399", et0, "ECLIPJ2000", "NONE", "10")[0])
    assert np.linalg.norm(craft[:2] - emb[:2]) < 1e-3  # km
    assert np.linalg.norm(craft[3:5] - emb[3:5]) < 1e-9  # km/s
    assert craft[2] == 0.0 and 0.0 < abs(emb[2]) < 2e4  # the ecliptic has moved since J2000
    offset = np.linalg.norm(craft[:3] - earth[:3])
    assert offset == pytest.approx(np.linalg.norm(earth[:3] - np.r_[emb[:2], 0.0]), abs=1e-3)
    assert np.linalg.norm(earth[:3] - emb[:3]) < 4.95e3 and offset < 4.95e3 + abs(emb[2])


def test_jga_files_split_at_the_soi_entry_with_the_flyby_velocity_change(exported, de421):
    _, res = exported["jga"]
    (et1, x1), (et2, x2) = res["segments"]
    assert et1[-1] == et2[0] and E.iso(et2[0]) == JGA_FLYBY
    pre, post = x1[-1], x2[0]
    assert np.array_equal(pre[:3], post[:3])  # the position does not jump
    assert np.linalg.norm(post[3:] - pre[3:]) > 5.0  # km/s: the flyby's delta-v
    jup = np.array(spiceypy.spkezr("5", et2[0], "ECLIPJ2000", "NONE", "10")[0])
    # on Jupiter's SOI (0.32 AU of the model), with |v_inf| kept by the patched conic
    assert np.linalg.norm(pre[:2] - jup[:2]) == pytest.approx(0.32 * AU / 1e3, abs=1.0)
    v_in, v_out = (np.linalg.norm(v[3:5] - jup[3:5]) for v in (pre, post))
    assert v_out == pytest.approx(v_in, rel=1e-9)
    assert _spk_states(res["spk"], [et2[0]])[0][3:] == pytest.approx(post[3:], abs=1e-9)


@pytest.mark.parametrize("case", ["direct", "jga"])
def test_coast_is_two_body_motion_out_to_200_au(exported, case):
    _, res = exported[case]
    plan = res["plan"]
    et, x = res["segments"][-1]
    coast = et >= plan.et0 + max(plan.t_end_thrust, plan.t_flyby or 0.0) * TU
    r = np.linalg.norm(x[coast, :3], axis=1) * 1e3  # m
    v = np.linalg.norm(x[coast, 3:], axis=1) * 1e3
    energy = 0.5 * v**2 - GM_SUN / r
    h = np.cross(x[coast, :3], x[coast, 3:])[:, 2]
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    np.testing.assert_allclose(h, h[0], rtol=1e-9)
    assert plan.reaches_target and r[-1] == pytest.approx(200.0 * AU, abs=1e3)
    if case == "jga":  # the model's own t_200AU (summary.json: the fast path, to ~1 s)
        assert (et[-1] - plan.et0) / YEAR == pytest.approx(JGA_T_200AU_YR, abs=1e-6)


def _history(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: [r[k] for r in rows] for k in rows[0]}


def test_a_thruster_cut_off_gets_a_node_and_the_files_stay_within_a_km(tmp_path):
    """mu_pp = 0.25 leaves 0.15 m0 of propellant above the 0.1 m0 floor (cutoffs.m_min_frac):
    the thrust stops within weeks, a jump of the acceleration the interpolation must not
    straddle; the orbit stays bound, so the files end at mission.t_target_yr."""
    cfg, genome = _real("direct", "initial.mu_pp=0.25")
    res = E.export(cfg, genome, tmp_path)
    h = _history(tmp_path / E.HISTORY_CSV)
    on = np.array(h["throttle"], dtype=float) > 0.0
    k = int(np.argmin(on))  # the first history point with the thruster off
    assert on[:k].all() and not on[k:].any() and 0 < k < len(on) - 1
    et_h = np.array(h["et_tdb_s"], dtype=float)
    et = res["segments"][0][0]
    assert np.any((et > et_h[k - 1]) & (et < et_h[k]))  # a node at the cut-off
    assert res["residual_km"] < KM_TOL
    plan = res["plan"]
    assert not plan.reaches_target
    assert (et[-1] - plan.et0) / YEAR == pytest.approx(cfg.mission.t_target_yr, abs=1e-9)


def test_history_has_the_calendar_under_the_real_sky(exported):
    run_dir, _ = exported["jga"]
    text = (run_dir / E.HISTORY_CSV).read_text().splitlines()
    assert text[0].split(",")[:3] == ["date_tdb", "jd_tdb", "et_tdb_s"]
    assert text[1].startswith(LAUNCH + ",")
    assert text[-1].split(",")[0] == JGA_FLYBY  # the thrust phase ends at the SOI entry


def test_sky_ideal_writes_the_history_but_no_oem_or_spk(tmp_path, capsys):
    cfg = load_config("jga")
    genome = load_genome(published_genome_path("jga"))[0]
    res = E.export(cfg, genome, tmp_path)
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [E.IDEAL_LINE] and "no calendar" in out[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == [E.HISTORY_CSV]
    assert set(res) == {"history"}
    h = read_csv(tmp_path / E.HISTORY_CSV)
    assert "date_tdb" not in h and "jd_tdb" not in h
    m, ref = h["mass_kg"], CONVERGED["jga"]
    assert np.all(np.diff(m) <= 0.0)
    assert m[0] == pytest.approx(ref["launch_mass_kg"], abs=0.5)
    assert m[-1] == pytest.approx(ref["launch_mass_kg"] - ref["propellant_kg"], abs=0.5)
    # the propellant is the thrust's mass flow F / (g0 Isp) integrated over the history
    flow = h["thrust_N"] / (G0 * cfg.spacecraft.isp)
    burnt = np.sum(0.5 * (flow[1:] + flow[:-1]) * np.diff(h["t_s"]))
    assert burnt == pytest.approx(m[0] - m[-1], rel=1e-3)
    # the available power is the model's P(r) = P0 (1 AU / r)^kappa (no cap in this setting)
    p0 = ref["P0_kW"] * 1e3
    np.testing.assert_allclose(h["power_W"], p0 * h["r_AU"] ** -cfg.spacecraft.kappa, rtol=2e-5)
    assert np.all((h["throttle"] >= 0.0) & (h["throttle"] <= 1.0))
    assert h["t_yr"][-1] * YEAR == pytest.approx(h["t_s"][-1])
