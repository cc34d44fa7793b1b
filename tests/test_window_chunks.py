"""mode=window split over processes: window.chunks / window.chunk / window.chunk_halo, and the
collector's merge of the chunks into one map (app/collect_window.py).

One tiny JGA map of 8 dates (8 genomes x 6 generations per date, migration every 3 generations:
2 migrations) is made in one process and in 2 chunks, without and with a halo of 2 dates."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys

import pytest
from conftest import interrupted_at_call
from omegaconf import OmegaConf

from sombrero_jax import load_config
from sombrero_jax.app.collect import CollectError, collect
from sombrero_jax.app.modes import window
from sombrero_jax.app.schema import ConfigError

MAP = [
    "mode=window",
    "mission.sky=real",
    "mission.launch_window=[2031-01-06,2031-03-17]",
    "initial.c3=0",
    "window.step_days=10",
    "window.population=8",
    "window.generations=6",
    "window.migrate_every=3",
    "window.ideal_payload_kg=3521.9",
    "checkpoint_every=100",
    "evolution.progress=false",
    "seed=0",
]
N_DATES = 8
MIGRATIONS = 6 // 3  # generations // migrate_every


def _read(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ----------------------------------------------------------------------------- the fields


@pytest.mark.parametrize(
    ("overrides", "field", "allowed"),
    [
        (["window.chunks=0"], "window.chunks", r"\[1.0, 8.0\]"),
        (["window.chunks=9"], "window.chunks", r"\[1.0, 8.0\] \(at most one chunk per date\)"),
        (["window.chunk=1"], "window.chunk", r"\[0, 0\] \(window.chunks=1\)"),
        (["window.chunks=4", "window.chunk=4"], "window.chunk", r"\[0, 3\] \(window.chunks=4\)"),
        (["window.chunks=4", "window.chunk=-1"], "window.chunk", ">= 0"),
        (["window.chunks=4", "window.chunk_halo=-2"], "window.chunk_halo", ">= 0"),
    ],
)
def test_bad_chunk_fails_naming_the_field_and_range_before_any_compile(overrides, field, allowed):
    with pytest.raises(ConfigError, match=rf"^{field}=.*{allowed}"):
        load_config("jga", MAP + overrides)


def test_more_chunks_than_dates_is_an_error_naming_the_number_of_dates():
    """A coarser step leaves fewer dates: 2031-01-06 .. 2031-03-17 every 30 d is 3 dates."""
    load_config("jga", MAP + ["window.step_days=30", "window.chunks=3", "window.chunk=2"])
    with pytest.raises(ConfigError, match=r"^window.chunks=4 is invalid: allowed \[1.0, 3.0\]"):
        load_config("jga", MAP + ["window.step_days=30", "window.chunks=4"])


@pytest.mark.parametrize("n_dates", [1, 2, 7, 8, 475])
def test_chunks_partition_the_dates_exactly(n_dates):
    """Every date in exactly one chunk, in order, the chunks' sizes within one of each other."""
    for chunks in sorted({1, 2, 3, 7, 8, n_dates} & set(range(1, n_dates + 1))):
        bounds = [window.chunk_bounds(n_dates, chunks, i) for i in range(chunks)]
        dates = [d for lo, hi in bounds for d in range(lo, hi)]
        assert dates == list(range(n_dates))
        sizes = [hi - lo for lo, hi in bounds]
        assert min(sizes) >= 1 and max(sizes) - min(sizes) <= 1


def test_chunk_of_a_config_adds_the_halo_inside_the_window():
    got = [
        window.chunk_of(load_config("jga", MAP + ["window.chunks=3", f"window.chunk={i}", h]))
        for i in range(3)
        for h in ("window.chunk_halo=0", "window.chunk_halo=2")
    ]
    # 8 dates in 3: [0, 2), [2, 5), [5, 8); a halo of 2 dates on each side, clipped to the map
    assert [(c.lo, c.hi, c.run_lo, c.run_hi) for c in got] == [
        (0, 2, 0, 2),
        (0, 2, 0, 4),
        (2, 5, 2, 5),
        (2, 5, 0, 7),
        (5, 8, 5, 8),
        (5, 8, 3, 8),
    ]
    one = window.chunk_of(load_config("jga", MAP + ["window.chunk_halo=3"]))
    assert (one.count, one.lo, one.hi, one.run_lo, one.run_hi) == (1, 0, 8, 0, 8)  # no halo


# ----------------------------------------------------------------------------- a real map


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    """The map in one process: its run dir and window.csv rows."""
    run_dir = tmp_path_factory.mktemp("window_single")
    window.main(load_config("jga", MAP), run_dir)
    return run_dir, _read(run_dir / "window.csv")


def _chunked(root, halo: int):
    """The map as a 2-chunk multirun (job dirs 0, 1 with the config hydra saves), collected."""
    for i in range(2):
        cfg = load_config(
            "jga", MAP + ["window.chunks=2", f"window.chunk={i}", f"window.chunk_halo={halo}"]
        )
        job = root / str(i)
        (job / ".hydra").mkdir(parents=True)
        OmegaConf.save(cfg, job / ".hydra" / "config.yaml")
        window.main(cfg, job)
    rows, files = collect(root)
    return rows, files


@pytest.fixture(scope="module")
def chunked(tmp_path_factory):
    """{halo: (multirun root, sweep rows, files)} for halo 0 and halo = the run's migrations."""
    out = {}
    for halo in (0, MIGRATIONS):
        root = tmp_path_factory.mktemp(f"window_chunks_h{halo}")
        out[halo] = (root, *_chunked(root, halo))
    return out


def test_each_chunk_maps_its_share_of_the_dates(chunked):
    root, rows, _ = chunked[0]
    assert [r["status"] for r in rows] == ["window", "window"]
    assert [r["n_dates"] for r in rows] == [4, 4]
    first = [_read(root / str(i) / "window.csv") for i in range(2)]
    assert [r["launch_date"][:10] for r in first[0]] == [
        "2031-01-06",
        "2031-01-16",
        "2031-01-26",
        "2031-02-05",
    ]
    assert first[1][0]["launch_date"][:10] == "2031-02-15"
    s = json.loads((root / "1" / window.SUMMARY).read_text())
    assert (s["chunks"], s["chunk"], s["dates_searched"]) == (2, 1, 4)
    h = json.loads((chunked[MIGRATIONS][0] / "1" / window.SUMMARY).read_text())
    assert h["dates_searched"] == 4 + MIGRATIONS and h["n_dates"] == 4  # the halo is not written


def test_merged_map_has_the_single_process_dates_columns_and_files(single, chunked):
    run_dir, want = single
    root, _, files = chunked[0]
    got = _read(root / "window.csv")
    with open(run_dir / "window.csv", newline="") as a, open(root / "window.csv", newline="") as b:
        assert next(csv.reader(a)) == next(csv.reader(b)) == list(window.WINDOW_COLUMNS)
    assert [r["launch_date"] for r in got] == [r["launch_date"] for r in want]
    assert len(got) == N_DATES
    names = {f.name for f in files}
    assert {"window.csv", window.SUMMARY, "window.png", "window_exit.png"} <= names
    assert (root / "window.png").stat().st_size > 10_000
    genomes = sorted(p.name for p in (root / window.GENOMES_DIR).iterdir())
    assert genomes == sorted(p.name for p in (run_dir / window.GENOMES_DIR).iterdir())
    s = json.loads((root / window.SUMMARY).read_text())
    parts = [json.loads((root / str(i) / window.SUMMARY).read_text()) for i in range(2)]
    assert s["n_dates"] == N_DATES and s["chunks"] == 2 and len(s["merged_from"]) == 2
    assert s["evaluations"] == sum(p["evaluations"] for p in parts)
    assert s["n_feasible"] == sum(p["n_feasible"] for p in parts)
    best = max(
        (r for r in got if r["feasible"] == "1"), key=lambda r: float(r["payload_kg"]), default=None
    )
    assert s["best_launch_date"] == (None if best is None else best["launch_date"])


def test_dates_far_from_a_chunk_edge_are_the_single_process_rows(single, chunked):
    """Migration moves a genome one date per migration, so a date more than the run's
    migrations away from a chunk's inner edge never meets the edge: its row is bitwise the
    one-process map's (every date draws from its own stream in every chunk). The first date of
    the first chunk is such a date in any map of fewer migrations than its chunk's dates."""
    _, want = single
    root, _, _ = chunked[0]
    got = _read(root / "window.csv")
    edges = (N_DATES // 2 - 1, N_DATES // 2)  # the last date of chunk 0, the first of chunk 1
    far = [k for k in range(N_DATES) if min(abs(k - e) for e in edges) >= MIGRATIONS]
    assert far == [0, 1, 6, 7]
    for k in far:
        assert got[k] == want[k], k


def test_a_halo_of_the_runs_migrations_gives_the_single_process_map_bitwise(single, chunked):
    run_dir, _ = single
    root, _, _ = chunked[MIGRATIONS]
    assert (root / "window.csv").read_bytes() == (run_dir / "window.csv").read_bytes()
    for f in (run_dir / window.GENOMES_DIR).iterdir():
        a = json.loads(f.read_text())["genome"]
        b = json.loads((root / window.GENOMES_DIR / f.name).read_text())["genome"]
        assert a == b, f.name


def test_a_missing_chunk_is_reported_and_not_merged(chunked, tmp_path):
    src, _, _ = chunked[0]
    shutil.copytree(src / "0", tmp_path / "0")
    with pytest.raises(CollectError, match=r"chunks \[1\] of 2 are missing"):
        collect(tmp_path, plots=False)
    assert not (tmp_path / "window.csv").exists()
    # run again into a folder under the multirun dir, the chunk is found there
    shutil.copytree(src / "1", tmp_path / "rerun" / "0")
    collect(tmp_path, plots=False)
    assert (tmp_path / "window.csv").read_bytes() == (src / "window.csv").read_bytes()


def test_an_interrupted_chunk_resumes_to_the_uninterrupted_chunk(chunked, tmp_path):
    root, _, _ = chunked[0]
    cfg = load_config("jga", MAP + ["window.chunks=2", "window.chunk=1"])
    # two calls for the initial population, then one per generation: Ctrl-C in generation 3
    out = window.main(cfg, tmp_path, evaluate=interrupted_at_call(2 + 3))
    assert out["interrupted"] and out["generations"] == 2
    resumed = load_config("jga", MAP + ["window.chunks=2", "window.chunk=1", f"resume={tmp_path}"])
    out = window.main(resumed, tmp_path / "unused")
    assert not out["interrupted"] and (out["chunk"], out["n_dates"]) == (1, 4)
    assert (tmp_path / "window.csv").read_bytes() == (root / "1" / "window.csv").read_bytes()


@pytest.mark.slow
def test_cli_multirun_of_chunks_collects_to_the_single_process_map(single, tmp_path):
    """``-m ... window.chunks=2 'window.chunk=range(2)' window.chunk_halo=2`` and ``python -m
    sombrero_jax.collect``: the one-process map's window.csv."""
    run_dir, _ = single
    sweep = tmp_path / "mr"
    cmd = [sys.executable, "-m", "sombrero_jax.run", "-m", "+case=jga", *MAP]
    cmd += ["window.chunks=2", "window.chunk=range(2)", f"window.chunk_halo={MIGRATIONS}"]
    p = subprocess.run(
        [*cmd, f"hydra.sweep.dir={sweep}"], cwd=tmp_path, capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr[-3000:]
    p = subprocess.run(
        [sys.executable, "-m", "sombrero_jax.collect", str(sweep)], capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr[-3000:]
    assert "window map of 2 chunks" in p.stdout
    assert (sweep / "window.csv").read_bytes() == (run_dir / "window.csv").read_bytes()
