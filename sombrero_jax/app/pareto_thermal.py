"""What a hotter array buys, read off a front of payload, t_200AU and the arrays' peak temperature
(mode=pareto with all three objectives): for each flight time of THERMAL_TIMES_YR and each
allowed peak temperature T of THERMAL_GRID_C, the largest payload among the feasible front
points with t_200AU <= t and T_array_max <= T (pareto_thermal.csv, pareto_thermal.png), and the
payload gained per 50 degC at 400 degC (the slope that app/collect_thermal.py states for the
``thermal_limit`` sweep, through the same least-squares rule), set beside that sweep's hard-limit
jobs (THERMAL_LIMIT_SWEEP).

The sweep re-optimises one trajectory per T_max with its perihelion held at r(T_max); the front
reads every T at once from one run, with the perihelion free inside the stage-1 window, so a
front point under T may sit anywhere outside r(T).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..model.thermal import ALPHA_NET_DEFAULT, EPS_DEFAULT
from ..search import pareto as pa
from .collect_thermal import MARGINAL_STEP_C, PAPER_T_MAX_C, emission_name, marginal_slope

THERMAL_TIMES_YR = (20.0, 25.0, 30.0)
THERMAL_GRID_C = tuple(200.0 + 25.0 * k for k in range(13))  # 200, 225, ..., 500 degC
# The thermal_limit sweep's hard-limit jobs, direct, t_target 25 yr, re-optimised per T_max with
# the perihelion at r(T_max) (docs/thermal.md, measured 2026-12-18 at 6ff1113; payload kg at
# rtol 1e-9), per emission: two-sided eps_front = eps_rear = alpha_net = 0.9, one-sided eps_rear 0
THERMAL_LIMIT_SWEEP = {
    ("direct", "two-sided"): tuple(zip(THERMAL_GRID_C, (
        1612.0, 1823.0, 2007.0, 2150.0, 2286.0, 2399.0, 2460.0, 2553.0, 2593.0, 2640.0, 2679.0,
        2710.0, 2715.0,
    ))),
    ("direct", "one-sided"): tuple(zip(THERMAL_GRID_C, (
        760.0, 1048.0, 1257.0, 1501.0, 1692.0, 1838.0, 2007.0, 2142.0, 2262.0, 2355.0, 2449.0,
        2477.0, 2553.0,
    ))),
}  # fmt: skip
THERMAL_SWEEP_T_YR = 25.0
THERMAL_SWEEP_SOURCE = "docs/thermal.md, thermal_limit, limit=hard"
THERMAL_OBJECTIVES = ("payload_kg", "t_200AU_yr", "T_array_max_C")


def applies(names: tuple[str, ...]) -> bool:
    """The front has payload, t_200AU and the peak temperature among its objectives."""
    return all(n in names for n in THERMAL_OBJECTIVES)


def emission_of(alpha_net: float, eps_front: float, eps_rear: float) -> str | None:
    """The sweep's emission name (collect_thermal.emission_name: 'two-sided' / 'one-sided') for
    its arrays (alpha_net = eps_front = the defaults, eps_rear the default or 0), None for any
    other arrays (no sweep to compare with)."""
    if alpha_net != ALPHA_NET_DEFAULT or eps_front != EPS_DEFAULT:
        return None
    if eps_rear not in (EPS_DEFAULT, 0.0):
        return None
    return emission_name(eps_front, eps_rear)


def attainment_table(
    t200_yr: np.ndarray,
    T_max_C: np.ndarray,
    payload_kg: np.ndarray,
    *,
    times_yr: tuple[float, ...] = THERMAL_TIMES_YR,
    temps_C: tuple[float, ...] = THERMAL_GRID_C,
) -> dict[str, np.ndarray]:
    """Columns T_allowed_C and payload_<t>yr_kg: per allowed temperature, the largest payload of
    the points (feasible ones only: the caller selects) with t_200AU <= t and T_array_max <= T
    (search/pareto.py attainment of the points under T; NaN where none)."""
    t200_yr = np.asarray(t200_yr, dtype=np.float64)
    T_max_C = np.asarray(T_max_C, dtype=np.float64)
    payload_kg = np.asarray(payload_kg, dtype=np.float64)
    out = {"T_allowed_C": np.asarray(temps_C, dtype=np.float64)}
    for t in times_yr:
        out[column_of(t)] = np.array(
            [pa.attainment(t200_yr[T_max_C <= T], payload_kg[T_max_C <= T], t) for T in temps_C]
        )
    return out


def column_of(t_yr: float) -> str:
    return f"payload_{t_yr:g}yr_kg"


def curves(table: dict[str, np.ndarray]) -> list[tuple[float, np.ndarray]]:
    """(t yr, best payload per allowed temperature) of each payload column of a table."""
    return [
        (float(col[len("payload_") : -len("yr_kg")]), v)
        for col, v in table.items()
        if col.startswith("payload_")
    ]


def marginals(table: dict[str, np.ndarray]) -> dict[float, float | None]:
    """{t (yr): payload (kg) per 50 degC of allowed temperature at 400 degC} (None: the front
    has no points on both sides of 400 degC within 50 degC)."""
    T = table["T_allowed_C"]
    return {
        t: marginal_slope(T, v, at_C=PAPER_T_MAX_C, step_C=MARGINAL_STEP_C)
        for t, v in curves(table)
    }


def plot_thermal(
    table: dict[str, np.ndarray],
    path: str | Path,
    *,
    sweep: tuple[tuple[float, float], ...] = (),
    sweep_label: str = "",
    title: str = "",
) -> None:
    """pareto_thermal.png: the front's best payload vs the allowed peak temperature, one curve
    per flight time, with the sweep's jobs (at THERMAL_SWEEP_T_YR) as stars."""
    fig = Figure(figsize=(7.2, 4.8), layout="constrained")
    ax = fig.subplots()
    T = table["T_allowed_C"]
    for t, v in curves(table):
        ax.plot(T, v, "o-", ms=4, lw=1.3, label=f"front: t_200AU <= {t:g} yr")
    if sweep:
        sT, sp = (np.asarray(a) for a in zip(*sweep))
        ax.plot(sT, sp, "*", ms=11, color="tab:red", zorder=4, label=sweep_label)
    ax.axvline(PAPER_T_MAX_C, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("allowed array peak temperature (degC)")
    ax.set_ylabel("payload at 200 AU (kg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)


def sweep_of(case: str, emission: str | None) -> tuple[tuple[float, float], ...]:
    return THERMAL_LIMIT_SWEEP.get((case, emission), ()) if emission else ()


def sweep_marginal(sweep: tuple[tuple[float, float], ...]) -> float | None:
    """The sweep's payload per 50 degC at 400 degC, by the same rule as the front's."""
    if not sweep:
        return None
    T, p = (np.asarray(a) for a in zip(*sweep))
    return marginal_slope(T, p, at_C=PAPER_T_MAX_C, step_C=MARGINAL_STEP_C)
