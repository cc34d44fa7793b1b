"""optimize mode: a strategy of search/ (evolution.strategy: ga, islands, cmaes, portfolio)
driving the batched evaluator, with checkpoints and resume.

Writes into the run directory: best_genome.json (conf/genomes format; genes 0-2 are the
C3 / launch angle / mu_pp actually used, so ``mode=simulate genome=.../best_genome.json``
reproduces it), history.csv / history.png (one row per generation), the report of the
best genome re-simulated at solver.rtol (summary.json, trajectory.csv, *.png),
checkpoint.npz (every ``checkpoint_every`` generations, atomically) and
optimize_config.yaml (the config ``resume=RUN_DIR`` continues with).

The driver is three steps over an explicit, immutable run state::

    ctx, rs = setup(cfg, run_dir, evaluate)      # fresh start (generation 0 evaluated) or resume
    while not done(ctx, rs):
        rs = generation(ctx, rs)                 # one generation (+ its continuation step)
    out = finish(ctx, rs, interrupted=False)     # best_genome.json, history, report, refine

``evaluate`` is the batch evaluator ``(static, params, genomes) -> Metrics`` (default
:func:`sombrero_jax.solve.batch.evaluate_batch`); tests pass their own. The context, the state and
the checkpoint format are app/modes/optimize_state.py's.

Screening margins: the strategy ranks at evolution.screen_rtol against mission.t_target_yr -
evolution.screen_t_margin_yr and, under spacecraft.array.limit=hard, against a perihelion floor of
r(T_max) + evolution.screen_r_margin_AU; the report re-simulates at solver.rtol against the true
t_target_yr and r(T_max). The driver also keeps the ARCHIVE_SIZE best distinct screening-feasible
genomes: should the best still arrive late, end inside r(T_max) or fail otherwise at solver.rtol,
the report is of the best of them that is feasible there, and of none (flagged infeasible, no
payload) when no one is (app/modes/fallback.py).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from omegaconf import DictConfig, OmegaConf

from ...model.fitness import FEASIBLE_J
from ...model.genome import LAUNCH_GENES
from ...search import ga as ev
from ...search.ranking import ranking_fitness
from ...search.refine import refine_top_k
from ...solve.batch import evaluate_batch
from ..adapters import (
    array_of,
    budget_of,
    hold_spec_of,
    make_params,
    refine_problem_of,
    schedule_of,
    screen_floor_AU,
    spec_of,
    static_of,
    strategy_of,
)
from ..files import atomic_write_text, embedding_note, load_genome, save_genome, write_csv
from ..plots import plot_history
from ..report import print_summary, write_report
from ..schema import ConfigError
from ..sweep import choose_warm_start
from .fallback import ARCHIVE_SIZE, feasible_at_solver_rtol, reported_fallback
from .fallback import archived as _archived
from .optimize_state import (
    CHECKPOINT,
    HISTORY_COLUMNS,
    N_EXTRA,
    Evaluator,
    RunContext,
    RunState,
    count_text,
    duration_text,
    history_columns,
    load_checkpoint,
    resume_setup,
    save_checkpoint,
)
from .refine import refine_stage

CONFIG_FILE = "optimize_config.yaml"
BEST_GENOME = "best_genome.json"


# --- the run's clock and schedule --------------------------------------------


def elapsed(ctx: RunContext, rs: RunState) -> float:
    """Seconds spent on the run so far, earlier processes included."""
    return rs.elapsed0 + time.perf_counter() - ctx.t0


def schedule_generation(ctx: RunContext, rs: RunState) -> int:
    """Where the next generation sits on the schedule (explore / exploit, continuation, launch
    hold): its generation for ga / islands, the share of the budget spent times
    ``generations`` for cmaes."""
    if ctx.strategy.generational:
        return int(rs.search.generation) + 1
    return min(ctx.G, rs.evals * ctx.G // max(ctx.budget, 1)) + 1


def spec_at(ctx: RunContext, g: int) -> ev.GenomeSpec:
    """The chromosome's bounds at schedule generation g (the launch hold fixes C3 and angle)."""
    return ctx.hold_spec if ctx.hold_spec is not None and g < ctx.hold_until else ctx.spec


def done(ctx: RunContext, rs: RunState) -> bool:
    """The budget is spent: ga / islands run all generations, and stop earlier only at an
    explicit evolution.budget_evals (their continuation steps re-evaluate beyond the nominal
    budget); cmaes stops at the budget."""
    out_of_evals = rs.evals >= ctx.budget
    if ctx.strategy.generational:
        explicit = int(ctx.cfg.evolution.budget_evals) > 0
        return (explicit and out_of_evals) or int(rs.search.generation) >= ctx.G
    return out_of_evals


# --- checkpoints -------------------------------------------------------------


def checkpoint(ctx: RunContext, rs: RunState) -> None:
    """Save the run state to checkpoint.npz and history.csv (to follow a long run)."""
    save_checkpoint(ctx.run_dir / CHECKPOINT, ctx, rs, elapsed(ctx, rs))
    write_csv(ctx.run_dir / "history.csv", history_columns(rs.history, HISTORY_COLUMNS))


def _resume_setup(cfg: DictConfig) -> tuple[Path, DictConfig]:
    """The run dir to continue and its saved config (authoritative: the same run)."""
    return resume_setup(cfg, "an optimize", CHECKPOINT, CONFIG_FILE)


# --- progress and outputs ----------------------------------------------------


def _fmt_J(J: float) -> str:
    return f"{J:.4f}" if J == 0.0 or abs(J) >= 1e-3 else f"{J:.2e}"


def _progress_line(row: dict, ctx: RunContext, eta_s: float) -> str:
    pay = row["best_payload_kg"]
    pay = f"{pay:7.1f}" if math.isfinite(pay) else "      -"
    gen = f"{int(row['generation']):>5d}" + (f"/{ctx.G}" if ctx.strategy.generational else "")
    return (
        f"gen {gen}  evals {count_text(row['evaluations'])}/{count_text(ctx.budget)}  "
        f"best J {_fmt_J(row['best_J'])}  payload {pay} kg  "
        f"feasible {100 * row['feasible_fraction']:5.1f} %  mean rank {_fmt_J(row['mean_rank'])}  "
        f"{row['evals_per_s']:6.0f} eval/s  ETA {duration_text(eta_s)}"
    )


def _write_history(run_dir: Path, history, case) -> None:
    hist = history_columns(history, HISTORY_COLUMNS)
    write_csv(run_dir / "history.csv", hist)
    plot_history(hist, run_dir / "history.png", title=f"{case or ''} optimisation")


def _refine_stage(cfg, run_dir: Path, population: tuple, spec) -> dict | None:
    """refine.top_k > 0: polish the best distinct feasible genomes of ``population`` = (genomes,
    ranking values) by gradient ascent (mode=refine's core)."""
    k = int(cfg.refine.top_k)
    print(
        f"refining the top {k} feasible genomes "
        f"({cfg.refine.steps} {cfg.refine.optimizer} steps each)",
        flush=True,
    )
    genome, _payload, _ = refine_stage(cfg, *population, run_dir)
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
    """A whole population in two calls of N/2 (as the GA's generations)."""
    if len(pop) == 0:
        return np.zeros(0), np.zeros((0, N_EXTRA))
    m = (len(pop) + 1) // 2
    return tuple(
        np.concatenate(x)
        for x in zip(*(_evaluate(ctx, pop[k * m : (k + 1) * m]) for k in range(2)))
    )


def _best_extra(
    prev_best: float, state: Any, fit_new: np.ndarray, extra_new: np.ndarray, best: np.ndarray
) -> np.ndarray:
    """(payload, J) of the best individual: the just-evaluated row with the highest ranking value
    when the strategy's best improved (the new best is one of them)."""
    if len(fit_new) and float(state.best_fitness) > prev_best:
        fit = np.where(np.isfinite(fit_new), fit_new, 0.0)
        return np.array(extra_new[int(np.argmax(fit))])
    return best


def _history_row(
    ctx: RunContext,
    rs: RunState,
    fit_new: np.ndarray,
    hyper: ev.Hyper,
    evals_per_s: float,
) -> dict:
    """One history row: ``best_J`` is the published J of the best individual, ``*_rank`` the value
    the strategy ranks by (evolution.ranking; equal to J for ``published``, and J >= 4 iff rank >=
    4 for ``shaped``), over the population (ga, islands) or the last generation (cmaes)."""
    fit = ctx.strategy.population(rs.search)[1] if ctx.strategy.generational else fit_new
    fit = np.asarray(fit, dtype=np.float64)
    fit = np.where(np.isfinite(fit), fit, 0.0)
    best_payload, best_J = (float(x) for x in rs.best)
    return dict(
        generation=int(rs.search.generation),
        best_J=best_J,
        best_rank=float(rs.search.best_fitness),
        mean_rank=float(fit.mean()) if fit.size else math.nan,
        best_payload_kg=best_payload if best_J >= FEASIBLE_J else math.nan,
        feasible_fraction=float(np.mean(fit >= FEASIBLE_J)) if fit.size else math.nan,
        evals_per_s=evals_per_s,
        p_m=float(hyper.p_m),
        sigma_m=float(hyper.sigma_m),
        release=float(hyper.release),
        elapsed_s=elapsed(ctx, rs),
        evaluations=float(rs.evals),
    )


def _advance(
    ctx: RunContext,
    rs: RunState,
    pending: Any,
    genomes,
    fit: np.ndarray,
    extra: np.ndarray,
    dt: float,
    hyper: ev.Hyper,
) -> RunState:
    """tell ``pending`` the fitness of ``genomes``; the new best, history row and progress line."""
    told = ctx.strategy.tell(pending, genomes, fit) if len(fit) else pending
    best = _best_extra(float(pending.best_fitness), told, fit, extra, rs.best)
    archive = _archived(ctx, rs.archive, genomes, fit, extra)
    rs = rs._replace(search=told, best=best, evals=rs.evals + len(fit), archive=archive)
    row = _history_row(ctx, rs, fit, hyper, len(fit) / max(dt, 1e-9))
    if ctx.progress:
        left = max(ctx.budget - rs.evals, 0) / max(len(fit), 1)
        if ctx.strategy.generational:
            left = ctx.G - row["generation"]
        eta = rs.gen_time * left if row["generation"] else math.nan
        print(_progress_line(row, ctx, eta), flush=True)
    return rs._replace(history=rs.history + (tuple(row[c] for c in HISTORY_COLUMNS),))


def _continuation_step(ctx: RunContext, rs: RunState, g: int, w: float) -> RunState:
    """Narrow the band of the released launch genes to w before schedule generation g;
    re-evaluate the population (ga, islands; the best so far belongs to the wider band and is
    forgotten)."""
    spec = spec_at(ctx, g)
    state = ctx.strategy.rebase(rs.search, spec, w)
    pop = ctx.strategy.initial(state)
    fit, extra = _evaluate_all(ctx, pop)
    if len(fit):
        state = ctx.strategy.tell(state, pop, fit)
    if ctx.progress:
        lo, hi = (np.asarray(x) for x in ev.release_band(ctx.spec, w))
        band = ", ".join(
            f"{nm} in [{a:.3g}, {b:.3g}]"
            for nm, a, b, f in zip(("C3", "angle", "mu_pp"), lo, hi, ctx.spec.fixed)
            if f
        )
        now = f", best J now {_fmt_J(float(extra[int(np.argmax(fit)), 1]))}" if len(fit) else ""
        print(
            f"continuation before generation {g}: band w = {float(w):.3f} ({band}); population "
            f"re-evaluated{now}",
            flush=True,
        )
    return rs._replace(
        search=state,
        best=_best_extra(-math.inf, state, fit, extra, np.full(N_EXTRA, math.nan)),
        evals=rs.evals + len(fit),
        release=float(w),
        # the wider band's genomes are forgotten (as the strategy's best)
        archive=_archived(ctx, None, pop, fit, extra),
    )


def _polish(ctx: RunContext, rs: RunState) -> RunState:
    """The memetic step: refine the top-k of the population (the refinement objective, a few
    L-BFGS steps), evaluate the best result at the screening tolerance and inject it; its cost
    (evolution.memetic.step_cost_evals per genome and step, plus the re-evaluations) is counted."""
    mem = ctx.cfg.evolution.memetic
    problem, p_refine, p_final = ctx.memetic
    pop, fit = ctx.strategy.population(rs.search)
    k = int(mem.top_k)
    genome, _payload, _ = refine_top_k(problem, pop, fit, p_refine, p_final, k=k)
    cost = k * int(mem.steps) * int(mem.step_cost_evals) + 2 * k
    if genome is None:  # nothing feasible to polish yet: nothing spent
        return rs._replace(polished_at=rs.evals)
    rs, e = _inject(ctx, rs, np.asarray(genome)[None], charged=cost + 1)
    if ctx.progress:
        print(
            f"memetic polish of the top {k} ({mem.steps} steps, {cost + 1} evaluations "
            f"charged): {_fmt_J(float(e[0, 1]))} (best J {_fmt_J(float(rs.best[1]))})",
            flush=True,
        )
    return rs._replace(polished_at=rs.evals)


def _inject(
    ctx: RunContext, rs: RunState, genomes: np.ndarray, charged: int
) -> tuple[RunState, np.ndarray]:
    """Evaluate genomes from outside the strategy's own samples (a memetic polish, a warm start)
    and keep the best of them where it is better; ``charged`` evaluations are counted. Returns
    the state and the genomes' extras (payload kg, published J)."""
    f, e = _evaluate(ctx, genomes)
    prev = float(rs.search.best_fitness)
    state = ctx.strategy.inject(rs.search, genomes, f)
    best = _best_extra(prev, state, f, e, rs.best)
    archive = _archived(ctx, rs.archive, genomes, f, e)
    return rs._replace(search=state, best=best, evals=rs.evals + charged, archive=archive), e


# the generation's operator settings in one dispatch (eagerly, ~15 array operations: 0.12 ms
# against 0.015 ms per generation)
_hyper_at = jax.jit(ev.hyper_at)


def generation(ctx: RunContext, rs: RunState) -> RunState:
    """The next generation: its continuation step (when the band narrows there), ask, evaluate the
    genomes asked for, tell; prints the progress line, adds the history row, checkpoints every
    checkpoint_every generations and when the budget is spent."""
    t = time.perf_counter()
    g = schedule_generation(ctx, rs)
    if rs.continuation:
        w = float(ev.release_at(ctx.schedule, g))
        if w < rs.release:
            rs = _continuation_step(ctx, rs, g, w)
    hyper = _hyper_at(ctx.schedule, g)
    offspring, pending = ctx.strategy.ask(rs.search, spec_at(ctx, g), hyper)
    fit, extra = _evaluate(ctx, offspring)
    dt = time.perf_counter() - t
    rs = rs._replace(
        gen_time=dt if not math.isfinite(rs.gen_time) else 0.8 * rs.gen_time + 0.2 * dt
    )
    rs = _advance(ctx, rs, pending, offspring, fit, extra, dt, hyper)
    mem = ctx.cfg.evolution.memetic
    if ctx.memetic is not None and rs.evals - rs.polished_at >= int(mem.every_evals):
        rs = _polish(ctx, rs)
    if int(rs.search.generation) % ctx.checkpoint_every == 0 or done(ctx, rs):
        checkpoint(ctx, rs)
    return rs


# --- setup and finish --------------------------------------------------------------


def _memetic_problem(cfg: DictConfig) -> tuple:
    """The refinement problem of the memetic polish: evolution.memetic.steps L-BFGS steps from
    each genome itself (one start) at the screening tolerance, quiet, in the band the strategy
    ranks against (under a hard array limit its floor is r(T_max) +
    evolution.screen_r_margin_AU)."""
    evo = cfg.evolution
    problem, p_refine, p_final = refine_problem_of(
        cfg,
        steps=int(evo.memetic.steps),
        n_starts=1,
        rtol=float(evo.screen_rtol),
        atol=float(evo.screen_atol),
        screen=True,
    )
    return dataclasses.replace(problem, progress_every=0), p_refine, p_final


def setup(
    cfg: DictConfig,
    run_dir: str | Path,
    evaluate: Evaluator = evaluate_batch,
    *,
    strategy_for: Callable[[DictConfig, ev.GenomeSpec], Any] | None = None,
) -> tuple[RunContext, RunState]:
    """Resume (cfg.resume: the run's saved config and checkpoint) or start fresh (warm start choice,
    optimize_config.yaml, initial population evaluated, first checkpoint). ``cfg`` is validated
    (by the entry point: the CLI or load_config); a resumed run's saved config is validated here.
    ``strategy_for(cfg, spec)`` builds the strategy from the effective config (default
    adapters.strategy_of; mode=window passes its launch-date islands)."""
    resuming = cfg.resume is not None
    if resuming:
        run_dir, cfg = _resume_setup(cfg)
        if cfg.mode == "window" and strategy_for is None:  # its islands are launch dates
            raise ConfigError(
                f"resume={str(run_dir)!r} is a mode=window run: resume it with mode=window"
            )
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    evo = cfg.evolution
    spec = spec_of(cfg)
    # init.genome, else sweep.warm_start (re-optimised sweeps), else a cold start
    warm_path = None if resuming else choose_warm_start(cfg, run_dir)
    warm, warm_note = None, None
    if warm_path is not None:  # a planar genome under mission.dynamics=3d: flown in 3D
        warm, warm_meta = load_genome(warm_path, spec.layout)
        warm_note = embedding_note(warm_path, warm_meta)
    n, G = int(evo.population_size), int(evo.generations)
    strategy = (strategy_for or strategy_of)(cfg, spec)
    # a strategy with a fixed generation size (the portfolios) is evaluated in buckets of it
    static = static_of(cfg, rows=getattr(strategy, "generation_rows", None))
    # under a hard array limit the stage-1 window's lower edge is r(T_max) + screen_r_margin_AU
    params = make_params(cfg, rtol=evo.screen_rtol, atol=evo.screen_atol, screen=True)
    t_rank = float(cfg.mission.t_target_yr) - float(evo.screen_t_margin_yr)
    params = params._replace(t_target_yr=jnp.asarray(t_rank, dtype=jnp.float64))
    # continuation (fixed launch genes released, then narrowed back) and the launch hold (free C3 /
    # angle held at 0 first): cold starts only; a warm start already solves the constrained
    # problem. A resumed run keeps what it started with.
    if resuming:
        rs = load_checkpoint(run_dir / CHECKPOINT, strategy)
        continuation, hold = rs.continuation, rs.hold
    else:
        continuation = any(spec.fixed) and evo.continuation_fraction > 0 and warm is None
        hold = warm is None
    schedule = schedule_of(evo, continuation=continuation)
    hold_spec = hold_spec_of(cfg, spec) if hold else None
    if continuation or hold_spec is not None:  # the genomes carry the launch genes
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
        strategy=strategy,
        budget=budget_of(evo),
        hold_spec=hold_spec,
        hold_until=round(float(evo.launch_hold_fraction) * G) + 1 if hold_spec else 0,
        memetic=_memetic_problem(cfg) if int(evo.memetic.every_evals) > 0 else None,
        r_floor_AU=screen_floor_AU(cfg),
        archive_size=ARCHIVE_SIZE if cfg.mode == "optimize" else 0,
    )

    free = [name for name, f in zip(LAUNCH_GENES, spec.fixed) if not f]
    start = f"warm start from {warm_path}" if warm is not None else "cold start"
    if continuation:
        held = ", ".join(nm for nm, f in zip(LAUNCH_GENES, spec.fixed) if f)
        start += (
            f" with continuation ({held} released, back to the configured value by generation "
            f"{int(schedule.release_until)} in {int(schedule.release_steps)} steps)"
        )
    if hold_spec is not None:
        held = ", ".join(
            nm for nm, f, h in zip(LAUNCH_GENES, spec.fixed, hold_spec.fixed) if h and not f
        )
        start += f", {held} held at 0 for the first {evo.launch_hold_fraction:g} of the budget"
    what = strategy.describe()
    if strategy.generational:
        what += f", {G} generations ({n // 2} new genomes each)"
    print(
        f"optimize {cfg.case} ({evo.strategy}): {what}, budget {ctx.budget} evaluations, "
        f"seed {cfg.seed}, "
        f"screening rtol {evo.screen_rtol:g} atol {evo.screen_atol:g}, evolved launch genes: "
        f"{', '.join(free) or 'none'}, {'resuming' if resuming else start}; run dir {run_dir}",
        flush=True,
    )
    if math.isfinite(ctx.r_floor_AU):
        r_T = array_of(cfg).r_T_AU
        print(
            "hard array limit: ranked against a perihelion floor of "
            f"{float(params.r_min_lo_AU):.6f} AU (r(T_max) = {r_T:.6f} AU + "
            f"evolution.screen_r_margin_AU = {ctx.r_floor_AU - r_T:g}); reported at rtol "
            f"{cfg.solver.rtol:g} against r(T_max)",
            flush=True,
        )
    if warm_note:
        print(warm_note, flush=True)
    if resuming:
        print(
            f"resumed at generation {int(rs.search.generation)} "
            f"(best J {_fmt_J(float(rs.best[1]))})",
            flush=True,
        )
        return ctx, rs
    atomic_write_text(run_dir / CONFIG_FILE, OmegaConf.to_yaml(cfg, resolve=True))
    w0 = float(ev.release_at(schedule, 0)) if continuation else 0.0
    state = strategy.init(
        jax.random.PRNGKey(int(cfg.seed)),
        None if warm is None else jnp.asarray(warm),
        w0,
        spec_at(ctx, 1),
    )
    rs = RunState(
        search=state,
        best=np.full(N_EXTRA, math.nan),
        history=(),
        elapsed0=0.0,
        continuation=continuation,
        hold=hold_spec is not None,
        release=w0,
    )
    print("compiling the evaluator and evaluating the initial population ...", flush=True)
    pop = strategy.initial(state)
    if len(pop):  # cmaes evaluates nothing before its first generation
        f0, e0 = _evaluate_all(ctx, pop)
        rs = _advance(
            ctx, rs, state, pop, f0, e0, time.perf_counter() - ctx.t0, ev.hyper_at(schedule, 0)
        )
    elif warm is not None:
        # cmaes / portfolio sample around a warm start but never evaluate it: evaluate and keep
        # it (one evaluation), so that a warm-started run never ends below its start
        genome = np.asarray(ev.constrain(spec_at(ctx, 1), jnp.asarray(warm)[None], w0))
        rs, _ = _inject(ctx, rs, genome, charged=1)
    checkpoint(ctx, rs)
    return ctx, rs


def _save_best(
    ctx: RunContext, rs: RunState, genome: np.ndarray, payload: float, J: float, rank: float,
    interrupted: bool, **extra: Any,
) -> None:  # fmt: skip
    """best_genome.json of the run (its screening numbers with it)."""
    cfg, evo = ctx.cfg, ctx.cfg.evolution
    gen = int(rs.search.generation)
    save_genome(
        ctx.run_dir / BEST_GENOME,
        genome,
        ctx.spec.layout,
        case=cfg.case,
        note=(
            f"sombrero_jax optimize ({evo.strategy}): best of generation {gen} (seed {cfg.seed}, "
            + (
                f"population {evo.population_size}"
                if ctx.strategy.generational
                else f"{rs.evals} evaluations"
            )
            + f", screening rtol {evo.screen_rtol:g}); genes 0-2 are the launch conditions used"
        ),
        extra={
            "fitness_screen": J,
            "payload_screen_kg": payload if math.isfinite(payload) else None,
            "ranking": str(evo.ranking),
            "rank_screen": rank,
            "generation": gen,
            "evaluations": int(rs.evals),
            "strategy": str(evo.strategy),
            "seed": int(cfg.seed),
            "interrupted": bool(interrupted),
            **extra,
        },
    )


class _Reported(NamedTuple):
    """The genome a run reports: its screening payload (nan: not feasible) and J, its ranking
    value, its report at solver.rtol (None without evolution.report), and the archive index it
    was taken from (None: the strategy's best)."""

    genome: np.ndarray
    payload_screen_kg: float
    J: float
    rank: float
    summary: dict | None
    fallback: int | None


def _fall_back_if_late(ctx: RunContext, rs: RunState, rep: _Reported, interrupted) -> _Reported:
    """rep, or (the archive on, rep infeasible at solver.rtol: late, or inside r(T_max)) the
    best archived genome that is feasible there, with best_genome.json and the report rewritten
    for it. With none feasible, rep (its report flagged infeasible)."""
    cfg = ctx.cfg
    if ctx.archive_size <= 0:
        return rep
    if rep.summary is not None:
        feasible, why = rep.summary["feasible"], rep.summary["infeasible_reason"]
    else:
        feasible, why = feasible_at_solver_rtol(ctx, rep.genome)
    if feasible:
        return rep
    fallback = reported_fallback(ctx, rs)
    arc = rs.archive
    if fallback is None:
        print(
            f"the best genome is not feasible at rtol {cfg.solver.rtol:g} ({why}), nor is "
            f"any of the {0 if arc is None else len(arc.rank)} archived "
            "screening-feasible genomes: the report is of an infeasible trajectory, no "
            "payload",
            flush=True,
        )
        return rep
    i, _ = fallback
    genome = np.asarray(arc.genomes[i])
    payload, J = (float(x) for x in arc.extra[i])
    rank = float(arc.rank[i])
    print(
        f"the best genome is not feasible at rtol {cfg.solver.rtol:g} ({why}): "
        f"reporting archived genome {i + 1} of {len(arc.rank)}, the best feasible there",
        flush=True,
    )
    _save_best(
        ctx, rs, genome, payload, J, rank, interrupted,
        reported_fallback={"archive_index": i, "best_infeasible_reason": why},
    )  # fmt: skip
    summary = write_report(cfg, genome, ctx.run_dir) if rep.summary is not None else None
    return _Reported(genome, payload, J, rank, summary, i)


def finish(ctx: RunContext, rs: RunState, interrupted: bool) -> dict:
    """best_genome.json, history.csv/png, (evolution.report) the report at the converged tolerance
    and (refine.top_k > 0, not interrupted) the refinement; returns the run's numbers.

    A best genome that is not feasible at solver.rtol (it arrives late there, or ends inside
    r(T_max)) gives way to the best archived genome that is: best_genome.json and the report are
    of that one (``reported_fallback``); with none feasible the report is of the best, flagged
    infeasible, and ``payload_kg`` is None."""
    cfg, run_dir, state = ctx.cfg, ctx.run_dir, rs.search
    wall = elapsed(ctx, rs)
    print(
        f"best J {_fmt_J(float(rs.best[1]))} after {int(state.generation)} generations and "
        f"{rs.evals} evaluations, "
        f"{duration_text(wall)} ({wall:.1f} s)",
        flush=True,
    )
    evo = cfg.evolution
    best = np.asarray(state.best_genome)
    gen = int(state.generation)
    best_payload, J = (float(x) for x in rs.best)
    best_payload = (
        best_payload if J >= FEASIBLE_J else math.nan
    )  # no payload reaches 200 AU in time
    rank = float(state.best_fitness)
    _save_best(ctx, rs, best, best_payload, J, rank, interrupted)
    _write_history(run_dir, rs.history, cfg.case)
    out = {
        "run_dir": str(run_dir),
        "generation": gen,
        "evaluations": int(rs.evals),
        "fitness_screen": J,
        "payload_screen_kg": best_payload,
        "interrupted": bool(interrupted),
        "wall_s": wall,
        "fitness": J,
    }
    reported = _fall_back_if_late(
        ctx,
        rs,
        _Reported(
            best,
            best_payload,
            J,
            rank,
            write_report(cfg, best, run_dir) if evo.report else None,
            fallback=None,
        ),
        interrupted,
    )
    best, best_payload, J, rank_reported, summary, fallback = reported
    if ctx.archive_size > 0:
        out.update(fitness_screen=J, payload_screen_kg=best_payload)
        out["reported_fallback"] = fallback is not None
    if summary is not None:
        print_summary(summary, cfg.case, reference=False)
        payload = summary["payload_kg"] if summary["feasible"] or not ctx.archive_size else None
        out.update(fitness=summary["fitness"], payload_kg=payload, summary=summary)
        if payload is not None and math.isfinite(best_payload) and best_payload != 0:
            out["payload_rel_diff_screen"] = payload / best_payload - 1.0
            print(
                f"payload at rtol {cfg.solver.rtol:g}: {payload:.2f} kg; "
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
        population = ctx.strategy.population(state)
        if out.get("reported_fallback"):  # the strategy's best is infeasible at solver.rtol
            population = (best[None], np.asarray([rank_reported]))
        out["refined"] = _refine_stage(cfg, run_dir, population, ctx.spec)
    return out


def main(cfg: DictConfig, run_dir: str | Path, *, evaluate: Evaluator | None = None) -> dict:
    """Run (or, with resume=RUN_DIR, continue) the GA; returns the best genome's numbers
    (re-simulated at solver.rtol when evolution.report). Ctrl-C checkpoints the last finished
    generation and writes its outputs. ``evaluate``: the batch evaluator (default
    evaluate_batch)."""
    ctx, rs = setup(cfg, run_dir, evaluate_batch if evaluate is None else evaluate)
    interrupted = False
    try:
        while not done(ctx, rs):
            rs = generation(ctx, rs)
    except KeyboardInterrupt:
        interrupted = True
        print(
            f"\ninterrupted: checkpoint at generation {int(rs.search.generation)}; "
            "writing the best genome so far",
            flush=True,
        )
        checkpoint(ctx, rs)
    return finish(ctx, rs, interrupted)
