"""Evaluate genomes under a config: the public entry points ``evaluate_population`` and
``dense_trajectory`` (config in, numpy out), and ``thrust_phase_at`` (the thrust phase at given
times, for the exported trajectory files)."""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, NamedTuple

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from ..model.constants import TU, V_EARTH, YEAR
from ..model.dynamics import Craft, Thrust, make_craft, thrust
from ..model.metrics import Metrics
from ..model.params import ModelParams
from ..model.thermal import array_T_K, celsius
from ..solve.batch import check_genomes, evaluate_batch
from ..solve.dense import dense_states
from ..solve.diffrax_path import solve_thrust_phase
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


STATES_CHUNK = 2048  # save times per compiled thrust-phase solve of thrust_phase_at


class ThrustPhase(NamedTuple):
    """One genome's thrust phase at requested ODE times (scaled state, model/dynamics.py)."""

    y: np.ndarray  # (n, 9) at the requested times (NaN after the end)
    thrust: Thrust  # the controller and thruster there, fields (n,) / inputs (n, k)
    t_end: float  # TU, the end of the thrust phase (an event or mission.t_thrust)
    y_end: np.ndarray  # (9,) the state there
    ok: bool  # the solver finished (at mission.t_thrust or an event), not at solver.max_steps
    craft: Craft  # the launch numbers (m0, P0, launch_jd under sky=real, ...)


@partial(jax.jit, static_argnums=0)
def _solve_at(static, params, genome, save_ts):
    craft, ctrl, ts, ys, sol = solve_thrust_phase(static, params, genome, save_ts=save_ts)
    ok = jnp.isfinite(ts)
    th = jax.vmap(lambda t, y: thrust(y, craft, ctrl, t))(
        jnp.where(ok, ts, ts[0]), jnp.where(ok[:, None], ys, ys[0])
    )
    return ts, ys, th, diffrax.is_okay(sol.result)


def thrust_phase_at(
    cfg: DictConfig,
    genome: np.ndarray | jax.Array,
    t_TU: np.ndarray,
    *,
    rtol: float | None = None,
    atol: float | None = None,
) -> ThrustPhase:
    """The published solver's dense output of one genome's thrust phase at the ODE times t_TU
    (TU after the launch, any order, in [0, mission.t_thrust]); NaN after the phase's end.

    The solver's steps do not depend on the save times (diffrax interpolates its dense output
    between them), so every call gives the same trajectory; the times are solved in chunks of
    STATES_CHUNK (one compile per sky and controller layout).
    """
    static = static_of(cfg)
    g = jnp.asarray(check_genomes(static.layout, genome)[0])
    params = make_params(cfg, rtol=rtol, atol=atol)
    t_in = np.asarray(t_TU, dtype=np.float64).reshape(-1)
    order = np.argsort(t_in, kind="stable")
    t_req = t_in[order]
    chunks = [t_req[i : i + STATES_CHUNK] for i in range(0, max(t_req.size, 1), STATES_CHUNK)]
    ys, ths = [], []
    for c in chunks:
        c = c if c.size else np.zeros(1)
        save = np.concatenate([c, np.full(STATES_CHUNK - c.size, c[-1])])
        ts, y, th, ok = (jax.tree.map(np.asarray, a) for a in _solve_at(static, params, g, save))
        # the saved times come first, then the end state (the last finite entry), then inf
        end = int(np.sum(np.isfinite(ts))) - 1
        t_end, y_end = float(ts[end]), y[end]
        keep = np.arange(c.size) < end
        pick = np.where(keep, np.arange(c.size), end)
        sel = keep | (c == t_end)  # a time after the end is NaN, the end itself its state
        ys.append(_masked(y, pick, sel))
        ths.append(jax.tree.map(partial(_masked, pick=pick, sel=sel), th))
    back = np.argsort(order)  # the caller's order
    y_all = np.concatenate(ys)[: t_req.size][back]
    th_all = jax.tree.map(lambda *a: np.concatenate(a)[: t_req.size][back], *ths)
    craft, _ = make_craft(params, g)
    return ThrustPhase(y_all, th_all, t_end, y_end, bool(ok), jax.tree.map(np.asarray, craft))


def _masked(a: np.ndarray, pick: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """a[pick] (n, ...), NaN where not sel (n,)."""
    out = a[pick].astype(np.float64)
    out[~sel] = np.nan
    return out
