"""Config validation, genome layout and genome files (no ODE compile needed)."""

from __future__ import annotations

import json
import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sombrero_jax import ConfigError, GenomeError, Layout, load_config, load_genome
from sombrero_jax.app.files import save_genome
from sombrero_jax.app.schema import published_genome_path, resolve_genome_path
from sombrero_jax.model.controller import Controller, flatten_controller


@pytest.mark.parametrize(
    "override, field",
    [
        ("spacecraft.alpha_EPS=0", "spacecraft.alpha_EPS"),
        ("spacecraft.alpha_EPS=-5", "spacecraft.alpha_EPS"),
        ("spacecraft.isp=0", "spacecraft.isp"),
        ("spacecraft.eta=1.2", "spacecraft.eta"),
        ("spacecraft.eta=0", "spacecraft.eta"),
        ("spacecraft.mu_s=1.0", "spacecraft.mu_s"),
        ("spacecraft.mu_s=-0.1", "spacecraft.mu_s"),
        ("mission.r_SOM=0.15", "mission.r_SOM"),
        ("mission.r_SOM=5.2", "mission.r_SOM"),
        ("initial.mu_pp=0.75", "initial.mu_pp"),  # mu_s + mu_pp >= 1
        ("spacecraft.p_cap=-1", "spacecraft.p_cap"),
        ("initial.c3=-1", "initial.c3"),
    ],
)
def test_invalid_values_name_field_value_and_range(override, field):
    with pytest.raises(ConfigError) as exc:
        load_config("direct", [override])
    msg = str(exc.value)
    assert field in msg and "allowed" in msg
    assert override.split("=")[1].rstrip("0").rstrip(".") in msg or override.split("=")[1] in msg


def test_unknown_case():
    with pytest.raises(ConfigError, match="case"):
        load_config("venus")


def test_valid_overrides_compose():
    cfg = load_config(
        "jga",
        [
            "spacecraft.alpha_EPS=150",
            "mission.r_SOM=0.4",
            "spacecraft.p_cap=81540",
            "launcher.m0_max=12000",
            "mission.t_target_yr=30",
            "initial.c3=5",
        ],
    )
    assert cfg.mission.flyby is True and cfg.spacecraft.alpha_EPS == 150.0
    assert cfg.spacecraft.p_cap == 81540 and cfg.initial.c3 == 5.0


def test_missing_genome_path(cfg_direct):
    with pytest.raises(ConfigError, match="genome="):
        resolve_genome_path(cfg_direct, "does/not/exist.json")


def test_genome_length_mismatch(tmp_path):
    layout = Layout(hidden_width=10)
    with pytest.raises(GenomeError, match=r"145 genes.*needs 75"):
        load_genome(published_genome_path("direct"), layout)


def test_layout_length_and_nodes():
    lay = Layout()
    assert lay.length == 145
    assert lay.n_nodes == 22
    assert Layout(hidden_width=8, n_hidden_layers=2).length == 3 + (8 + 32) + 2 * (8 + 64) + (
        2 + 16
    )
    idx = lay.node_index
    # neuron j of the first layer: bias at 3 + j, weights at 3 + 20 + 4 j ... + 3
    assert list(idx[2][:5]) == [5, 23 + 8, 23 + 9, 23 + 10, 23 + 11]
    # every network gene belongs to exactly one node
    genes = idx[idx >= 0]
    assert sorted(genes.tolist()) == list(range(3, 145))


def test_controller_genome_roundtrip(published_genomes):
    g = published_genomes["direct"]
    lay = Layout()
    ctrl = Controller.from_genome(lay, jnp.asarray(g))
    assert ctrl.weights[0].shape == (20, 4) and ctrl.biases[1].shape == (2,)
    np.testing.assert_array_equal(np.asarray(flatten_controller(ctrl)), g[3:])
    # row j of W1 holds the incoming weights of hidden neuron j (row-major)
    assert float(ctrl.weights[0][0, 1]) == g[3 + 20 + 1]
    theta, u = ctrl(jnp.asarray([1.0, 0.0, -math.pi / 2, 1.0]))
    assert -math.pi <= float(theta) < 0.0 and 0.0 <= float(u) <= 1.0


def test_random_controller_init_bounds():
    c = Controller(Layout(), key=jax.random.PRNGKey(0))
    assert float(jnp.max(jnp.abs(c.weights[0]))) <= 0.5
    assert float(jnp.max(jnp.abs(c.weights[1]))) <= 1 / math.sqrt(20)


def test_save_genome_roundtrip(tmp_path, published_genomes):
    p = tmp_path / "g.json"
    save_genome(p, published_genomes["jga"], Layout(), case="jga", note="test")
    g, meta = load_genome(p, Layout())
    np.testing.assert_array_equal(g, published_genomes["jga"])
    assert meta["layout"]["hidden_width"] == 20 and json.loads(p.read_text())["case"] == "jga"


def test_genome_launch_genes_are_checked_against_mu_s(cfg_direct, published_genomes):
    from sombrero_jax.app.schema import validate_launch_genes

    g = published_genomes["direct"].copy()
    validate_launch_genes(cfg_direct, g)
    g[2] = 0.75  # mu_s + mu_pp >= 1
    with pytest.raises(
        ConfigError,
        match=r"gene 2 \(mu_pp; spacecraft.mu_s=0.3\)=0.75 is invalid: allowed \(0.0, 0.7",
    ):
        validate_launch_genes(cfg_direct, g)
    fixed = load_config("direct", ["initial.mu_pp=0.5"])
    validate_launch_genes(fixed, g)  # the config fixes mu_pp: the gene is not used


def test_r_min_band_follows_r_som():
    from sombrero_jax.app.adapters import band_of as r_min_band

    assert r_min_band(load_config("direct")) == (0.25, 0.70)
    assert r_min_band(load_config("direct", ["mission.r_SOM=0.25"])) == pytest.approx((0.2, 0.70))
    assert r_min_band(load_config("direct", ["mission.r_SOM=0.7"])) == pytest.approx((0.25, 0.9))
    assert r_min_band(
        load_config("direct", ["mission.r_min_lo_AU=0.1", "mission.r_min_hi_AU=0.9"])
    ) == (0.1, 0.9)
    with pytest.raises(ConfigError, match=r"mission\.r_min_lo_AU"):
        load_config("direct", ["mission.r_min_lo_AU=0.35"])


def test_r_min_tol_holds_the_window_around_r_som():
    from sombrero_jax.app.adapters import band_of as r_min_band

    assert r_min_band(
        load_config("direct", ["mission.r_SOM=0.5", "mission.r_min_tol_AU=0.02"])
    ) == pytest.approx((0.48, 0.52))
    with pytest.raises(ConfigError, match=r"mission\.r_min_tol_AU"):
        load_config("direct", ["mission.r_min_tol_AU=0.2"])


# --- the schema declares each field's allowed values once (app/schema.py, app/schema_modes.py) ---


def _numeric_fields():
    """(path, dataclasses.Field) of every int / float / list[float] field of the schema
    (bool excluded)."""
    import dataclasses
    import typing

    from sombrero_jax.app.schema import Config

    def walk(cls, prefix):
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            hint = hints[f.name]
            if dataclasses.is_dataclass(hint):
                yield from walk(hint, f"{prefix}{f.name}.")
                continue
            args = set(typing.get_args(hint)) - {type(None)}
            if hint in (int, float) or args & {int, float}:
                yield f"{prefix}{f.name}", f

    return list(walk(Config, ""))


def test_every_numeric_field_declares_its_range_or_is_explicitly_unbounded():
    from sombrero_jax.app.schema import CHECK, Choice, Unbounded

    fields = _numeric_fields()
    assert {"seed", "solver.lanes", "initial.mu_pp", "sensitivity.thresholds_kg"} <= set(
        dict(fields)
    )
    undeclared = [p for p, f in fields if CHECK not in f.metadata]
    assert not undeclared, (
        f"numeric fields without a declared range (bounded / integer / unbounded): {undeclared}"
    )
    assert not [p for p, f in fields if isinstance(f.metadata[CHECK], Choice)]
    assert [p for p, f in fields if isinstance(f.metadata[CHECK], Unbounded)] == ["seed"]


def _edges(d):
    """(values just outside, values just inside) the constant bounds of a declaration;
    None if it refers to fields."""
    from sombrero_jax.app.schema import Integer, Range

    s = d.spec
    if isinstance(s, Integer):
        outside = (
            [s.min - 1]
            + ([s.max + 1] if s.max is not None else [])
            + ([s.min + 1] if s.even else [])
        )
        return outside, [s.min] + ([s.max] if s.max is not None else [])
    if not isinstance(s, Range) or s.refs():
        return None
    lo, hi = float(s.lo), float(s.hi)
    eps_lo, eps_hi = 1e-9 * max(1.0, abs(lo)), 1e-9 * max(1.0, abs(hi))
    outside = [lo - eps_lo if s.lo_incl else lo]
    # just inside only at the lower edge: near hi,
    # the ranges of fields that refer to this one may bind
    inside = [lo if s.lo_incl else lo + eps_lo]
    if math.isfinite(hi):
        outside.append(hi + eps_hi if s.hi_incl else hi)
    return outside, inside


# the mode that reads a section only some modes read (schema.USED_BY); every other field: optimize,
# the default mode of cfg_direct (it reads the optimiser's sections)
MODE_READING = {
    "refine": "refine",
    "sensitivity": "sensitivity",
    "window": "window",
    "pareto": "pareto",
}


def _with(cfg, path, value):
    """A copy of cfg with path = value, under a mode that reads path."""
    import copy

    from omegaconf import OmegaConf

    out = copy.deepcopy(cfg)
    is_list = OmegaConf.is_list(OmegaConf.select(cfg, path))  # an `each` field: a one-element list
    OmegaConf.update(out, path, [value] if is_list else value, merge=False)
    if path != "mode" and path != "refine.top_k":  # optimize reads refine.top_k
        out.mode = MODE_READING.get(path.split(".")[0], out.mode)
    return out


def test_declared_constant_ranges_are_enforced_at_their_edges(cfg_direct):
    from sombrero_jax.app.schema import FIELDS, validate

    checked = 0
    for path, d in FIELDS.items():
        edges = _edges(d)
        if edges is None or d.value is not None:
            continue
        outside, inside = edges
        shown = f"{path}[0]" if d.each else path
        for v in outside:
            with pytest.raises(ConfigError) as exc:
                validate(_with(cfg_direct, path, v))
            assert str(exc.value).startswith(f"{shown}=") and " is invalid: allowed " in str(
                exc.value
            ), path
        for v in inside:
            try:
                validate(_with(cfg_direct, path, v))
            except (
                ConfigError
            ) as exc:  # a cross-field rule may reject the combination, the field's range not
                assert not str(exc).startswith(f"{shown}="), path
        checked += 1
    assert checked > 60


@pytest.mark.parametrize(
    "path, outside, inside",
    [
        ("mission.r_SOM", 0.15, 0.15 + 1e-9),  # > mission.r_sundive_AU
        ("mission.r_target_AU", 5.2, 5.2 + 1e-9),  # > mission.r_jupiter_AU
        ("initial.mu_pp", 0.7, 0.7 - 1e-9),  # < 1 - spacecraft.mu_s
        ("mission.r_min_tol_AU", 0.3 - 0.15, 0.3 - 0.15 - 1e-9),  # < r_SOM - r_sundive_AU
        ("mission.r_min_lo_AU", 0.3, 0.3 - 1e-9),  # the effective band: < r_SOM
        ("mission.r_min_hi_AU", 0.3, 0.3 + 1e-9),  # > r_SOM
        ("sensitivity.alpha_max", 50.0, 50.0 + 1e-9),  # > sensitivity.alpha_min
        ("sensitivity.mu_s_max", 0.15, 0.15 + 1e-9),  # > sensitivity.mu_s_min
        ("evolution.ranking", "best", "published"),
        ("refine.optimizer", "sgd", "adam"),
        ("sensitivity.reference", "table", "paper"),
        ("mode", "plot", "simulate"),
    ],
)
def test_declared_field_references_and_choices_are_enforced(cfg_direct, path, outside, inside):
    from sombrero_jax.app.schema import validate

    with pytest.raises(
        ConfigError, match=rf"^{path.replace('.', '[.]')}={outside!r} is invalid: allowed "
    ):
        validate(_with(cfg_direct, path, outside))
    validate(_with(cfg_direct, path, inside))


def test_launch_genes_use_the_initial_fields_ranges(cfg_direct, published_genomes):
    from sombrero_jax.app.schema import validate_launch_genes

    g = published_genomes["direct"].copy()
    g[0] = 400.0
    with pytest.raises(
        ConfigError, match=r"gene 0 \(C3, km\^2/s\^2\)=400.0 is invalid: allowed \[0.0, 400.0\)"
    ):
        validate_launch_genes(cfg_direct, g)
    g[0], g[1] = 0.0, -math.pi
    validate_launch_genes(cfg_direct, g)
    g[1] = 3.5
    with pytest.raises(ConfigError, match=r"gene 1 \(launch angle, rad\)=3.5"):
        validate_launch_genes(cfg_direct, g)


def test_schema_default_mode_is_the_config_yaml_default():
    from omegaconf import OmegaConf

    from sombrero_jax.app.schema import CONF_DIR, MODES, Config

    assert Config().mode == OmegaConf.load(CONF_DIR / "config.yaml").mode == "optimize"
    assert Config().mode in MODES and load_config("direct").mode == Config().mode


# --- a setting is checked where it is used: under the modes that read it (schema.USED_BY) --------

# settings only the optimiser reads (mode=optimize, mode=window), each invalid: the message that
# mode=optimize (the default mode) refuses it with
OPTIMISER_ONLY = [
    (
        ["evolution/strategy=islands", "evolution.population_size=100"],
        "evolution.population_size=100 is invalid: allowed a multiple of 2 * "
        "evolution.islands.n_islands = 8 (even islands)",
    ),
    (["evolution.population_size=3"], "evolution.population_size=3 is invalid: allowed an even"),
    (["init.copy_fraction=2"], "init.copy_fraction=2.0 is invalid: allowed [0.0, 1.0]"),
    (["sweep.scale_r_SOM=-1"], "sweep.scale_r_SOM=-1.0 is invalid: allowed (0.0, inf)"),
    (["checkpoint_every=0"], "checkpoint_every=0 is invalid: allowed an integer >= 1"),
]


@pytest.mark.parametrize("overrides, message", OPTIMISER_ONLY)
def test_simulating_ignores_an_invalid_optimiser_setting_that_optimizing_refuses(
    overrides, message
):
    for mode in ("simulate", "sensitivity", "refine"):
        cfg = load_config("direct", [f"mode={mode}", *overrides])
        assert cfg.mode == mode  # composed with the setting, which this mode never reads
    for ov in (overrides, ["mode=optimize", *overrides]):  # load_config's default mode: optimize
        with pytest.raises(ConfigError, match="^" + re.escape(message)):
            load_config("direct", ov)


def test_the_refinement_settings_are_checked_where_the_refinement_runs():
    bad = "refine.steps=0"
    for ov in (["mode=simulate"], ["mode=optimize"], ["mode=sensitivity"]):  # no refinement
        assert load_config("direct", [*ov, bad]).refine.steps == 0
    # mode=refine, and mode=optimize with its refinement stage or its memetic polish
    for ov in (["mode=refine"], ["refine.top_k=2"], ["evolution.memetic.every_evals=1000"]):
        with pytest.raises(ConfigError, match=r"^refine\.steps=0 is invalid: allowed an integer"):
            load_config("direct", [*ov, bad])
    with pytest.raises(ConfigError, match=r"^refine\.top_k=-1 is invalid"):  # optimize reads it
        load_config("direct", ["refine.top_k=-1"])
    assert load_config("direct", ["mode=refine", "refine.top_k=-1"]).mode == "refine"


@pytest.mark.parametrize(
    "override, mode, message",
    [
        ("sensitivity.n_alpha=1", "sensitivity", r"sensitivity\.n_alpha=1 is invalid"),
        ("window.step_days=0", "window", r"window\.step_days=0\.0 is invalid: allowed \(0\.0"),
    ],
)
def test_a_mode_section_is_checked_only_under_its_mode(override, mode, message):
    for other in ("simulate", "optimize", "refine"):
        assert load_config("direct", [f"mode={other}", override]).mode == other
    with pytest.raises(ConfigError, match="^" + message):
        load_config("direct", [f"mode={mode}", override])


@pytest.mark.parametrize(
    "override, message",
    [
        ("spacecraft.alpha_EPS=-1", "spacecraft.alpha_EPS=-1.0 is invalid: allowed (0.0, inf)"),
        ("solver.rtol=1", "solver.rtol=1.0 is invalid: allowed (0.0, 0.01)"),
        ("mission.r_SOM=0.1", "mission.r_SOM=0.1 is invalid: allowed (0.15, 5.2)"),
    ],
)
def test_a_setting_every_mode_reads_is_refused_in_every_mode(override, message):
    from sombrero_jax.app.schema import MODES

    for mode in MODES:
        with pytest.raises(ConfigError, match="^" + re.escape(message)):
            load_config("direct", [f"mode={mode}", override])


def test_the_mode_gated_entries_name_fields_or_sections_of_the_schema():
    import dataclasses

    from sombrero_jax.app.schema import FIELDS, USED_BY, Config

    top_level = {f.name for f in dataclasses.fields(Config)}  # sections and checkpoint_every
    assert set(USED_BY) <= set(FIELDS) | top_level
    assert {"evolution", "init", "refine", "sensitivity", "sweep", "window"} <= set(USED_BY)
