"""A collected job's row, shared by the multirun collector (app/collect.py) and its comparison
of array temperature limits (app/collect_thermal.py): the config paths of the swept columns, the
numeric access to a row, the job's feasibility (a hard-limit job ending inside r(T_max) never is)
and the line a curve of jobs is plotted with.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.fitness import FEASIBLE_J

ALPHA, MU_S, R_SOM, T_TARGET = (
    "spacecraft.alpha_EPS",
    "spacecraft.mu_s",
    "mission.r_SOM",
    "mission.t_target_yr",
)
T_MAX, EPS_FRONT, EPS_REAR, LIMIT = (
    "spacecraft.array.T_max_C",
    "spacecraft.array.eps_front",
    "spacecraft.array.eps_rear",
    "spacecraft.array.limit",
)
FMT = {ALPHA: "{:g} W/kg", MU_S: "mu_s = {:g}", R_SOM: "r_SOM = {:g} AU", T_TARGET: "{:g} yr"}


def num(r, k):
    v = r.get(k)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def varying(rows, key) -> list:
    return sorted({r[key] for r in rows if isinstance(r.get(key), (int, float))})


def inside_limit_AU(r: dict) -> float | None:
    """How far (AU) a ``spacecraft.array.limit=hard`` job's reported trajectory ends inside its
    limit r(T_max): r(T_max) - r_closest (r_min where r_closest is absent) when that is > 0, else
    None (outside it, no hard limit, or not known)."""
    if r.get(LIMIT) != "hard":
        return None
    r_T = num(r, "r_T_max_AU")
    r_c = num(r, "r_closest_AU")
    if not math.isfinite(r_c):
        r_c = num(r, "r_min_AU")
    if not (math.isfinite(r_T) and math.isfinite(r_c)) or r_c >= r_T:
        return None
    return r_T - r_c


def feasible(r: dict) -> bool:
    """A job's feasible flag, else fitness >= FEASIBLE_J (reaches 200 AU within t_target,
    MODEL.md 6); never for a hard-limit job whose trajectory ends inside r(T_max)."""
    if inside_limit_AU(r) is not None:
        return False
    return bool(r.get("feasible", num(r, "fitness") >= FEASIBLE_J))


def infeasible_why(r: dict) -> str | None:
    """Why a job is not feasible, in a few words (None when it is)."""
    if feasible(r):
        return None
    inside = inside_limit_AU(r)
    if inside is not None:
        return f"ends {inside:.2g} AU inside r(T_max) at the reported tolerance"
    reason = r.get("infeasible_reason")
    return str(reason) if reason else f"fitness < {FEASIBLE_J:g}"


def plot_line(ax, rs, x_key, y_key="payload_kg", label="", color=None, ls="-", infeasible_y=None):
    """Line through the jobs; filled markers where feasible, open where not (``infeasible_y``:
    the infeasible ones at that value and left out of the line)."""
    x = np.array([num(r, x_key) for r in rs])
    y = np.array([num(r, y_key) for r in rs])
    feas = np.array([feasible(r) for r in rs], dtype=bool)
    if infeasible_y is not None:
        (ln,) = ax.plot(x[feas], y[feas], ls, lw=1.2, label=label, color=color)
        y = np.where(feas, y, float(infeasible_y))
    else:
        (ln,) = ax.plot(x, y, ls, lw=1.2, label=label, color=color)
    ax.plot(x[feas], y[feas], "o", color=ln.get_color(), ms=5)
    ax.plot(x[~feas], y[~feas], "o", mfc="white", color=ln.get_color(), ms=5)
