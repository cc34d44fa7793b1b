"""sensitivity mode: closed-form payload map and alpha_EPS thresholds of one reference trajectory.

``python -m sombrero_jax.run +case=direct mode=sensitivity`` evaluates the reference
(cfg.genome, or the case's published genome, at solver.rtol) and writes into the run
directory sensitivity_map.png, sensitivity_grid.csv and sensitivity.json. The closed
form itself is :mod:`sombrero_jax.search.sensitivity` (MODEL.md section 8).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from ...model.fitness import FEASIBLE_J
from ...model.reference import PAPER, PUBLISHED_DESIGN
from ...search.sensitivity import (
    PUBLISHED_THRESHOLDS,
    Reference,
    SensitivityError,
    format_thresholds,
    paper_reference,
    payload_grid,
    reference_from_summary,
    threshold_key,
    thresholds,
)
from ..adapters import layout_of
from ..files import load_genome, write_csv, write_json
from ..plots import plot_map
from ..report import summarize
from ..schema import ConfigError, published_genome_path, resolve_genome_path, validate_launch_genes
from ..sweep import job_config, point_of

FILES = ("sensitivity_map.png", "sensitivity_grid.csv", "sensitivity.json")
CASE_NAMES = {"direct": "Direct", "jga": "JGA"}


def _is_published(cfg: DictConfig, genome_path: Path) -> bool:
    """True when genome_path is cfg.case's published genome
    (the one the published table describes)."""
    return cfg.case in PAPER and genome_path.resolve() == published_genome_path(cfg.case).resolve()


def trajectory_reference(cfg: DictConfig, genome_path: Path) -> tuple[Reference, dict]:
    """Evaluate the genome under cfg (solver tolerance of the config); return (reference, summary).

    The reference is flown at cfg's spacecraft.alpha_EPS (W/kg) and spacecraft.mu_s.
    """
    genome, _ = load_genome(genome_path, layout_of(cfg))
    validate_launch_genes(cfg, genome, source=f"genome {genome_path.name}")
    summary = summarize(cfg, genome)
    try:
        ref = reference_from_summary(
            summary,
            alpha_EPS=cfg.spacecraft.alpha_EPS,
            mu_s=cfg.spacecraft.mu_s,
            label=f"{genome_path.name} evaluated at rtol = {cfg.solver.rtol:g}",
        )
    except SensitivityError as exc:
        raise ConfigError(f"genome={str(genome_path)!r}: {exc}") from None
    return ref, summary


def _warn_if_other_point(cfg: DictConfig, genome_path: Path) -> None:
    """Warn (stderr) when genome_path's job was optimised at another sweep point than cfg's: under
    this config it flies another trajectory."""
    job_cfg = job_config(genome_path)
    if job_cfg is None:
        return
    try:
        theirs, ours = point_of(job_cfg), point_of(cfg)
    except (TypeError, ValueError):
        return
    diff = [
        f"{k}: {theirs[k]:g} there, {ours[k]:g} here"
        for k in ours
        if not np.isclose(theirs[k], ours[k])
    ]
    if diff:
        print(
            f"warning: {genome_path} was optimised at other parameters ({'; '.join(diff)}); "
            "pass the same "
            "overrides to evaluate its trajectory as optimised",
            file=sys.stderr,
            flush=True,
        )


def write_grid_csv(
    path: str | Path, alpha: np.ndarray, mu_s: np.ndarray, payload: np.ndarray
) -> None:
    """Long format: one row per grid point (alpha_EPS_W_per_kg, mu_s, payload_kg)."""
    A, S = np.meshgrid(alpha, mu_s)
    write_csv(
        path, {"alpha_EPS_W_per_kg": A.ravel(), "mu_s": S.ravel(), "payload_kg": payload.ravel()}
    )


def _rel(a: float, b: float) -> float | None:
    return (a - b) / b if np.isfinite(a) else None


def main(cfg: DictConfig, run_dir: Path) -> dict:
    """mode=sensitivity: closed-form map and thresholds (W/kg) of one reference trajectory for
    cfg.case.

    Returns the sensitivity.json contents.
    """
    se = cfg.sensitivity
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    genome_path = resolve_genome_path(cfg)
    published = _is_published(cfg, genome_path)
    if se.reference == "paper" and not published:
        raise ConfigError(
            f"sensitivity.reference='paper' uses the published table of the published genome; "
            f"genome={cfg.genome!r} is another genome: use sensitivity.reference=trajectory"
        )

    out: dict = {
        "case": cfg.case,
        "genome": str(genome_path),
        "reference_kind": se.reference,
        "threshold_mu_s": float(se.threshold_mu_s),
    }
    variants: dict[str, Reference] = {}
    if se.reference == "trajectory" or published:
        _warn_if_other_point(cfg, genome_path)
        print(
            f"evaluating the reference trajectory {genome_path} (rtol = {cfg.solver.rtol:g})",
            flush=True,
        )
        ref_t, summary = trajectory_reference(cfg, genome_path)
        variants["trajectory"] = ref_t
        out["reference_summary"] = {
            k: summary.get(k)
            for k in ("payload_kg", "t_200AU_yr", "r_min_AU", "fitness", "feasible")
        }
        out["reference_feasible"] = bool(summary.get("feasible"))
        if not out["reference_feasible"]:
            print(
                "warning: the reference trajectory is not feasible "
                f"(fitness {summary.get('fitness')} < {FEASIBLE_J:g}: "
                f"it misses {cfg.mission.r_target_AU:g} AU within {cfg.mission.t_target_yr:g} "
                "yr); the map rescales it all the same",
                file=sys.stderr,
                flush=True,
            )
    if published:
        variants["paper"] = paper_reference(cfg.case)
    ref = variants[se.reference]

    ths = thresholds(ref, se.thresholds_kg, se.threshold_mu_s)
    out.update(ths)
    out["reference"] = ref.as_dict()
    out["variants"] = {
        name: {"reference": r.as_dict(), **thresholds(r, se.thresholds_kg, se.threshold_mu_s)}
        for name, r in variants.items()
    }
    at_published_mu_s = np.isclose(se.threshold_mu_s, PUBLISHED_DESIGN.mu_s)
    pub = PUBLISHED_THRESHOLDS.get(cfg.case, {}) if at_published_mu_s else {}
    if pub:
        out["published_thresholds"] = {threshold_key(m): a for m, a in pub.items()}
        for v in out["variants"].values():
            v["rel_error_vs_published"] = {
                threshold_key(m): _rel(v.get(threshold_key(m), np.nan), a)
                for m, a in pub.items()
                if threshold_key(m) in v
            }

    alpha, mu_s, payload = payload_grid(
        ref, (se.alpha_min, se.alpha_max, se.n_alpha), (se.mu_s_min, se.mu_s_max, se.n_mu_s)
    )
    write_grid_csv(run_dir / "sensitivity_grid.csv", alpha, mu_s, payload)
    case_name = CASE_NAMES.get(cfg.case, str(cfg.case))
    plot_map(
        alpha,
        mu_s,
        payload,
        run_dir / "sensitivity_map.png",
        ref_point=(ref.alpha_EPS, ref.mu_s, ref.payload_kg),
        ref_label=ref.label,
        title=f"{case_name} case: closed-form payload (same trajectory, rescaled masses)\n"
        f"reference: {ref.label}",
        step_kg=se.isoline_step_kg,
        threshold_mu_s=se.threshold_mu_s,
        threshold_values={float(m): ths[threshold_key(float(m))] for m in se.thresholds_kg},
    )
    out["files"] = list(FILES)
    write_json(run_dir / "sensitivity.json", out)
    print(format_thresholds(out), flush=True)
    print(f"wrote {', '.join(out['files'])} to {run_dir}", flush=True)
    return out
