"""simulate mode: hot-start a genome file, print the results table and write the report files."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from ..adapters import layout_of
from ..files import load_genome
from ..report import print_summary, published_settings, write_report
from ..schema import CONF_DIR, resolve_genome_path, validate_launch_genes


def main(cfg: DictConfig, run_dir: Path) -> dict:
    """Simulate ``genome=`` (default: the case's published genome) at solver.rtol;
    returns the summary."""
    path = resolve_genome_path(cfg)
    genome, _ = load_genome(path, layout_of(cfg))
    validate_launch_genes(cfg, genome, source=f"genome={path.name}")
    print(f"simulating {path} ({cfg.case}, rtol = atol = {cfg.solver.rtol:g})", flush=True)
    summary = write_report(cfg, genome, run_dir)
    published = path.parent.resolve() == (CONF_DIR / "genomes").resolve()
    print_summary(summary, cfg.case, reference=published and published_settings(cfg))
    print(
        f"wrote summary.json, trajectory.csv, trajectory.png, controller.png to {run_dir}",
        flush=True,
    )
    return summary
