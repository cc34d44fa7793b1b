"""Figures: one trajectory, an optimisation or refinement history, a sensitivity map.

Figures are drawn on ``matplotlib.figure.Figure`` objects and saved to files, without
pyplot: no GUI backend is chosen or needed, and importing this module changes no
global matplotlib state.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from ..model.constants import R_JUPITER_ORBIT_AU
from ..model.fitness import FEASIBLE_J


def _coloured_path(ax, x, y, c, norm, cmap="viridis", lw=1.6):
    pts = np.column_stack([x, y]).reshape(-1, 1, 2)
    seg = np.concatenate([pts[:-1], pts[1:]], axis=1)
    lc = LineCollection(seg, cmap=cmap, norm=norm, linewidths=lw)
    lc.set_array(0.5 * (c[:-1] + c[1:]))
    ax.add_collection(lc)
    return lc


def _orbits(ax, lim):
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="tab:blue", lw=0.8, ls="--", label="Earth orbit (1 AU)")
    if lim > 4:
        ax.plot(
            R_JUPITER_ORBIT_AU * np.cos(th),
            R_JUPITER_ORBIT_AU * np.sin(th),
            color="tab:orange",
            lw=0.8,
            ls="--",
            label="Jupiter orbit (5.2 AU)",
        )
    ax.plot(0, 0, marker="o", color="gold", ms=10 if lim > 2 else 16, mec="darkorange", zorder=5)


class JupiterOverlay(NamedTuple):
    """What the trajectory plot shows of the real Jupiter (sky=real; ecliptic J2000, AU)."""

    orbit: np.ndarray  # (n, 2) one revolution from the launch
    at_flyby: np.ndarray | None  # (2,) its position at the flyby (None: no encounter)
    track: np.ndarray | None  # (k, 2) its positions +-60 days around the flyby
    r_soi_AU: float
    # mission.dynamics=3d: its (x, y, z) at the flyby (the out-of-plane panel; None: planar or no
    # encounter)
    at_flyby_3d: np.ndarray | None = None


def _real_jupiter(ax, jup: JupiterOverlay, *, zoom: bool = False) -> None:
    ax.plot(*jup.orbit.T, color="tab:orange", lw=0.8, ls="--", label="Jupiter's orbit (DE421)")
    if jup.at_flyby is not None:
        ax.plot(
            *jup.at_flyby,
            "o",
            color="tab:orange",
            mec="k",
            ms=9 if zoom else 7,
            label="Jupiter at the flyby",
            zorder=6,
        )
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(
            jup.at_flyby[0] + jup.r_soi_AU * np.cos(th),
            jup.at_flyby[1] + jup.r_soi_AU * np.sin(th),
            color="tab:orange",
            lw=0.8,
            label=f"SOI ({jup.r_soi_AU:g} AU)",
        )
        if zoom and jup.track is not None:
            ax.plot(*jup.track.T, ".", color="tab:orange", ms=3, label="Jupiter +-60 d")


def plot_trajectory(
    traj: dict,
    summary: dict,
    path: str | Path,
    *,
    title: str = "",
    jupiter: JupiterOverlay | None = None,
) -> None:
    """Thrust-phase trajectory coloured by |v|, with a zoomed near-Sun panel; under sky=real
    (``jupiter``) Jupiter's real orbit, its position at the flyby and a third, encounter panel;
    under mission.dynamics=3d (a ``z_AU`` column) a last panel, the height above the ecliptic
    against the heliocentric distance (the x-y panels are the projection on the ecliptic)."""
    x, y, v = traj["x_AU"], traj["y_AU"], traj["v_kms"]
    thrusting = traj["thrust_N"] > 0
    norm = Normalize(v.min(), v.max())
    three_d = "z_AU" in traj
    n_panels = (2 if jupiter is None else 3) + three_d
    fig = Figure(figsize=(6.5 * n_panels, 6.2))
    axes = fig.subplots(1, n_panels)
    for k, (ax, lim) in enumerate(
        zip(axes, (max(5.6, np.nanmax(np.abs(np.r_[x, y])) * 1.05), 0.9))
    ):
        if jupiter is not None and k == 0:
            th = np.linspace(0, 2 * np.pi, 400)
            ax.plot(np.cos(th), np.sin(th), color="tab:blue", lw=0.8, ls="--", label="1 AU")
            ax.plot(0, 0, marker="o", color="gold", ms=10, mec="darkorange", zorder=5)
            _real_jupiter(ax, jupiter)
        else:
            _orbits(ax, lim)
        lc = _coloured_path(ax, x, y, v, norm)
        ax.scatter(
            x[~thrusting][:: max(1, (~thrusting).sum() // 60)],
            y[~thrusting][:: max(1, (~thrusting).sum() // 60)],
            s=4,
            color="grey",
            zorder=4,
            label="coasting (no thrust)",
        )
        ax.plot(x[0], y[0], "s", color="tab:blue", ms=6, label="launch")
        ax.plot(x[-1], y[-1], "^", color="tab:red", ms=7, label="end of thrust phase")
        i_p = int(np.argmin(np.where(traj["t_yr"] > 0.1, traj["r_AU"], np.inf)))
        ax.plot(
            x[i_p],
            y[i_p],
            "*",
            color="k",
            ms=9,
            label=f"perihelion {summary.get('r_min_AU') or traj['r_AU'][i_p]:.4f} AU",
        )
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xlabel("x [AU]")
        ax.set_ylabel("y [AU]")
        ax.grid(alpha=0.3)
    axes[0].set_title("heliocentric thrust phase" + (" (ecliptic J2000)" if jupiter else ""))
    axes[1].set_title("near-Sun pass (solar Oberth manoeuvre)")
    if jupiter is not None:
        _encounter_panel(axes[2], jupiter, traj, summary, norm)
    if three_d:
        _out_of_plane_panel(axes[-1], traj, summary, norm, jupiter)
    axes[0].legend(loc="lower left", fontsize=7)
    cb = fig.colorbar(lc, ax=axes, shrink=0.85, pad=0.02)
    cb.set_label("|v| [km/s]")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)


def _encounter_panel(ax, jup: JupiterOverlay, traj: dict, summary: dict, norm) -> None:
    """Zoom on the Jupiter encounter (or, without one, on the closest approach)."""
    x, y = traj["x_AU"], traj["y_AU"]
    if jup.at_flyby is not None:
        centre = jup.at_flyby
        half = 4.0 * jup.r_soi_AU
        ax.set_title(
            f"Jupiter encounter {summary.get('flyby_date') or ''}\n"
            f"r_p {summary.get('r_p_RJ') or float('nan'):.2f} R_J, v_inf "
            f"{(summary.get('v_inf_jupiter_ms') or float('nan')) / 1e3:.2f} km/s, turn "
            f"{summary.get('turn_angle_deg') or float('nan'):.1f} deg",
            fontsize=9,
        )
    else:
        centre = np.array([x[-1], y[-1]])
        half = 1.5
        ax.set_title(
            "no Jupiter encounter: closest approach "
            f"{summary.get('closest_approach_jupiter_AU') or float('nan'):.3f} AU",
            fontsize=9,
        )
    _real_jupiter(ax, jup, zoom=True)
    _coloured_path(ax, x, y, traj["v_kms"], norm)
    ax.plot(x[-1], y[-1], "^", color="tab:red", ms=7, label="end of thrust phase")
    lon = summary.get("exit_longitude_deg")
    if lon is not None and jup.at_flyby is not None:
        d = np.radians(lon)
        ax.annotate(
            "",
            xy=(centre[0] + half * 0.8 * np.cos(d), centre[1] + half * 0.8 * np.sin(d)),
            xytext=tuple(centre),
            arrowprops=dict(arrowstyle="->", color="tab:green"),
        )
        ax.plot([], [], color="tab:green", label=f"exit asymptote {lon:.1f} deg")
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x [AU]")
    ax.set_ylabel("y [AU]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=7)


def _out_of_plane_panel(ax, traj: dict, summary: dict, norm, jup: JupiterOverlay | None) -> None:
    """mission.dynamics=3d: z (AU) against the 3D heliocentric distance r (AU), coloured by |v|,
    with Jupiter at the flyby (sky=real: its DE421 height; sky=ideal: the published model's
    Jupiter, in the ecliptic at mission.r_jupiter_AU)."""
    r, z = traj["r_AU"], traj["z_AU"]
    _coloured_path(ax, r, z, traj["v_kms"], norm)
    ax.axhline(0.0, color="0.5", lw=0.8, ls="--", label="ecliptic (z = 0)")
    ax.plot(r[0], z[0], "s", color="tab:blue", ms=6, label="launch")
    ax.plot(r[-1], z[-1], "^", color="tab:red", ms=7, label="end of thrust phase")
    k = int(np.argmax(np.abs(z)))
    ax.plot(r[k], z[k], "D", color="tab:purple", ms=5, label=f"|z| max {abs(z[k]):.3g} AU")
    if jup is not None and jup.at_flyby_3d is not None:
        pj = np.asarray(jup.at_flyby_3d)
        ax.plot(
            np.sqrt(np.sum(pj**2)),
            pj[2],
            "o",
            color="tab:orange",
            mec="k",
            ms=8,
            label=f"Jupiter at the flyby (z = {pj[2]:+.3f} AU)",
            zorder=6,
        )
    elif jup is None and summary.get("reached_5p2AU"):
        ax.plot(
            R_JUPITER_ORBIT_AU,
            0.0,
            "o",
            color="tab:orange",
            mec="k",
            ms=8,
            label="Jupiter (the published model: in the ecliptic)",
            zorder=6,
        )
    lat = summary.get("exit_latitude_deg")
    inc = summary.get("inclination_deg")
    ax.set_title(
        "out of the ecliptic"
        + (f": inclination {inc:.2f} deg" if inc is not None else "")
        + (f", exit latitude {lat:+.2f} deg" if lat is not None else ""),
        fontsize=9,
    )
    # room for Jupiter (5.2 AU, ~0.1 AU above or below the ecliptic) and a flat path (z = 0)
    z_jup = abs(float(jup.at_flyby_3d[2])) if jup is not None and jup.at_flyby_3d is not None else 0
    top = max(float(np.nanmax(np.abs(z))), z_jup, 1e-3) * 1.3
    ax.set_ylim(-top, top)
    r_jup = (
        float(np.sqrt(np.sum(np.asarray(jup.at_flyby_3d) ** 2)))
        if jup is not None and jup.at_flyby_3d is not None
        else R_JUPITER_ORBIT_AU
    )
    ax.set_xlim(0.0, max(float(np.nanmax(r)), r_jup, R_JUPITER_ORBIT_AU) * 1.08)
    ax.set_xlabel("heliocentric distance r [AU]")
    ax.set_ylabel("z above the ecliptic [AU]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=7)


def plot_controller(traj: dict, summary: dict, path: str | Path, *, title: str = "") -> None:
    """Cumulative delta-v and energy gain on top; controller inputs and outputs; at the bottom the
    arrays' temperature (degC, with T_max) and the available power against the full-Sun P(r)
    (kW)."""
    t = traj["t_yr"]
    fig = Figure(figsize=(13, 12.5))
    ax = fig.subplots(4, 2, sharex=True)
    a = ax[0, 0]
    a.plot(t, traj["dv_ms"] / 1e3, color="tab:blue")
    a.set_ylabel("cumulative EP delta-v [km/s]")
    a2 = ax[0, 1]
    a2.plot(t, traj["energy_gain_ep_J_per_kg"] / 1e9, color="tab:red")
    a2.set_ylabel("EP energy gain [GJ/kg]")
    ax[1, 0].plot(t, traj["in_r_AU"], label="r [AU]")
    ax[1, 0].plot(t, traj["in_angle_rev"], label="true anomaly / 2 pi (unwrapped)")
    ax[1, 0].set_ylabel("controller inputs")
    ax[1, 0].legend(fontsize=8)
    ax[1, 1].plot(t, traj["in_phi_rad"], label="flight-path angle phi [rad]")
    ax[1, 1].plot(t, traj["in_v_over_vE"], label="|v| / v_E")
    if "in_sin_jupiter" in traj:  # controller.inputs=phasing
        ax[1, 1].plot(t, traj["in_sin_jupiter"], label="sin(Jupiter lon - polar angle)")
        ax[1, 1].plot(t, traj["in_cos_jupiter"], label="cos(Jupiter lon - polar angle)")
    if "beta_rad" in traj:  # mission.dynamics=3d
        ax[1, 1].plot(t, traj["in_z_over_r"], label="z / r")
        ax[1, 1].plot(t, traj["in_vz_over_v"], label="v_z / |v|")
    ax[1, 1].set_ylabel("controller inputs")
    ax[1, 1].legend(fontsize=8)
    ax[2, 0].plot(t, np.degrees(traj["theta_rad"]), color="tab:purple")
    ax[2, 0].set_ylabel("thrust angle theta [deg] (0 = prograde)")
    if "beta_rad" in traj:
        ax[2, 0].lines[-1].set_label("theta, in the orbit plane")
        ax[2, 0].plot(
            t,
            np.degrees(traj["beta_rad"]),
            color="tab:cyan",
            label="beta, out of the plane (+ north)",
        )
        ax[2, 0].set_ylabel("thrust angles [deg] (theta 0 = prograde)")
        ax[2, 0].legend(fontsize=8)
    ax[2, 1].plot(t, traj["throttle"], color="tab:green", label="throttle u")
    ax[2, 1].set_ylabel("throttle (after cut-offs)")
    ax3 = ax[2, 1].twinx()
    ax3.plot(t, traj["thrust_N"], color="tab:gray", lw=0.8, label="thrust [N]")
    ax3.set_ylabel("thrust [N]", color="tab:gray")
    _array_panels(ax[3, 0], ax[3, 1], traj, summary)
    tp = summary.get("t_perihelion_yr")
    for a in ax.flat:
        a.grid(alpha=0.3)
        if tp is not None:
            a.axvline(tp, color="k", lw=0.6, ls=":")
    for a in ax[3]:
        a.set_xlabel("time since launch [yr]")
    fig.suptitle(title + ("\n(dotted line: perihelion)" if tp is not None else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _array_panels(ax_T, ax_P, traj: dict, summary: dict) -> None:
    """The arrays' temperature (degC) with the limit T_max, and the available power (after the
    p_cap / tilt caps) against the full-Sun P0 (1 AU / r)^kappa (kW); insets zoom on the
    perihelion."""
    t = traj["t_yr"]
    T_max, limit = summary.get("T_max_C"), summary.get("array_limit")
    tp = summary.get("t_perihelion_yr")
    near = (np.abs(t - tp) <= 0.06) if tp is not None else np.zeros_like(t, dtype=bool)
    panels = (
        (ax_T, (("T_array_C", "tab:red", "-", "array temperature"),)),
        (
            ax_P,
            (
                ("power_kW", "tab:orange", "-", "available power (after caps)"),
                ("power_full_sun_kW", "tab:brown", "--", "full-Sun P0 (1 AU / r)^kappa"),
            ),
        ),
    )
    for ax, series in panels:
        axes = [ax]
        if near.sum() > 2:
            axes.append(ax.inset_axes([0.6, 0.3, 0.38, 0.62]))
        for i, a in enumerate(axes):
            sel = slice(None) if i == 0 else near
            for key, colour, ls, label in series:
                a.plot(
                    t[sel],
                    traj[key][sel],
                    color=colour,
                    ls=ls,
                    lw=1.2 if i == 0 else 1.0,
                    label=label if i == 0 else None,
                )
            if ax is ax_T and T_max is not None:
                r_T = summary.get("r_T_max_AU")
                r_txt = f", r(T_max) = {r_T:.4f} AU" if r_T is not None else ""
                a.axhline(
                    T_max,
                    color="k",
                    lw=1.0,
                    ls=":",
                    label=f"T_max = {T_max:g} degC ({limit}{r_txt})" if i == 0 else None,
                )
            if i:
                a.tick_params(labelsize=7)
                a.grid(alpha=0.3)
                a.set_title("near the perihelion", fontsize=7)
    ax_T.set_ylabel("array temperature [degC]")
    ax_T.legend(fontsize=8, loc="upper left")
    ax_P.set_ylabel("array power [kW]")
    ax_P.legend(fontsize=8, loc="upper left")


def _level_crossing(
    alpha: np.ndarray, mu_s: np.ndarray, payload: np.ndarray, level: float, s: float
) -> float | None:
    """alpha_EPS (W/kg) where the payload map reaches `level` (kg) at structure fraction s; None off
    the map.

    Linear in mu_s and in 1 / alpha_EPS between grid points: exact for the closed form.
    """
    i = int(np.clip(np.searchsorted(mu_s, s) - 1, 0, len(mu_s) - 2))
    w = (s - mu_s[i]) / (mu_s[i + 1] - mu_s[i])
    row = (1.0 - w) * payload[i] + w * payload[i + 1]
    if not (np.all(np.diff(row) > 0.0) and row[0] <= level <= row[-1]):
        return None
    return float(1.0 / np.interp(level, row, 1.0 / alpha))


def plot_map(
    alpha: np.ndarray,
    mu_s: np.ndarray,
    payload: np.ndarray,
    path: str | Path,
    *,
    ref_point: tuple[float, float, float],
    ref_label: str = "",
    title: str = "",
    step_kg: float = 1000.0,
    threshold_mu_s: float | None = None,
    threshold_values: dict[float, float] | None = None,
) -> None:
    """Closed-form sensitivity map: payload (kg, shape (n_mu_s, n_alpha)) over alpha_EPS (W/kg) x
    mu_s.

    Heat map with labelled isolines every step_kg (kg), the m_pl = 0 boundary, the 100 kg isoline
    dashed, the reference point ref_point = (alpha_EPS W/kg, mu_s, payload kg) and, optionally, the
    thresholds {payload kg: alpha_EPS W/kg} at threshold_mu_s marked.
    """
    fig = Figure(figsize=(7.6, 5.6), constrained_layout=True)
    ax = fig.subplots()
    top = float(np.ceil(max(float(np.nanmax(payload)), step_kg) / 500.0) * 500.0)
    ax.set_facecolor("0.88")
    # contourf leaves values below the lowest level (m_pl < 0) unfilled, with an exact boundary
    mesh = ax.contourf(alpha, mu_s, payload, levels=np.linspace(0.0, top, 41), cmap="viridis")
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("payload at 200 AU (kg)")
    if payload.min() < 0.0:
        ax.contourf(
            alpha, mu_s, payload, levels=[payload.min() - 1.0, 0.0], colors="none", hatches=["//"]
        )

    levels = np.arange(step_kg, top, step_kg)
    if levels.size:
        cs = ax.contour(alpha, mu_s, payload, levels=levels, colors="white", linewidths=1.0)
        ax.clabel(cs, fmt=lambda v: f"{v:,.0f} kg", fontsize=8)
    ax.contour(alpha, mu_s, payload, levels=[0.0], colors="black", linewidths=2.0)
    ax.contour(alpha, mu_s, payload, levels=[100.0], colors="aqua", linewidths=1.4, linestyles="--")
    # the two lines run close together: label them by hand, on either side
    box = dict(boxstyle="round,pad=0.2", fc="white", ec="0.4", alpha=0.9)
    for level, frac, offset, text in (
        (0.0, 0.75, (-78, 12), "m_pl = 0"),
        (100.0, 0.2, (22, -4), "100 kg"),
    ):
        s_lab = mu_s[0] + frac * (mu_s[-1] - mu_s[0])
        a_lab = _level_crossing(alpha, mu_s, payload, level, s_lab)
        if a_lab is not None:
            ax.annotate(
                text,
                (a_lab, s_lab),
                xytext=offset,
                textcoords="offset points",
                fontsize=8,
                bbox=box,
                arrowprops=dict(arrowstyle="-", color="0.2", lw=0.8),
            )

    if threshold_mu_s is not None:
        ax.axhline(threshold_mu_s, color="0.3", lw=0.6, ls=":")
        for i, (m, a) in enumerate(sorted((threshold_values or {}).items())):
            if np.isfinite(a) and alpha[0] <= a <= alpha[-1]:
                ax.plot(a, threshold_mu_s, marker="o", ms=5, color="tab:red", zorder=6)
                # alternate below-left / above-right so that close thresholds stay readable
                xy, ha = ((-6, -28), "right") if i % 2 == 0 else ((6, 8), "left")
                ax.annotate(
                    f"{a:.2f} W/kg\n({m:g} kg)",
                    (a, threshold_mu_s),
                    xytext=xy,
                    ha=ha,
                    textcoords="offset points",
                    fontsize=7,
                    color="tab:red",
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8),
                )
    a_ref, s_ref, m_ref = ref_point
    ax.plot(
        a_ref,
        s_ref,
        marker="*",
        ms=15,
        color="tab:orange",
        mec="black",
        zorder=7,
        label=f"reference: {a_ref:g} W/kg, mu_s = {s_ref:.2f}, {m_ref:,.0f} kg",
    )
    ax.plot([], [], color="black", lw=2.0, label="m_pl = 0 (feasibility boundary)")
    ax.plot([], [], color="aqua", lw=1.4, ls="--", label="100 kg")
    ax.plot([], [], color="white", lw=1.0, label=f"every {step_kg:,.0f} kg")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9, facecolor="0.7", edgecolor="0.3")
    ax.set_xlabel("specific power alpha_EPS (W/kg)")
    ax.set_ylabel("structure fraction mu_s")
    ax.set_title(title or ref_label, fontsize=9)
    fig.savefig(path, dpi=140)


def plot_history(hist: dict, path: str | Path, *, title: str = "") -> None:
    """Best / mean fitness and best payload per generation (for optimise and refine)."""
    g = hist["generation"]
    fig = Figure(figsize=(12, 4.5))
    ax = fig.subplots(1, 2)
    ax[0].plot(g, hist["best_J"], label="best J")
    for key, label in (("best_rank", "best ranking value"), ("mean_rank", "mean ranking value")):
        if key in hist:
            ax[0].plot(g, hist[key], label=label, alpha=0.7, lw=1.0)
    ax[0].axhline(FEASIBLE_J, color="k", lw=0.6, ls=":", label=f"feasible (J = {FEASIBLE_J:g})")
    released = np.asarray(hist.get("release", np.zeros_like(g))) > 0.0
    if released.any():  # the continuation phase: fixed launch genes still released
        for a in ax:
            a.axvspan(g[0], g[released].max(), color="0.9", zorder=0)
        ax[0].plot([], [], color="0.8", lw=6, label="continuation (launch genes released)")
    ax[0].set_xlabel("generation")
    ax[0].set_ylabel("fitness J")
    ax[0].legend(loc="lower right", fontsize=8)
    ax[1].plot(g, hist["best_payload_kg"], color="tab:green")
    ax[1].set_xlabel("generation")
    ax[1].set_ylabel("payload of the best [kg]")
    ax[1].ticklabel_format(axis="y", useOffset=False, style="plain")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_refine_history(
    hist: dict, path: str | Path, *, target_yr: float, band: tuple[float, float], title: str = ""
) -> None:
    """Exact-model payload (kg), t_200AU (yr, target_yr dashed) and r_min (AU, band dashed) of every
    refinement start against the iteration (the history columns of search.refine.refine_genomes)."""
    fig = Figure(figsize=(15, 4.5))
    ax = fig.subplots(1, 3)
    keys = np.unique(np.stack([hist["genome"], hist["start"]], axis=1), axis=0)
    for gk, sk in keys:
        sel = (hist["genome"] == gk) & (hist["start"] == sk)
        st, feas = hist["step"][sel], hist["feasible"][sel] > 0.5
        lab = f"genome {int(gk)} start {int(sk)}"
        (line,) = ax[0].plot(st, np.where(feas, hist["payload_kg"][sel], np.nan), lw=1.2, label=lab)
        ax[0].plot(
            st,
            np.where(feas, np.nan, hist["payload_kg"][sel]),
            ".",
            ms=2,
            color=line.get_color(),
            alpha=0.4,
        )
        ax[1].plot(st, hist["t_200AU_yr"][sel], lw=1.0, color=line.get_color())
        ax[2].plot(st, hist["r_min_AU"][sel], lw=1.0, color=line.get_color())
    first = hist["step"] == 0
    for p0 in np.unique(hist["payload_kg"][first & (hist["start"] == 0)]):
        ax[0].axhline(p0, color="k", lw=0.6, ls=":")
    ax[0].set_ylabel("payload, exact model [kg] (dots: infeasible)")
    ax[1].axhline(target_yr, color="r", lw=0.8, ls="--", label="target")
    t_all = hist["t_200AU_yr"][np.isfinite(hist["t_200AU_yr"])]
    if t_all.size:  # zoom on the constraint; far-off early iterates leave the frame
        lo_t = max(float(t_all.min()), target_yr - 0.1)
        ax[1].set_ylim(lo_t - 0.005, min(float(t_all.max()), target_yr + 0.05) + 0.005)
    ax[1].set_ylabel("t_200AU [yr] (zoomed on the target)")
    for b in band:
        ax[2].axhline(b, color="r", lw=0.8, ls="--")
    ax[2].set_ylabel("r_min after aphelion [AU]")
    for a in ax:
        a.set_xlabel("iteration")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_window(
    dates: list,
    payload_kg: np.ndarray,
    feasible: np.ndarray,
    path: str | Path,
    *,
    ideal_kg: float,
    ideal_label: str,
    title: str = "",
) -> None:
    """mode=window: payload of each date's best genome vs launch date (datetimes, TDB); feasible
    dates as dots, infeasible ones as crosses on the axis (nothing delivered in time); the
    sky=ideal reference dashed."""
    fig = Figure(figsize=(12, 4.8))
    ax = fig.subplots()
    ok = np.asarray(feasible, dtype=bool)
    pay = np.asarray(payload_kg, dtype=np.float64)
    x = np.asarray(dates, dtype="datetime64[s]")
    ax.plot(x, np.where(ok, pay, np.nan), color="tab:blue", lw=1.0, alpha=0.6)
    ax.plot(x[ok], pay[ok], "o", ms=3.5, color="tab:blue", label=f"feasible ({ok.sum()} dates)")
    ax.plot(
        x[~ok],
        np.zeros((~ok).sum()),
        "x",
        ms=4,
        color="0.55",
        clip_on=False,
        label=f"infeasible ({(~ok).sum()} dates: no payload at 200 AU in time)",
    )
    if np.isfinite(ideal_kg):
        ax.axhline(ideal_kg, color="k", ls="--", lw=1.0, label=ideal_label)
    top = np.nanmax(np.concatenate([pay[ok], [ideal_kg if np.isfinite(ideal_kg) else 1.0]]))
    ax.set_ylim(0.0, 1.3 * top)  # room for the legend above the data
    ax.set_xlabel("launch date (TDB)")
    ax.set_ylabel("payload to 200 AU [kg]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_window_exit(
    year: np.ndarray,
    exit_longitude_deg: np.ndarray,
    payload_kg: np.ndarray,
    feasible: np.ndarray,
    path: str | Path,
    *,
    nose_lon_deg: float,
    cone: tuple[float, float] | None = None,
    title: str = "",
) -> None:
    """mode=window: exit longitude (angle) of each date's best genome, launch date as the radius,
    colour = payload (feasible dates; infeasible ones grey); the nose's longitude and, with an
    exit constraint, its cone (centre, half-width in deg) marked."""
    fig = Figure(figsize=(7.5, 7.0))
    ax = fig.add_subplot(projection="polar")
    ok = np.asarray(feasible, dtype=bool) & np.isfinite(exit_longitude_deg)
    th = np.radians(np.asarray(exit_longitude_deg, dtype=np.float64))
    r0 = float(np.floor(np.nanmin(year))) - 1.0  # the innermost year sits off the centre
    r = np.asarray(year, dtype=np.float64) - r0
    bad = ~ok & np.isfinite(th)
    ax.scatter(th[bad], r[bad], s=12, c="0.7", marker="x", label="infeasible")
    if ok.any():
        sc = ax.scatter(th[ok], r[ok], s=22, c=payload_kg[ok], cmap="viridis", label="feasible")
        fig.colorbar(sc, ax=ax, pad=0.1, shrink=0.75, label="payload [kg]")
    r_max = float(np.nanmax(r)) + 0.5
    if cone is not None:
        c, w = np.radians(cone[0]), np.radians(cone[1])
        ax.fill_between(
            np.linspace(c - w, c + w, 50), 0.0, r_max, color="tab:orange", alpha=0.15,
            label=f"exit cone ({cone[1]:g} deg)",
        )  # fmt: skip
    ax.plot([np.radians(nose_lon_deg)] * 2, [0.0, r_max], color="tab:red", lw=1.5,
            label=f"nose ({nose_lon_deg:g} deg)")  # fmt: skip
    ticks = np.arange(np.ceil(np.nanmin(year)), np.nanmax(year) + 1.0, 2.0 if r_max > 8 else 1.0)
    ax.set_rticks(ticks - r0)
    ax.set_yticklabels([f"{t:.0f}" for t in ticks], fontsize=7)
    ax.set_rlim(0.0, r_max)
    ax.set_title(title or "exit longitude (ecliptic J2000) vs launch year (radius)", fontsize=10)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.15, -0.12), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
