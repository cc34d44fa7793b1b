"""optimize mode: the GA of evolution.py driving the batched evaluator, with checkpoints and resume.

Writes into the run directory: best_genome.json (conf/genomes format; genes 0-2 are the
C3 / launch angle / mu_pp actually used, so ``mode=simulate genome=.../best_genome.json``
reproduces it), history.csv / history.png (one row per generation), the report of the
best genome re-simulated at solver.rtol (summary.json, trajectory.csv, *.png),
checkpoint.npz (every ``checkpoint_every`` generations, atomically) and
optimize_config.yaml (the config ``resume=RUN_DIR`` continues with).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from omegaconf import DictConfig, OmegaConf

from . import evolution as ev
from .config import ConfigError, validate
from .evaluate import evaluate_batch, static_of
from .fitness import ranking_fitness
from .genome import load_genome, save_genome
from .io import atomic_write_text, write_csv
from .params import make_params
from .sweep import choose_warm_start

CHECKPOINT = "checkpoint.npz"
CONFIG_FILE = "optimize_config.yaml"
BEST_GENOME = "best_genome.json"
HISTORY_COLUMNS = (
    "generation", "best_J", "best_rank", "mean_rank", "best_payload_kg", "feasible_fraction", "evals_per_s",
    "p_m", "sigma_m", "release", "elapsed_s",
)
# per individual, besides the ranking value the GA keeps: payload (kg) and the published J
N_EXTRA = 2
LAUNCH_GENES = ("C3", "launch angle", "mu_pp")  # genes 0-2
FEASIBLE_J = 4.0  # J >= 4: all four trajectory stages passed (MODEL.md section 6)
_CHECKPOINT_VERSION = 2


# --- checkpoints -------------------------------------------------------------


def save_checkpoint(path: Path, state: ev.GAState, *, best: np.ndarray, history: list, elapsed_s: float,
                    continuation: bool = False) -> None:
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
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path) -> tuple[ev.GAState, np.ndarray, list, float, bool]:
    """(state, best (payload, J), history rows, elapsed seconds, continuation on) of a checkpoint
    written by save_checkpoint."""
    with np.load(path) as z:
        if int(z["version"]) != _CHECKPOINT_VERSION:
            raise ConfigError(f"resume={str(path.parent)!r}: checkpoint version {int(z['version'])} is not "
                              f"{_CHECKPOINT_VERSION}")
        state = ev.GAState(**{f: jnp.asarray(z[f]) for f in ev.GAState._fields})
        return (state, np.array(z["best"]), [list(r) for r in z["history"]], float(z["elapsed_s"]),
                bool(z["continuation"]))


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _resume_setup(cfg: DictConfig) -> tuple[Path, DictConfig]:
    """The run dir to continue and its saved config (authoritative: the run must stay the same run)."""
    run_dir = Path(str(cfg.resume)).expanduser()
    if not (run_dir / CHECKPOINT).is_file() or not (run_dir / CONFIG_FILE).is_file():
        raise ConfigError(f"resume={str(cfg.resume)!r}: not an optimize run dir (needs {CHECKPOINT} and {CONFIG_FILE})")
    saved = OmegaConf.load(run_dir / CONFIG_FILE)
    now = _flat(OmegaConf.to_container(cfg, resolve=True))
    old = _flat(OmegaConf.to_container(saved, resolve=True))
    ignored = sorted(k for k in now if k != "resume" and k in old and now[k] != old[k])
    if ignored:
        print("resume: continuing with the run's saved config; ignoring " +
              ", ".join(f"{k}={now[k]!r} (run: {old[k]!r})" for k in ignored), flush=True)
    validate(saved)
    return run_dir, saved


# --- progress and outputs ----------------------------------------------------


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "-"
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def _fmt_J(J: float) -> str:
    return f"{J:.4f}" if J == 0.0 or abs(J) >= 1e-3 else f"{J:.2e}"


def _progress_line(row: dict, generations: int, eta_s: float) -> str:
    pay = row["best_payload_kg"]
    pay = f"{pay:7.1f}" if math.isfinite(pay) else "      -"
    return (f"gen {int(row['generation']):>5d}/{generations}  best J {_fmt_J(row['best_J'])}  payload {pay} kg  "
            f"feasible {100 * row['feasible_fraction']:5.1f} %  mean rank {_fmt_J(row['mean_rank'])}  "
            f"{row['evals_per_s']:6.0f} eval/s  ETA {_duration(eta_s)}")


def _history_dict(history: list) -> dict[str, np.ndarray]:
    h = np.asarray(history, dtype=np.float64).reshape(-1, len(HISTORY_COLUMNS))
    return {c: h[:, i] for i, c in enumerate(HISTORY_COLUMNS)}


def _write_history(run_dir: Path, history: list, case) -> None:
    from .plots import plot_history

    hist = _history_dict(history)
    write_csv(run_dir / "history.csv", hist)
    plot_history(hist, run_dir / "history.png", title=f"{case or ''} optimisation")


def _finish(cfg, run_dir: Path, state: ev.GAState, best_extra: np.ndarray, history: list, *,
            interrupted: bool, wall_s: float) -> dict:
    """best_genome.json, history.csv/png and (evolution.report) the report at the converged tolerance."""
    evo = cfg.evolution
    spec = ev.spec_of(cfg)
    best = np.asarray(state.best_genome)
    gen = int(state.generation)
    best_payload, J = (float(x) for x in best_extra)
    best_payload = best_payload if J >= FEASIBLE_J else math.nan  # no payload reaches 200 AU in time
    save_genome(
        run_dir / BEST_GENOME, best, spec.layout, case=cfg.case,
        note=(f"sombrero_jax optimize: best of generation {gen} (seed {cfg.seed}, population "
              f"{evo.population_size}, screening rtol {evo.screen_rtol:g}); genes 0-2 are the launch "
              "conditions used"),
        extra={"fitness_screen": J, "payload_screen_kg": best_payload if math.isfinite(best_payload) else None,
               "ranking": str(evo.ranking), "rank_screen": float(state.best_fitness), "generation": gen,
               "seed": int(cfg.seed), "interrupted": bool(interrupted)},
    )
    _write_history(run_dir, history, cfg.case)
    out = {"run_dir": str(run_dir), "generation": gen, "fitness_screen": J, "payload_screen_kg": best_payload,
           "interrupted": bool(interrupted), "wall_s": wall_s, "fitness": J}
    if evo.report:
        from .report import print_summary, write_report

        summary = write_report(cfg, best, run_dir)
        print_summary(summary, cfg.case, reference=False)
        out.update(fitness=summary["fitness"], payload_kg=summary["payload_kg"], summary=summary)
        if summary["payload_kg"] is not None and math.isfinite(best_payload) and best_payload != 0:
            out["payload_rel_diff_screen"] = summary["payload_kg"] / best_payload - 1.0
            print(f"payload at rtol {cfg.solver.rtol:g}: {summary['payload_kg']:.2f} kg; at the screening "
                  f"rtol {evo.screen_rtol:g}: {best_payload:.2f} kg ({100 * out['payload_rel_diff_screen']:+.4f} %)",
                  flush=True)
    print(f"wrote {BEST_GENOME}, history.csv, history.png" + (", summary.json, trajectory.csv, trajectory.png, "
          "controller.png" if evo.report else "") + f" to {run_dir}", flush=True)
    if int(cfg.refine.top_k) > 0 and not interrupted:
        out["refined"] = _refine_stage(cfg, run_dir, state, spec)
    return out


def _refine_stage(cfg, run_dir: Path, state: ev.GAState, spec) -> dict | None:
    """refine.top_k > 0: polish the best distinct feasible genomes by gradient ascent (mode=refine's core)."""
    from .refine import refine_top_k
    from .report import print_summary, write_report

    k = int(cfg.refine.top_k)
    print(f"refining the top {k} feasible genomes ({cfg.refine.steps} {cfg.refine.optimizer} steps each)", flush=True)
    genome, payload, _ = refine_top_k(cfg, np.asarray(state.population), np.asarray(state.fitness), run_dir)
    if genome is None:
        print("no feasible genome to refine", flush=True)
        return None
    save_genome(run_dir / "refined_genome.json", genome, spec.layout, case=cfg.case,
                note=f"sombrero_jax optimize + refine (top {k}); genes 0-2 are the launch conditions used")
    summary = write_report(cfg, genome, run_dir, label="refined")
    print_summary(summary, cfg.case, reference=False)
    print(f"wrote refined_genome.json, refined_summary.json, refine_history.csv/png to {run_dir}", flush=True)
    return summary


# --- the run -----------------------------------------------------------------


def _best_extra(prev_best: float, state: ev.GAState, extra_new: np.ndarray, best: np.ndarray) -> np.ndarray:
    """(payload, J) of the best individual: taken from the just-evaluated rows (the last
    len(extra_new)) when one of them became the best."""
    fit = np.asarray(state.fitness)
    i, n, m = int(np.argmax(fit)), fit.size, extra_new.shape[0]
    return np.array(extra_new[i - (n - m)]) if fit[i] > prev_best and i >= n - m else best


def _history_row(state: ev.GAState, hyper: ev.Hyper, best: np.ndarray, evals_per_s: float, elapsed_s: float
                 ) -> dict:
    """One history row: ``best_J`` is the published J of the best individual, ``*_rank`` the value the
    GA ranks by (evolution.ranking; equal to J for ``published``, and J >= 4 iff rank >= 4 for ``shaped``)."""
    fit = np.asarray(state.fitness)
    best_payload, best_J = (float(x) for x in best)
    return dict(generation=int(state.generation), best_J=best_J, best_rank=float(state.best_fitness),
                mean_rank=float(fit.mean()), best_payload_kg=best_payload if best_J >= FEASIBLE_J else math.nan,
                feasible_fraction=float(np.mean(fit >= FEASIBLE_J)), evals_per_s=evals_per_s,
                p_m=float(hyper.p_m), sigma_m=float(hyper.sigma_m), release=float(hyper.release), elapsed_s=elapsed_s)


def main(cfg: DictConfig, run_dir: Path) -> dict:
    """Run (or, with resume=RUN_DIR, continue) the GA; returns the best genome's numbers
    (re-simulated at solver.rtol when evolution.report)."""
    validate(cfg)
    resuming = cfg.resume is not None
    if resuming:
        run_dir, cfg = _resume_setup(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    evo = cfg.evolution
    spec = ev.spec_of(cfg)
    # init.genome, else sweep.warm_start (re-optimised sweeps), else a cold start
    warm_path = None if resuming else choose_warm_start(cfg, run_dir)
    warm = None if warm_path is None else load_genome(warm_path, spec.layout)[0]
    static = static_of(cfg)
    params = make_params(cfg, rtol=evo.screen_rtol, atol=evo.screen_atol)
    t_rank = float(cfg.mission.t_target_yr) - float(evo.screen_t_margin_yr)
    params = params._replace(t_target_yr=jnp.asarray(t_rank, dtype=jnp.float64))
    n, G = int(evo.population_size), int(evo.generations)
    m = n // 2
    # continuation (fixed launch genes released, then narrowed back): cold starts only; a warm start
    # already solves the constrained problem. A resumed run keeps what it started with.
    if resuming:
        state, best, history, elapsed0, continuation = load_checkpoint(run_dir / CHECKPOINT)
    else:
        continuation = any(spec.fixed) and evo.continuation_fraction > 0 and warm is None
    schedule = ev.schedule_of(evo, continuation=continuation)
    if continuation:  # the genomes carry the launch genes (constrain keeps them in the band)
        params = params._replace(ic_fixed=jnp.zeros_like(params.ic_fixed))

    def evaluate(genomes):
        """(ranking value (M,), extras (M, 2) = payload kg, published J) of genomes (M, L)."""
        out = evaluate_batch(static, params, genomes)
        rank = ranking_fitness(out, t_target_yr=t_rank, kind=str(evo.ranking),
                               time_bonus_kg_per_yr=float(evo.time_bonus_kg_per_yr))
        return np.asarray(rank), np.stack([np.asarray(out["payload_kg"]), np.asarray(out["fitness"])], axis=1)

    t0 = time.perf_counter()
    elapsed = lambda: elapsed0 + time.perf_counter() - t0  # noqa: E731

    def checkpoint():
        save_checkpoint(run_dir / CHECKPOINT, state, best=best, history=history, elapsed_s=elapsed(),
                        continuation=continuation)
        write_csv(run_dir / "history.csv", _history_dict(history))  # to follow a long run

    def evaluate_all(pop):
        """The whole population in two calls of N/2 (the shape every generation uses: one compile)."""
        return tuple(np.concatenate(x) for x in zip(*(evaluate(pop[k * m:(k + 1) * m]) for k in range(2))))

    def continuation_step(state, g):
        """Narrow the band of the released launch genes before generation g; re-evaluate everyone."""
        w = ev.release_at(schedule, g)
        state = ev.rebase(state, spec, w)
        fit, extra = evaluate_all(state.population)
        state = ev.tell(state, state.population, jnp.asarray(fit))
        if evo.progress:
            lo, hi = (np.asarray(x) for x in ev.release_band(spec, w))
            band = ", ".join(f"{nm} in [{a:.3g}, {b:.3g}]" for nm, a, b, f in
                             zip(("C3", "angle", "mu_pp"), lo, hi, spec.fixed) if f)
            print(f"continuation before generation {g}: band w = {float(w):.3f} ({band}); population "
                  f"re-evaluated, best J now {_fmt_J(float(extra[int(np.argmax(fit)), 1]))}", flush=True)
        return state, _best_extra(-math.inf, state, extra, np.full(N_EXTRA, math.nan))

    def advance(state, genomes, fit, extra, best, dt):
        """tell + bookkeeping: (state, best individual's (payload, J))."""
        told = ev.tell(state, genomes, jnp.asarray(fit))
        best = _best_extra(float(state.best_fitness), told, extra, best)
        row = _history_row(told, ev.hyper_at(schedule, int(told.generation)), best, len(fit) / max(dt, 1e-9),
                           elapsed())
        history.append([row[c] for c in HISTORY_COLUMNS])
        if evo.progress:
            eta = gen_time * (G - row["generation"]) if row["generation"] else math.nan
            print(_progress_line(row, G, eta), flush=True)
        return told, best

    free = [name for name, f in zip(LAUNCH_GENES, spec.fixed) if not f]
    start = f"warm start from {warm_path}" if warm is not None else "cold start"
    if continuation:
        held = ", ".join(nm for nm, f in zip(LAUNCH_GENES, spec.fixed) if f)
        start += (f" with continuation ({held} released, back to the configured value by generation "
                  f"{int(schedule.release_until)} in {int(schedule.release_steps)} steps)")
    print(f"optimize {cfg.case}: population {n}, {G} generations ({m} new genomes each), seed {cfg.seed}, "
          f"screening rtol {evo.screen_rtol:g} atol {evo.screen_atol:g}, evolved launch genes: "
          f"{', '.join(free) or 'none'}, {'resuming' if resuming else start}; run dir {run_dir}", flush=True)
    gen_time = math.nan
    if resuming:
        if state.population.shape != (n, spec.length):
            raise ConfigError(f"resume={str(run_dir)!r}: checkpoint population {state.population.shape} does not "
                              f"match evolution.population_size={n} and the controller layout")
        print(f"resumed at generation {int(state.generation)} (best J {_fmt_J(float(best[1]))})",
              flush=True)
    else:
        atomic_write_text(run_dir / CONFIG_FILE, OmegaConf.to_yaml(cfg, resolve=True))
        history, best, elapsed0 = [], np.full(N_EXTRA, math.nan), 0.0
        state = ev.init(jax.random.PRNGKey(int(cfg.seed)), spec, n, None if warm is None else jnp.asarray(warm),
                        float(cfg.init.copy_fraction), float(cfg.init.jitter_sigma),
                        ev.release_at(schedule, 0) if continuation else 0.0)
        print("compiling the evaluator and evaluating the initial population ...", flush=True)
        pop = state.population
        f0, e0 = evaluate_all(pop)
        state, best = advance(state, pop, f0, e0, best, time.perf_counter() - t0)
        checkpoint()

    interrupted = False
    try:
        while int(state.generation) < G:
            t = time.perf_counter()
            g = int(state.generation) + 1
            if continuation and bool(ev.narrows_at(schedule, g)):
                state, best = continuation_step(state, g)
            offspring, pending = ev.ask(state, spec, ev.hyper_at(schedule, g))
            fit, extra = evaluate(offspring)
            dt = time.perf_counter() - t
            gen_time = dt if not math.isfinite(gen_time) else 0.8 * gen_time + 0.2 * dt
            state, best = advance(pending, offspring, fit, extra, best, dt)
            if g % int(cfg.checkpoint_every) == 0 or g == G:
                checkpoint()
    except KeyboardInterrupt:
        interrupted = True
        print(f"\ninterrupted: checkpoint at generation {int(state.generation)}; writing the best genome so far",
              flush=True)
        checkpoint()
    wall = elapsed()
    print(f"best J {_fmt_J(float(best[1]))} after {int(state.generation)} generations, "
          f"{_duration(wall)} ({wall:.1f} s)", flush=True)
    return _finish(cfg, run_dir, state, best, history, interrupted=interrupted, wall_s=wall)
