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
from ..model.dynamics3d import I_M, N_STATE_3D, POS, VEL, Thrust3D, thrust3d
from ..model.metrics import Metrics
from ..model.params import ModelParams
from ..model.thermal import array_T_K, celsius
from ..solve.batch import check_genomes, evaluate_batch
from ..solve.dense import dense_states
from ..solve.diffrax_path import solve_thrust_phase
from ..solve.diffrax_path3d import solve_thrust_phase_3d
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
    """Time series of one individual's thrust phase (for CSV and plots), SI / AU / yr.

    Under mission.dynamics=3d r_AU and v_kms are the 3D radius and speed, and the columns z_AU,
    vz_kms, latitude_deg (the craft's ecliptic latitude), beta_rad (the out-of-plane thrust
    angle), thrust_dir_x/y/z (the unit thrust direction, ecliptic) and the inputs in_z_over_r,
    in_vz_over_v follow the planar ones.
    """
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
    three_d = static.layout.dynamics == "3d"
    pos, vel, rest = state_parts(ys)
    m0 = float(craft.m0)
    r_AU, speed = radius_speed(np.hstack([pos, vel]))
    n_planar = static.layout.n_planar_inputs if three_d else static.layout.n_inputs
    phasing = {}
    if n_planar > 4:  # controller.inputs=phasing
        phasing = {"in_sin_jupiter": th.inputs[:, 4], "in_cos_jupiter": th.inputs[:, 5]}
    out = {
        "t_yr": ts * TU / YEAR,
        "x_AU": pos[:, 0],
        "y_AU": pos[:, 1],
        "r_AU": r_AU,
        "v_kms": speed * V_EARTH / 1e3,
        "mass_kg": rest[:, 0] * m0,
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
        "dv_ms": rest[:, 1] * V_EARTH,
        "energy_gain_ep_J_per_kg": rest[:, 3] * V_EARTH**2,
    }
    if not three_d:
        return out
    return out | {
        "z_AU": pos[:, 2],
        "vz_kms": vel[:, 2] * V_EARTH / 1e3,
        # the craft's ecliptic latitude
        "latitude_deg": np.degrees(np.arctan2(pos[:, 2], np.hypot(pos[:, 0], pos[:, 1]))),
        "beta_rad": th.beta,
        # the unit thrust direction (ecliptic; model/dynamics3d.py steer_vector)
        "thrust_dir_x": th.direction[:, 0],
        "thrust_dir_y": th.direction[:, 1],
        "thrust_dir_z": th.direction[:, 2],
        "in_z_over_r": th.inputs[:, n_planar],
        "in_vz_over_v": th.inputs[:, n_planar + 1],
    }


def radius_speed(states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(r, |v|) (AU, v_E) of scaled positions and velocities (n, 4) (planar) or (n, 6) (3D)."""
    d = states.shape[1] // 2
    if d == 2:
        return np.hypot(states[:, 0], states[:, 1]), np.hypot(states[:, 2], states[:, 3])
    pos, vel = states[:, :d], states[:, d:]
    return np.sqrt(np.sum(pos**2, axis=1)), np.sqrt(np.sum(vel**2, axis=1))


def state_parts(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, the rest: m, dv, angle, EP energy, r dt) of scaled states: planar
    (..., 9) with position and velocity (..., 2), 3D (..., 11) with (..., 3)."""
    if y.shape[-1] == N_STATE_3D:
        return y[..., POS], y[..., VEL], y[..., I_M:]
    return y[..., 0:2], y[..., 2:4], y[..., 4:]


STATES_CHUNK = 2048  # save times per compiled thrust-phase solve of thrust_phase_at


class ThrustPhase(NamedTuple):
    """One genome's thrust phase at requested ODE times (scaled state, model/dynamics.py; under
    mission.dynamics=3d model/dynamics3d.py's (11,) state and Thrust3D)."""

    y: np.ndarray  # (n, 9) at the requested times (NaN after the end); 3d: (n, 11)
    thrust: Thrust | Thrust3D  # the controller and thruster there, fields (n,) / inputs (n, k)
    t_end: float  # TU, the end of the thrust phase (an event or mission.t_thrust)
    y_end: np.ndarray  # (9,) the state there; 3d: (11,)
    ok: bool  # the solver finished (at mission.t_thrust or an event), not at solver.max_steps
    craft: Craft  # the launch numbers (m0, P0, launch_jd under sky=real, ...)

    @property
    def pos(self) -> np.ndarray:
        """(n, 2) AU at the requested times; 3d: (n, 3)."""
        return state_parts(self.y)[0]

    @property
    def vel(self) -> np.ndarray:
        """(n, 2) v_E; 3d: (n, 3)."""
        return state_parts(self.y)[1]

    @property
    def mass(self) -> np.ndarray:
        """(n,) in units of m0."""
        return state_parts(self.y)[2][:, 0]


@partial(jax.jit, static_argnums=0)
def _solve_at(static, params, genome, save_ts):
    three_d = static.layout.dynamics == "3d"
    solve, at = (solve_thrust_phase_3d, thrust3d) if three_d else (solve_thrust_phase, thrust)
    craft, ctrl, ts, ys, sol = solve(static, params, genome, save_ts=save_ts)
    ok = jnp.isfinite(ts)
    th = jax.vmap(lambda t, y: at(y, craft, ctrl, t))(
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
    STATES_CHUNK (one compile per sky and controller layout). Under mission.dynamics=3d the
    states are (n, 11) and the thrust a Thrust3D (solve/diffrax_path3d.py).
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
