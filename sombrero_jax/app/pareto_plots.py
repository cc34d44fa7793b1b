"""Figures of mode=pareto: the front (pareto.png) and its hypervolume vs evaluations
(hypervolume.png). Drawn on ``matplotlib.figure.Figure`` objects without pyplot, as app/plots.py.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

LABELS = {
    "payload_kg": "payload at 200 AU (kg)",
    "t_200AU_yr": "time to 200 AU (yr)",
    "T_array_max_C": "array peak temperature (degC)",
    "r_min_AU": "perihelion r_min (AU)",
}
# the horizontal axis of a panel: time first, then the others in this order
_AXIS_ORDER = ("t_200AU_yr", "r_min_AU", "T_array_max_C", "payload_kg")


def _pairs(names: tuple[str, ...]) -> list[tuple[int, int]]:
    """(x, y) objective indices of the 2-D panels: every pair once, x the earlier of
    _AXIS_ORDER (t_200AU on the horizontal axis, payload on the vertical)."""
    out = []
    for i, j in itertools.combinations(range(len(names)), 2):
        a, b = (i, j) if _AXIS_ORDER.index(names[i]) < _AXIS_ORDER.index(names[j]) else (j, i)
        out.append((a, b))
    return out


def plot_front(
    values: np.ndarray,
    names: tuple[str, ...],
    feasible: np.ndarray,
    path: str | Path,
    *,
    sweep: tuple[tuple[float, float], ...] = (),
    sweep_source: str = "",
    title: str = "",
) -> None:
    """The front: values (K, k) of the objectives ``names`` (their units), feasible (K,) at the
    report's tolerance (others hollow). Two objectives: one panel; three or more: every 2-D
    projection (coloured by a third objective). ``sweep``: (t_200AU yr, payload kg) points of the
    single-objective sweep, drawn on the payload-vs-time panel."""
    values = np.asarray(values, dtype=np.float64).reshape(-1, len(names))
    feasible = np.asarray(feasible, dtype=bool)
    pairs = _pairs(names)
    cols = min(3, len(pairs))  # four objectives: two rows of three projections
    rows = -(-len(pairs) // cols)
    fig = Figure(figsize=(6.4 * cols, 4.8 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, (i, j) in zip(axes, pairs):
        x, y = values[:, i], values[:, j]
        others = [k for k in range(len(names)) if k not in (i, j)]
        if others:
            c = values[:, others[0]]
            sc = ax.scatter(x[feasible], y[feasible], c=c[feasible], s=14, cmap="viridis", zorder=3)
            if feasible.any():
                fig.colorbar(sc, ax=ax, label=LABELS[names[others[0]]])
        else:
            order = np.argsort(x[feasible])
            ax.step(x[feasible][order], y[feasible][order], where="post", lw=1.0, color="tab:blue")
            ax.plot(x[feasible], y[feasible], ".", ms=5, color="tab:blue", label="Pareto front")
        if (~feasible).any():
            ax.plot(
                x[~feasible], y[~feasible], "o", mfc="none", ms=5, color="tab:gray",
                label="infeasible at the report's rtol",
            )  # fmt: skip
        if sweep and {names[i], names[j]} == {"t_200AU_yr", "payload_kg"}:
            t, p = (np.asarray(a) for a in zip(*sweep))
            sx, sy = (t, p) if names[i] == "t_200AU_yr" else (p, t)
            ax.plot(
                sx, sy, "*", ms=12, color="tab:red", zorder=4,
                label=f"single-objective optimum ({sweep_source})",
            )  # fmt: skip
        ax.set_xlabel(LABELS[names[i]])
        ax.set_ylabel(LABELS[names[j]])
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)


def plot_hypervolume(
    evaluations: np.ndarray,
    hypervolume: np.ndarray,
    path: str | Path,
    *,
    unit: str,
    reference: str,
    title: str = "",
) -> None:
    """Hypervolume of the archive after each generation vs the evaluations spent."""
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(np.asarray(evaluations), np.asarray(hypervolume), lw=1.4)
    ax.set_xlabel("evaluations")
    ax.set_ylabel(f"hypervolume ({unit})")
    ax.set_title(f"reference point: {reference}", fontsize=9)
    ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)


def plot_run(
    run_dir: Path,
    cols: dict[str, np.ndarray],
    names: tuple[str, ...],
    hist: dict[str, np.ndarray],
    **kw,
) -> None:
    """pareto.png and hypervolume.png of a run: the front's columns (app/modes/pareto.py
    FRONT_COLUMNS, ``feasible`` at the report's tolerance) and its history; ``kw``: sweep,
    sweep_source, unit, reference, title."""
    values = np.stack([cols[n] for n in names], axis=1)
    plot_front(
        values, names, cols["feasible"] > 0.5, Path(run_dir) / "pareto.png",
        sweep=kw.get("sweep", ()), sweep_source=kw.get("sweep_source", ""),
        title=kw.get("title", ""),
    )  # fmt: skip
    plot_hypervolume(
        hist["evaluations"], hist["hypervolume"], Path(run_dir) / "hypervolume.png",
        unit=kw["unit"], reference=kw["reference"], title=kw.get("title", ""),
    )  # fmt: skip
