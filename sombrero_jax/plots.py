"""Figures of one trajectory and of an optimisation history (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from .physics.constants import R_JUPITER_ORBIT_AU  # noqa: E402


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
        ax.plot(R_JUPITER_ORBIT_AU * np.cos(th), R_JUPITER_ORBIT_AU * np.sin(th), color="tab:orange",
                lw=0.8, ls="--", label="Jupiter orbit (5.2 AU)")
    ax.plot(0, 0, marker="o", color="gold", ms=10 if lim > 2 else 16, mec="darkorange", zorder=5)


def plot_trajectory(traj: dict, summary: dict, path: str | Path, *, title: str = "") -> None:
    """Thrust-phase trajectory coloured by |v|, with a zoomed near-Sun panel."""
    x, y, v = traj["x_AU"], traj["y_AU"], traj["v_kms"]
    thrusting = traj["thrust_N"] > 0
    norm = plt.Normalize(v.min(), v.max())
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2))
    for ax, lim in zip(axes, (max(5.6, np.nanmax(np.abs(np.r_[x, y])) * 1.05), 0.9)):
        _orbits(ax, lim)
        lc = _coloured_path(ax, x, y, v, norm)
        ax.scatter(x[~thrusting][:: max(1, (~thrusting).sum() // 60)],
                   y[~thrusting][:: max(1, (~thrusting).sum() // 60)],
                   s=4, color="grey", zorder=4, label="coasting (no thrust)")
        ax.plot(x[0], y[0], "s", color="tab:blue", ms=6, label="launch")
        ax.plot(x[-1], y[-1], "^", color="tab:red", ms=7, label="end of thrust phase")
        i_p = int(np.argmin(np.where(traj["t_yr"] > 0.1, traj["r_AU"], np.inf)))
        ax.plot(x[i_p], y[i_p], "*", color="k", ms=9,
                label=f"perihelion {summary.get('r_min_AU') or traj['r_AU'][i_p]:.4f} AU")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xlabel("x [AU]")
        ax.set_ylabel("y [AU]")
        ax.grid(alpha=0.3)
    axes[0].set_title("heliocentric thrust phase")
    axes[1].set_title("near-Sun pass (solar Oberth manoeuvre)")
    axes[0].legend(loc="lower left", fontsize=7)
    cb = fig.colorbar(lc, ax=axes, shrink=0.85, pad=0.02)
    cb.set_label("|v| [km/s]")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_controller(traj: dict, summary: dict, path: str | Path, *, title: str = "") -> None:
    """Cumulative delta-v and energy gain on top; controller inputs and outputs below."""
    t = traj["t_yr"]
    fig, ax = plt.subplots(3, 2, figsize=(13, 9.5), sharex=True)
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
    ax[1, 1].set_ylabel("controller inputs")
    ax[1, 1].legend(fontsize=8)
    ax[2, 0].plot(t, np.degrees(traj["theta_rad"]), color="tab:purple")
    ax[2, 0].set_ylabel("thrust angle theta [deg] (0 = prograde)")
    ax[2, 1].plot(t, traj["throttle"], color="tab:green", label="throttle u")
    ax[2, 1].set_ylabel("throttle (after cut-offs)")
    ax3 = ax[2, 1].twinx()
    ax3.plot(t, traj["thrust_N"], color="tab:gray", lw=0.8, label="thrust [N]")
    ax3.set_ylabel("thrust [N]", color="tab:gray")
    tp = summary.get("t_perihelion_yr")
    for a in ax.flat:
        a.grid(alpha=0.3)
        if tp is not None:
            a.axvline(tp, color="k", lw=0.6, ls=":")
    for a in ax[2]:
        a.set_xlabel("time since launch [yr]")
    fig.suptitle(title + ("\n(dotted line: perihelion)" if tp is not None else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_history(hist: dict, path: str | Path, *, title: str = "") -> None:
    """Best / mean fitness and best payload per generation (for optimise and refine)."""
    g = hist["generation"]
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    ax[0].plot(g, hist["best_J"], label="best J")
    for key, label in (("best_rank", "best ranking value"), ("mean_rank", "mean ranking value")):
        if key in hist:
            ax[0].plot(g, hist[key], label=label, alpha=0.7, lw=1.0)
    ax[0].axhline(4.0, color="k", lw=0.6, ls=":", label="feasible (J = 4)")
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
    plt.close(fig)
