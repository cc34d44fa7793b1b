"""Aggregate a hydra multirun into one CSV and plots.

    python -m sombrero_jax.collect multirun/2026-01-01/12-00-00_direct
    python -m sombrero_jax.collect MULTIRUN_DIR [--out DIR] [--reference published]

Reads every job dir under the multirun dir (``.hydra/config.yaml``,
``.hydra/overrides.yaml``, ``summary.json``, ``sensitivity.json``) and writes
into the multirun dir (or --out):

- sweep.csv: one row per job: overrides, swept config values, summary scalars, and
  the closed-form payload of the reference trajectory at the job's (alpha_EPS, mu_s);
- payload_vs_r_SOM.png: payload vs r_SOM, one curve per alpha_EPS (when r_SOM varies);
- payload_vs_t_target.png: best payload vs time to 200 AU allowed (when t_target_yr varies);
- reoptimised_vs_closed_form.png: re-optimised vs closed-form payload on the
  alpha_EPS x mu_s points, with the difference (when they vary);
- sensitivity_map_<case>_<reference>.png: copies of the maps of mode=sensitivity jobs;
- thermal.csv and payload_vs_T_max.png (when spacecraft.array.T_max_C varies): payload vs the
  arrays' temperature limit, one curve per case x emission (eps_rear) x limit (hard, tilt), with
  the paper's 400 degC / 0.3 AU point; main() prints the marginal payload per 50 degC at 400 degC
  of each curve and where tilt beats hard (app/collect_thermal.py);
- a chunked window map (mode=window jobs with window.chunks > 1 and window.chunk = 0 .. N-1):
  the chunks merged into one window.csv, window_genomes/, window_summary.json, window.png and
  window_exit.png, as one process writes them (app/collect_window.py; several maps in one
  multirun: one folder window_map_K each). A mode=window job's row in sweep.csv holds its
  window_summary.json scalars (status ``window``).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import shutil
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.figure import Figure
from omegaconf import OmegaConf

from ..model.fitness import FEASIBLE_J
from ..model.reference import CONVERGED, PAPER, PUBLISHED_DESIGN, DesignPoint
from ..search.sensitivity import (
    THRESHOLD_PREFIX,
    Reference,
    SensitivityError,
    closed_form_payload,
    reference_from_summary,
)
from .collect_rows import ALPHA, EPS_FRONT, EPS_REAR, FMT, LIMIT, MU_S, R_SOM, T_MAX, T_TARGET
from .collect_rows import feasible as _feasible
from .collect_rows import num as _num
from .collect_rows import plot_line as _line
from .collect_rows import varying as _varying
from .collect_thermal import format_thermal, plot_payload_vs_T_max, thermal_table
from .collect_window import SUMMARY as WINDOW_SUMMARY
from .collect_window import Merged, merge_chunks
from .files import atomic_write
from .schema import dotted_items
from .sweep import dir_config

# config values written for every job (plus every overridden path)
CONFIG_COLUMNS = (
    "case",
    "mode",
    "seed",
    ALPHA,
    MU_S,
    R_SOM,
    T_TARGET,
    "mission.flyby",
    "cutoffs.m_min_frac",
    "cutoffs.m_min_kg",
    "launcher.m0_max",
    "evolution.population_size",
    "evolution.generations",
    "sweep.warm_start",
    "sensitivity.reference",
    T_MAX,
    EPS_FRONT,
    EPS_REAR,
    LIMIT,
)
# swept config path -> its summary.json key, which is also its DesignPoint field
DESIGN_KEYS = {
    ALPHA: "alpha_EPS_W_per_kg",
    MU_S: "mu_s",
    R_SOM: "r_SOM_AU",
    T_TARGET: "t_target_yr",
}


class CollectError(ValueError):
    """A multirun dir that cannot be collected."""


# ----------------------------------------------------------------------------- reading


def find_jobs(root: Path) -> list[Path]:
    """Job dirs under root: dirs holding .hydra/config.yaml or summary.json, in job-number order."""
    dirs = {p.parent.parent for p in root.rglob(".hydra/config.yaml")}
    dirs |= {p.parent for p in root.rglob("summary.json")}

    def order(d: Path):
        rel = d.relative_to(root).parts
        return tuple((0, int(x), "") if x.isdigit() else (1, 0, x) for x in rel)

    return sorted((d for d in dirs if d == root or root in d.parents), key=order)


def _scalar(v):
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    return None


def _read_json(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError:
        return None
    return data if isinstance(data, dict) else None


def _override_values(overrides: list[str]) -> dict[str, str]:
    """config path -> raw value of every (non-hydra) command-line override."""
    out = {}
    for o in overrides:
        key, sep, val = str(o).partition("=")
        key = key.lstrip("+~")
        if sep and key and not key.startswith("hydra"):
            out[key] = val
    return out


def read_job(job: Path, root: Path) -> dict:
    """One CSV row of a job dir: job, overrides, config values, summary
    (and sensitivity) scalars."""
    row: dict = {"job": str(job.relative_to(root)) if job != root else "."}
    ov_file = job / ".hydra" / "overrides.yaml"
    overrides = list(OmegaConf.to_container(OmegaConf.load(ov_file))) if ov_file.is_file() else []
    row["overrides"] = " ".join(str(o) for o in overrides)
    cfg = dir_config(job)
    summary = _read_json(job / "summary.json")
    window = _read_json(job / WINDOW_SUMMARY) if summary is None else None
    ov = _override_values(overrides)
    for path in dict.fromkeys(CONFIG_COLUMNS + tuple(ov)):
        v = OmegaConf.select(cfg, path, default=None) if cfg is not None else None
        if (
            v is None and summary is not None
        ):  # jobs without a saved config (summary keys of report.py)
            v = summary.get({**DESIGN_KEYS, "case": "case"}.get(path, "\0"))
        if v is None:  # e.g. a config group such as +experiment=...
            v = ov.get(path)
        row[path] = _scalar(v)
    sens = _read_json(job / "sensitivity.json")
    row["status"] = (
        "ok"
        if summary is not None
        else "window"
        if window is not None
        else ("sensitivity" if sens is not None else "no summary.json")
    )
    for k, v in dotted_items(window or {}).items():
        if _scalar(v) is not None or v is None:
            row.setdefault(k, v)
    if summary is not None:
        for k, v in dotted_items(summary).items():
            if _scalar(v) is not None or v is None:  # lists and other non-scalars are left out
                row.setdefault(k, v)
        if "feasible" not in row and isinstance(row.get("fitness"), (int, float)):
            row["feasible"] = row["fitness"] >= FEASIBLE_J
    if sens is not None:
        for k, v in sens.items():
            if k.startswith(THRESHOLD_PREFIX):
                row[f"sensitivity.{k}"] = v
    return row


# ----------------------------------------------------------------------------- closed form


class ClosedFormRef(NamedTuple):
    """A case's closed-form reference: its masses, flown at reference.alpha_EPS (W/kg) and
    reference.mu_s, on a trajectory that holds only at r_SOM_AU (AU) and t_target_yr (yr)."""

    case: str
    reference: Reference
    r_SOM_AU: float
    t_target_yr: float

    @property
    def label(self) -> str:
        """Where the reference comes from (for the CSV and the plots)."""
        return self.reference.label


def _closed_form_ref(
    case: str, summary: Mapping, label: str, point: DesignPoint = PUBLISHED_DESIGN
) -> ClosedFormRef | None:
    """The reference of a summary's masses at a DesignPoint;
    None when the masses are missing or not finite."""
    try:
        ref = reference_from_summary(
            summary, alpha_EPS=point.alpha_EPS_W_per_kg, mu_s=point.mu_s, label=label
        )
    except SensitivityError:
        return None
    return ClosedFormRef(case, ref, float(point.r_SOM_AU), float(point.t_target_yr))


def references(rows: list[dict], how: str) -> dict[str, ClosedFormRef]:
    """case -> closed-form reference: 'published' (this model's converged published trajectory),
    'paper' (the published table), 'sweep' (the sweep's own job at PUBLISHED_DESIGN, else
    'published') or a path to a summary.json."""
    pub = {c: _closed_form_ref(c, CONVERGED[c], "published genome (converged)") for c in CONVERGED}
    if how == "published":
        return pub
    if how == "paper":
        return {c: _closed_form_ref(c, PAPER[c], "published table (paper)") for c in PAPER}
    if how == "sweep":
        out = dict(pub)
        for r in rows:
            at_ref = all(
                _close(r.get(k), getattr(PUBLISHED_DESIGN, f)) for k, f in DESIGN_KEYS.items()
            )
            case = r.get("case")
            if at_ref and case in out and out[case].label.startswith("published"):
                out[case] = _closed_form_ref(case, r, f"sweep job {r['job']}") or out[case]
        return out
    p = Path(how)
    s = _read_json(p)
    ref = None
    if s is not None and s.get("case") is not None:
        # the summary's own design point, the published one where it does not say
        point = DesignPoint(
            **{
                f: float(s[f])
                if isinstance(s.get(f), (int, float))
                else getattr(PUBLISHED_DESIGN, f)
                for f in DESIGN_KEYS.values()
            }
        )
        ref = _closed_form_ref(s["case"], s, str(p), point)
    if ref is None:
        raise CollectError(
            f"--reference {how!r}: not 'published', 'paper', 'sweep' or a summary.json with "
            "case, launch_mass_kg, propellant_kg, eps_mass_kg"
        )
    return {ref.case: ref}


def _close(a, b, tol=1e-9) -> bool:
    return (
        isinstance(a, (int, float))
        and not isinstance(a, bool)
        and abs(a - b) <= tol * max(1.0, abs(b))
    )


def add_closed_form(rows: list[dict], refs: Mapping[str, ClosedFormRef]) -> None:
    """Columns closed_form_payload_kg and reopt_minus_closed_form_kg (kg) where the job's r_SOM and
    t_target_yr equal the reference's and without an array temperature limit (the closed form
    changes only alpha_EPS and mu_s)."""
    for r in rows:
        ref = refs.get(r.get("case"))
        ok = (
            ref is not None
            and isinstance(r.get("payload_kg"), (int, float))
            and r.get(T_MAX) is None
            and _close(r.get(R_SOM), ref.r_SOM_AU)
            and _close(r.get(T_TARGET), ref.t_target_yr)
            and isinstance(r.get(ALPHA), (int, float))
            and isinstance(r.get(MU_S), (int, float))
        )
        cf = float(closed_form_payload(ref.reference, r[ALPHA], r[MU_S])) if ok else None
        r["closed_form_payload_kg"] = cf
        r["reopt_minus_closed_form_kg"] = r["payload_kg"] - cf if ok else None
        r["closed_form_reference"] = ref.label if ok else None


# ----------------------------------------------------------------------------- writing


def write_rows_csv(path: Path, rows: list[dict]) -> None:
    """Rows -> CSV (columns: every key in first-seen order; None -> empty), written atomically."""
    cols = list(dict.fromkeys(k for r in rows for k in r))
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=cols, restval="")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    atomic_write(path, buf.getvalue())


def _group_label(case, vals: dict, fmt: dict) -> str:
    parts = [str(case)] + [fmt[k].format(v) for k, v in vals.items()]
    return ", ".join(parts)


def _curves(ok_rows, x_key, group_keys):
    """{label: [rows sorted by x_key]}, grouped by case and those group_keys that vary."""
    vary = [k for k in group_keys if len(_varying(ok_rows, k)) > 1]
    groups: dict = {}
    for r in ok_rows:
        if not math.isfinite(_num(r, x_key)):
            continue
        key = (str(r.get("case")),) + tuple(r.get(k) for k in vary)
        groups.setdefault(key, []).append(r)
    out = {}
    for key, rs in sorted(groups.items(), key=lambda kv: tuple(str(x) for x in kv[0])):
        out[_group_label(key[0], dict(zip(vary, key[1:])), FMT)] = sorted(
            rs, key=lambda r: _num(r, x_key)
        )
    return out


INFEASIBLE_LABEL = f"open: not feasible (fitness < {FEASIBLE_J:g})"


def plot_payload_vs(
    ok_rows: list[dict],
    x_key: str,
    path: Path,
    *,
    xlabel: str,
    title: str,
    group_keys: tuple[str, ...] = (ALPHA, MU_S, R_SOM, T_TARGET),
) -> None:
    """Payload (kg) vs the config value x_key, one curve per case and varying group_keys value."""
    fig = Figure(figsize=(7, 4.6), constrained_layout=True)
    ax = fig.subplots()
    for label, rs in _curves(ok_rows, x_key, [k for k in group_keys if k != x_key]).items():
        _line(ax, rs, x_key, label=label)
    ax.plot([], [], "o", mfc="white", color="0.3", label=INFEASIBLE_LABEL)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("payload at 200 AU (kg)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=130)


def plot_reopt_vs_closed_form(
    rows: list[dict], refs: Mapping[str, ClosedFormRef], path: Path
) -> bool:
    """Re-optimised vs closed-form payload (kg) at the swept (alpha_EPS, mu_s) points, per case.

    False (and no file) when no case has two jobs to compare.
    """
    cmp_rows = [
        r
        for r in rows
        if r.get("closed_form_payload_kg") is not None and math.isfinite(_num(r, "payload_kg"))
    ]
    cases = sorted({str(r["case"]) for r in cmp_rows})
    cases = [c for c in cases if len([r for r in cmp_rows if r["case"] == c]) >= 2]
    if not cases:
        return False
    grid = {
        c: len(_varying([r for r in cmp_rows if r["case"] == c], ALPHA)) > 1
        and len(_varying([r for r in cmp_rows if r["case"] == c], MU_S)) > 1
        for c in cases
    }
    ncol = 3 if any(grid.values()) else 2
    fig = Figure(figsize=(4.6 * ncol, 4.0 * len(cases)), constrained_layout=True)
    axes = fig.subplots(len(cases), ncol, squeeze=False)
    for ax_row, case in zip(axes, cases):
        rs = [r for r in cmp_rows if r["case"] == case]
        ref = refs[case]
        if grid[case]:
            _grid_panels(ax_row, rs, case, ref)
        else:
            _line_panels(ax_row, rs, case, ref)
            for ax in ax_row[2:]:
                ax.set_visible(False)
    fig.suptitle(
        "re-optimised vs closed-form payload (closed form: same trajectory, rescaled masses)",
        fontsize=10,
    )
    fig.savefig(path, dpi=130)
    return True


def _grid_panels(axes, rs, case, ref):
    al, mu = _varying(rs, ALPHA), _varying(rs, MU_S)
    grids = {
        k: np.full((len(mu), len(al)), np.nan)
        for k in ("payload_kg", "closed_form_payload_kg", "reopt_minus_closed_form_kg")
    }
    infeasible = np.zeros((len(mu), len(al)), dtype=bool)
    for r in rs:
        i, j = mu.index(r[MU_S]), al.index(r[ALPHA])
        for k in grids:
            grids[k][i, j] = _num(r, k)
        infeasible[i, j] = not _feasible(r)
    lim = np.nanmax(np.abs(grids["reopt_minus_closed_form_kg"])) or 1.0
    vmax = np.nanmax([grids["payload_kg"], grids["closed_form_payload_kg"]])
    vmin = min(0.0, np.nanmin([grids["payload_kg"], grids["closed_form_payload_kg"]]))
    panels = (
        ("payload_kg", "re-optimised (* not feasible)", "viridis", vmin, vmax),
        ("closed_form_payload_kg", f"closed form ({ref.label})", "viridis", vmin, vmax),
        ("reopt_minus_closed_form_kg", "difference re-optimised - closed form", "RdBu", -lim, lim),
    )
    for ax, (k, title, cmap, lo, hi) in zip(axes, panels):
        im = ax.imshow(grids[k], origin="lower", cmap=cmap, vmin=lo, vmax=hi, aspect="auto")
        for i in range(len(mu)):
            for j in range(len(al)):
                v = grids[k][i, j]
                if math.isfinite(v):
                    star = "*" if infeasible[i, j] and k != "closed_form_payload_kg" else ""
                    ax.text(
                        j,
                        i,
                        f"{v:,.0f}{star}",
                        ha="center",
                        va="center",
                        fontsize=8,
                        color="white"
                        if cmap == "viridis" and v < lo + 0.5 * (hi - lo)
                        else "black",
                    )
        ax.set_xticks(range(len(al)), [f"{a:g}" for a in al])
        ax.set_yticks(range(len(mu)), [f"{m:g}" for m in mu])
        ax.set_xlabel("alpha_EPS (W/kg)")
        ax.set_ylabel("mu_s")
        ax.set_title(f"{case}: {title}", fontsize=8)
        ax.figure.colorbar(im, ax=ax, label="kg")


def _line_panels(axes, rs, case, ref):
    x_key = ALPHA if len(_varying(rs, ALPHA)) > 1 else MU_S
    other = MU_S if x_key == ALPHA else ALPHA
    ax, axd = axes[0], axes[1]
    for val in _varying(rs, other):
        sub = sorted((r for r in rs if r[other] == val), key=lambda r: r[x_key])
        x = np.array([r[x_key] for r in sub])
        xs = np.linspace(x.min(), x.max(), 200) if x.size > 1 else x
        cf = (
            closed_form_payload(ref.reference, xs, val)
            if x_key == ALPHA
            else closed_form_payload(ref.reference, val, xs)
        )
        lab = FMT[other].format(val)
        (ln,) = ax.plot(xs, cf, "--", lw=1.0, label=f"closed form, {lab}")
        _line(ax, sub, x_key, label=f"re-optimised, {lab}", color=ln.get_color())
        _line(axd, sub, x_key, y_key="reopt_minus_closed_form_kg", label=lab, color=ln.get_color())
    xl = "alpha_EPS (W/kg)" if x_key == ALPHA else "mu_s"
    for a in (ax, axd):
        a.axhline(0.0, color="0.5", lw=0.6)
        a.set_xlabel(xl)
        a.grid(alpha=0.3)
    ax.set_ylabel("payload at 200 AU (kg)")
    axd.set_ylabel("re-optimised - closed form (kg)")
    ax.plot([], [], "o", mfc="white", color="0.3", label=INFEASIBLE_LABEL)
    ax.set_title(f"{case}: reference {ref.label}", fontsize=8)
    axd.set_title(f"{case}: difference", fontsize=8)
    ax.legend(fontsize=7)


def _gather_maps(root: Path, jobs: list[Path], rows: list[dict], out_dir: Path) -> list[Path]:
    """Copy each sensitivity job's map to out_dir as sensitivity_map_<case>_<reference>.png."""
    out = []
    for job, r in zip(jobs, rows):
        src = job / "sensitivity_map.png"
        if src.is_file():
            ref = r.get("sensitivity.reference") or "map"
            dst = out_dir / f"sensitivity_map_{r.get('case')}_{ref}.png"
            if dst in out:  # several jobs of one case and reference: keep them apart
                dst = dst.with_name(f"{dst.stem}_job{r['job'].replace(os.sep, '_')}.png")
            shutil.copyfile(src, dst)
            out.append(dst)
    return out


def collect(
    root: str | Path,
    *,
    out: str | Path | None = None,
    reference: str = "published",
    plots: bool = True,
    merged: list[Merged] | None = None,
) -> tuple[list[dict], list[Path]]:
    """Read every job under root; write sweep.csv (+ plots) into out (default root), and merge
    chunked window maps (``merged``, where given, receives them; a map lacking a chunk raises
    CollectError after the rest is written). Returns (rows, files)."""
    root = Path(root)
    if not root.is_dir():
        raise CollectError(f"multirun dir {str(root)!r}: no such directory")
    jobs = find_jobs(root)
    if not jobs:
        raise CollectError(
            f"multirun dir {str(root)!r}: no job dirs (.hydra/config.yaml or summary.json) in it"
        )
    rows = [read_job(j, root) for j in jobs]
    refs = references(rows, reference)
    add_closed_form(rows, refs)
    out_dir = Path(out) if out is not None else root
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "sweep.csv"]
    write_rows_csv(files[0], rows)
    files += _gather_maps(root, jobs, rows, out_dir)
    maps, problems = merge_chunks(jobs, out_dir, plots=plots)
    for m in maps:
        files += list(m.files)
    if merged is not None:
        merged.extend(maps)
    if problems:
        raise CollectError("; ".join(problems) + f" (wrote {', '.join(str(f) for f in files)})")
    ok_rows = [r for r in rows if r["status"] == "ok" and math.isfinite(_num(r, "payload_kg"))]
    thermal = len(_varying(ok_rows, T_MAX)) > 1
    if thermal:
        files.append(out_dir / "thermal.csv")
        write_rows_csv(files[-1], thermal_table(ok_rows))
    if not plots:
        return rows, files
    if thermal:
        files.append(out_dir / "payload_vs_T_max.png")
        plot_payload_vs_T_max(ok_rows, files[-1])
    if len(_varying(ok_rows, R_SOM)) > 1:
        files.append(out_dir / "payload_vs_r_SOM.png")
        plot_payload_vs(
            ok_rows,
            R_SOM,
            files[-1],
            xlabel="r_SOM (AU)",
            title="payload vs solar Oberth perihelion r_SOM",
            group_keys=(ALPHA, MU_S, T_TARGET),
        )
    if len(_varying(ok_rows, T_TARGET)) > 1:
        # x = the allowed time: defined for every job (a feasible job arrives within it)
        files.append(out_dir / "payload_vs_t_target.png")
        plot_payload_vs(
            ok_rows,
            T_TARGET,
            files[-1],
            xlabel="time to 200 AU allowed, t_target_yr (yr)",
            title="best payload vs time to 200 AU",
            group_keys=(ALPHA, MU_S, R_SOM),
        )
    f = out_dir / "reoptimised_vs_closed_form.png"
    if plot_reopt_vs_closed_form(rows, refs, f):
        files.append(f)
    return rows, files


def seed_summary(rows: list[dict]) -> list[dict]:
    """Repeats of one setting over seeds: per group of jobs that differ only in ``seed``, the number
    of seeds, how many ended feasible, and the median / best / worst payload (an infeasible job
    counts 0 kg)."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r.get("status") != "ok":
            continue
        key = tuple((c, r.get(c)) for c in CONFIG_COLUMNS if c != "seed")
        groups.setdefault(key, []).append(r)
    out = []
    for key, rs in groups.items():
        if len({r.get("seed") for r in rs}) < 2:
            continue
        feas = [_feasible(r) for r in rs]
        pay = np.array([_num(r, "payload_kg") if f else 0.0 for r, f in zip(rs, feas)])
        out.append(
            {
                **dict(key),
                "seeds": " ".join(str(r.get("seed")) for r in rs),
                "n_seeds": len(rs),
                "n_feasible": int(sum(feas)),
                "median_payload_kg": float(np.median(pay)),
                "best_payload_kg": float(pay.max()),
                "worst_payload_kg": float(pay.min()),
            }
        )
    return out


def format_seed_summary(summary: list[dict]) -> str:
    """Plain-text table of seed_summary(): seeds, feasible count and median / best / worst payload
    (kg)."""
    lines = [
        f"{'case':>8}{'seeds':>12}{'feasible':>10}{'median kg':>12}{'best kg':>10}{'worst kg':>10}"
    ]
    for s in summary:
        lines.append(
            f"{s['case']!s:>8}{s['seeds']:>12}{s['n_feasible']:>7d}/{s['n_seeds']:<2d}"
            f"{s['median_payload_kg']:>12.1f}{s['best_payload_kg']:>10.1f}{s['worst_payload_kg']:>10.1f}"
        )
    return "\n".join(lines)


def format_rows(rows: list[dict]) -> str:
    """Plain-text table of the jobs: swept values, payload (kg), time to 200 AU (yr), fitness,
    closed form (kg)."""
    cols = [
        ("job", "{}"),
        ("case", "{}"),
        (ALPHA, "{:g}"),
        (MU_S, "{:g}"),
        (R_SOM, "{:g}"),
        (T_TARGET, "{:g}"),
        ("payload_kg", "{:.1f}"),
        ("t_200AU_yr", "{:.2f}"),
        ("fitness", "{:.4f}"),
        ("closed_form_payload_kg", "{:.1f}"),
    ]
    head = [
        "job",
        "case",
        "alpha",
        "mu_s",
        "r_SOM",
        "t_tgt",
        "payload",
        "t_200AU",
        "fitness",
        "closed form",
    ]
    lines = ["".join(f"{h:>12}" for h in head)]
    for r in rows:
        cells = []
        for k, f in cols:
            v = r.get(k)
            cells.append(
                f"{'-' if v is None else (f.format(v) if not isinstance(v, str) else v):>12}"
            )
        lines.append("".join(cells))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m sombrero_jax.collect``: collect, print the tables; exit status 0,
    or 2 on a CollectError."""
    ap = argparse.ArgumentParser(
        prog="python -m sombrero_jax.collect", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("multirun_dir", help="a hydra multirun dir (holding the job dirs 0, 1, ...)")
    ap.add_argument(
        "--out", default=None, help="where to write sweep.csv and the plots (default: multirun_dir)"
    )
    ap.add_argument(
        "--reference",
        default="published",
        help="closed-form reference: published (default: this model's converged published "
        "trajectory), paper (the published table), sweep (the sweep's job at the published "
        "point), or a summary.json path",
    )
    ap.add_argument("--no-plots", action="store_true")
    a = ap.parse_args(argv)
    maps: list[Merged] = []
    try:
        rows, files = collect(
            a.multirun_dir, out=a.out, reference=a.reference, plots=not a.no_plots, merged=maps
        )
    except CollectError as exc:
        print(f"sombrero_jax.collect: error: {exc}", file=sys.stderr)
        return 2
    print(format_rows(rows))
    for m in maps:
        s = m.summary
        best = (
            "no feasible date"
            if s["best_launch_date"] is None
            else f"best {s['best_launch_date'][:10]} {s['best_payload_kg']:.1f} kg"
        )
        print(
            f"window map of {len(m.jobs)} chunks -> {m.out_dir}: {s['n_feasible']} of "
            f"{s['n_dates']} dates feasible, {best}"
        )
    seeds = seed_summary(rows)
    if seeds:
        files.append(Path(a.out or a.multirun_dir) / "seeds.csv")
        write_rows_csv(files[-1], seeds)
        print("over seeds (an infeasible job counts 0 kg):\n" + format_seed_summary(seeds))
    ok_rows = [r for r in rows if r["status"] == "ok" and math.isfinite(_num(r, "payload_kg"))]
    if len(_varying(ok_rows, T_MAX)) > 1:
        print(format_thermal(ok_rows))
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
