"""Numeric model parameters as a pytree of traced scalars (one compile serves every sweep point)."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from .ephemeris import Ephemeris


class SkyParams(NamedTuple):
    """The numbers of ``sky=real`` (model/sky.py): ephemeris tables, launch window, encounter.

    Under ``sky=ideal`` ``ModelParams.sky`` is None: the pytree, and so the compiled program,
    are those of the published model.
    """

    eph: Ephemeris  # DE421 excerpt (traced arrays)
    jd_window_start: jnp.ndarray  # JD TDB of the launch window's start (= the launch date if fixed)
    window_days: jnp.ndarray  # days, length of the launch window (0: a fixed launch date)
    mission_fixed: jnp.ndarray  # (3,) 1.0 where a mission gene comes from the config
    mission_value: jnp.ndarray  # (3,) the fixed values (launch day, r_p R_J, side)
    rp_min_RJ: jnp.ndarray  # lower bound of the flyby periapsis gene
    rp_max_RJ: jnp.ndarray  # upper bound
    r_soi_AU: jnp.ndarray  # Jupiter's sphere of influence (the encounter event)
    t_horizon_s: jnp.ndarray  # the encounter is looked for up to this time after launch
    exit_lon_rad: jnp.ndarray  # target ecliptic longitude of the exit asymptote (NaN = off)
    exit_cone_rad: jnp.ndarray  # half-angle of the allowed exit cone


class SpaceParams(NamedTuple):
    """The numbers of ``mission.dynamics=3d`` (model/dynamics3d.py, model/space.py).

    Under the planar dynamics ``ModelParams.space`` is None: the pytree, and so the compiled
    program, are the planar ones. Angles in rad.
    """

    dec_fixed: jnp.ndarray  # 1.0: the launch declination is initial.launch_dec_deg, not a gene
    dec_value: jnp.ndarray  # rad, that value
    dec_max_rad: jnp.ndarray  # the declination gene is clipped to [-dec_max, dec_max]
    bplane_fixed: jnp.ndarray  # 1.0: the B-plane angle is initial.flyby_bplane_deg, not a gene
    bplane_value: jnp.ndarray  # rad, that value
    bplane_lo_rad: jnp.ndarray  # the B-plane gene is clipped to [lo, hi]
    bplane_hi_rad: jnp.ndarray
    dla_max_rad: jnp.ndarray  # initial.dla_max_deg: |DLA| above it fails the exit stage (NaN: off)
    exit_lat_rad: jnp.ndarray  # ecliptic latitude of the exit cone's axis (with exit_lon_rad)


class ModelParams(NamedTuple):
    """All numbers of the model that do not change array shapes (SI unless stated)."""

    m0_max: jnp.ndarray  # kg
    gamma: jnp.ndarray  # s^2/km^2
    alpha_EPS: jnp.ndarray  # W/kg
    mu_s: jnp.ndarray
    kappa: jnp.ndarray
    isp: jnp.ndarray  # s
    eta: jnp.ndarray
    p_cap: jnp.ndarray  # W (inf = no cap)
    # the arrays' temperature limit (model/thermal.py)
    T_max_K: jnp.ndarray  # K, NaN = no limit
    alpha_net: jnp.ndarray  # net solar absorptance (absorbed minus converted to power)
    eps_front: jnp.ndarray  # emissivity of the sunlit side
    eps_rear: jnp.ndarray  # emissivity of the rear side (0 = it does not emit)
    limit_hard: jnp.ndarray  # 1.0: a perihelion inside r(T_max) is infeasible
    limit_tilt: jnp.ndarray  # 1.0: tilted arrays inside r(T_max), power held at P(r(T_max))
    r_SOM: jnp.ndarray  # AU
    t_thrust: jnp.ndarray  # s
    t_target_yr: jnp.ndarray  # yr
    r_target_AU: jnp.ndarray  # AU
    flyby: jnp.ndarray  # 1.0 = model the JGA
    r_jupiter_AU: jnp.ndarray
    r_sundive_AU: jnp.ndarray
    flyby_rp_RJ: jnp.ndarray
    r_min_lo_AU: jnp.ndarray
    r_min_hi_AU: jnp.ndarray
    cut_r_AU: jnp.ndarray
    cut_m_kg: jnp.ndarray
    cut_m_frac: jnp.ndarray
    cut_p_frac: jnp.ndarray
    ic_fixed: jnp.ndarray  # (3,) 1.0 where C3 / launch angle / mu_pp come from the config
    ic_value: jnp.ndarray  # (3,) the fixed values
    rtol: jnp.ndarray
    atol: jnp.ndarray
    sky: SkyParams | None = None  # None = sky=ideal (the published model)
    space: SpaceParams | None = None  # None = mission.dynamics=planar


def r_min_band(
    r_SOM: float,
    *,
    tol_AU: float | None = None,
    lo_AU: float | None = None,
    hi_AU: float | None = None,
) -> tuple[float, float]:
    """The stage-1 window (AU) of r_min: ``lo_AU`` / ``hi_AU`` where given, else r_SOM -/+
    ``tol_AU``, else the published 0.25 / 0.70 widened around r_SOM (so that a perihelion sweep,
    e.g. r_SOM = 0.25 or 0.7, keeps a window around it)."""
    if tol_AU is not None:
        lo_default, hi_default = r_SOM - tol_AU, r_SOM + tol_AU
    else:
        lo_default, hi_default = min(0.25, r_SOM - 0.05), max(0.70, r_SOM + 0.20)
    lo = lo_default if lo_AU is None else lo_AU
    hi = hi_default if hi_AU is None else hi_AU
    return float(lo), float(hi)
