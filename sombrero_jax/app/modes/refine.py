"""refine mode: gradient refinement (search/refine.py) of a genome file, and the refinement stage
of mode=optimize (refine.top_k > 0).

mode=refine writes into the run directory: refined_genome.json (conf/genomes format),
refine_history.csv / refine_history.png (one row per iteration and start), the report of
the refined genome at solver.rtol (summary.json, trajectory.csv, *.png) and refine_summary.json
(the report plus the before/after numbers), and prints a before/after table.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...search.refine import refine_genomes, refine_top_k
from ..adapters import layout_of, refine_problem_of
from ..evaluate import evaluate_population
from ..files import embedding_note, load_genome, save_genome, write_csv, write_json
from ..plots import plot_refine_history
from ..report import write_report
from ..schema import resolve_genome_path, validate_launch_genes

if TYPE_CHECKING:
    import jax
    from omegaconf import DictConfig

TABLE_ROWS = (
    ("payload_kg", "{:12.2f}"),
    ("t_200AU_yr", "{:12.4f}"),
    ("r_min_AU", "{:12.5f}"),
    ("fitness", "{:12.5f}"),
)


def _write_history(hist: dict, run_dir: Path, cfg, *, title: str) -> None:
    """refine_history.csv (the per-iteration columns) and refine_history.png (t_200AU target in yr,
    r_min band in AU marked)."""
    write_csv(run_dir / "refine_history.csv", {k: v for k, v in hist.items() if k != "final"})
    target, band = float(cfg.mission.t_target_yr), hist["final"]["r_min_band_AU"]
    plot_refine_history(
        hist, run_dir / "refine_history.png", target_yr=target, band=band, title=title
    )


def refine_stage(
    cfg: DictConfig,
    population: np.ndarray | jax.Array,
    fitness: np.ndarray | jax.Array,
    run_dir: str | Path | None = None,
) -> tuple[np.ndarray | None, float, dict]:
    """Refinement stage of mode=optimize: refine the top refine.top_k distinct feasible genomes of a
    population (N, L) with fitness (N,); with `run_dir` also write refine_history.csv / .png there.

    Returns (best genome (L,) of the refined and unrefined ones, its exact-model payload (kg),
    the history); (None, nan, {}) when top_k = 0 or no genome is feasible.
    """
    problem, p_refine, p_final = refine_problem_of(cfg)
    k = int(cfg.refine.top_k)
    genome, payload, hist = refine_top_k(problem, population, fitness, p_refine, p_final, k=k)
    if genome is None:
        return None, math.nan, {}
    if run_dir is not None:
        n = int(np.size(hist["final"]["after"]["payload_kg"]))
        _write_history(hist, Path(run_dir), cfg, title=f"{cfg.case}: refinement of the top {n}")
    return genome, payload, hist


def main(cfg: DictConfig, run_dir: str | Path) -> dict:
    """mode=refine: refine the genome file `genome=` (default: the case's published genome).

    Returns the refined genome's summary plus payload_before_kg / payload_after_kg / gain_kg (kg),
    t_200AU_before_yr, r_min_before_AU, fitness_before, improved and refine_seconds.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    layout = layout_of(cfg)
    path = resolve_genome_path(cfg)
    genome, meta = load_genome(path, layout)
    note = embedding_note(path, meta)
    if note:
        print(note, flush=True)
    validate_launch_genes(cfg, genome, source=f"genome={path.name}")
    rf = cfg.refine
    print(
        f"refining {path} ({cfg.case}): {rf.optimizer}, {rf.steps} steps x {rf.n_starts} starts, "
        f"objective {rf.objective}",
        flush=True,
    )
    problem, p_refine, p_final = refine_problem_of(cfg)
    refined, hist = refine_genomes(problem, genome[None, :], p_refine, p_final)
    fin = hist["final"]
    b = {k: float(v[0]) for k, v in fin["before"].items()}
    a = {k: float(v[0]) for k, v in fin["after"].items()}
    res = evaluate_population(cfg, refined)
    ic = {
        "C3_km2_s2": float(res.c3_km2_s2[0]),
        "launch_angle_rad": float(res.launch_angle_rad[0]),
        "mu_pp": float(res.mu_pp[0]),
    }
    note = (
        f"Gradient-refined ({rf.optimizer}, {rf.steps} steps, {rf.n_starts} starts, objective "
        f"{rf.objective}) from {path.name}; exact model at rtol = atol = {cfg.solver.rtol:g}: "
        f"payload {b['payload_kg']:.2f} -> {a['payload_kg']:.2f} kg."
    )
    save_genome(
        run_dir / "refined_genome.json",
        refined[0],
        layout,
        case=cfg.case,
        note=note,
        fixed_initial_conditions=ic,
        extra={"refined_from": str(path), "before": b, "after": a},
    )
    _write_history(
        hist,
        run_dir,
        cfg,
        title=f"{cfg.case}: refinement of {path.name} "
        f"({b['payload_kg']:.1f} -> {a['payload_kg']:.1f} kg)",
    )
    summary = write_report(cfg, refined[0], run_dir)
    out = dict(summary)
    out.update(
        payload_before_kg=b["payload_kg"],
        payload_after_kg=a["payload_kg"],
        gain_kg=a["payload_kg"] - b["payload_kg"],
        t_200AU_before_yr=b["t_200AU_yr"],
        r_min_before_AU=b["r_min_AU"],
        fitness_before=b["fitness"],
        improved=bool(fin["improved"][0]),
        refine_seconds=float(fin["seconds"]),
    )
    write_json(run_dir / "refine_summary.json", out)
    print(f"{'':22s}{'before':>12s}{'after':>12s}")
    for k, f in TABLE_ROWS:
        print(f"{k:22s}" + f.format(b[k]) + f.format(a[k]))
    print(
        "wrote refined_genome.json, refine_history.csv/png, refine_summary.json, summary.json, "
        f"trajectory.csv/png, controller.png to {run_dir}",
        flush=True,
    )
    return out


__all__ = ["main", "refine_stage"]
