"""mode=window: the launch-date map (sky=real). One tiny JGA map (4 dates x 8 genomes, 6
generations) is shared; the search operators are checked on their own with a synthetic fitness."""

from __future__ import annotations

import csv
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import interrupted_at_call

from sombrero_jax import load_config, load_genome
from sombrero_jax.app.adapters import (
    layout_of,
    make_params,
    spec_of,
    static_of,
    window_dates_of,
    window_strategy_of,
)
from sombrero_jax.app.modes import optimize, window
from sombrero_jax.app.schema import ConfigError
from sombrero_jax.model.ephemeris import jd_tdb_to_iso
from sombrero_jax.model.fitness import FEASIBLE_J
from sombrero_jax.search.ga import Hyper
from sombrero_jax.search.window import DateIslands, neighbour_migrants
from sombrero_jax.solve.batch import evaluate_batch

# 2031-02-25 opens a JGA window (the sky=ideal cold-start network is feasible there and 10 d
# later after a few generations), the other two dates do not
MAP = [
    "mode=window",
    "mission.sky=real",
    "mission.launch_window=[2031-02-05,2031-03-07]",
    "initial.c3=0",
    "window.step_days=10",
    "window.population=8",
    "window.generations=6",
    "window.migrate_every=2",
    "window.ideal_payload_kg=3521.9",
    "checkpoint_every=1",
    "seed=0",
]
NOSE = ["mission.exit_longitude_deg=255.8", "mission.exit_cone_deg=20"]  # the nose, 20 deg cone
DATES = ("2031-02-05", "2031-02-15", "2031-02-25", "2031-03-07")


def _rows(run_dir) -> list[dict]:
    with open(run_dir / "window.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _num(cell: str) -> float:
    return float(cell) if cell else math.nan


@pytest.fixture(scope="module")
def map_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("window_a")
    cfg = load_config("jga", MAP)
    return cfg, run_dir, window.main(cfg, run_dir)


def test_csv_has_the_columns_and_one_row_per_date_in_order(map_run):
    _, run_dir, summary = map_run
    with open(run_dir / "window.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert tuple(header) == window.WINDOW_COLUMNS
    rows = _rows(run_dir)
    assert [r["launch_date"] for r in rows] == [f"{d}T00:00:00" for d in DATES]
    assert summary["n_dates"] == len(DATES) and summary["generations"] == 6
    for r in rows:  # the direct-case fields exist for a JGA flyby only, and only there
        flew_by = r["flyby_date"] != ""
        assert flew_by == (r["r_p_RJ"] != "") == (r["v_inf_jupiter_ms"] != "")
        if r["feasible"] == "1":
            assert flew_by and _num(r["t_200AU_yr"]) <= 25.0
            assert r["launch_date"] < r["flyby_date"]
    best = max((r for r in rows if r["feasible"] == "1"), key=lambda r: _num(r["payload_kg"]))
    assert summary["best_launch_date"] == best["launch_date"]
    assert summary["best_to_ideal"] == pytest.approx(_num(best["payload_kg"]) / 3521.9, rel=1e-9)
    for png in ("window.png", "window_exit.png", "history.png"):
        assert (run_dir / png).stat().st_size > 10_000


def test_each_row_is_its_genome_flown_from_its_date(map_run):
    """The saved genome of a date, re-evaluated with that date as a fixed initial.launch_date,
    gives the row's payload: the map's launch-day gene was the date."""
    cfg, run_dir, _ = map_run
    rows = _rows(run_dir)
    layout = layout_of(cfg)
    days = window_dates_of(cfg).days
    genomes = []
    for date, day in zip(DATES, days):
        g, meta = load_genome(run_dir / window.GENOMES_DIR / f"{date}.json", layout)
        assert g[layout.network_end] == day and meta["launch_date"].startswith(date)
        genomes.append(g)
    for date, g, row in zip(DATES, genomes, rows):
        fixed = load_config("jga", [o for o in MAP if not o.startswith("mode=")] + [
            "mode=simulate",
            "mission.launch_window=null",
            f"initial.launch_date={date}",
        ])  # fmt: skip
        m = evaluate_batch(static_of(fixed), make_params(fixed), jnp.asarray(g)[None])
        assert jd_tdb_to_iso(float(m.launch_jd[0])) == row["launch_date"]
        assert float(m.payload_kg[0]) == pytest.approx(_num(row["payload_kg"]), rel=1e-8)
        assert (float(m.fitness[0]) >= FEASIBLE_J) == (row["feasible"] == "1")


def _toy(K=5, n=6, migrate_every=3, neighbours=True):
    cfg = load_config(
        "jga",
        [
            "mode=window",
            "mission.sky=real",
            "mission.launch_window=[2031-01-01,2031-05-01]",
            f"window.step_days={120 / (K - 1)}",
            f"window.population={n}",
            f"window.migrate_every={migrate_every}",
            f"window.warm_from_neighbours={neighbours}",
        ],
    )
    spec = spec_of(cfg)
    return spec, window_strategy_of(cfg, spec)


def _fake_fitness(genomes):
    """A smooth synthetic fitness (no integration): the operators' bookkeeping only."""
    return 4.0 + jnp.tanh(jnp.sum(genomes[:, 3:40], axis=1))


HYPER = Hyper(jnp.float64(0.3), jnp.float64(0.2), jnp.asarray(True), jnp.float64(0.0))


def test_pinned_dates_never_move():
    spec, s = _toy()
    day = spec.layout.network_end
    days = np.asarray(s.days)
    state = s.init(jax.random.PRNGKey(0))
    state = s.tell(state, s.initial(state), _fake_fitness(s.initial(state)))
    for _ in range(7):  # across two migrations
        off, state = s.ask(state, spec, HYPER)
        np.testing.assert_array_equal(np.asarray(off)[:, day], np.repeat(days, s.island_size // 2))
        state = s.tell(state, off, _fake_fitness(off))
        pop = np.asarray(state.islands.population)
        np.testing.assert_array_equal(pop[:, :, day], np.broadcast_to(days[:, None], pop.shape[:2]))
        np.testing.assert_array_equal(np.asarray(state.islands.best_genome)[:, day], days)
    assert len(np.unique(pop[:, :, day])) == len(days)


def test_neighbour_migration_moves_genomes_only_between_adjacent_dates():
    spec, s = _toy(migrate_every=3)
    _, never = _toy(neighbours=False)  # same dates, no migration
    assert never.migrate_every == 0
    day = spec.layout.network_end
    state = s.init(jax.random.PRNGKey(1))
    state = s.tell(state, s.initial(state), _fake_fitness(s.initial(state)))
    for _ in range(2):
        off, state = s.ask(state, spec, HYPER)
        state = s.tell(state, off, _fake_fitness(off))
    K, m = s.n_islands, s.island_size // 2
    off, _ = s.ask(state, spec, HYPER)  # generation 3: a migration
    plain, _ = never.ask(state, spec, HYPER)
    off, plain = (np.asarray(x).reshape(K, m, -1) for x in (off, plain))
    best = np.asarray(state.islands.best_genome)
    for k in range(K):
        changed = [j for j in range(m) if not np.array_equal(off[k, j], plain[k, j])]
        sources = ([k - 1] if k > 0 else []) + ([k + 1] if k < K - 1 else [])
        assert len(changed) == len(sources), (k, changed)
        for j, src in zip((m - 1, m - 2) if k > 0 else (m - 2,), sources):
            want = best[src].copy()
            want[day] = s.days[k]
            np.testing.assert_array_equal(off[k, j], want)
    pure = neighbour_migrants(jnp.asarray(plain), jnp.asarray(best), jnp.asarray(s.days), day)
    np.testing.assert_array_equal(np.asarray(pure), off)


def test_same_seed_gives_the_same_map(map_run, tmp_path):
    cfg, run_dir, _ = map_run
    window.main(cfg, tmp_path)
    assert (tmp_path / "window.csv").read_bytes() == (run_dir / "window.csv").read_bytes()
    for date in DATES:
        a = json.loads((tmp_path / window.GENOMES_DIR / f"{date}.json").read_text())["genome"]
        b = json.loads((run_dir / window.GENOMES_DIR / f"{date}.json").read_text())["genome"]
        assert a == b


def test_interrupted_then_resumed_map_is_bitwise_the_uninterrupted_one(map_run, tmp_path):
    _, run_dir, _ = map_run
    # two calls for the initial population, then one per generation: Ctrl-C in generation 3
    out = window.main(load_config("jga", MAP), tmp_path, evaluate=interrupted_at_call(2 + 3))
    assert out["interrupted"] and out["generations"] == 2
    out = window.main(load_config("jga", MAP + [f"resume={tmp_path}"]), tmp_path / "unused")
    assert not out["interrupted"] and out["generations"] == 6
    assert (tmp_path / "window.csv").read_bytes() == (run_dir / "window.csv").read_bytes()
    for date in DATES:
        a = json.loads((tmp_path / window.GENOMES_DIR / f"{date}.json").read_text())["genome"]
        b = json.loads((run_dir / window.GENOMES_DIR / f"{date}.json").read_text())["genome"]
        assert a == b


def test_exit_cone_applies_to_the_map(map_run):
    """Under mission.exit_longitude_deg = 255.8 (the nose) with a 20 deg cone the map's feasible
    genomes, which leave far from the nose, stop being feasible: the window config carries the
    constraint into the fitness."""
    cfg, run_dir, _ = map_run
    rows = _rows(run_dir)
    ok = [i for i, r in enumerate(rows) if r["feasible"] == "1"]
    assert ok and all(_num(rows[i]["angle_to_nose_deg"]) > 20.0 for i in ok)
    nose = load_config(
        "jga", MAP + ["mission.exit_longitude_deg=255.8", "mission.exit_cone_deg=20"]
    )
    layout = layout_of(cfg)
    g = np.stack(
        [load_genome(run_dir / window.GENOMES_DIR / f"{DATES[i]}.json", layout)[0] for i in ok]
    )
    free = evaluate_batch(static_of(cfg), make_params(cfg), jnp.asarray(g))
    cone = evaluate_batch(static_of(nose), make_params(nose), jnp.asarray(g))
    assert np.all(np.asarray(free.fitness) >= FEASIBLE_J)
    assert np.all(np.asarray(cone.fitness) < FEASIBLE_J)
    assert not np.any(np.asarray(cone.in_exit_cone))


def test_ideal_reference_is_the_sky_ideal_model():
    """window.ideal_genome=published at C3 = 0 is the published JGA hot start under sky=ideal
    (3110.1 kg, MODEL.md's converged reference)."""
    cfg = load_config(
        "jga", MAP + ["window.ideal_payload_kg=null", "window.ideal_genome=published"]
    )
    ref = window.ideal_reference(cfg)
    assert ref.feasible and ref.payload_kg == pytest.approx(3110.1, abs=0.1)
    assert "genome_jga.json under sky=ideal" in ref.source


def test_openings_and_their_best_dates():
    jds = 2460000.5 + 10.0 * np.arange(8)
    feasible = np.array([0, 1, 1, 0, 0, 1, 0, 1], dtype=bool)
    pay = np.array([0, 10, 30, 0, 0, 20, 0, 5], dtype=float)
    m = window.Metrics(*([np.zeros(8)] * len(window.Metrics._fields)))._replace(payload_kg=pay)
    ops = window.openings_of(window.WindowMap(jds, np.zeros((8, 3)), m, feasible), 10.0)
    assert [o.width_days for o in ops] == [20.0, 10.0, 10.0]
    assert [o.best_jd for o in ops] == [jds[2], jds[5], jds[7]]
    assert [o.best_payload_kg for o in ops] == [30.0, 20.0, 5.0]


WINDOW = "mission.launch_window"


@pytest.mark.parametrize(
    ("overrides", "field", "allowed"),
    [
        (["window.step_days=0"], "window.step_days", r"\(0.0, inf\)"),
        (["window.step_days=-5"], "window.step_days", r"\(0.0, inf\)"),
        (
            ["mission.launch_window=[2034-01-01,2030-01-01]"],
            "mission.launch_window",
            "end >= start",
        ),
        (["mission.launch_window=[2030-01-01,2048-01-01]"], "mission.launch_window", "2043-01-10"),
        (["mission.launch_window=[2015-01-01,2031-01-01]"], "mission.launch_window", "2019-12-31"),
        (["mission.sky=ideal", "mission.launch_window=null"], "mission.sky", "real under mode"),
        (["initial.launch_date=2031-02-25"], "initial.launch_date", "null under mode=window"),
        (["mission.launch_window=null"], "mission.launch_window", r"\[start, end\]"),
        (["window.population=5"], "window.population", "even"),
        (["evolution.memetic.every_evals=1000"], "evolution.memetic.every_evals", "0 under"),
    ],
)
def test_bad_window_input_fails_naming_the_field_before_any_compile(overrides, field, allowed):
    base = [o for o in MAP if o != "mission.launch_window=[2031-02-05,2031-03-07]"]
    base.append("mission.launch_window=[2031-02-05,2031-03-07]")
    with pytest.raises(ConfigError, match=rf"^{field}=.*{allowed}"):
        load_config("jga", base + overrides)


def test_date_islands_need_one_day_per_island():
    spec, s = _toy()
    with pytest.raises(ValueError, match="one day per island"):
        DateIslands(spec, n_islands=3, island_size=6, days=(0.0, 1.0), day_gene=s.day_gene)


def test_peaks_are_the_best_dates_of_their_synodic_neighbourhood():
    """Two humps 400 d apart (the Earth-Jupiter synodic period on a 10 d grid), one infeasible
    date inside the first: one peak per hump, its 90 % width stops at the infeasible date."""
    jds = 2460000.5 + 10.0 * np.arange(60)
    t = np.arange(60)
    pay = 3000.0 + 500.0 * np.cos(2.0 * np.pi * (t - 10) / 40.0)
    feasible = np.ones(60, dtype=bool)
    feasible[13] = False
    m = window.Metrics(*([np.zeros(60)] * len(window.Metrics._fields)))._replace(payload_kg=pay)
    peaks = window.peaks_of(window.WindowMap(jds, np.zeros((60, 3)), m, feasible), 10.0)
    assert [p.jd for p in peaks] == [jds[10], jds[50]]
    assert np.diff([p.jd for p in peaks]).tolist() == [400.0]
    assert peaks[0].last_date == jd_tdb_to_iso(jds[12])
    assert all(p.payload_kg == 3500.0 for p in peaks)


def test_a_window_run_is_not_resumed_as_an_optimisation(map_run):
    _, run_dir, _ = map_run
    with pytest.raises(ConfigError, match="mode=window run: resume it with mode=window"):
        optimize.main(load_config("jga", [f"resume={run_dir}"]), run_dir / "unused")
