"""Numeric model parameters as a pytree of traced scalars (one compile serves every sweep point)."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from .config import r_min_band
from .genome import Layout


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


def make_params(cfg, *, rtol: float | None = None, atol: float | None = None) -> ModelParams:
    """Build the traced parameters from a validated config (optionally other tolerances)."""
    sc, la, mi, cu, ini, so = cfg.spacecraft, cfg.launcher, cfg.mission, cfg.cutoffs, cfg.initial, cfg.solver
    ic = [ini.c3, ini.launch_angle, ini.mu_pp]
    band = r_min_band(cfg)
    f = lambda x: jnp.asarray(x, dtype=jnp.float64)  # noqa: E731
    return ModelParams(
        m0_max=f(la.m0_max), gamma=f(la.gamma), alpha_EPS=f(sc.alpha_EPS), mu_s=f(sc.mu_s),
        kappa=f(sc.kappa), isp=f(sc.isp), eta=f(sc.eta),
        p_cap=f(np.inf if sc.p_cap is None else sc.p_cap),
        r_SOM=f(mi.r_SOM), t_thrust=f(mi.t_thrust), t_target_yr=f(mi.t_target_yr),
        r_target_AU=f(mi.r_target_AU), flyby=f(1.0 if mi.flyby else 0.0),
        r_jupiter_AU=f(mi.r_jupiter_AU), r_sundive_AU=f(mi.r_sundive_AU), flyby_rp_RJ=f(mi.flyby_rp_RJ),
        r_min_lo_AU=f(band[0]), r_min_hi_AU=f(band[1]),
        cut_r_AU=f(cu.r_max_AU), cut_m_kg=f(cu.m_min_kg), cut_m_frac=f(cu.m_min_frac),
        cut_p_frac=f(cu.p_min_frac),
        ic_fixed=f([0.0 if v is None else 1.0 for v in ic]),
        ic_value=f([0.0 if v is None else v for v in ic]),
        rtol=f(so.rtol if rtol is None else rtol), atol=f(so.atol if atol is None else atol),
    )


def layout_of(cfg) -> Layout:
    return Layout(hidden_width=int(cfg.controller.hidden_width), n_hidden_layers=int(cfg.controller.n_hidden_layers))
