"""simulate mode: hot-start a genome file, print the results table and write the report files
(and the trajectory files of app/export.py: thrust_history.csv; trajectory.oem and trajectory.bsp
under mission.sky=real)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from ..adapters import layout_of, mission_pad_of
from ..export import HISTORY_CSV, OEM_FILE, SPK_FILE, export
from ..files import describe_pad, embedding_note, load_genome
from ..report import print_summary, published_settings, write_report
from ..schema import CONF_DIR, resolve_genome_path, validate_launch_genes


def main(cfg: DictConfig, run_dir: Path) -> dict:
    """Simulate ``genome=`` (default: the case's published genome) at solver.rtol;
    returns the summary."""
    path = resolve_genome_path(cfg)
    layout = layout_of(cfg)
    # a sky=ideal genome (e.g. the published one) runs under the real sky with explicit mission
    # genes: the window's first day (or initial.launch_date), r_p at its minimum and the
    # counter-clockwise turn of the published model (or initial.flyby_rp_RJ and flyby_side, under
    # mission.dynamics=3d the B-plane angle initial.flyby_bplane_deg or 0)
    pad = mission_pad_of(cfg)
    genome, meta = load_genome(path, layout, pad_mission=pad, index=cfg.pareto.index)
    if pad is not None and meta.get("sky", "ideal") == "ideal":
        print(
            f"{path.name} is a sky=ideal genome: mission genes appended (launch day 0 of the "
            f"window, {describe_pad(layout, pad)})",
            flush=True,
        )
    note = embedding_note(path, meta)
    if note:
        print(note, flush=True)
    validate_launch_genes(cfg, genome, source=f"genome={path.name}")
    print(f"simulating {path} ({cfg.case}, rtol = atol = {cfg.solver.rtol:g})", flush=True)
    summary = write_report(cfg, genome, run_dir)
    published = path.parent.resolve() == (CONF_DIR / "genomes").resolve()
    print_summary(summary, cfg.case, reference=published and published_settings(cfg))
    try:
        files = export(cfg, genome, run_dir)
    except ValueError as exc:  # the thrust phase did not finish: no trajectory to export
        print(f"no {HISTORY_CSV}, {OEM_FILE} or {SPK_FILE}: {exc}", flush=True)
        files = {}
    if "line" in files:
        print(files["line"], flush=True)
    names = ["summary.json", "trajectory.csv", "trajectory.png", "controller.png"]
    names += [p.name for k, p in files.items() if k in ("history", "oem", "spk")]
    print(f"wrote {', '.join(names)} to {run_dir}", flush=True)
    return summary
