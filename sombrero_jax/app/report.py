"""Everything simulate mode writes for one genome: summary.json, trajectory.csv and the figures."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import jax
import numpy as np

from ..model.ephemeris import iso_to_jd_tdb, jd_tdb_to_iso, planar
from ..model.fitness import FEASIBLE_J
from ..model.metrics import Metrics
from ..model.reference import CONVERGED, PAPER
from . import plots as P
from .adapters import array_of, dynamics_of, r_SOM_of, sky_of
from .ephemeris_data import load_ephemeris
from .evaluate import dense_trajectory, evaluate_population
from .files import jsonable, write_csv, write_json
from .schema import Config

if TYPE_CHECKING:
    from omegaconf import DictConfig

SUMMARY_KEYS = (
    "payload_kg",
    "propellant_kg",
    "eps_mass_kg",
    "structure_mass_kg",
    "launch_mass_kg",
    "P0_kW",
    "P_at_rmin_kW",
    "max_thrust_N",
    "r_min_AU",
    "r_aphelion_AU",
    "dv_ep_ms",
    "dv_tsiolkovsky_ms",
    "dv_jga_ms",
    "speed_after_flyby_ms",
    "t_200AU_yr",
    "v_inf_AU_per_yr",
    "fitness",
    "fitness_stages",
    "energy_gain_ep_J_per_kg",
    "energy_gain_jga_J_per_kg",
    "energy_gain_analytic_J_per_kg",
    "oberth_leverage",
    "reached_5p2AU",
    "sun_dive",
    "hyperbolic",
    "som_candidate",
    "c3_km2_s2",
    "launch_angle_rad",
    "mu_pp",
    "t_perihelion_yr",
    "t_end_thrust_yr",
    "n_accepted",
    "n_rejected",
    "r_closest_AU",
    "r_T_max_AU",
    "T_array_rmin_C",
    "T_array_max_C",
    "below_thermal_limit",
    "exit_longitude_deg",
    "angle_to_nose_deg",
)
# summary.json under mission.sky=real adds these (dates as ISO 8601 TDB to the second; positions
# [x, y] AU, ecliptic J2000)
SKY_KEYS = (
    "earth_position_at_launch_AU",
    "jupiter_position_at_flyby_AU",
    "closest_approach_jupiter_AU",
    "r_p_RJ",
    "v_inf_jupiter_ms",
    "turn_angle_deg",
    "t_flyby_yr",
    "jupiter_encounter",
    "in_exit_cone",
)
# summary.json under mission.dynamics=3d adds these, "dynamics": "3d" and "dla_max_deg"
# (initial.dla_max_deg; model/space.py; the sky=real ones, launch asymptote and flyby, are null
# under sky=ideal); a planar summary has none of them
SPACE_KEYS = (
    "exit_latitude_deg",
    "exit_offset_deg",
    "inclination_deg",
    "z_max_AU",
    "launch_dec_deg",
    "launch_dla_deg",
    "launch_rla_deg",
    "in_dla_limit",
    "bplane_angle_deg",
    "jupiter_z_at_flyby_AU",
    "aim_miss_RJ",
)

# (key, label, unit, scale, format) for the printed table
TABLE = (
    ("payload_kg", "payload", "kg", 1.0, "{:.1f}"),
    ("t_200AU_yr", "t_200AU", "yr", 1.0, "{:.3f}"),
    ("r_min_AU", "r_min after aphelion", "AU", 1.0, "{:.4f}"),
    ("P0_kW", "P0", "kW", 1.0, "{:.2f}"),
    ("eps_mass_kg", "m_EPS", "kg", 1.0, "{:.1f}"),
    ("propellant_kg", "propellant", "kg", 1.0, "{:.1f}"),
    ("structure_mass_kg", "structure", "kg", 1.0, "{:.1f}"),
    ("launch_mass_kg", "m0", "kg", 1.0, "{:.0f}"),
    ("dv_ep_ms", "EP delta-v", "m/s", 1.0, "{:.0f}"),
    ("max_thrust_N", "peak thrust", "N", 1.0, "{:.1f}"),
    ("P_at_rmin_kW", "P at r_min", "kW", 1.0, "{:.1f}"),
    ("speed_after_flyby_ms", "speed after flyby", "km/s", 1e-3, "{:.3f}"),
    ("dv_jga_ms", "JGA delta-v", "m/s", 1.0, "{:.0f}"),
    ("v_inf_AU_per_yr", "v_inf_sun", "AU/yr", 1.0, "{:.3f}"),
    ("r_T_max_AU", "r(T_max) array limit", "AU", 1.0, "{:.4f}"),
    ("T_array_rmin_C", "T_array at r_min", "degC", 1.0, "{:.1f}"),
    ("T_array_max_C", "T_array max", "degC", 1.0, "{:.1f}"),
    ("fitness", "fitness J", "", 1.0, "{:.4f}"),
)


# rows of TABLE printed only with an array temperature limit (spacecraft.array.T_max_C)
ARRAY_ROWS = ("r_T_max_AU", "T_array_rmin_C", "T_array_max_C")


def summarize(
    cfg: DictConfig,
    genome: np.ndarray | jax.Array,
    *,
    rtol: float | None = None,
    atol: float | None = None,
) -> dict:
    """Metrics of one genome at the config's (converged) tolerance, JSON-ready
    (non-finite -> None)."""
    res = evaluate_population(cfg, np.asarray(genome)[None, :], rtol=rtol, atol=atol)
    out = {k: getattr(res, k)[0] for k in SUMMARY_KEYS}
    out["sky"] = sky_of(cfg)
    if out["sky"] == "real":
        out.update({k: getattr(res, k)[0] for k in SKY_KEYS})
        out["launch_date"] = _iso(res.launch_jd[0])
        out["flyby_date"] = _iso(res.flyby_jd[0])
    if dynamics_of(cfg) == "3d":
        out["dynamics"] = "3d"
        out.update({k: getattr(res, k)[0] for k in SPACE_KEYS})
        dla_max = getattr(cfg.initial, "dla_max_deg", None)
        out["dla_max_deg"] = None if dla_max is None else float(dla_max)
    out["case"] = cfg.case
    out["alpha_EPS_W_per_kg"] = float(cfg.spacecraft.alpha_EPS)
    out["mu_s"] = float(cfg.spacecraft.mu_s)
    out["r_SOM_AU"] = r_SOM_of(cfg)  # the effective target: r(T_max) under a hard array limit
    out["t_target_yr"] = float(cfg.mission.t_target_yr)
    ar = array_of(cfg)
    out["T_max_C"] = ar.T_max_C
    out["array_limit"] = ar.limit if ar.on else None
    out["rtol"] = float(cfg.solver.rtol if rtol is None else rtol)
    out["feasible"] = bool(res.fitness[0] >= FEASIBLE_J)
    out["infeasible_reason"] = (
        None
        if out["feasible"]
        else infeasible_reason(jax.tree.map(lambda a: a[0], res), ar.T_max_C)
    )
    return jsonable(out)


def _iso(jd) -> str | None:
    """ISO 8601 date-time (TDB, to the second) of a JD; None where it does not exist (NaN)."""
    return jd_tdb_to_iso(float(jd)) if np.isfinite(jd) else None


def infeasible_reason(m: Metrics, T_max_C: float | None = None) -> str:
    """Why one genome's metrics (a Metrics of scalars) are not feasible (J < 4), in words."""
    if bool(m.below_thermal_limit):
        return (
            f"perihelion {float(m.r_closest_AU):.4f} AU below the array temperature limit "
            f"r(T_max = {T_max_C:g} degC) = {float(m.r_T_max_AU):.4f} AU "
            "(spacecraft.array.limit=hard)"
        )
    if bool(m.sun_dive):
        return "sun dive (inside mission.r_sundive_AU)"
    if not bool(m.solver_ok):
        return "the solver did not finish (solver.max_steps)"
    if not bool(m.som_candidate):
        return (
            "not a solar Oberth candidate "
            "(one aphelion >= 2 AU before one solar pass, ending beyond 1 AU)"
        )
    stages = np.asarray(m.fitness_stages, dtype=float)
    missed = (
        f"does not enter Jupiter's SOI (closest approach {float(m.closest_approach_jupiter_AU):.3f}"
        " AU)"
        if np.isfinite(m.closest_approach_jupiter_AU)
        else "does not reach mission.r_jupiter_AU"
    )
    for k, why in (
        (1, f"r_min = {float(m.r_min_AU):.4f} AU outside the stage-1 window"),
        (2, missed),
        (3, "not hyperbolic after the thrust phase"),
    ):
        if stages[k] == 0.0:
            return why
    if not bool(m.in_dla_limit):  # mission.dynamics=3d, initial.dla_max_deg (planar: true)
        return (
            f"launch asymptote declination DLA = {float(m.launch_dla_deg):.2f} deg beyond "
            "initial.dla_max_deg"
        )
    if not bool(m.in_exit_cone):
        if np.isfinite(m.exit_offset_deg):  # mission.dynamics=3d: the cone about (lon, lat)
            return (
                f"exit direction (longitude {float(m.exit_longitude_deg):.1f} deg, latitude "
                f"{float(m.exit_latitude_deg):+.1f} deg) {float(m.exit_offset_deg):.1f} deg from "
                "the exit cone's axis, outside the cone"
            )
        return f"exit longitude {float(m.exit_longitude_deg):.1f} deg outside the exit cone"
    if stages[3] < 1.0:
        return f"late: t_200AU = {float(m.t_200AU_yr):.3f} yr > mission.t_target_yr"
    return f"fitness J = {float(m.fitness):.4f} < {FEASIBLE_J:g}"


def write_report(
    cfg: DictConfig,
    genome: np.ndarray | jax.Array,
    run_dir: str | Path,
    *,
    label: str = "",
    plots: bool = True,
) -> dict:
    """Write summary.json, trajectory.csv, trajectory.png, controller.png into run_dir;
    return the summary."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    prefix = f"{label}_" if label else ""
    summary = summarize(cfg, genome)
    write_json(run_dir / f"{prefix}summary.json", summary)
    traj = dense_trajectory(cfg, genome)
    write_csv(run_dir / f"{prefix}trajectory.csv", traj)
    if plots:
        title = (
            f"{cfg.case or ''}  payload {_fmt(summary['payload_kg'], '{:.1f}')} kg, "
            f"t_200AU {_fmt(summary['t_200AU_yr'], '{:.2f}')} yr, "
            f"J = {_fmt(summary['fitness'], '{:.3f}')}"
        )
        overlay = jupiter_overlay(cfg, summary) if summary.get("sky") == "real" else None
        P.plot_trajectory(
            traj, summary, run_dir / f"{prefix}trajectory.png", title=title, jupiter=overlay
        )
        P.plot_controller(traj, summary, run_dir / f"{prefix}controller.png", title=title)
    return summary


def jupiter_overlay(cfg: DictConfig, summary: dict) -> P.JupiterOverlay:
    """Jupiter's real orbit (one revolution from the launch), its track around the flyby and the
    outgoing v_inf direction, for the trajectory plot (ecliptic J2000, AU)."""
    eph = load_ephemeris()
    jd0 = iso_to_jd_tdb(summary["launch_date"])
    lo, hi = float(eph.jd_min), float(eph.jd_max)
    orbit_jd = np.clip(jd0 + np.linspace(0.0, 4333.0, 400), lo, hi)  # one 11.86 yr revolution
    orbit = np.asarray(planar(eph, "jupiter", orbit_jd)[0])
    at_flyby, track, at_flyby_3d = None, None, None
    if summary.get("flyby_date"):
        jd_f = iso_to_jd_tdb(summary["flyby_date"])
        at_flyby = np.asarray(summary["jupiter_position_at_flyby_AU"])
        track = np.asarray(
            planar(eph, "jupiter", np.clip(jd_f + np.linspace(-60, 60, 25), lo, hi))[0]
        )
        if summary.get("dynamics") == "3d":  # with its height above the ecliptic (AU)
            at_flyby_3d = np.append(at_flyby, summary["jupiter_z_at_flyby_AU"])
    return P.JupiterOverlay(
        orbit=orbit,
        at_flyby=at_flyby,
        track=track,
        r_soi_AU=float(cfg.mission.r_soi_AU),
        at_flyby_3d=at_flyby_3d,
    )


def _fmt(v, f):
    return "-" if v is None else f.format(v)


def format_summary(summary: dict, case: str | None, *, reference: bool = True) -> str:
    """The results table; with reference=True next to the paper's and the converged published
    values."""
    paper = PAPER.get(case, {}) if reference else {}
    conv = CONVERGED.get(case, {}) if reference else {}
    head = f"{'quantity':<22}{'unit':<7}{'sombrero_jax':>14}"
    if reference:
        head += f"{'paper':>12}{'converged':>12}{'diff %':>9}"
    lines = [head, "-" * len(head)]
    limited = summary.get("T_max_C") is not None
    for key, label, unit, scale, f in TABLE:
        if key in ARRAY_ROWS and not limited:  # the published table: no array temperature limit
            continue
        v = summary.get(key)
        row = f"{label:<22}{unit:<7}{_fmt(None if v is None else v * scale, f):>14}"
        if reference:
            p, c = paper.get(key), conv.get(key)
            row += f"{_fmt(None if p is None else p * scale, f):>12}"
            row += f"{_fmt(None if c is None else c * scale, f):>12}"
            row += f"{(100 * (v / c - 1)):>+9.3f}" if (v is not None and c) else f"{'':>9}"
        lines.append(row)
    st = summary.get("fitness_stages") or []
    lines.append(f"{'fitness stages':<22}{'':<7}" + " ".join(f"{s:.4f}" for s in st))
    # sky=real JGA (a closest approach exists): the encounter replaces the 5.2 AU event
    real_jga = summary.get("sky") == "real" and summary.get("closest_approach_jupiter_AU")
    reached = "entered Jupiter's SOI" if real_jga else "reached 5.2 AU"
    lines.append(
        f"{reached}: {summary.get('reached_5p2AU')}   "
        f"feasible (J >= {FEASIBLE_J:g}): {summary.get('feasible')}   "
        f"Oberth leverage: {_fmt(summary.get('oberth_leverage'), '{:.2f}')}"
    )
    if summary.get("T_max_C") is not None:
        lines.append(
            f"array limit: T_max = {summary['T_max_C']:g} degC ({summary.get('array_limit')}), "
            f"r(T_max) = {_fmt(summary.get('r_T_max_AU'), '{:.4f}')} AU, "
            f"target r_SOM = {_fmt(summary.get('r_SOM_AU'), '{:.4f}')} AU"
        )
    if summary.get("sky") == "real":
        lines.append(
            f"sky=real: launch {summary.get('launch_date')} TDB, flyby {summary.get('flyby_date')}"
            f" TDB, closest approach to Jupiter "
            f"{_fmt(summary.get('closest_approach_jupiter_AU'), '{:.3f}')} AU, r_p "
            f"{_fmt(summary.get('r_p_RJ'), '{:.3f}')} R_J, v_inf "
            f"{_fmt(summary.get('v_inf_jupiter_ms'), '{:.0f}')} m/s, turn "
            f"{_fmt(summary.get('turn_angle_deg'), '{:.2f}')} deg"
        )
    lines.append(
        f"exit asymptote: longitude {_fmt(summary.get('exit_longitude_deg'), '{:.2f}')} deg"
        + (" (sky=ideal: from the model's x axis)" if summary.get("sky") != "real" else "")
        + f", {_fmt(summary.get('angle_to_nose_deg'), '{:.2f}')} deg from the heliosphere's nose"
    )
    if summary.get("dynamics") == "3d":
        lines.extend(_space_lines(summary))
    if summary.get("infeasible_reason"):
        lines.append(f"not feasible: {summary['infeasible_reason']}")
    return "\n".join(lines)


def _space_lines(summary: dict) -> list[str]:
    """The printed table's lines of mission.dynamics=3d: the orbit out of the ecliptic, the
    launch asymptote and (sky=real) the flyby's B-plane angle."""
    g = summary.get
    lines = [
        f"3d: inclination {_fmt(g('inclination_deg'), '{:.3f}')} deg, |z| max "
        f"{_fmt(g('z_max_AU'), '{:.4f}')} AU, exit latitude "
        f"{_fmt(g('exit_latitude_deg'), '{:+.2f}')} deg"
        + (
            f" ({g('exit_offset_deg'):.2f} deg from the exit cone's axis)"
            if g("exit_offset_deg") is not None
            else ""
        )
        + f", launch declination {_fmt(g('launch_dec_deg'), '{:+.2f}')} deg"
    ]
    if g("sky") == "real":
        limit = g("dla_max_deg")
        lines.append(
            f"3d launch asymptote: DLA {_fmt(g('launch_dla_deg'), '{:+.2f}')} deg, RLA "
            f"{_fmt(g('launch_rla_deg'), '{:.2f}')} deg (equator of J2000)"
            + (
                ""
                if limit is None
                else f", |DLA| <= initial.dla_max_deg = {limit:g}: {g('in_dla_limit')}"
            )
            + f"; flyby B-plane angle {_fmt(g('bplane_angle_deg'), '{:.1f}')} deg, Jupiter z "
            f"{_fmt(g('jupiter_z_at_flyby_AU'), '{:+.4f}')} AU, the SOI entry aims "
            f"{_fmt(g('aim_miss_RJ'), '{:.0f}')} R_J from the genes' aim point"
        )
    return lines


def print_summary(
    summary: dict, case: str | None, *, reference: bool = True, file: TextIO | None = None
) -> None:
    print(format_summary(summary, case, reference=reference), file=file or sys.stdout, flush=True)


def published_settings(cfg: DictConfig) -> bool:
    """True when the config is the published model (reference columns are meaningful)."""
    d = Config()
    sc, la, mi = cfg.spacecraft, cfg.launcher, cfg.mission
    return (
        sky_of(cfg) == "ideal"
        and sc.alpha_EPS == d.spacecraft.alpha_EPS
        and sc.mu_s == d.spacecraft.mu_s
        and sc.kappa == d.spacecraft.kappa
        and sc.isp == d.spacecraft.isp
        and sc.eta == d.spacecraft.eta
        and sc.p_cap is None
        and not array_of(cfg).on
        and la.m0_max == d.launcher.m0_max
        and mi.r_SOM == d.mission.r_SOM
        and mi.t_target_yr == d.mission.t_target_yr
    )
