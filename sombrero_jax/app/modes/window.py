"""window mode: payload vs launch date over mission.launch_window (sky=real), every date
re-optimised.

The D dates (the window's start + k * window.step_days) are the islands of one island GA
(search/window.py DateIslands): window.population genomes per date, the launch-day gene pinned
to the date, the D * population / 2 offspring of a generation evaluated in one batched call (one
compile serves every date: the date is a gene, a traced number), the best genome of each
neighbouring date migrating every window.migrate_every generations. The generations, checkpoints
and resume are optimize mode's (app/modes/optimize.py) on the effective config of
:func:`effective_config`, so ``resume=RUN_DIR`` continues an interrupted map bitwise.

Writes into the run directory: window.csv (one row per date, WINDOW_COLUMNS), window_genomes/
(each date's best genome: ``mode=simulate mission.sky=real initial.launch_date=DATE
genome=window_genomes/DATE.json`` re-runs it), window_summary.json, window.png (payload vs
launch date, the sky=ideal payload dashed), window_exit.png (polar: exit longitude per date),
history.csv / history.png, checkpoint.npz and optimize_config.yaml (the effective config).

A map split over processes (window.chunks = N > 1, window.chunk = i, docs/cluster.md): the run
maps the i-th contiguous share of the dates (:func:`chunk_bounds`) and writes the same files for
them, plus window_map.npz (the map's arrays); ``python -m sombrero_jax.collect MULTIRUN_DIR``
merges the chunks of a multirun into one map with :func:`write_map` (app/collect_window.py).
Date k of the map draws from the same PRNG stream in every chunk (Islands.first_island), so a
chunk's dates differ from the one-process map only where migration from a neighbouring date
crosses the chunk's edge: each chunk's first and last dates start from the start genome alone
and have no neighbour beyond the edge. ``window.chunk_halo = H`` also maps the H dates beyond
each edge (and does not write them); with H >= generations // migrate_every (the migrations of
the run) a chunk's rows are bitwise those of the one-process map.
"""

from __future__ import annotations

import dataclasses
import io
import math
import time
from datetime import datetime
from pathlib import Path
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from omegaconf import DictConfig, open_dict

from ...model.constants import NOSE_LON_DEG
from ...model.ephemeris import JD_J2000, jd_tdb_to_iso
from ...model.fitness import FEASIBLE_J
from ...model.genome import Layout
from ...model.metrics import Metrics
from ...search.window import DateIslands
from ...solve.batch import evaluate_batch
from ..adapters import (
    dynamics_of,
    layout_of,
    make_params,
    mission_pad_of,
    static_of,
    window_dates_of,
    window_strategy_of,
)
from ..files import (
    atomic_write,
    describe_pad,
    embedding_note,
    file_dynamics,
    load_genome,
    read_csv,
    save_genome,
    write_json,
    write_table,
)
from ..paths import CONF_DIR
from ..plots import plot_history, plot_window, plot_window_exit
from ..schema import ConfigError, published_genome_path, resolve_genome_path
from . import optimize

WINDOW_COLUMNS = (
    "launch_date",
    "feasible",
    "payload_kg",
    "t_200AU_yr",
    "flyby_date",
    "r_p_RJ",
    "v_inf_jupiter_ms",
    "exit_longitude_deg",
    "angle_to_nose_deg",
)
# mission.dynamics=3d appends the out-of-plane numbers (model/metrics.py) to window.csv
WINDOW_COLUMNS_3D = (
    "exit_latitude_deg",
    "exit_offset_deg",
    "launch_dec_deg",
    "launch_dla_deg",
    "inclination_deg",
    "bplane_angle_deg",
    "jupiter_z_at_flyby_AU",
    "aim_miss_RJ",
)
START_GENOME = "window_start_genome.json"
GENOMES_DIR = "window_genomes"
SUMMARY = "window_summary.json"
MAP_ARRAYS = "window_map.npz"  # a chunk's map (jds, genomes, metrics), for the merge
JD_YEAR_DAYS = 365.25  # a Julian year, for the decimal years of the polar plot
# a peak of the map is the best feasible date within +-PEAK_SEPARATION_DAYS (half the 398.9 d
# Earth-Jupiter synodic period, so one peak per synodic period at most; the measured spacing of
# the peaks is not forced by it, only bounded below); its width is the run of feasible dates
# around it with at least PEAK_FRACTION of its payload
PEAK_SEPARATION_DAYS = 200.0
PEAK_FRACTION = 0.9


class IdealReference(NamedTuple):
    """The sky=ideal payload the map is compared with, and where it comes from."""

    payload_kg: float
    feasible: bool
    source: str


class Opening(NamedTuple):
    """A run of consecutive feasible dates of the map."""

    first_date: str  # ISO TDB
    last_date: str
    width_days: float  # last - first + step (the grid's resolution)
    best_date: str
    best_payload_kg: float
    best_jd: float


class Peak(NamedTuple):
    """A local maximum of the map's payload (PEAK_SEPARATION_DAYS) and its width."""

    date: str  # ISO TDB
    jd: float
    payload_kg: float
    first_date: str  # the run of feasible dates around it with >= PEAK_FRACTION of its payload
    last_date: str
    width_days: float  # last - first + step


class WindowMap(NamedTuple):
    """Every date's best genome re-evaluated at the converged tolerance."""

    jds: np.ndarray  # (D,) JD TDB of the dates
    genomes: np.ndarray  # (D, L)
    metrics: Metrics  # (D,) leaves at solver.rtol / atol
    feasible: np.ndarray  # (D,) J >= FEASIBLE_J at solver.rtol


class Chunk(NamedTuple):
    """The dates one mode=window run maps, as indices into the window's dates."""

    index: int  # window.chunk
    count: int  # window.chunks
    lo: int  # its own dates are [lo, hi): searched and written
    hi: int
    run_lo: int  # the dates searched: its own and window.chunk_halo on each side
    run_hi: int

    @property
    def n_run(self) -> int:
        return self.run_hi - self.run_lo


def chunk_bounds(n_dates: int, chunks: int, chunk: int) -> tuple[int, int]:
    """[lo, hi) of chunk ``chunk`` of ``chunks``: contiguous shares of the n_dates dates that
    differ in size by one at most and together hold every date once."""
    return chunk * n_dates // chunks, (chunk + 1) * n_dates // chunks


def chunk_of(cfg: DictConfig) -> Chunk:
    """The dates of window.chunk of window.chunks (every date where the fields are absent: the
    saved config of an older run), with window.chunk_halo dates on each side inside the
    window."""
    n_dates = len(window_dates_of(cfg).days)
    wi = cfg.window
    count, index = int(getattr(wi, "chunks", 1)), int(getattr(wi, "chunk", 0))
    halo = int(getattr(wi, "chunk_halo", 0)) if count > 1 else 0
    lo, hi = chunk_bounds(n_dates, count, index)
    if hi <= lo:
        raise ConfigError(
            f"window.chunks={count} is invalid: allowed [1, {n_dates}] (at most one chunk per date)"
        )
    return Chunk(index, count, lo, hi, max(lo - halo, 0), min(hi + halo, n_dates))


def strategy_of(cfg: DictConfig, spec) -> DateIslands:
    """The map's launch-date islands (adapters.window_strategy_of), only the chunk's dates (and
    its halo) where window.chunks > 1."""
    whole = window_strategy_of(cfg, spec)
    c = chunk_of(cfg)
    if c.count == 1:
        return whole
    # date k of the chunk is date run_lo + k of the map and draws that date's stream, so the same
    # seed gives a date the same search in every chunk
    return dataclasses.replace(
        whole, n_islands=c.n_run, days=whole.days[c.run_lo : c.run_hi], first_island=c.run_lo
    )


def _genome_file(cfg: DictConfig, value: str) -> Path:
    """The file of window.start_genome / ideal_genome: "cold", "published" or a path."""
    if value == "cold":
        return CONF_DIR / "genomes" / f"cold_{cfg.case}.json"
    if value == "published":
        return published_genome_path(cfg.case)
    return resolve_genome_path(cfg, value)


def effective_config(cfg: DictConfig, run_dir: Path) -> DictConfig:
    """The config optimize's driver runs: evolution.* from window.* (the islands strategy, one
    island of window.population per date searched (the chunk's, :func:`chunk_of`),
    window.generations, no explicit evaluation budget) and
    init.genome = the start genome (init.genome, else window.start_genome) with its mission genes,
    written to the run dir."""
    eff = cfg.copy()
    n_dates = chunk_of(cfg).n_run
    wi = cfg.window
    with open_dict(eff):
        evo = eff.evolution
        evo.strategy = "islands"
        evo.population_size = n_dates * int(wi.population)
        evo.generations = int(wi.generations)
        evo.budget_evals = 0
        evo.islands.n_islands = n_dates
        evo.islands.migrate_every = int(wi.migrate_every) if bool(wi.warm_from_neighbours) else 0
        evo.islands.migrants = 1
        eff.sweep.warm_start = None
        eff.init.genome = None
    start = cfg.init.genome if cfg.init.genome is not None else wi.start_genome
    if cfg.resume is None and start is not None:
        path = _genome_file(cfg, str(start))
        layout = layout_of(cfg)
        # r_p at its minimum, the counter-clockwise turn; the launch day is pinned per date later
        pad = mission_pad_of(cfg, fixed=False)
        genome, meta = load_genome(path, layout, pad_mission=pad)
        note = embedding_note(path, meta)
        if note:
            print(note, flush=True)
        run_dir.mkdir(parents=True, exist_ok=True)
        save_genome(
            run_dir / START_GENOME,
            genome,
            layout,
            case=cfg.case,
            note=f"mode=window start genome: {path}"
            + (
                f" (a sky=ideal network; mission genes {describe_pad(layout, pad)} appended)"
                if meta.get("sky", "ideal") == "ideal"
                else ""
            )
            + (f"; {note}" if note else ""),
        )
        with open_dict(eff):
            eff.init.genome = str((run_dir / START_GENOME).resolve())
    return eff


def ideal_reference(cfg: DictConfig, evaluate=evaluate_batch) -> IdealReference:
    """window.ideal_payload_kg, or window.ideal_genome evaluated under sky=ideal with the map's
    spacecraft, launcher and initial.* at solver.rtol (no launch date, no exit constraint: the
    idealised sky has neither), by the planar dynamics unless the genome is a 3D one (in the
    idealised sky Earth and Jupiter move in the ecliptic: a planar genome flies the same
    trajectory in 3D)."""
    wi = cfg.window
    if wi.ideal_payload_kg is not None:
        return IdealReference(float(wi.ideal_payload_kg), True, "window.ideal_payload_kg (config)")
    ideal = cfg.copy()
    with open_dict(ideal):
        ideal.mission.sky = "ideal"
        ideal.controller.inputs = "published"  # the sky=ideal genomes' inputs (phasing: sky=real)
        ideal.mission.launch_window = None
        ideal.mission.exit_longitude_deg = None
        ideal.initial.launch_date = None
    path = _genome_file(cfg, str(wi.ideal_genome))
    if file_dynamics(load_genome(path)[1]) == "planar":
        with open_dict(ideal):
            ideal.mission.dynamics = "planar"
    genome, _ = load_genome(path, layout_of(ideal))
    m = evaluate(static_of(ideal), make_params(ideal), jnp.asarray(genome)[None])
    pay, J = float(np.asarray(m.payload_kg)[0]), float(np.asarray(m.fitness)[0])
    return IdealReference(
        pay,
        J >= FEASIBLE_J,
        f"{path.name} under sky=ideal (C3 {float(m.c3_km2_s2[0]):g} km^2/s^2), rtol "
        f"{float(cfg.solver.rtol):g}" + ("" if J >= FEASIBLE_J else f" (infeasible: J = {J:.4f})"),
    )


def evaluate_map(ctx: optimize.RunContext, rs: optimize.RunState) -> WindowMap:
    """Every date's best genome at the converged tolerance (solver.rtol / atol), one call (a
    chunk: its own dates, not the halo)."""
    genomes, _ = ctx.strategy.per_date_best(rs.search)
    c = chunk_of(ctx.cfg)
    genomes = np.asarray(genomes)[c.lo - c.run_lo : c.hi - c.run_lo]
    dates = window_dates_of(ctx.cfg)
    m = ctx.evaluate(ctx.static, make_params(ctx.cfg), jnp.asarray(genomes))
    m = Metrics(*(np.asarray(x) for x in m))
    return WindowMap(dates.jds[c.lo : c.hi], genomes, m, m.fitness >= FEASIBLE_J)


def save_map(path: Path, wm: WindowMap) -> None:
    """A map's arrays as .npz (atomically): jds, genomes, feasible and metrics.<field>."""
    buf = io.BytesIO()
    arrays = {f"metrics.{k}": np.asarray(v) for k, v in wm.metrics._asdict().items()}
    np.savez(buf, jds=wm.jds, genomes=wm.genomes, feasible=wm.feasible, **arrays)
    atomic_write(path, buf.getvalue())


def load_map(path: Path) -> WindowMap:
    """The map :func:`save_map` wrote."""
    with np.load(path) as z:
        try:
            m = Metrics(*(z[f"metrics.{k}"] for k in Metrics._fields))
        except KeyError as exc:
            raise ValueError(f"{path}: not a window map of this version ({exc})") from None
        return WindowMap(z["jds"], z["genomes"], m, z["feasible"])


def concat_maps(maps: list[WindowMap]) -> WindowMap:
    """Maps of consecutive chunks as one map, in their order."""
    return WindowMap(
        np.concatenate([w.jds for w in maps]),
        np.concatenate([w.genomes for w in maps]),
        Metrics(*(np.concatenate(x) for x in zip(*(w.metrics for w in maps)))),
        np.concatenate([w.feasible for w in maps]),
    )


def _iso(jd: float) -> str | None:
    return jd_tdb_to_iso(jd) if math.isfinite(jd) else None


def _year(jd: np.ndarray) -> np.ndarray:
    return 2000.0 + (np.asarray(jd) - JD_J2000) / JD_YEAR_DAYS


def columns_of(cfg: DictConfig) -> tuple[str, ...]:
    """window.csv's columns: WINDOW_COLUMNS, and under mission.dynamics=3d WINDOW_COLUMNS_3D."""
    return WINDOW_COLUMNS + (WINDOW_COLUMNS_3D if dynamics_of(cfg) == "3d" else ())


def rows_of(wm: WindowMap, extra: tuple[str, ...] = ()) -> list[tuple]:
    """window.csv's rows (WINDOW_COLUMNS, then the metrics named in ``extra``), in date
    order."""
    m = wm.metrics
    return [
        (
            jd_tdb_to_iso(float(m.launch_jd[i])),
            bool(wm.feasible[i]),
            float(m.payload_kg[i]),
            float(m.t_200AU_yr[i]),
            _iso(float(m.flyby_jd[i])),
            float(m.r_p_RJ[i]),
            float(m.v_inf_jupiter_ms[i]),
            float(m.exit_longitude_deg[i]),
            float(m.angle_to_nose_deg[i]),
            *(float(getattr(m, name)[i]) for name in extra),
        )
        for i in range(len(wm.jds))
    ]


def openings_of(wm: WindowMap, step_days: float) -> list[Opening]:
    """The runs of consecutive feasible dates, each with its best date."""
    out, i, n = [], 0, len(wm.jds)
    pay = wm.metrics.payload_kg
    while i < n:
        if not wm.feasible[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and wm.feasible[j + 1]:
            j += 1
        b = i + int(np.argmax(pay[i : j + 1]))
        out.append(
            Opening(
                jd_tdb_to_iso(wm.jds[i]),
                jd_tdb_to_iso(wm.jds[j]),
                float(wm.jds[j] - wm.jds[i] + step_days),
                jd_tdb_to_iso(wm.jds[b]),
                float(pay[b]),
                float(wm.jds[b]),
            )
        )
        i = j + 1
    return out


def peaks_of(wm: WindowMap, step_days: float) -> list[Peak]:
    """The map's peaks in date order: feasible dates that carry the most payload within
    +-PEAK_SEPARATION_DAYS, each with its PEAK_FRACTION width."""
    pay = np.where(wm.feasible, wm.metrics.payload_kg, -np.inf)
    out = []
    for i in np.flatnonzero(wm.feasible):
        near = np.abs(wm.jds - wm.jds[i]) <= PEAK_SEPARATION_DAYS
        if pay[i] < np.max(pay[near]):
            continue
        if np.any((pay[near] == pay[i]) & (np.flatnonzero(near) < i)):
            continue  # a tie: the earlier date is the peak
        lo = hi = i
        while lo > 0 and pay[lo - 1] >= PEAK_FRACTION * pay[i]:
            lo -= 1
        while hi + 1 < len(pay) and pay[hi + 1] >= PEAK_FRACTION * pay[i]:
            hi += 1
        out.append(
            Peak(
                jd_tdb_to_iso(wm.jds[i]),
                float(wm.jds[i]),
                float(pay[i]),
                jd_tdb_to_iso(wm.jds[lo]),
                jd_tdb_to_iso(wm.jds[hi]),
                float(wm.jds[hi] - wm.jds[lo] + step_days),
            )
        )
    return out


class RunFacts(NamedTuple):
    """What a map's search cost (window_summary.json)."""

    generations: int
    evaluations: int
    cost_s: float  # setup, compiles and generations, earlier processes included
    interrupted: bool


def write_outputs(
    ctx: optimize.RunContext, rs: optimize.RunState, wm: WindowMap, ideal: IdealReference, *,
    interrupted: bool,
) -> dict:  # fmt: skip
    """window.csv, window_genomes/, window_summary.json, window.png, window_exit.png (and a
    chunk's window_map.npz); returns the summary."""
    cfg = ctx.cfg
    facts = RunFacts(
        int(rs.search.generation),
        int(rs.evals) + len(wm.jds),
        optimize.elapsed(ctx, rs),
        bool(interrupted),
    )
    c = chunk_of(cfg)
    extra = None
    if c.count > 1:
        extra = {
            "chunks": c.count,
            "chunk": c.index,
            "chunk_halo": int(cfg.window.chunk_halo),
            "chunk_first_date": jd_tdb_to_iso(wm.jds[0]),
            "chunk_last_date": jd_tdb_to_iso(wm.jds[-1]),
            "dates_searched": c.n_run,
        }
        save_map(ctx.run_dir / MAP_ARRAYS, wm)
    return write_map(cfg, ctx.run_dir, wm, ideal, ctx.spec.layout, facts, extra=extra)


def write_map(
    cfg: DictConfig, run_dir: Path, wm: WindowMap, ideal: IdealReference, layout: Layout,
    facts: RunFacts, *, extra: dict | None = None, plots: bool = True,
) -> dict:  # fmt: skip
    """window.csv, window_genomes/, window_summary.json (with ``extra``'s keys), window.png and
    window_exit.png of a map (a run's, a chunk's or chunks merged); returns the summary."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    columns = columns_of(cfg)
    write_table(run_dir / "window.csv", columns, rows_of(wm, columns[len(WINDOW_COLUMNS) :]))
    gdir = run_dir / GENOMES_DIR
    gdir.mkdir(exist_ok=True)
    for jd, g, J, pay in zip(wm.jds, wm.genomes, wm.metrics.fitness, wm.metrics.payload_kg):
        date = jd_tdb_to_iso(jd)
        save_genome(
            gdir / f"{date[:10]}.json",
            g,
            layout,
            case=cfg.case,
            note=f"mode=window: best genome at launch date {date} TDB (launch-day gene = days "
            f"after {jd_tdb_to_iso(window_dates_of(cfg).start_jd)}); re-run with mode=simulate "
            f"mission.sky=real initial.launch_date={date}"
            + (" mission.dynamics=3d" if layout.dynamics == "3d" else ""),
            extra={"launch_date": date, "fitness": float(J), "payload_kg": float(pay)},
        )
    pay = wm.metrics.payload_kg
    ok = wm.feasible
    best = int(np.argmax(np.where(ok, pay, -np.inf))) if ok.any() else None
    step = float(cfg.window.step_days)
    openings = openings_of(wm, step)
    peaks = peaks_of(wm, step)
    spacing = np.diff([p.jd for p in peaks])
    summary = {
        "case": cfg.case,
        "dynamics": dynamics_of(cfg),
        "launch_window": list(cfg.mission.launch_window),
        "step_days": step,
        "n_dates": len(wm.jds),
        "n_feasible": int(ok.sum()),
        "population_per_date": int(cfg.window.population),
        "generations": int(facts.generations),
        "warm_from_neighbours": bool(cfg.window.warm_from_neighbours),
        "initial_c3": cfg.initial.c3,
        "exit_longitude_deg": cfg.mission.exit_longitude_deg,
        "exit_cone_deg": float(cfg.mission.exit_cone_deg),
        "best_launch_date": None if best is None else jd_tdb_to_iso(wm.jds[best]),
        "best_payload_kg": None if best is None else float(pay[best]),
        "ideal_payload_kg": ideal.payload_kg,
        "ideal_source": ideal.source,
        "best_to_ideal": None if best is None else float(pay[best]) / ideal.payload_kg,
        "openings": [o._asdict() for o in openings],
        "peaks": [p._asdict() for p in peaks],
        "peak_spacing_days": [float(x) for x in spacing],
        "period_days": float(np.mean(spacing)) if len(spacing) else None,
        "cost_s": float(facts.cost_s),  # the search: setup, compiles and generations
        "evaluations": int(facts.evaluations),
        "interrupted": bool(facts.interrupted),
        "solver_rtol": float(cfg.solver.rtol),
        **(extra or {}),
    }
    write_json(run_dir / SUMMARY, summary)
    if not plots:
        return summary
    year = _year(wm.jds)
    cone = None
    if cfg.mission.exit_longitude_deg is not None:
        cone = (float(cfg.mission.exit_longitude_deg), float(cfg.mission.exit_cone_deg))
    c3 = "C3 free" if cfg.initial.c3 is None else f"C3 = {float(cfg.initial.c3):g} km^2/s^2"
    space = ", 3D" if dynamics_of(cfg) == "3d" else ""
    what = f"{cfg.case}, sky=real{space}, {c3}" + (
        "" if cone is None else f", exit within {cone[1]:g} deg of {cone[0]:g} deg"
    )
    plot_window(
        [datetime.fromisoformat(jd_tdb_to_iso(jd)) for jd in wm.jds],
        pay,
        ok,
        run_dir / "window.png",
        ideal_kg=ideal.payload_kg,
        ideal_label=f"sky=ideal {ideal.payload_kg:.0f} kg ({ideal.source})",
        title=f"payload vs launch date ({what}; {len(wm.jds)} dates every {step:g} d)",
    )
    plot_window_exit(
        year,
        wm.metrics.exit_longitude_deg,
        pay,
        ok,
        run_dir / "window_exit.png",
        nose_lon_deg=NOSE_LON_DEG,
        cone=cone,
        title=f"exit longitude vs launch year (radius)\n{what}",
    )
    return summary


def _print_map(summary: dict, wm: WindowMap) -> None:
    print(
        f"window: {summary['n_feasible']} of {summary['n_dates']} dates feasible; sky=ideal "
        f"{summary['ideal_payload_kg']:.1f} kg ({summary['ideal_source']})",
        flush=True,
    )
    for o in summary["openings"]:
        print(
            f"  opening {o['first_date'][:10]} .. {o['last_date'][:10]} ({o['width_days']:g} d): "
            f"best {o['best_date'][:10]} {o['best_payload_kg']:.1f} kg",
            flush=True,
        )
    for p in summary["peaks"]:
        print(
            f"  peak {p['date'][:10]} {p['payload_kg']:.1f} kg, >= {PEAK_FRACTION:g} of it "
            f"{p['first_date'][:10]} .. {p['last_date'][:10]} ({p['width_days']:g} d)",
            flush=True,
        )
    if summary["period_days"] is not None:
        print(f"  mean spacing of the peaks {summary['period_days']:.1f} d", flush=True)
    if summary["best_launch_date"] is not None:
        print(
            f"best launch {summary['best_launch_date']} TDB: {summary['best_payload_kg']:.1f} kg "
            f"({summary['best_to_ideal']:.3f} x sky=ideal); {summary['evaluations']} evaluations "
            f"in {summary['cost_s']:.0f} s",
            flush=True,
        )


def main(cfg: DictConfig, run_dir: str | Path, *, evaluate=None) -> dict:
    """Map the launch window (or, with resume=RUN_DIR, continue an interrupted map); returns the
    summary. Ctrl-C checkpoints the last finished generation and writes the map so far."""
    evaluate = evaluate_batch if evaluate is None else evaluate
    run_dir = Path(run_dir)
    eff = effective_config(cfg, run_dir)
    t = time.perf_counter()
    ctx, rs = optimize.setup(eff, run_dir, evaluate, strategy_for=strategy_of)
    c = chunk_of(ctx.cfg)
    if c.count > 1:
        d = window_dates_of(ctx.cfg).jds
        print(
            f"window: chunk {c.index} of {c.count}, dates {c.lo}-{c.hi - 1} of {len(d)} "
            f"({jd_tdb_to_iso(d[c.lo])[:10]} .. {jd_tdb_to_iso(d[c.hi - 1])[:10]}), searched "
            f"with {c.lo - c.run_lo} + {c.run_hi - c.hi} halo dates",
            flush=True,
        )
    print(
        f"window: {ctx.strategy.n_islands} dates x {ctx.strategy.island_size} genomes, "
        f"{ctx.G} generations, one batched evaluation of "
        f"{ctx.strategy.n_islands * ctx.strategy.island_size // 2} genomes per generation "
        f"(setup {time.perf_counter() - t:.1f} s)",
        flush=True,
    )
    interrupted = False
    try:
        while not optimize.done(ctx, rs):
            rs = optimize.generation(ctx, rs)
    except KeyboardInterrupt:
        interrupted = True
        print(
            f"\ninterrupted: checkpoint at generation {int(rs.search.generation)}; "
            "writing the map so far",
            flush=True,
        )
        optimize.checkpoint(ctx, rs)
    optimize.checkpoint(ctx, rs)  # also history.csv
    wm = evaluate_map(ctx, rs)
    ideal = ideal_reference(ctx.cfg, evaluate)
    summary = write_outputs(ctx, rs, wm, ideal, interrupted=interrupted)
    plot_history(
        read_csv(ctx.run_dir / "history.csv"),
        ctx.run_dir / "history.png",
        title=f"{ctx.cfg.case} window map: the best date's fitness",
    )
    _print_map(summary, wm)
    npz = f", {MAP_ARRAYS}" if c.count > 1 else ""
    print(
        f"wrote window.csv, {GENOMES_DIR}/, {SUMMARY}, window.png, window_exit.png{npz} to "
        f"{run_dir}"
    )
    return summary


__all__ = [
    "WINDOW_COLUMNS",
    "chunk_bounds",
    "chunk_of",
    "effective_config",
    "ideal_reference",
    "main",
    "write_map",
]
