"""The collector's merge of a chunked window map (mode=window, window.chunks = N > 1).

A multirun such as ``-m ... mode=window window.chunks=8 'window.chunk=range(8)'`` leaves one job
dir per chunk, each holding its share of the dates (window.csv, window_genomes/, window_map.npz,
window_summary.json). :func:`merge_chunks` groups the chunk jobs of a multirun by their config
less ``window.chunk`` (a multirun may hold several maps, e.g. C3 = 0 and C3 free), checks that
each group holds every chunk 0 .. N-1 once, and writes each complete group as one map with
app/modes/window.py's ``write_map``: the same window.csv, window_genomes/, window_summary.json,
window.png and window_exit.png as a one-process map of those dates (its openings and peaks found
across the chunks' edges). A group that lacks a chunk is reported and not merged; a chunk run
again into a folder under the multirun dir (``hydra.sweep.dir=MULTIRUN_DIR/rerun``) is found
there, and where a chunk is present twice the later job dir (in job order) is used.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import numpy as np
from omegaconf import DictConfig, OmegaConf

from .adapters import layout_of, window_dates_of
from .modes import window
from .modes.window import MAP_ARRAYS, SUMMARY
from .sweep import dir_config


class WindowChunkError(ValueError):
    """Chunk jobs that cannot be merged into one map."""


class ChunkJob(NamedTuple):
    """One job dir of a chunked window map."""

    job: Path
    chunk: int
    chunks: int
    cfg: DictConfig
    summary: dict


class Merged(NamedTuple):
    """A merged map: where it was written and from which job dirs."""

    out_dir: Path
    jobs: tuple[Path, ...]
    summary: dict
    files: tuple[Path, ...]


def chunk_jobs(jobs: list[Path]) -> list[ChunkJob]:
    """The job dirs of chunked window maps (window_summary.json with ``chunks`` > 1 and
    window_map.npz), in the order given."""
    out = []
    for job in jobs:
        f = job / SUMMARY
        if not (f.is_file() and (job / MAP_ARRAYS).is_file()):
            continue
        try:
            summary = json.loads(f.read_text())
        except json.JSONDecodeError:
            continue
        if int(summary.get("chunks") or 1) <= 1:
            continue
        cfg = dir_config(job)
        if cfg is None:
            continue
        out.append(ChunkJob(job, int(summary["chunk"]), int(summary["chunks"]), cfg, summary))
    return out


def _map_key(cfg: DictConfig) -> str:
    """The config of a map: the job's config less window.chunk (and resume)."""
    data = OmegaConf.to_container(cfg, resolve=False)
    data.get("window", {}).pop("chunk", None)
    data.pop("resume", None)
    return json.dumps(data, sort_keys=True, default=str)


def group_chunks(jobs: list[ChunkJob]) -> list[list[ChunkJob]]:
    """Chunk jobs grouped by map (in the order of each map's first job), each group in chunk
    order with one job per chunk (the later of two)."""
    groups: dict[str, dict[int, ChunkJob]] = {}
    for j in jobs:
        groups.setdefault(_map_key(j.cfg), {})[j.chunk] = j
    return [[g[i] for i in sorted(g)] for g in groups.values()]


def missing_chunks(group: list[ChunkJob]) -> list[int]:
    """The chunks 0 .. N-1 a group lacks."""
    have = {j.chunk for j in group}
    return [i for i in range(group[0].chunks) if i not in have]


def merge_group(group: list[ChunkJob], out_dir: Path, *, plots: bool = True) -> Merged:
    """Write one complete group of chunks as one map into out_dir (window.py write_map)."""
    missing = missing_chunks(group)
    if missing:
        raise WindowChunkError(
            f"chunks {missing} of {group[0].chunks} are missing (no {MAP_ARRAYS}); run them "
            "with window.chunk=i into a folder under the multirun dir"
        )
    cfg = group[0].cfg
    maps = [window.load_map(j.job / MAP_ARRAYS) for j in group]
    wm = window.concat_maps(maps)
    want = window_dates_of(cfg).jds
    if wm.jds.shape != want.shape or not np.array_equal(wm.jds, want):
        raise WindowChunkError(
            f"the chunks of {group[0].job.parent} hold {len(wm.jds)} dates, not the "
            f"{len(want)} dates of mission.launch_window every window.step_days in order"
        )
    s0 = group[0].summary
    ideal = window.IdealReference(
        float(s0["ideal_payload_kg"]), True, str(s0.get("ideal_source", ""))
    )
    facts = window.RunFacts(
        min(int(j.summary.get("generations", 0)) for j in group),
        sum(int(j.summary.get("evaluations", 0)) for j in group),
        sum(float(j.summary.get("cost_s") or 0.0) for j in group),
        any(bool(j.summary.get("interrupted")) for j in group),
    )
    extra = {
        "chunks": group[0].chunks,
        "chunk": None,
        "chunk_halo": int(s0.get("chunk_halo", 0)),
        "merged_from": [str(j.job) for j in group],
    }
    summary = window.write_map(
        cfg, out_dir, wm, ideal, layout_of(cfg), facts, extra=extra, plots=plots
    )
    files = [out_dir / "window.csv", out_dir / window.GENOMES_DIR, out_dir / SUMMARY]
    if plots:
        files += [out_dir / "window.png", out_dir / "window_exit.png"]
    return Merged(out_dir, tuple(j.job for j in group), summary, tuple(files))


def merge_chunks(
    jobs: list[Path], out_dir: Path, *, plots: bool = True
) -> tuple[list[Merged], list[str]]:
    """Merge every complete chunked map among jobs: one map into out_dir, several into
    out_dir/window_map_K (K = 0, 1, ... in the order of their first jobs). Returns the merged
    maps and a message per map that could not be merged."""
    groups = group_chunks(chunk_jobs(jobs))
    merged, problems = [], []
    for k, group in enumerate(groups):
        dest = out_dir if len(groups) == 1 else out_dir / f"window_map_{k}"
        try:
            merged.append(merge_group(group, dest, plots=plots))
        except WindowChunkError as exc:
            problems.append(f"window map of {', '.join(str(j.job) for j in group)}: {exc}")
    return merged, problems


__all__ = ["Merged", "WindowChunkError", "chunk_jobs", "group_chunks", "merge_chunks"]
