"""Evaluate genomes under a config: the public entry points ``evaluate_population`` and
``dense_trajectory`` (config in, numpy out)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np

from ..model.constants import TU, V_EARTH, YEAR
from ..model.dynamics import make_craft
from ..model.metrics import Metrics
from ..model.params import ModelParams
from ..model.thermal import array_T_K, celsius
from ..solve.batch import check_genomes, evaluate_batch
from ..solve.dense import dense_states
from .adapters import make_params, static_of

if TYPE_CHECKING:
    from omegaconf import DictConfig


def evaluate_population(
    cfg: DictConfig,
    genomes: np.ndarray | jax.Array,
    *,
    rtol: float | None = None,
    atol: float | None = None,
    params: ModelParams | None = None,
) -> Metrics:
    """Evaluate genomes (N, L) under config `cfg`; returns Metrics of numpy arrays of shape (N,).

    ``fitness_stages`` has shape (N, 5). Quantities that do not exist for an
    individual (e.g. t_200AU of a bound orbit) are inf / NaN.
    """
    static = static_of(cfg)
    g = check_genomes(static.layout, genomes)
    p = make_params(cfg, rtol=rtol, atol=atol) if params is None else params
    out = evaluate_batch(static, p, jnp.asarray(g))
    return jax.tree.map(np.asarray, out)


def dense_trajectory(
    cfg: DictConfig,
    genome: np.ndarray | jax.Array,
    *,
    n_points: int | None = None,
    rtol: float | None = None,
    atol: float | None = None,
) -> dict[str, np.ndarray]:
    """Time series of one individual's thrust phase (for CSV and plots), SI / AU / yr."""
    static = static_of(cfg, n_save=n_points or cfg.solver.dense_points)
    g = check_genomes(static.layout, genome)[0]
    params = make_params(cfg, rtol=rtol, atol=atol)
    ts, ys, th = (
        np.asarray(a) if not isinstance(a, tuple) else a
        for a in dense_states(static, params, jnp.asarray(g))
    )
    ok = np.isfinite(ts)
    # drop the duplicate last grid point when the run ended exactly on it
    ts, ys = ts[ok], ys[ok]
    th = jax.tree_util.tree_map(lambda a: np.asarray(a)[ok], th)
    craft, _ = make_craft(params, jnp.asarray(g))
    m0 = float(craft.m0)
    r_AU = np.hypot(ys[:, 0], ys[:, 1])
    phasing = {}
    if th.inputs.shape[1] > 4:  # controller.inputs=phasing
        phasing = {"in_sin_jupiter": th.inputs[:, 4], "in_cos_jupiter": th.inputs[:, 5]}
    return {
        "t_yr": ts * TU / YEAR,
        "x_AU": ys[:, 0],
        "y_AU": ys[:, 1],
        "r_AU": r_AU,
        "v_kms": np.hypot(ys[:, 2], ys[:, 3]) * V_EARTH / 1e3,
        "mass_kg": ys[:, 4] * m0,
        "throttle": th.throttle,
        "theta_rad": th.theta,
        "thrust_N": th.thrust_N,
        "power_kW": th.power_W / 1e3,
        # P0 (1 AU / r)^kappa: the power without spacecraft.p_cap and without tilted arrays
        "power_full_sun_kW": float(craft.P0) * r_AU ** (-float(params.kappa)) / 1e3,
        # the arrays' temperature (model/thermal.py; held at T_max where they tilt)
        "T_array_C": np.asarray(celsius(array_T_K(r_AU, params))),
        "in_r_AU": th.inputs[:, 0],
        "in_angle_rev": th.inputs[:, 1],
        "in_phi_rad": th.inputs[:, 2],
        "in_v_over_vE": th.inputs[:, 3],
        **phasing,
        "dv_ms": ys[:, 5] * V_EARTH,
        "energy_gain_ep_J_per_kg": ys[:, 7] * V_EARTH**2,
    }
