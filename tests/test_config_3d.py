"""mission.dynamics=planar|3d in the config and app layers: the 3D settings' ranges (refused by
load_config, before anything is compiled), the 3D layout and search boxes, the traced 3D
parameters, and planar genome files flown in 3D (no ODE evaluation needed)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from sombrero_jax import ConfigError, GenomeError, load_config, load_genome
from sombrero_jax.app.adapters import (
    BPLANE_FLOOR_RAD,
    DEC_FLOOR_RAD,
    layout_of,
    make_params,
    mission_boxes_of,
    mission_pad_of,
    spec_of,
    static_of,
    window_strategy_of,
)
from sombrero_jax.app.files import embedding_note, save_genome
from sombrero_jax.app.schema import SPACE_ONLY, published_genome_path
from sombrero_jax.app.sweep import nearest
from sombrero_jax.model.genome import (
    INPUT_SETS,
    INPUT_SETS_3D,
    Layout,
    Layout3D,
    layout_3d_of,
    split_layers,
)
from sombrero_jax.solve.batch import evaluate_batch

REAL = ["mission.sky=real", "initial.launch_date=2031-03-01"]
REAL_3D = ["mission.dynamics=3d", *REAL]
WINDOW_3D = [
    "mission.dynamics=3d",
    "mission.sky=real",
    "mission.launch_window=[2035-01-01,2035-03-01]",
]


# --- the 3D settings' ranges -------------------------------------------------------------------

# (case, overrides, field, value as the message shows it, allowed range as the message shows it)
BAD_VALUES = [
    ("direct", ["mission.dynamics=xyz"], "mission.dynamics", "'xyz'", "one of ('planar', '3d')"),
    ("direct", ["mission.dynamics=3d", "mission.launch_dec_max_deg=0"],
     "mission.launch_dec_max_deg", "0.0", "(0.0, 90.0]"),
    ("direct", ["mission.dynamics=3d", "mission.launch_dec_max_deg=90.5"],
     "mission.launch_dec_max_deg", "90.5", "(0.0, 90.0]"),
    ("direct", ["mission.dynamics=3d", "initial.launch_dec_deg=30.5"],
     "initial.launch_dec_deg", "30.5", "[-30.0, 30.0] (deg, within +-mission.launch_dec_max_deg)"),
    ("direct", ["mission.dynamics=3d", "initial.launch_dec_deg=-30.5"],
     "initial.launch_dec_deg", "-30.5", "[-30.0, 30.0]"),
    ("direct", ["mission.dynamics=3d", "mission.launch_dec_max_deg=10",
                "initial.launch_dec_deg=12"],
     "initial.launch_dec_deg", "12.0", "[-10.0, 10.0]"),
    ("direct", [*REAL_3D, "initial.dla_max_deg=0"], "initial.dla_max_deg", "0.0", "(0.0, 90.0]"),
    ("direct", [*REAL_3D, "initial.dla_max_deg=91"], "initial.dla_max_deg", "91.0", "(0.0, 90.0]"),
    ("jga", ["mission.dynamics=3d", "mission.flyby_bplane_min_deg=-181"],
     "mission.flyby_bplane_min_deg", "-181.0", "[-180.0, 180.0)"),
    ("jga", ["mission.dynamics=3d", "mission.flyby_bplane_min_deg=180"],
     "mission.flyby_bplane_min_deg", "180.0", "[-180.0, 180.0)"),
    ("jga", ["mission.dynamics=3d", "mission.flyby_bplane_max_deg=181"],
     "mission.flyby_bplane_max_deg", "181.0", "(-180.0, 180.0]"),
    ("jga", ["mission.dynamics=3d", "mission.flyby_bplane_min_deg=20",
             "mission.flyby_bplane_max_deg=20"],
     "mission.flyby_bplane_max_deg", "20.0", "(20.0, 180.0]"),
    ("jga", [*REAL_3D, "initial.flyby_bplane_deg=-181"],
     "initial.flyby_bplane_deg", "-181.0", "[-180.0, 180.0]"),
    ("jga", [*REAL_3D, "mission.flyby_bplane_min_deg=-90", "mission.flyby_bplane_max_deg=90",
             "initial.flyby_bplane_deg=100"],
     "initial.flyby_bplane_deg", "100.0",
     "[-90.0, 90.0] (deg, within mission.flyby_bplane_min_deg .. mission.flyby_bplane_max_deg)"),
    ("direct", ["mission.dynamics=3d", "mission.exit_latitude_deg=90.5"],
     "mission.exit_latitude_deg", "90.5", "[-90.0, 90.0]"),
    ("direct", ["mission.dynamics=3d", "mission.exit_latitude_deg=-91"],
     "mission.exit_latitude_deg", "-91.0", "[-90.0, 90.0]"),
]  # fmt: skip


@pytest.mark.parametrize("case, overrides, field, value, allowed", BAD_VALUES)
def test_a_bad_3d_setting_is_refused_naming_the_field_and_its_range_before_any_compile(
    case, overrides, field, value, allowed
):
    compiled = evaluate_batch._cache_size()
    for mode in ("optimize", "simulate", "window"):
        with pytest.raises(ConfigError) as exc:
            load_config(case, [f"mode={mode}", *overrides])
        msg = str(exc.value)
        assert msg.startswith(f"{field}={value} is invalid: allowed "), msg
        assert allowed in msg, msg
    assert evaluate_batch._cache_size() == compiled


# a value other than the default of every 3d-only setting (valid under 3d with the real sky)
SPACE_VALUES = {
    "mission.launch_dec_max_deg": "20",
    "mission.flyby_bplane_min_deg": "-90",
    "mission.flyby_bplane_max_deg": "90",
    "mission.exit_latitude_deg": "0",
    "initial.launch_dec_deg": "2.5",
    "initial.dla_max_deg": "28.5",
    "initial.flyby_bplane_deg": "180",
}


def test_every_3d_only_setting_is_listed_with_a_test_value():
    assert set(SPACE_VALUES) == set(SPACE_ONLY)


@pytest.mark.parametrize("path", SPACE_ONLY)
def test_a_3d_only_setting_is_refused_under_planar_naming_mission_dynamics_3d(path):
    setting = f"{path}={SPACE_VALUES[path]}"
    assert load_config("jga", [*REAL_3D, setting]).mission.dynamics == "3d"
    for planar in ([], ["mission.dynamics=planar"]):
        with pytest.raises(ConfigError) as exc:
            load_config("jga", [*REAL, *planar, setting])
        msg = str(exc.value)
        assert msg.startswith("mission.dynamics='planar' is invalid: allowed '3d'"), msg
        assert path in msg and "mission.dynamics=3d" in msg, msg


def test_a_3d_only_setting_at_its_default_is_accepted_under_planar():
    cfg = load_config(
        "jga", [*REAL, "mission.launch_dec_max_deg=30", "mission.exit_latitude_deg=5.2"]
    )
    assert cfg.mission.dynamics == "planar"


def test_the_flyby_side_is_refused_under_3d_naming_the_b_plane_angle():
    assert load_config("jga", [*REAL, "initial.flyby_side=-1"]).initial.flyby_side == -1
    with pytest.raises(ConfigError) as exc:
        load_config("jga", [*REAL_3D, "initial.flyby_side=-1"])
    msg = str(exc.value)
    assert msg.startswith(
        "initial.flyby_side=-1 is invalid: allowed null under mission.dynamics=3d"
    )
    assert "initial.flyby_bplane_deg" in msg and "180 for side -1" in msg


@pytest.mark.parametrize("setting", ["initial.dla_max_deg=28.5", "initial.flyby_bplane_deg=90"])
def test_the_dla_limit_and_a_fixed_b_plane_angle_need_the_real_sky(setting):
    with pytest.raises(ConfigError) as exc:
        load_config("jga", ["mission.dynamics=3d", setting])
    msg = str(exc.value)
    assert (
        msg.startswith("mission.sky='ideal' is invalid: allowed 'real'")
        and setting.split("=")[0] in msg
    )


def test_a_fixed_b_plane_angle_needs_a_flyby():
    message = r"^initial\.flyby_bplane_deg=90\.0 is invalid: allowed null without a flyby"
    with pytest.raises(ConfigError, match=message):
        load_config("direct", [*REAL_3D, "initial.flyby_bplane_deg=90"])


# --- the layout, the search boxes and the parameters -----------------------------------------


@pytest.mark.parametrize(
    "overrides, planar_length",
    [([], 145), (REAL, 148), (["controller.inputs=phasing", *REAL], 188)],
)
def test_3d_gives_the_3d_layout_of_the_planar_one_with_one_declination_gene(
    overrides, planar_length
):
    planar = layout_of(load_config("jga", ["mode=simulate", *overrides]))
    cfg = load_config("jga", ["mode=simulate", "mission.dynamics=3d", *overrides])
    layout = layout_of(cfg)
    assert type(planar) is Layout and planar.length == planar_length
    assert isinstance(layout, Layout3D) and layout == layout_3d_of(planar)
    # the out-of-plane inputs (20 weights each), a third output neuron (bias + 20 weights), and
    # the declination gene
    extra = INPUT_SETS_3D[planar.inputs] - INPUT_SETS[planar.inputs]
    assert extra >= 2 and layout.n_inputs == planar.n_inputs + extra
    assert layout.length == planar_length + extra * 20 + 21 + 1
    assert layout.dec_gene == layout.network_end == layout.mission_start - 1
    assert layout.n_mission == planar.n_mission
    assert static_of(cfg).layout == layout and spec_of(cfg).layout == layout
    assert spec_of(cfg).length == layout.length


def test_under_sky_ideal_the_3d_genome_ends_with_the_declination_box():
    cfg = load_config("direct", ["mission.dynamics=3d"])
    (dec,) = mission_boxes_of(cfg)
    top, start = math.radians(30.0), math.radians(5.0)
    assert dec == (-top, top, -start, start, DEC_FLOOR_RAD)
    assert math.radians(1.0) == DEC_FLOOR_RAD
    lo, hi = spec_of(cfg).init_bounds
    assert lo[-1] == pytest.approx(-start) and hi[-1] == pytest.approx(start)
    narrow = mission_boxes_of(
        load_config("direct", ["mission.dynamics=3d", "mission.launch_dec_max_deg=3"])
    )
    assert narrow[0][:4] == pytest.approx((-math.radians(3.0), math.radians(3.0)) * 2)
    fixed = mission_boxes_of(
        load_config("direct", ["mission.dynamics=3d", "initial.launch_dec_deg=-2"])
    )
    assert fixed[0][:4] == (math.radians(-2.0),) * 4
    assert mission_boxes_of(load_config("direct")) == ()


def test_under_sky_real_the_3d_boxes_are_declination_day_periapsis_and_b_plane_angle():
    cfg = load_config("jga", WINDOW_3D)
    dec, day, rp, bplane = mission_boxes_of(cfg)
    planar_day, planar_rp, side = mission_boxes_of(load_config("jga", WINDOW_3D[1:]))
    assert dec[:2] == (-math.radians(30.0), math.radians(30.0))
    assert (day, rp) == (planar_day, planar_rp) and day[1] == 59.0  # 2035-01-01 .. 03-01
    assert side == (-1.0, 1.0, -1.0, 1.0, 0.5)
    assert (
        bplane == (-math.pi, math.pi, -math.pi, math.pi, BPLANE_FLOOR_RAD)
        and BPLANE_FLOOR_RAD == 0.3
    )
    narrow = load_config(
        "jga", [*REAL_3D, "mission.flyby_bplane_min_deg=-45", "mission.flyby_bplane_max_deg=90"]
    )
    assert mission_boxes_of(narrow)[3][:4] == pytest.approx(
        (-math.pi / 4, math.pi / 2, -math.pi / 4, math.pi / 2)
    )
    fixed = load_config("jga", [*REAL_3D, "initial.flyby_bplane_deg=180", "initial.flyby_rp_RJ=3"])
    boxes = mission_boxes_of(fixed)
    assert boxes[3][:4] == (math.pi,) * 4 and boxes[2][:4] == (3.0,) * 4


def test_the_window_pins_the_launch_day_gene_after_the_declination_under_3d():
    cfg = load_config("jga", ["mode=window", *WINDOW_3D])
    spec = spec_of(cfg)
    islands = window_strategy_of(cfg, spec)
    assert islands.day_gene == spec.layout.mission_start == spec.layout.network_end + 1
    planar = load_config("jga", ["mode=window", *WINDOW_3D[1:]])
    assert window_strategy_of(planar, spec_of(planar)).day_gene == layout_of(planar).network_end


def test_planar_params_have_no_space_and_3d_params_are_in_radians():
    assert make_params(load_config("jga", REAL)).space is None
    assert make_params(load_config("direct")).space is None
    sp = make_params(load_config("jga", [*REAL_3D, "initial.dla_max_deg=28.5"])).space
    assert float(sp.dec_fixed) == 0.0 and float(sp.bplane_fixed) == 0.0
    assert float(sp.dec_max_rad) == pytest.approx(math.radians(30.0))
    assert (float(sp.bplane_lo_rad), float(sp.bplane_hi_rad)) == pytest.approx((-math.pi, math.pi))
    assert float(sp.dla_max_rad) == pytest.approx(math.radians(28.5))
    assert float(sp.exit_lat_rad) == pytest.approx(math.radians(5.2))
    sp = make_params(
        load_config("jga", [*REAL_3D, "initial.launch_dec_deg=-4", "initial.flyby_bplane_deg=90"])
    ).space
    assert float(sp.dec_fixed) == 1.0 and float(sp.dec_value) == pytest.approx(math.radians(-4.0))
    assert float(sp.bplane_fixed) == 1.0 and float(sp.bplane_value) == pytest.approx(math.pi / 2)
    assert math.isnan(float(sp.dla_max_rad))


def test_the_pad_of_a_sky_ideal_genome_under_3d_carries_the_b_plane_angle():
    assert mission_pad_of(load_config("jga")) is None
    assert mission_pad_of(load_config("jga", REAL)) == (0.0, 1.34, 1.0)
    assert mission_pad_of(load_config("jga", REAL_3D)) == (0.0, 1.34, 0.0)
    fixed = load_config("jga", [*REAL_3D, "initial.flyby_bplane_deg=180", "initial.flyby_rp_RJ=2"])
    assert mission_pad_of(fixed) == (0.0, 2.0, math.pi)
    assert mission_pad_of(fixed, fixed=False) == (0.0, 1.34, 0.0)


# --- genome files ---------------------------------------------------------------------------


def _assert_flies_the_planar_controller(planar: Layout, g: np.ndarray, g3: np.ndarray):
    """Every planar network gene in its 3D place; zero weights from the out-of-plane inputs,
    a zero beta neuron, launch declination 0."""
    spatial = layout_3d_of(planar)
    np.testing.assert_array_equal(g3[:3], g[:3])
    layers = list(zip(split_layers(planar, g), split_layers(spatial, g3)))
    for k, ((b, w), (b3, w3)) in enumerate(layers):
        n_out, n_in = w.shape
        np.testing.assert_array_equal(b3[:n_out], b)
        np.testing.assert_array_equal(w3[:n_out, :n_in], w)
        assert not np.any(w3[:n_out, n_in:]), "weights from the out-of-plane inputs"
        if k == len(layers) - 1:
            assert b3[n_out] == 0.0 and not np.any(w3[n_out]), "the beta neuron"
    assert g3[spatial.dec_gene] == 0.0


def test_a_planar_genome_file_loads_into_a_3d_layout_flying_its_controller():
    path = published_genome_path("direct")
    planar_g, _ = load_genome(path)
    layout = layout_of(load_config("direct", ["mission.dynamics=3d"]))
    g3, meta = load_genome(path, layout)
    assert g3.shape == (layout.length,) == (207,)
    _assert_flies_the_planar_controller(Layout(), planar_g, g3)
    assert embedding_note(path, meta) == (
        "genome_direct.json is a planar genome: flown in 3D with zero out-of-plane steering, "
        "launch declination 0"
    )
    assert embedding_note(path, load_genome(path, Layout())[1]) is None  # planar into planar


def test_a_sky_ideal_planar_genome_under_3d_real_sky_gets_the_declination_and_the_pad():
    cfg = load_config("jga", [*REAL_3D, "initial.flyby_bplane_deg=180"])
    layout, pad = layout_of(cfg), mission_pad_of(cfg)
    path = published_genome_path("jga")
    planar_g, _ = load_genome(path)
    g3, meta = load_genome(path, layout, pad_mission=pad)
    assert g3.shape == (layout.length,) == (210,)
    _assert_flies_the_planar_controller(Layout(), planar_g, g3[: -layout.n_mission])
    np.testing.assert_array_equal(g3[-3:], [0.0, 1.34, math.pi])
    assert embedding_note(path, meta).startswith("genome_jga.json is a planar genome: flown in 3D")


def test_a_planar_sky_real_genome_turns_its_side_into_the_b_plane_angle(tmp_path):
    planar_cfg = load_config("jga", REAL)
    planar = layout_of(planar_cfg)
    g = load_genome(published_genome_path("jga"), planar, pad_mission=(12.0, 3.5, -1.0))[0]
    save_genome(tmp_path / "real.json", g, planar, case="jga", note="planar, sky=real")
    g3, meta = load_genome(tmp_path / "real.json", layout_of(load_config("jga", REAL_3D)))
    np.testing.assert_array_equal(g3[-3:], [12.0, 3.5, math.pi])  # side -1: theta_B = 180 deg
    _assert_flies_the_planar_controller(planar, g, g3)
    assert "B-plane angle 0/180 deg" in embedding_note(tmp_path / "real.json", meta)


def test_a_3d_genome_file_round_trips_and_records_its_dynamics(tmp_path):
    layout = layout_of(load_config("jga", REAL_3D))
    g = np.random.default_rng(3).normal(size=layout.length)
    g[layout.dec_gene] = 0.07
    save_genome(tmp_path / "g3.json", g, layout, case="jga", note="3d")
    back, meta = load_genome(tmp_path / "g3.json", layout)
    np.testing.assert_array_equal(back, g)
    assert meta["dynamics"] == "3d" and meta["layout"]["n_outputs"] == 3
    assert meta["fixed_initial_conditions"]["launch_dec_rad"] == 0.07
    assert embedding_note(tmp_path / "g3.json", meta) is None
    save_genome(
        tmp_path / "g2.json", g[:148], layout_of(load_config("jga", REAL)), case="jga", note=""
    )
    assert load_genome(tmp_path / "g2.json")[1]["dynamics"] == "planar"


def test_a_3d_genome_file_is_refused_by_a_planar_config_naming_mission_dynamics(tmp_path):
    layout = layout_of(load_config("direct", ["mission.dynamics=3d"]))
    save_genome(tmp_path / "g3.json", np.zeros(layout.length), layout, case="direct", note="3d")
    planar = layout_of(load_config("direct"))
    with pytest.raises(GenomeError) as exc:
        load_genome(tmp_path / "g3.json", planar)
    msg = str(exc.value)
    assert "is a mission.dynamics=3d genome (207 genes)" in msg
    assert re.search(
        r"the config has mission\.dynamics=planar \(145 genes\): set mission\.dynamics=3d", msg
    )


def test_a_sweep_under_3d_may_start_from_the_planar_origin_genome():
    cfg = load_config("direct", ["mission.dynamics=3d", "sweep.warm_start=sweep"])
    assert nearest(cfg, []).path == published_genome_path("direct")


# --- the experiments -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, case, window, dates",
    [
        ("window_jga_nose_3d", "jga", ["2035-01-01", "2040-12-31"], 220),
        ("window_direct_nose_3d", "direct", ["2030-01-01", "2032-12-31"], 110),
    ],
)
def test_the_3d_nose_maps_compose_one_3d_map_and_their_planar_twin(name, case, window, dates):
    from sombrero_jax.app.adapters import window_dates_of

    cfg = load_config(None, [f"+experiment={name}"])
    assert (cfg.mode, cfg.case, cfg.mission.dynamics, cfg.mission.sky) == (
        "window",
        case,
        "3d",
        "real",
    )
    assert list(cfg.mission.launch_window) == window and cfg.initial.c3 is None
    assert (cfg.mission.exit_longitude_deg, cfg.mission.exit_cone_deg) == (255.8, 20.0)
    assert len(window_dates_of(cfg).days) == dates and isinstance(layout_of(cfg), Layout3D)
    twin = load_config(None, [f"+experiment={name}", "mission.dynamics=planar"])
    assert type(layout_of(twin)) is Layout and len(window_dates_of(twin).days) == dates


# --- the modes' hot starts (no evaluation) -------------------------------------------------------


def test_the_window_starts_a_3d_map_from_the_planar_cold_genome(tmp_path, capsys):
    from sombrero_jax.app.modes import window

    cfg = load_config("jga", ["mode=window", *WINDOW_3D])
    eff = window.effective_config(cfg, tmp_path)
    layout = layout_of(cfg)
    g, meta = load_genome(eff.init.genome, layout)
    assert meta["dynamics"] == "3d" and g.shape == (layout.length,)
    cold = load_genome(published_genome_path("jga").with_name("cold_jga.json"))[0]
    _assert_flies_the_planar_controller(Layout(), cold, g[: -layout.n_mission])
    np.testing.assert_array_equal(g[-3:], [0.0, 1.34, 0.0])  # r_p at its minimum, theta_B = 0
    out = capsys.readouterr().out
    assert "cold_jga.json is a planar genome: flown in 3D with zero out-of-plane steering" in out
    assert "B-plane angle 0 deg appended" in meta["note"]


def test_pareto_seeds_under_3d_are_the_planar_genomes_flown_in_3d(capsys):
    from sombrero_jax.app.modes import pareto

    cfg = load_config("direct", ["mode=pareto", "mission.dynamics=3d"])
    genomes, files = pareto.load_seeds(cfg)
    assert genomes.shape == (1, layout_of(cfg).length) and files[0].endswith("free_direct.json")
    _assert_flies_the_planar_controller(Layout(), load_genome(files[0])[0], genomes[0])
    assert "free_direct.json is a planar genome: flown in 3D" in capsys.readouterr().out
