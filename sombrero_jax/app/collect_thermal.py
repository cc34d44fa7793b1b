"""The multirun collector's comparison of array temperature limits (when spacecraft.array.T_max_C
varies; app/collect.py calls it): thermal.csv and payload_vs_T_max.png, payload vs the arrays'
temperature limit, one curve per case x emission (eps_rear) x limit (hard, tilt), with the paper's
400 degC / 0.3 AU point, and the text of the marginal payload per 50 degC at 400 degC of each
curve and of where tilt beats hard.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..model.fitness import FEASIBLE_J
from ..model.reference import CONVERGED, PUBLISHED_DESIGN
from .collect_rows import (
    ALPHA,
    EPS_FRONT,
    EPS_REAR,
    FMT,
    LIMIT,
    MU_S,
    R_SOM,
    T_MAX,
    T_TARGET,
    infeasible_why,
)
from .collect_rows import feasible as _feasible
from .collect_rows import num as _num
from .collect_rows import plot_line as _line
from .collect_rows import varying as _varying

PAPER_T_MAX_C = 400.0  # degC: the paper's cell temperature for its r_SOM = 0.3 AU
MARGINAL_STEP_C = 50.0  # degC: the marginal payload is stated per this step
# payload vs T_max: an infeasible job (a hard one inside r(T_max) included) sits at 0 kg
THERMAL_INFEASIBLE_LABEL = (
    f"open, at 0 kg: not feasible at the reported tolerance (fitness < {FEASIBLE_J:g} or inside "
    "r(T_max)); counts 0 kg"
)


def emission_name(eps_front: float, eps_rear: float) -> str:
    """'one-sided' (eps_rear = 0), 'two-sided' (eps_rear = eps_front) or 'eps_rear = x'."""
    if eps_rear == 0.0:
        return "one-sided"
    return "two-sided" if eps_rear == eps_front else f"eps_rear = {eps_rear:g}"


def _emission(r: dict) -> str:
    return emission_name(_num(r, EPS_FRONT), _num(r, EPS_REAR))


def _counted_kg(r: dict) -> float:
    """The payload (kg) a job delivers: 0 when infeasible (as in seed_summary)."""
    return _num(r, "payload_kg") if _feasible(r) else 0.0


def thermal_curves(ok_rows: list[dict]) -> dict[tuple, list[dict]]:
    """{(case, emission, limit, other varying values):
    rows sorted by T_max_C} of the jobs with a limit."""
    rs = [r for r in ok_rows if math.isfinite(_num(r, T_MAX))]
    other = [k for k in (ALPHA, MU_S, R_SOM, T_TARGET) if len(_varying(rs, k)) > 1]
    out: dict[tuple, list[dict]] = {}
    for r in rs:
        key = (str(r.get("case")), _emission(r), str(r.get(LIMIT))) + tuple(
            (k, r.get(k)) for k in other
        )
        out.setdefault(key, []).append(r)
    return {
        k: sorted(v, key=lambda r: _num(r, T_MAX))
        for k, v in sorted(out.items(), key=lambda kv: str(kv[0]))
    }


def _curve_label(key: tuple) -> str:
    return ", ".join(list(key[:3]) + [FMT[k].format(v) for k, v in key[3:]])


def marginal_kg_per_step(
    rs: list[dict],
    *,
    at_C: float = PAPER_T_MAX_C,
    step_C: float = MARGINAL_STEP_C,
    half_width_C: float = MARGINAL_STEP_C,
) -> float | None:
    """Payload gained (kg) per step_C (degC) of T_max at at_C: the slope of a least-squares line
    through the jobs (infeasible ones count 0 kg) within +-half_width_C of at_C, with jobs on both
    sides; None otherwise."""
    temps_C = np.array([_num(r, T_MAX) for r in rs])
    p = np.array([_counted_kg(r) for r in rs])
    return marginal_slope(temps_C, p, at_C=at_C, step_C=step_C, half_width_C=half_width_C)


def marginal_slope(
    temps_C: np.ndarray,
    payload_kg: np.ndarray,
    *,
    at_C: float = PAPER_T_MAX_C,
    step_C: float = MARGINAL_STEP_C,
    half_width_C: float = MARGINAL_STEP_C,
) -> float | None:
    """Payload gained (kg) per step_C (degC) at at_C: the slope of a least-squares line through
    the points (temps_C, payload_kg) within +-half_width_C of at_C, with points on both sides;
    None otherwise (also used for the Pareto front's payload vs allowed array temperature)."""
    temps_C = np.asarray(temps_C, dtype=np.float64)
    p = np.asarray(payload_kg, dtype=np.float64)
    near = (np.abs(temps_C - at_C) <= half_width_C) & np.isfinite(p)
    if not (np.any(near & (temps_C < at_C)) and np.any(near & (temps_C > at_C))):
        return None
    slope = np.polyfit(temps_C[near], p[near], 1)[0]
    return float(np.round(slope * step_C, 9)) + 0.0  # + 0.0: no "-0.0" for a flat curve


def tilt_vs_hard(curves: dict[tuple, list[dict]]) -> list[dict]:
    """Per (case, emission, ...) with both limits: every common T_max_C (degC) with the tilt - hard
    payload (kg; infeasible jobs count 0 kg), the T_max where both are feasible, and per limit the
    (T_max, why) of its infeasible jobs."""
    out = []
    for key, rs in curves.items():
        if key[2] != "tilt":
            continue
        hard = curves.get(key[:2] + ("hard",) + key[3:])
        if not hard:
            continue
        h = {_num(r, T_MAX): _counted_kg(r) for r in hard}
        diffs = [
            (_num(r, T_MAX), _counted_kg(r) - h[_num(r, T_MAX)]) for r in rs if _num(r, T_MAX) in h
        ]
        feasible = {
            lim: {_num(r, T_MAX) for r in jobs if _feasible(r)}
            for lim, jobs in (("hard", hard), ("tilt", rs))
        }
        out.append(
            {
                "curve": _curve_label(key[:2] + key[3:]),
                "diffs": diffs,
                "both_feasible": sorted(feasible["hard"] & feasible["tilt"]),
                "infeasible": {
                    lim: [(_num(r, T_MAX), infeasible_why(r)) for r in jobs if not _feasible(r)]
                    for lim, jobs in (("hard", hard), ("tilt", rs))
                },
            }
        )
    return out


def thermal_table(ok_rows: list[dict]) -> list[dict]:
    """thermal.csv: one row per (case, emission, other swept values, T_max_C) with each limit's
    payload (kg), feasibility, r_min (AU), hottest array temperature (degC) and job, and tilt - hard
    (kg)."""
    table: dict[tuple, dict] = {}
    for key, rs in thermal_curves(ok_rows).items():
        case, emission, limit = key[:3]
        for r in rs:
            T = _num(r, T_MAX)
            row = table.setdefault(
                (case, emission) + key[3:] + (T,),
                {
                    "case": case,
                    "emission": emission,
                    "eps_front": r.get(EPS_FRONT),
                    "eps_rear": r.get(EPS_REAR),
                    **{k: v for k, v in key[3:]},
                    "T_max_C": T,
                    "r_T_max_AU": r.get("r_T_max_AU"),
                },
            )
            # an infeasible job carries no payload (it counts 0 kg); why, in infeasible_<limit>
            row[f"payload_{limit}_kg"] = r.get("payload_kg") if _feasible(r) else None
            row[f"feasible_{limit}"] = _feasible(r)
            row[f"infeasible_{limit}"] = infeasible_why(r)
            row[f"r_min_{limit}_AU"] = r.get("r_min_AU")
            row[f"T_array_max_{limit}_C"] = r.get("T_array_max_C")
            row[f"job_{limit}"] = r.get("job")
    rows = [table[k] for k in sorted(table, key=lambda k: (str(k[:-1]), k[-1]))]
    for row in rows:
        if "feasible_hard" in row and "feasible_tilt" in row:
            counted = {
                lim: (_num(row, f"payload_{lim}_kg") if row[f"feasible_{lim}"] else 0.0)
                for lim in ("hard", "tilt")
            }
            row["tilt_minus_hard_kg"] = counted["tilt"] - counted["hard"]
    return rows


def plot_payload_vs_T_max(ok_rows: list[dict], path: Path, *, title: str | None = None) -> None:
    """Payload (kg) vs T_max (degC): colour per case x emission, solid = hard, dashed = tilt; the
    paper's 400 degC / 0.3 AU point (the published genomes, converged) marked per case;
    infeasible jobs open at 0 kg. ``title``: a second title line (where the jobs come from)."""
    fig = Figure(figsize=(8, 5.2), constrained_layout=True)
    ax = fig.subplots()
    colours: dict = {}
    cycle = iter(
        [
            "tab:blue",
            "tab:orange",
            "tab:green",
            "tab:red",
            "tab:purple",
            "tab:brown",
            "tab:pink",
            "tab:gray",
            "tab:olive",
            "tab:cyan",
        ]
        * 4
    )
    for key, rs in thermal_curves(ok_rows).items():
        colour = colours.setdefault(key[:2] + key[3:], next(cycle))
        _line(
            ax,
            rs,
            T_MAX,
            label=_curve_label(key),
            color=colour,
            ls="-" if key[2] == "hard" else "--",
            infeasible_y=0.0,
        )
    for case in sorted({str(r.get("case")) for r in ok_rows if math.isfinite(_num(r, T_MAX))}):
        if case in CONVERGED:
            ax.plot(
                PAPER_T_MAX_C,
                CONVERGED[case]["payload_kg"],
                "*",
                ms=14,
                color="gold",
                mec="black",
                zorder=6,
                label=f"paper: {PAPER_T_MAX_C:g} degC / {PUBLISHED_DESIGN.r_SOM_AU:g} AU "
                f"({case}, converged)",
            )
    ax.plot([], [], "o", mfc="white", color="0.3", label=THERMAL_INFEASIBLE_LABEL)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.axvline(PAPER_T_MAX_C, color="0.5", lw=0.6, ls=":")
    ax.set_xlabel("array temperature limit T_max (degC); solid: hard limit, dashed: tilted arrays")
    ax.set_ylabel("payload at 200 AU (kg)")
    head = "payload vs array temperature limit (re-optimised per point)"
    ax.set_title(head if title is None else f"{head}\n{title}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=130)


def _ranges(runs: list[tuple[float, float]]) -> str:
    """'200-300, 450 degC' of runs (first, last) of consecutive grid temperatures (degC)."""
    return ", ".join(f"{a:g}-{b:g}" if a != b else f"{a:g}" for a, b in runs) + " degC"


def format_thermal(ok_rows: list[dict]) -> str:
    """The marginal payload per 50 degC at 400 degC of every curve, and where tilt beats hard: the
    largest margin among the T_max where both jobs are feasible, and the T_max where a job of
    either limit is not (it counts 0 kg; a hard one inside its r(T_max) is named so)."""
    curves = thermal_curves(ok_rows)
    lines = [
        f"marginal payload per {MARGINAL_STEP_C:g} degC of T_max at {PAPER_T_MAX_C:g} degC "
        "(least squares within +-50 degC; infeasible jobs count 0 kg):"
    ]
    for key, rs in curves.items():
        m = marginal_kg_per_step(rs)
        lines.append(f"  {_curve_label(key):<40} {'-' if m is None else f'{m:+.1f} kg':>12}")
    for c in tilt_vs_hard(curves):
        grid = [T for T, _ in c["diffs"]]
        wins = [T for T, d in c["diffs"] if d > 0.0]
        runs: list[tuple[float, float]] = []
        for T in wins:
            if runs and grid.index(T) == grid.index(runs[-1][1]) + 1:
                runs[-1] = (runs[-1][0], T)
            else:
                runs.append((T, T))
        both = [(T, d) for T, d in c["diffs"] if T in c["both_feasible"]]
        best = max(both, key=lambda td: td[1]) if both else None
        if not wins:
            text = "tilt never beats hard"
        elif best is not None and best[1] > 0.0:
            text = (
                f"tilt beats hard at T_max = {_ranges(runs)} "
                f"(by up to {best[1]:.1f} kg at {best[0]:g} degC where both are feasible)"
            )
        else:
            text = f"tilt beats hard at T_max = {_ranges(runs)} (only where hard is infeasible)"
        for lim in ("hard", "tilt"):
            bad = c["infeasible"][lim]
            if bad:
                text += f"; {lim} infeasible (counted 0 kg) at " + ", ".join(
                    f"{T:g} degC ({why})" for T, why in bad
                )
        lines.append(f"  {c['curve']}: {text}")
    return "\n".join(lines)
