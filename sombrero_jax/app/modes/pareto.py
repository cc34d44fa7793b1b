"""pareto mode: the Pareto front of payload vs flight time to 200 AU (pareto.objectives; also the
arrays' peak temperature or the perihelion) with pymoo's NSGA-II, SMS-EMOA or NSGA-III
(search/pareto.py), one batched evaluation of each generation's offspring.

The driver owns the loop through pymoo's ask / tell::

    ctx, st = setup(cfg, run_dir, evaluate)   # fresh start (first population evaluated) or resume
    while not done(ctx, st):
        generation(ctx, st)                   # ask, one evaluate_batch call, tell, archive
    out = finish(ctx, st, interrupted=False)  # the front re-evaluated at solver.rtol, files

Evaluation: at evolution.screen_rtol / screen_atol (under a hard array limit the stage-1
window's lower edge at r(T_max) + evolution.screen_r_margin_AU, as mode=optimize ranks), with
mission.t_target_yr replaced by the upper end of pareto.t_range_yr: the published J's time stage
then never binds inside the range, and the objectives and constraints are read from the Metrics
(search/pareto.py). The archive keeps every feasible evaluation that no other dominates, over
the whole run; the front is re-evaluated at solver.rtol at the end (pareto.csv's ``feasible``
and values; the screening values beside them).

Writes into the run directory: pareto.csv (one row per front point, sorted by t_200AU when it is
an objective), pareto_genomes.npz (their genomes in that order, with the layout and sky:
``mode=simulate genome=RUN_DIR/pareto_genomes.npz pareto.index=K`` simulates row K; pass the
run's own overrides, e.g. the sky and launch date, and mission.t_target_yr for its feasibility
line), pareto.png, hypervolume.png, history.csv, pareto_checkpoint.pkl (every checkpoint_every
generations, atomically) and pareto_config.yaml (what ``resume=RUN_DIR`` continues with).

Hypervolume: of the archive's F (payload in tonnes negated, t_200AU in years, T_array_max in
100 degC, r_min in AU negated; t x yr for payload and time) up to pareto.reference_point
(DEFAULT_REFERENCE: payload 0 kg, t_200AU the range's upper end, 600 degC, 0 AU). Checkpoints
pickle pymoo's algorithm object (its population and numpy random state), the archive and the
counters: a resumed run continues bitwise (resume only run dirs you made: it is a pickle).
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pymoo
from omegaconf import DictConfig, OmegaConf

from ...model.genome import GenomeError
from ...model.metrics import Metrics
from ...model.params import ModelParams
from ...search import pareto as pa
from ...solve.batch import evaluate_batch
from ...solve.static import Static
from .. import pareto_thermal as pt
from ..adapters import layout_of, make_params, mission_pad_of, spec_of, static_of
from ..files import (
    atomic_write,
    atomic_write_text,
    embedding_note,
    load_genome,
    save_front,
    write_csv,
)
from ..pareto_plots import plot_run
from ..paths import CONF_DIR
from ..schema import (
    ConfigError,
    best_genome_path,
    published_genome_path,
    resolve_genome_path,
)
from .optimize_state import count_text, duration_text, history_columns, resume_setup

CHECKPOINT = "pareto_checkpoint.pkl"
CONFIG_FILE = "pareto_config.yaml"
FRONT_CSV = "pareto.csv"
FRONT_NPZ = "pareto_genomes.npz"
THERMAL_CSV = "pareto_thermal.csv"
THERMAL_PNG = "pareto_thermal.png"
# 2 (2026-12-24): the GA mutation holds its annealed sigma (pareto.sigma_m_final)
_CHECKPOINT_VERSION = 2
HISTORY_COLUMNS = (
    "generation", "evaluations", "hypervolume", "front_size", "feasible_fraction",
    "best_payload_kg", "min_t_200AU_yr", "evals_per_s", "elapsed_s",
)  # fmt: skip
# pareto.csv (and pareto_genomes.npz's columns): at solver.rtol, then the screening values
FRONT_COLUMNS = (
    "payload_kg", "t_200AU_yr", "T_array_max_C", "r_min_AU", "c3_km2_s2", "launch_angle_rad",
    "mu_pp", "feasible", "fitness_J", "payload_screen_kg", "t_200AU_screen_yr",
    "T_array_max_screen_C", "r_min_screen_AU", "found_at_evaluation",
)  # fmt: skip
# the screening values of FRONT_COLUMNS: column -> the archive's (VALUE_FIELDS) name
SCREEN_COLUMNS = {
    "payload_screen_kg": "payload_kg", "t_200AU_screen_yr": "t_200AU_yr",
    "T_array_max_screen_C": "T_array_max_C", "r_min_screen_AU": "r_min_AU",
}  # fmt: skip
# the hypervolume's default reference point, per objective in its own unit (None: the upper end
# of pareto.t_range_yr)
DEFAULT_REFERENCE = {"payload_kg": 0.0, "t_200AU_yr": None, "T_array_max_C": 600.0, "r_min_AU": 0.0}
# the single-objective optimum at four flight times (yr, kg): docs/sweeps.md, experiment
# sweep_t_target (re-optimised mode=optimize per t_target, rtol 1e-9; C3 free, thrust floors 0,
# mission.r_min_tol_AU=0.02; 2026-12-16 ab8cc2c, JGA 2026-12-17 c30fd87), the table the front is
# compared with (pareto.png, the summary, benchmarks/pareto.py)
SWEEP_T_TARGET = {
    "direct": ((20.0, 793.5), (25.0, 2449.1), (30.0, 3316.3), (35.0, 3869.2)),
    "jga": ((20.0, 1971.8), (25.0, 3801.1), (30.0, 4651.3), (35.0, 5053.2)),
}
SWEEP_SOURCE = "docs/sweeps.md, sweep_t_target"

Evaluator = Any  # (Static, ModelParams, genomes) -> Metrics, as solve.batch.evaluate_batch


class ParetoContext(NamedTuple):
    """What a run fixes once, in setup (the saved config when resuming)."""

    cfg: DictConfig
    run_dir: Path
    frame: pa.Frame
    static: Static
    params: ModelParams  # screening tolerances, t_target at the range's upper end
    names: tuple[str, ...]  # pareto.objectives
    t_range: tuple[float, float]
    ref_F: np.ndarray  # the hypervolume's reference point, in F
    budget: int
    checkpoint_every: int
    progress: bool
    evaluate: Evaluator
    t0: float  # time.perf_counter() when this process started


@dataclass
class ParetoState:
    """What the generations change. Mutable: pymoo's algorithm is a stateful object (its
    population and random state); ``rng_before_ask`` is its random state before an ask whose
    tell has not finished (a Ctrl-C there restores it, so that the checkpoint is the last
    finished generation's)."""

    algorithm: Any
    archive: pa.Archive
    history: tuple[tuple[float, ...], ...] = ()
    evals: int = 0
    generation: int = -1  # the last generation told (0 = the first population)
    elapsed0: float = 0.0  # seconds spent by earlier processes of this run
    gen_time: float = math.nan  # smoothed seconds per generation (the ETA)
    rng_before_ask: Any = None
    telling: bool = False


def elapsed(ctx: ParetoContext, st: ParetoState) -> float:
    return st.elapsed0 + time.perf_counter() - ctx.t0


def hypervolume_unit(names: tuple[str, ...]) -> str:
    return " x ".join(pa.OBJECTIVES[n].unit for n in names)


def reference_F(cfg: DictConfig) -> np.ndarray:
    """pareto.reference_point (or DEFAULT_REFERENCE) in F."""
    names = tuple(cfg.pareto.objectives)
    ref = cfg.pareto.reference_point
    if ref is None:
        hi = float(cfg.pareto.t_range_yr[1])
        ref = [hi if DEFAULT_REFERENCE[n] is None else DEFAULT_REFERENCE[n] for n in names]
    return pa.to_F(np.asarray([float(v) for v in ref])[None], names)[0]


def seed_path(cfg: DictConfig, name: str) -> Path:
    """The genome file of a pareto.seed_genomes entry."""
    if name == "best":
        return best_genome_path(cfg.case)
    if name == "published":
        return published_genome_path(cfg.case)
    if name == "cold":
        return CONF_DIR / "genomes" / f"cold_{cfg.case}.json"
    return resolve_genome_path(cfg, name)


def load_seeds(cfg: DictConfig) -> tuple[np.ndarray, list[str]]:
    """(genomes (K, L), their files) of pareto.seed_genomes; a sky=ideal genome gets mission
    genes appended under sky=real (launch day 0, r_p at its minimum or initial.flyby_rp_RJ, side
    +1 or initial.flyby_side; under mission.dynamics=3d the B-plane angle
    initial.flyby_bplane_deg or 0), and a planar genome under 3d is flown in 3D (files.load_genome
    embeds it; one line says so). A named seed of another layout (e.g. controller.inputs=phasing) is
    skipped with a note; a genome file that does not fit is a ConfigError."""
    layout = layout_of(cfg)
    pad = mission_pad_of(cfg)
    genomes, files = [], []
    for i, name in enumerate(cfg.pareto.seed_genomes):
        where = f"pareto.seed_genomes[{i}]={str(name)!r}"
        try:
            path = seed_path(cfg, str(name))
            g, meta = load_genome(path, layout, pad_mission=pad)
        except (ConfigError, GenomeError) as exc:
            if str(name) in ("best", "published", "cold"):
                print(f"{where}: skipped ({exc})", flush=True)
                continue
            raise ConfigError(f"{where} is invalid: {exc}") from None
        note = embedding_note(path, meta)
        if note:
            print(f"{where}: {note}", flush=True)
        genomes.append(g)
        files.append(str(path))
    return np.asarray(genomes, dtype=np.float64).reshape(-1, layout.length), files


# --- checkpoints -------------------------------------------------------------------------------


def save_checkpoint(ctx: ParetoContext, st: ParetoState) -> None:
    """The state (the algorithm object, archive, history and counters; not the transient
    fields), pickled and replaced atomically."""
    saved = dataclasses.replace(st, elapsed0=elapsed(ctx, st), gen_time=math.nan)
    saved.rng_before_ask, saved.telling = None, False
    blob = {"version": _CHECKPOINT_VERSION, "pymoo": pymoo.__version__, "state": saved}
    atomic_write(ctx.run_dir / CHECKPOINT, pickle.dumps(blob, protocol=pickle.HIGHEST_PROTOCOL))


def load_checkpoint(path: Path) -> ParetoState:
    """The state save_checkpoint wrote; ConfigError (naming ``resume=``) for any other file."""
    where = f"resume={str(path.parent)!r}: {path.name}"
    try:
        blob = pickle.loads(path.read_bytes())
        version = blob["version"]
    except (OSError, pickle.UnpicklingError, EOFError, KeyError, TypeError, AttributeError) as e:
        raise ConfigError(f"{where} is not a pareto checkpoint ({e})") from e
    if version != _CHECKPOINT_VERSION or blob.get("pymoo") != pymoo.__version__:
        raise ConfigError(
            f"{where} is format {version} of pymoo {blob.get('pymoo')}; this sombrero_jax reads "
            f"format {_CHECKPOINT_VERSION} of pymoo {pymoo.__version__} (resume it with the "
            "versions that wrote it, or start a new run)"
        )
    return blob["state"]


def checkpoint(ctx: ParetoContext, st: ParetoState) -> None:
    save_checkpoint(ctx, st)
    write_csv(ctx.run_dir / "history.csv", history_columns(st.history, HISTORY_COLUMNS))


def _resume_setup(cfg: DictConfig) -> tuple[Path, DictConfig]:
    """The run dir to continue and its saved config (authoritative: the same run)."""
    return resume_setup(cfg, "a pareto", CHECKPOINT, CONFIG_FILE)


# --- setup, generations ---------------------------------------------------------------------


def setup(
    cfg: DictConfig, run_dir: str | Path, evaluate: Evaluator = evaluate_batch
) -> tuple[ParetoContext, ParetoState]:
    """Resume (cfg.resume) or start fresh (seeds, pareto_config.yaml, the first population
    evaluated, the first checkpoint). ``cfg`` is validated by the entry point."""
    resuming = cfg.resume is not None
    if resuming:
        run_dir, cfg = _resume_setup(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    pc, evo = cfg.pareto, cfg.evolution
    names = tuple(str(n) for n in pc.objectives)
    t_range = (float(pc.t_range_yr[0]), float(pc.t_range_yr[1]))
    params = make_params(cfg, rtol=evo.screen_rtol, atol=evo.screen_atol, screen=True)
    params = params._replace(t_target_yr=jnp.asarray(t_range[1], dtype=jnp.float64))
    if resuming:
        st = load_checkpoint(run_dir / CHECKPOINT)
        frame = st.algorithm.repair.frame
        seeds, files = np.zeros((0, frame.spec.length)), []
    else:
        seeds, files = load_seeds(cfg)
        frame = pa.Frame.of(spec_of(cfg), float(pc.bound), seeds)
    ctx = ParetoContext(
        cfg, run_dir, frame, static_of(cfg), params, names, t_range, reference_F(cfg),
        int(pc.budget_evals), int(cfg.checkpoint_every), bool(pc.progress), evaluate,
        time.perf_counter(),
    )  # fmt: skip
    seeded = f"{len(files)} seed genome(s) ({', '.join(Path(f).name for f in files)})"
    print(
        f"pareto {cfg.case} ({pc.algorithm}): objectives {', '.join(names)}, population "
        f"{pc.population_size}, budget {ctx.budget} evaluations, t_200AU in [{t_range[0]:g}, "
        f"{t_range[1]:g}] yr, seed {cfg.seed}, screening rtol {evo.screen_rtol:g}, "
        f"{'resuming' if resuming else seeded if files else 'cold start'}; run dir {run_dir}",
        flush=True,
    )
    if resuming:
        print(f"resumed at generation {st.generation} ({st.evals} evaluations)", flush=True)
        return ctx, st
    atomic_write_text(run_dir / CONFIG_FILE, OmegaConf.to_yaml(cfg, resolve=True))
    key, n = jax.random.PRNGKey(int(cfg.seed)), int(pc.population_size)
    x0 = pa.initial_population(key, frame, n, seeds, pc.seed_fraction, pc.seed_jitter)
    ops = dict(
        crossover_eta=float(pc.crossover_eta), mutation=str(pc.mutation), p_m=float(pc.p_m),
        sigma_m=float(pc.sigma_m), mutation_eta=float(pc.mutation_eta),
        sigma_m_final=None if pc.sigma_m_final is None else float(pc.sigma_m_final),
    )  # fmt: skip
    algorithm = pa.make_algorithm(str(pc.algorithm), frame, len(names), x0, seed=cfg.seed, **ops)
    st = ParetoState(algorithm=algorithm, archive=pa.Archive.empty(frame.spec.length, len(names)))
    print("compiling the evaluator and evaluating the first population ...", flush=True)
    generation(ctx, st)
    return ctx, st


def _evaluate(ctx: ParetoContext, genomes: np.ndarray, params: ModelParams | None = None):
    """(Metrics of numpy arrays, F, G, values) of genomes (M, L), one evaluator call."""
    p = ctx.params if params is None else params
    m = ctx.evaluate(ctx.static, p, jnp.asarray(genomes))
    m = Metrics(*(np.asarray(x) for x in m))
    F, G, values = pa.objectives_and_constraints(m, p, ctx.names, ctx.t_range)
    return m, F, G, values


def done(ctx: ParetoContext, st: ParetoState) -> bool:
    """The next generation would spend more than the budget (or pymoo has nothing to ask)."""
    n_off = int(st.algorithm.n_offsprings)
    return st.evals + n_off > ctx.budget or st.algorithm.termination.has_terminated()


def generation(ctx: ParetoContext, st: ParetoState) -> ParetoState:
    """Ask pymoo for a population, evaluate it in one batch, tell it, merge the feasible
    non-dominated evaluations into the archive; the history row, progress line and checkpoint
    (every checkpoint_every generations and when the budget is spent). Mutates and returns st."""
    t = time.perf_counter()
    alg = st.algorithm
    st.rng_before_ask = alg.random_state.bit_generator.state
    pa.set_progress(alg, st.evals / ctx.budget)  # the mutation's annealed sigma
    pop = alg.ask()
    if pop is None or len(pop) == 0:  # pymoo could not make new offspring: it has terminated
        st.rng_before_ask = None
        return st
    genomes = ctx.frame.decode(pop.get("X"))
    _, F, G, values = _evaluate(ctx, genomes)
    pop.set("F", F, "G", G)
    st.telling = True
    alg.tell(infills=pop)
    ok = pa.feasible(G)
    st.archive = pa.update_archive(st.archive, genomes, F, values, ok, st.evals)
    st.evals += len(genomes)
    st.generation += 1
    st.telling, st.rng_before_ask = False, None
    dt = time.perf_counter() - t
    st.gen_time = dt if not math.isfinite(st.gen_time) else 0.8 * st.gen_time + 0.2 * dt
    row = _history_row(ctx, st, float(ok.mean()), len(genomes) / max(dt, 1e-9))
    st.history = st.history + (tuple(row[c] for c in HISTORY_COLUMNS),)
    if ctx.progress:
        print(_progress_line(ctx, st, row), flush=True)
    if st.generation % ctx.checkpoint_every == 0 or done(ctx, st):
        checkpoint(ctx, st)
    return st


def _history_row(ctx: ParetoContext, st: ParetoState, feasible: float, rate: float) -> dict:
    arc = st.archive
    pay = arc.values[:, pa.VALUE_FIELDS.index("payload_kg")]
    t200 = arc.values[:, pa.VALUE_FIELDS.index("t_200AU_yr")]
    return dict(
        generation=st.generation,
        evaluations=st.evals,
        hypervolume=pa.hypervolume(arc.F, ctx.ref_F),
        front_size=len(arc.F),
        feasible_fraction=feasible,
        best_payload_kg=float(pay.max()) if len(pay) else math.nan,
        min_t_200AU_yr=float(t200.min()) if len(t200) else math.nan,
        evals_per_s=rate,
        elapsed_s=elapsed(ctx, st),
    )


def _progress_line(ctx: ParetoContext, st: ParetoState, row: dict) -> str:
    n_off = max(int(st.algorithm.n_offsprings), 1)
    eta = st.gen_time * max(ctx.budget - st.evals, 0) // n_off if st.generation else math.nan
    tmin = row["min_t_200AU_yr"]
    fastest = f"t_200AU >= {tmin:.2f} yr  " if math.isfinite(tmin) else ""
    return (
        f"gen {st.generation:>5d}  evals {count_text(st.evals)}/{count_text(ctx.budget)}  "
        f"HV {row['hypervolume']:.4f} {hypervolume_unit(ctx.names)}  front {row['front_size']:>4d}"
        f"  feasible {100 * row['feasible_fraction']:5.1f} %  {fastest}"
        f"{row['evals_per_s']:6.0f} eval/s  ETA {duration_text(eta)}"
    )


# --- the front ----------------------------------------------------------------------------------


def front_table(ctx: ParetoContext, archive: pa.Archive) -> tuple[np.ndarray, dict]:
    """(genomes (K, L), FRONT_COLUMNS) of the front in search.pareto.front_order, re-evaluated at
    solver.rtol (t_target at the range's upper end, the stage-1 window of the report)."""
    order = pa.front_order(archive.F, ctx.names)
    genomes = archive.genomes[order]
    cols = {c: np.zeros(len(order)) for c in FRONT_COLUMNS}
    if not len(order):
        return genomes, cols
    p = make_params(ctx.cfg)._replace(t_target_yr=jnp.asarray(ctx.t_range[1], dtype=jnp.float64))
    m, _, G, _ = _evaluate(ctx, genomes, p)
    screen = archive.values[order]
    for c in FRONT_COLUMNS[:7]:  # the Metrics fields
        cols[c] = np.asarray(getattr(m, c), dtype=np.float64)
    cols["feasible"] = pa.feasible(G).astype(np.float64)
    cols["fitness_J"] = np.asarray(m.fitness, dtype=np.float64)
    for c, f in SCREEN_COLUMNS.items():
        cols[c] = screen[:, pa.VALUE_FIELDS.index(f)]
    cols["found_at_evaluation"] = archive.found_at[order].astype(np.float64)
    return genomes, cols


def finish(ctx: ParetoContext, st: ParetoState, interrupted: bool) -> dict:
    """pareto.csv, pareto_genomes.npz, pareto.png, hypervolume.png, history.csv; returns the
    run's numbers."""
    cfg, run_dir = ctx.cfg, ctx.run_dir
    wall = elapsed(ctx, st)
    hv = pa.hypervolume(st.archive.F, ctx.ref_F)
    genomes, cols = front_table(ctx, st.archive)
    write_csv(run_dir / FRONT_CSV, {"index": np.arange(len(genomes)), **cols})
    launch = cfg.initial.launch_date
    note = f"sombrero_jax pareto ({cfg.pareto.algorithm}, seed {cfg.seed}, {st.evals} evaluations)"
    text = {"objectives": ",".join(ctx.names), "launch_date": "" if launch is None else launch}
    save_front(
        run_dir / FRONT_NPZ, genomes, ctx.frame.spec.layout, case=cfg.case, note=note,
        columns=cols, text=text,
    )  # fmt: skip
    hist = history_columns(st.history, HISTORY_COLUMNS)
    write_csv(run_dir / "history.csv", hist)
    feas = cols["feasible"] > 0.5
    sweep = SWEEP_T_TARGET.get(str(cfg.case), ()) if "payload_kg" in ctx.names else ()
    ref = pa.from_F(ctx.ref_F[None], ctx.names)[0]
    ref_text = ", ".join(f"{n} {v:g}" for n, v in zip(ctx.names, ref))
    plot_run(
        run_dir, cols, ctx.names, hist, sweep=sweep, sweep_source=SWEEP_SOURCE,
        unit=hypervolume_unit(ctx.names), reference=ref_text,
        title=f"{cfg.case} {cfg.pareto.algorithm}: {len(genomes)} front points, {st.evals} evals",
    )  # fmt: skip
    t200, pay = cols["t_200AU_yr"][feas], cols["payload_kg"][feas]
    out = dict(
        run_dir=str(run_dir), generation=st.generation, evaluations=st.evals,
        front_size=len(genomes), feasible_at_rtol=int(feas.sum()), hypervolume=hv,
        hypervolume_unit=hypervolume_unit(ctx.names),
        min_t_200AU_yr=float(t200.min()) if len(t200) else math.nan,
        interrupted=bool(interrupted), wall_s=wall, vs_sweep=pa.compare(t200, pay, sweep),
    )  # fmt: skip
    print(
        f"front of {len(genomes)} points ({out['feasible_at_rtol']} feasible at rtol "
        f"{cfg.solver.rtol:g}) after {st.generation} generations and {st.evals} evaluations, "
        f"hypervolume {hv:.4f} {out['hypervolume_unit']} (reference {ref_text}), "
        f"{duration_text(wall)} ({wall:.1f} s)",
        flush=True,
    )
    if len(t200):
        print(f"shortest feasible t_200AU: {out['min_t_200AU_yr']:.3f} yr", flush=True)
    for r in out["vs_sweep"]:
        rel = "-" if r["rel"] is None else f"{100 * r['rel']:+.1f} %"
        print(
            f"payload with t_200AU <= {r['t_yr']:g} yr: {r['front_kg']:.1f} kg (single-objective "
            f"sweep {r['sweep_kg']:.1f} kg, {rel})",
            flush=True,
        )
    written = f"{FRONT_CSV}, {FRONT_NPZ}, pareto.png, hypervolume.png, history.csv"
    if pt.applies(ctx.names):
        out["thermal"] = _thermal(ctx, cols)
        written += f", {THERMAL_CSV}, {THERMAL_PNG}"
    print(f"wrote {written} to {run_dir}", flush=True)
    return out


def _thermal(ctx: ParetoContext, cols: dict) -> dict:
    """pareto_thermal.csv / .png of a front with payload, t_200AU and T_array_max: the best
    payload per flight time and allowed peak temperature, the payload per 50 degC at 400 degC,
    beside the thermal_limit sweep where its arrays and case match (app/pareto_thermal.py)."""
    cfg = ctx.cfg
    feas = cols["feasible"] > 0.5
    table = pt.attainment_table(
        cols["t_200AU_yr"][feas], cols["T_array_max_C"][feas], cols["payload_kg"][feas]
    )
    write_csv(ctx.run_dir / THERMAL_CSV, table)
    arr = cfg.spacecraft.array
    emission = pt.emission_of(float(arr.alpha_net), float(arr.eps_front), float(arr.eps_rear))
    sweep = pt.sweep_of(str(cfg.case), emission)
    label = f"{pt.THERMAL_SWEEP_SOURCE}, {emission}, t_target {pt.THERMAL_SWEEP_T_YR:g} yr"
    pt.plot_thermal(
        table, ctx.run_dir / THERMAL_PNG, sweep=sweep, sweep_label=label,
        title=f"{cfg.case}: payload vs allowed array peak temperature, from the front",
    )  # fmt: skip
    marg = pt.marginals(table)
    sweep_marg = pt.sweep_marginal(sweep)
    for t, v in marg.items():
        text = "-" if v is None else f"{v:+.1f} kg"
        print(f"payload per 50 degC of allowed array temperature at 400 degC, t_200AU <= {t:g} "
              f"yr: {text}", flush=True)  # fmt: skip
    if sweep_marg is not None:
        print(f"  the thermal_limit sweep ({emission}, hard, t_target "
              f"{pt.THERMAL_SWEEP_T_YR:g} yr): {sweep_marg:+.1f} kg", flush=True)  # fmt: skip
    return dict(
        marginal_kg_per_50C={f"{t:g}": v for t, v in marg.items()},
        sweep_marginal_kg_per_50C=sweep_marg,
        emission=emission,
    )


def main(cfg: DictConfig, run_dir: str | Path, *, evaluate: Evaluator | None = None) -> dict:
    """Run (or, with resume=RUN_DIR, continue) the front search; returns its numbers. Ctrl-C
    checkpoints the last finished generation and writes the front so far."""
    ctx, st = setup(cfg, run_dir, evaluate_batch if evaluate is None else evaluate)
    interrupted = False
    try:
        while not done(ctx, st):
            generation(ctx, st)
    except KeyboardInterrupt:
        interrupted = True
        if st.telling:  # pymoo was interrupted mid-update: the last checkpoint stays
            print(f"\ninterrupted: the last checkpoint (<= {st.generation}) stays", flush=True)
        else:
            if st.rng_before_ask is not None:  # asked, not told: undo the ask's draws
                st.algorithm.random_state.bit_generator.state = st.rng_before_ask
                st.rng_before_ask = None
            print(f"\ninterrupted: checkpoint at generation {st.generation}", flush=True)
            checkpoint(ctx, st)
    return finish(ctx, st, interrupted)
