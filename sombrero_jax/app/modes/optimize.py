"""optimize mode: the GA of search/ga.py driving the batched evaluator, with checkpoints and resume.

Writes into the run directory: best_genome.json (conf/genomes format; genes 0-2 are the
C3 / launch angle / mu_pp actually used, so ``mode=simulate genome=.../best_genome.json``
reproduces it), history.csv / history.png (one row per generation), the report of the
best genome re-simulated at solver.rtol (summary.json, trajectory.csv, *.png),
checkpoint.npz (every ``checkpoint_every`` generations, atomically) and
optimize_config.yaml (the config ``resume=RUN_DIR`` continues with).

The driver is three steps over an explicit, immutable run state::

    ctx, rs = setup(cfg, run_dir, evaluate)      # fresh start (generation 0 evaluated) or resume
    while rs.ga.generation < ctx.G:
        rs = generation(ctx, rs)                 # one generation (+ its continuation step)
    out = finish(ctx, rs, interrupted=False)     # best_genome.json, history, report, refine

``evaluate`` is the batch evaluator ``(static, params, genomes) -> Metrics`` (default
:func:`sombrero_jax.solve.batch.evaluate_batch`); tests pass their own.
"""

from __future__ import annotations

import io
import math
import time
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from omegaconf import DictConfig, OmegaConf

from ...model.fitness import FEASIBLE_J
from ...model.genome import LAUNCH_GENES
from ...model.metrics import Metrics
from ...model.params import ModelParams
from ...search import ga as ev
from ...search.ranking import ranking_fitness
from ...solve.batch import evaluate_batch
from ...solve.static import Static
from ..adapters import make_params, schedule_of, spec_of, static_of
from ..files import atomic_write, atomic_write_text, load_genome, save_genome, write_csv
from ..plots import plot_history
from ..report import print_summary, write_report
from ..schema import ConfigError, dotted_items, validate
from ..sweep import choose_warm_start
from .refine import refine_stage

CHECKPOINT = "checkpoint.npz"
CONFIG_FILE = "optimize_config.yaml"
BEST_GENOME = "best_genome.json"
HISTORY_COLUMNS = (
    "generation",
    "best_J",
    "best_rank",
    "mean_rank",
    "best_payload_kg",
    "feasible_fraction",
    "evals_per_s",
    "p_m",
    "sigma_m",
    "release",
    "elapsed_s",
)
# per individual, besides the ranking value the GA keeps: payload (kg) and the published J
N_EXTRA = 2
_CHECKPOINT_VERSION = 2
_CHECKPOINT_FIELDS = (
    *ev.GAState._fields,
    "best",
    "history",
    "elapsed_s",
    "continuation",
    "version",
)
# what np.load / NpzFile raise on a file that is not (or no longer) a readable .npz
_NPZ_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile)
_ZIP_MAGIC, _NPY_MAGIC = b"PK\x03\x04", b"\x93NUMPY"  # an .npz is a zip archive of .npy files

Evaluator = Callable[[Static, ModelParams, jax.Array], Metrics]


# --- the run's context and state ---------------------------------------------


class RunContext(NamedTuple):
    """What a run fixes once, in setup: the effective config (the saved one when resuming) and
    the typed values derived from it, the run dir and the evaluator."""

    cfg: DictConfig
    run_dir: Path
    spec: ev.GenomeSpec
    static: Static
    params: (
        ModelParams  # screening tolerances, ranked at t_rank; ic_fixed cleared under continuation
    )
    schedule: ev.Schedule
    n: int  # population size
    G: int  # generations
    # the t_target (yr) the GA ranks against: mission.t_target_yr - evolution.screen_t_margin_yr
    t_rank: float
    ranking: str  # evolution.ranking
    time_bonus_kg_per_yr: float
    checkpoint_every: int
    progress: bool
    evaluate: Evaluator
    t0: float  # time.perf_counter() when this process started the run


class RunState(NamedTuple):
    """Everything a generation changes (immutable; a checkpoint stores all of it but gen_time)."""

    ga: ev.GAState
    best: np.ndarray  # (N_EXTRA,) payload (kg) and published J of the best individual
    history: tuple[tuple[float, ...], ...]  # one row of HISTORY_COLUMNS per generation
    elapsed0: float  # seconds spent by earlier processes of this run (resume)
    continuation: bool  # released launch genes, narrowed back by the schedule
    gen_time: float = math.nan  # smoothed seconds per generation of this process (for the ETA)


def elapsed(ctx: RunContext, rs: RunState) -> float:
    """Seconds spent on the run so far, earlier processes included."""
    return rs.elapsed0 + time.perf_counter() - ctx.t0


# --- checkpoints -------------------------------------------------------------


def save_checkpoint(
    path: Path,
    state: ev.GAState,
    *,
    best: np.ndarray,
    history: Sequence[Sequence[float]],
    elapsed_s: float,
    continuation: bool = False,
) -> None:
    """The whole GA state (incl. the base PRNG key), the best individual's (payload, J) and the
    history so far, replaced atomically."""
    arrays = {f: np.asarray(getattr(state, f)) for f in ev.GAState._fields}
    arrays.update(
        best=np.asarray(best, dtype=np.float64).reshape(N_EXTRA),
        history=np.asarray(history, dtype=np.float64).reshape(-1, len(HISTORY_COLUMNS)),
        elapsed_s=np.float64(elapsed_s),
        continuation=np.bool_(continuation),
        version=np.int64(_CHECKPOINT_VERSION),
    )
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(path, buf.getvalue())


def load_checkpoint(path: Path) -> tuple[ev.GAState, np.ndarray, list, float, bool]:
    """(state, best (payload, J), history rows, elapsed seconds, continuation on) of a checkpoint
    written by save_checkpoint; ConfigError (naming ``resume=``) for any other file."""
    where = f"resume={str(path.parent)!r}: {path.name}"
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(_NPY_MAGIC))
    except OSError as exc:
        raise ConfigError(f"{where} cannot be read ({exc})") from exc
    if not head.startswith(_ZIP_MAGIC):
        what = "a single .npy array" if head == _NPY_MAGIC else "no .npz archive"
        raise ConfigError(f"{where} is not an optimize checkpoint ({what})")
    try:
        z = np.load(path)
    except _NPZ_ERRORS as exc:
        raise ConfigError(
            f"{where} is not an optimize checkpoint (a damaged .npz archive: {exc})"
        ) from exc
    with z:
        if "version" not in z.files:
            raise ConfigError(
                f"{where} is not an optimize checkpoint (no version field; it holds "
                f"{', '.join(sorted(z.files)) or 'nothing'})"
            )
        try:
            version = int(z["version"])
        except (*_NPZ_ERRORS, TypeError) as exc:
            raise ConfigError(f"{where} has an unreadable version field ({exc})") from exc
        if version != _CHECKPOINT_VERSION:
            raise ConfigError(
                f"{where} is checkpoint format version {version}; this sombrero_jax reads version "
                f"{_CHECKPOINT_VERSION} (resume it with the sombrero_jax that wrote it, or start a "
                "new run)"
            )
        missing = [f for f in _CHECKPOINT_FIELDS if f not in z.files]
        if missing:
            raise ConfigError(
                f"{where} (version {version}) lacks {', '.join(missing)}: a damaged or foreign "
                "checkpoint"
            )
        try:
            a = {f: np.asarray(z[f]) for f in _CHECKPOINT_FIELDS}
        except _NPZ_ERRORS as exc:
            raise ConfigError(f"{where} is damaged ({exc})") from exc
    if (
        a["best"].shape != (N_EXTRA,)
        or a["history"].ndim != 2
        or a["history"].shape[1] != len(HISTORY_COLUMNS)
    ):
        raise ConfigError(
            f"{where}: best {a['best'].shape} / history {a['history'].shape} are not "
            f"({N_EXTRA},) / (G, {len(HISTORY_COLUMNS)})"
        )
    state = ev.GAState(**{f: jnp.asarray(a[f]) for f in ev.GAState._fields})
    return (
        state,
        np.array(a["best"]),
        [list(r) for r in a["history"]],
        float(a["elapsed_s"]),
        bool(a["continuation"]),
    )


def checkpoint(ctx: RunContext, rs: RunState) -> None:
    """Save the run state to checkpoint.npz and history.csv (to follow a long run)."""
    save_checkpoint(
        ctx.run_dir / CHECKPOINT,
        rs.ga,
        best=rs.best,
        history=rs.history,
        elapsed_s=elapsed(ctx, rs),
        continuation=rs.continuation,
    )
    write_csv(ctx.run_dir / "history.csv", _history_dict(rs.history))


def _resume_setup(cfg: DictConfig) -> tuple[Path, DictConfig]:
    """The run dir to continue and its saved config
    (authoritative: the run must stay the same run)."""
    run_dir = Path(str(cfg.resume)).expanduser()
    if not (run_dir / CHECKPOINT).is_file() or not (run_dir / CONFIG_FILE).is_file():
        raise ConfigError(
            f"resume={str(cfg.resume)!r}: not an optimize run dir "
            f"(needs {CHECKPOINT} and {CONFIG_FILE})"
        )
    saved = OmegaConf.load(run_dir / CONFIG_FILE)
    now = dotted_items(OmegaConf.to_container(cfg, resolve=True))
    old = dotted_items(OmegaConf.to_container(saved, resolve=True))
    ignored = sorted(k for k in now if k != "resume" and k in old and now[k] != old[k])
    if ignored:
        print(
            "resume: continuing with the run's saved config; ignoring "
            + ", ".join(f"{k}={now[k]!r} (run: {old[k]!r})" for k in ignored),
            flush=True,
        )
    validate(saved)
    return run_dir, saved


# --- progress and outputs ----------------------------------------------------


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "-"
    s = round(s)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def _fmt_J(J: float) -> str:
    return f"{J:.4f}" if J == 0.0 or abs(J) >= 1e-3 else f"{J:.2e}"


def _progress_line(row: dict, generations: int, eta_s: float) -> str:
    pay = row["best_payload_kg"]
    pay = f"{pay:7.1f}" if math.isfinite(pay) else "      -"
    return (
        f"gen {int(row['generation']):>5d}/{generations}  best J {_fmt_J(row['best_J'])}  "
        f"payload {pay} kg  "
        f"feasible {100 * row['feasible_fraction']:5.1f} %  mean rank {_fmt_J(row['mean_rank'])}  "
        f"{row['evals_per_s']:6.0f} eval/s  ETA {_duration(eta_s)}"
    )


def _history_dict(history) -> dict[str, np.ndarray]:
    h = np.asarray(history, dtype=np.float64).reshape(-1, len(HISTORY_COLUMNS))
    return {c: h[:, i] for i, c in enumerate(HISTORY_COLUMNS)}


def _write_history(run_dir: Path, history, case) -> None:
    hist = _history_dict(history)
    write_csv(run_dir / "history.csv", hist)
    plot_history(hist, run_dir / "history.png", title=f"{case or ''} optimisation")


def _refine_stage(cfg, run_dir: Path, state: ev.GAState, spec) -> dict | None:
    """refine.top_k > 0: polish the best distinct feasible genomes by gradient ascent
    (mode=refine's core)."""
    k = int(cfg.refine.top_k)
    print(
        f"refining the top {k} feasible genomes "
        f"({cfg.refine.steps} {cfg.refine.optimizer} steps each)",
        flush=True,
    )
    genome, _payload, _ = refine_stage(
        cfg, np.asarray(state.population), np.asarray(state.fitness), run_dir
    )
    if genome is None:
        print("no feasible genome to refine", flush=True)
        return None
    save_genome(
        run_dir / "refined_genome.json",
        genome,
        spec.layout,
        case=cfg.case,
        note=f"sombrero_jax optimize + refine (top {k}); genes 0-2 are the launch conditions used",
    )
    summary = write_report(cfg, genome, run_dir, label="refined")
    print_summary(summary, cfg.case, reference=False)
    print(
        f"wrote refined_genome.json, refined_summary.json, refine_history.csv/png to {run_dir}",
        flush=True,
    )
    return summary


# --- one generation ------------------------------------------------------------


def _evaluate(ctx: RunContext, genomes) -> tuple[np.ndarray, np.ndarray]:
    """(ranking value (M,), extras (M, 2) = payload kg, published J) of genomes (M, L)."""
    out = ctx.evaluate(ctx.static, ctx.params, genomes)
    rank = ranking_fitness(
        out, t_target_yr=ctx.t_rank, kind=ctx.ranking, time_bonus_kg_per_yr=ctx.time_bonus_kg_per_yr
    )
    return np.asarray(rank), np.stack([np.asarray(out.payload_kg), np.asarray(out.fitness)], axis=1)


def _evaluate_all(ctx: RunContext, pop) -> tuple[np.ndarray, np.ndarray]:
    """The whole population in two calls of N/2 (the shape every generation uses: one compile)."""
    m = ctx.n // 2
    return tuple(
        np.concatenate(x)
        for x in zip(*(_evaluate(ctx, pop[k * m : (k + 1) * m]) for k in range(2)))
    )


def _best_extra(
    prev_best: float, state: ev.GAState, extra_new: np.ndarray, best: np.ndarray
) -> np.ndarray:
    """(payload, J) of the best individual: taken from the just-evaluated rows (the last
    len(extra_new)) when one of them became the best."""
    fit = np.asarray(state.fitness)
    i, n, m = int(np.argmax(fit)), fit.size, extra_new.shape[0]
    return np.array(extra_new[i - (n - m)]) if fit[i] > prev_best and i >= n - m else best


def _history_row(
    state: ev.GAState, hyper: ev.Hyper, best: np.ndarray, evals_per_s: float, elapsed_s: float
) -> dict:
    """One history row: ``best_J`` is the published J of the best individual, ``*_rank`` the value
    the GA ranks by (evolution.ranking; equal to J for ``published``, and J >= 4 iff rank >= 4 for
    ``shaped``)."""
    fit = np.asarray(state.fitness)
    best_payload, best_J = (float(x) for x in best)
    return dict(
        generation=int(state.generation),
        best_J=best_J,
        best_rank=float(state.best_fitness),
        mean_rank=float(fit.mean()),
        best_payload_kg=best_payload if best_J >= FEASIBLE_J else math.nan,
        feasible_fraction=float(np.mean(fit >= FEASIBLE_J)),
        evals_per_s=evals_per_s,
        p_m=float(hyper.p_m),
        sigma_m=float(hyper.sigma_m),
        release=float(hyper.release),
        elapsed_s=elapsed_s,
    )


def _advance(
    ctx: RunContext,
    rs: RunState,
    pending: ev.GAState,
    genomes,
    fit: np.ndarray,
    extra: np.ndarray,
    dt: float,
) -> RunState:
    """tell ``pending`` the fitness of ``genomes``; the new best, history row and progress line."""
    told = ev.tell(pending, genomes, jnp.asarray(fit))
    best = _best_extra(float(pending.best_fitness), told, extra, rs.best)
    row = _history_row(
        told,
        ev.hyper_at(ctx.schedule, int(told.generation)),
        best,
        len(fit) / max(dt, 1e-9),
        elapsed(ctx, rs),
    )
    if ctx.progress:
        eta = rs.gen_time * (ctx.G - row["generation"]) if row["generation"] else math.nan
        print(_progress_line(row, ctx.G, eta), flush=True)
    return rs._replace(
        ga=told, best=best, history=rs.history + (tuple(row[c] for c in HISTORY_COLUMNS),)
    )


def _continuation_step(ctx: RunContext, rs: RunState, g: int) -> RunState:
    """Narrow the band of the released launch genes before generation g; re-evaluate everyone
    (the best so far belongs to the wider band and is forgotten)."""
    w = ev.release_at(ctx.schedule, g)
    state = ev.rebase(rs.ga, ctx.spec, w)
    fit, extra = _evaluate_all(ctx, state.population)
    state = ev.tell(state, state.population, jnp.asarray(fit))
    if ctx.progress:
        lo, hi = (np.asarray(x) for x in ev.release_band(ctx.spec, w))
        band = ", ".join(
            f"{nm} in [{a:.3g}, {b:.3g}]"
            for nm, a, b, f in zip(("C3", "angle", "mu_pp"), lo, hi, ctx.spec.fixed)
            if f
        )
        print(
            f"continuation before generation {g}: band w = {float(w):.3f} ({band}); population "
            f"re-evaluated, best J now {_fmt_J(float(extra[int(np.argmax(fit)), 1]))}",
            flush=True,
        )
    return rs._replace(
        ga=state, best=_best_extra(-math.inf, state, extra, np.full(N_EXTRA, math.nan))
    )


def generation(ctx: RunContext, rs: RunState) -> RunState:
    """The next generation: its continuation step (when the band narrows there), ask, evaluate the
    N/2 offspring, tell; prints the progress line, adds the history row, checkpoints every
    checkpoint_every generations and at the last one."""
    t = time.perf_counter()
    g = int(rs.ga.generation) + 1
    if rs.continuation and bool(ev.narrows_at(ctx.schedule, g)):
        rs = _continuation_step(ctx, rs, g)
    offspring, pending = ev.ask(rs.ga, ctx.spec, ev.hyper_at(ctx.schedule, g))
    fit, extra = _evaluate(ctx, offspring)
    dt = time.perf_counter() - t
    rs = rs._replace(
        gen_time=dt if not math.isfinite(rs.gen_time) else 0.8 * rs.gen_time + 0.2 * dt
    )
    rs = _advance(ctx, rs, pending, offspring, fit, extra, dt)
    if g % ctx.checkpoint_every == 0 or g == ctx.G:
        checkpoint(ctx, rs)
    return rs


# --- setup and finish --------------------------------------------------------------


def setup(
    cfg: DictConfig, run_dir: str | Path, evaluate: Evaluator = evaluate_batch
) -> tuple[RunContext, RunState]:
    """Resume (cfg.resume: the run's saved config and checkpoint) or start fresh (warm start choice,
    optimize_config.yaml, initial population evaluated, first checkpoint). ``cfg`` is validated
    (by the entry point: the CLI or load_config); a resumed run's saved config is validated here."""
    resuming = cfg.resume is not None
    if resuming:
        run_dir, cfg = _resume_setup(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    evo = cfg.evolution
    spec = spec_of(cfg)
    # init.genome, else sweep.warm_start (re-optimised sweeps), else a cold start
    warm_path = None if resuming else choose_warm_start(cfg, run_dir)
    warm = None if warm_path is None else load_genome(warm_path, spec.layout)[0]
    static = static_of(cfg)
    params = make_params(cfg, rtol=evo.screen_rtol, atol=evo.screen_atol)
    t_rank = float(cfg.mission.t_target_yr) - float(evo.screen_t_margin_yr)
    params = params._replace(t_target_yr=jnp.asarray(t_rank, dtype=jnp.float64))
    n, G = int(evo.population_size), int(evo.generations)
    # continuation (fixed launch genes released, then narrowed back): cold starts only; a warm start
    # already solves the constrained problem. A resumed run keeps what it started with.
    if resuming:
        state, best, history, elapsed0, continuation = load_checkpoint(run_dir / CHECKPOINT)
    else:
        continuation = any(spec.fixed) and evo.continuation_fraction > 0 and warm is None
    schedule = schedule_of(evo, continuation=continuation)
    if continuation:  # the genomes carry the launch genes (constrain keeps them in the band)
        params = params._replace(ic_fixed=jnp.zeros_like(params.ic_fixed))
    ctx = RunContext(
        cfg=cfg,
        run_dir=run_dir,
        spec=spec,
        static=static,
        params=params,
        schedule=schedule,
        n=n,
        G=G,
        t_rank=t_rank,
        ranking=str(evo.ranking),
        time_bonus_kg_per_yr=float(evo.time_bonus_kg_per_yr),
        checkpoint_every=int(cfg.checkpoint_every),
        progress=bool(evo.progress),
        evaluate=evaluate,
        t0=time.perf_counter(),
    )

    free = [name for name, f in zip(LAUNCH_GENES, spec.fixed) if not f]
    start = f"warm start from {warm_path}" if warm is not None else "cold start"
    if continuation:
        held = ", ".join(nm for nm, f in zip(LAUNCH_GENES, spec.fixed) if f)
        start += (
            f" with continuation ({held} released, back to the configured value by generation "
            f"{int(schedule.release_until)} in {int(schedule.release_steps)} steps)"
        )
    print(
        f"optimize {cfg.case}: population {n}, {G} generations ({n // 2} new genomes each), "
        f"seed {cfg.seed}, "
        f"screening rtol {evo.screen_rtol:g} atol {evo.screen_atol:g}, evolved launch genes: "
        f"{', '.join(free) or 'none'}, {'resuming' if resuming else start}; run dir {run_dir}",
        flush=True,
    )
    if resuming:
        if state.population.shape != (n, spec.length):
            raise ConfigError(
                f"resume={str(run_dir)!r}: checkpoint population {state.population.shape} does not "
                f"match evolution.population_size={n} and the controller layout"
            )
        print(
            f"resumed at generation {int(state.generation)} (best J {_fmt_J(float(best[1]))})",
            flush=True,
        )
        return ctx, RunState(
            ga=state,
            best=best,
            history=tuple(tuple(r) for r in history),
            elapsed0=elapsed0,
            continuation=continuation,
        )
    atomic_write_text(run_dir / CONFIG_FILE, OmegaConf.to_yaml(cfg, resolve=True))
    state = ev.init(
        jax.random.PRNGKey(int(cfg.seed)),
        spec,
        n,
        None if warm is None else jnp.asarray(warm),
        float(cfg.init.copy_fraction),
        float(cfg.init.jitter_sigma),
        ev.release_at(schedule, 0) if continuation else 0.0,
    )
    rs = RunState(
        ga=state,
        best=np.full(N_EXTRA, math.nan),
        history=(),
        elapsed0=0.0,
        continuation=continuation,
    )
    print("compiling the evaluator and evaluating the initial population ...", flush=True)
    pop = state.population
    f0, e0 = _evaluate_all(ctx, pop)
    rs = _advance(ctx, rs, state, pop, f0, e0, time.perf_counter() - ctx.t0)
    checkpoint(ctx, rs)
    return ctx, rs


def finish(ctx: RunContext, rs: RunState, interrupted: bool) -> dict:
    """best_genome.json, history.csv/png, (evolution.report) the report at the converged tolerance
    and (refine.top_k > 0, not interrupted) the refinement; returns the run's numbers."""
    cfg, run_dir, state = ctx.cfg, ctx.run_dir, rs.ga
    wall = elapsed(ctx, rs)
    print(
        f"best J {_fmt_J(float(rs.best[1]))} after {int(state.generation)} generations, "
        f"{_duration(wall)} ({wall:.1f} s)",
        flush=True,
    )
    evo = cfg.evolution
    best = np.asarray(state.best_genome)
    gen = int(state.generation)
    best_payload, J = (float(x) for x in rs.best)
    best_payload = (
        best_payload if J >= FEASIBLE_J else math.nan
    )  # no payload reaches 200 AU in time
    save_genome(
        run_dir / BEST_GENOME,
        best,
        ctx.spec.layout,
        case=cfg.case,
        note=(
            f"sombrero_jax optimize: best of generation {gen} (seed {cfg.seed}, population "
            f"{evo.population_size}, screening rtol {evo.screen_rtol:g}); genes 0-2 are the launch "
            "conditions used"
        ),
        extra={
            "fitness_screen": J,
            "payload_screen_kg": best_payload if math.isfinite(best_payload) else None,
            "ranking": str(evo.ranking),
            "rank_screen": float(state.best_fitness),
            "generation": gen,
            "seed": int(cfg.seed),
            "interrupted": bool(interrupted),
        },
    )
    _write_history(run_dir, rs.history, cfg.case)
    out = {
        "run_dir": str(run_dir),
        "generation": gen,
        "fitness_screen": J,
        "payload_screen_kg": best_payload,
        "interrupted": bool(interrupted),
        "wall_s": wall,
        "fitness": J,
    }
    if evo.report:
        summary = write_report(cfg, best, run_dir)
        print_summary(summary, cfg.case, reference=False)
        out.update(fitness=summary["fitness"], payload_kg=summary["payload_kg"], summary=summary)
        if summary["payload_kg"] is not None and math.isfinite(best_payload) and best_payload != 0:
            out["payload_rel_diff_screen"] = summary["payload_kg"] / best_payload - 1.0
            print(
                f"payload at rtol {cfg.solver.rtol:g}: {summary['payload_kg']:.2f} kg; "
                f"at the screening rtol {evo.screen_rtol:g}: {best_payload:.2f} kg "
                f"({100 * out['payload_rel_diff_screen']:+.4f} %)",
                flush=True,
            )
    print(
        f"wrote {BEST_GENOME}, history.csv, history.png"
        + (", summary.json, trajectory.csv, trajectory.png, controller.png" if evo.report else "")
        + f" to {run_dir}",
        flush=True,
    )
    if int(cfg.refine.top_k) > 0 and not interrupted:
        out["refined"] = _refine_stage(cfg, run_dir, state, ctx.spec)
    return out


def main(cfg: DictConfig, run_dir: str | Path, *, evaluate: Evaluator | None = None) -> dict:
    """Run (or, with resume=RUN_DIR, continue) the GA; returns the best genome's numbers
    (re-simulated at solver.rtol when evolution.report). Ctrl-C checkpoints the last finished
    generation and writes its outputs. ``evaluate``: the batch evaluator (default
    evaluate_batch)."""
    ctx, rs = setup(cfg, run_dir, evaluate_batch if evaluate is None else evaluate)
    interrupted = False
    try:
        while int(rs.ga.generation) < ctx.G:
            rs = generation(ctx, rs)
    except KeyboardInterrupt:
        interrupted = True
        print(
            f"\ninterrupted: checkpoint at generation {int(rs.ga.generation)}; "
            "writing the best genome so far",
            flush=True,
        )
        checkpoint(ctx, rs)
    return finish(ctx, rs, interrupted)
