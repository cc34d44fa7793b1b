"""Batched evaluation: thrust phase (diffrax Dopri5 + events), flyby, coast, metrics, fitness.

One call of :func:`evaluate_batch` evaluates the whole population in one jitted
call. The static shape (controller layout, number of save points, step budget,
solver path) is the jit cache key; every model number is a traced parameter, so
sweeps and GA generations reuse the compiled evaluator.

Two solver paths give the same numbers (``Static.fast``, config ``solver.fast``):

- published settings (``fast=False``): ``vmap`` of :func:`evaluate_one`, i.e.
  ``diffrax.diffeqsolve`` with Dopri5, the PID controller and the two terminal
  events on the MODEL.md right-hand side, exactly as specified;
- fast (``fast=True``, the default): the same Dopri5 method, step-size control
  and events driven by :mod:`.lane_pool` (refilled lanes instead of a vmap that
  waits for its slowest member) on the vectorised right-hand side
  ``physics.dynamics.rhs_lanes``, with the population split over the host's
  CPU devices (see ``sombrero_jax/__init__.py``). The metrics are computed by
  the same code (:func:`_metrics`) from the same save grid.

:func:`evaluate_one` (single genome, differentiable) always takes the diffrax path.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from .config import validate
from .controller import Controller
from .fitness import staged_fitness
from .genome import GenomeError, Layout
from .lane_pool import GRID_COMPONENTS, integrate_population
from .params import ModelParams, layout_of, make_params
from .physics.coast import hyperbolic_time_to_radius, specific_energy
from .physics.constants import AU, AU_PER_YR, G0, GM_SUN, R_JUPITER, TU, V_EARTH, YEAR
from .physics.dynamics import Craft, LaneNet, make_craft, net_of_controller, rhs, thrust, thrust_lanes, to_si
from .physics.flyby import jupiter_flyby


@dataclass(frozen=True)
class Static:
    """Everything that fixes array shapes / the compiled program.

    fast: solve with the lane pool (see module docstring); lanes: its largest width
    per device (a share of n genomes uses min(lanes, max(64, n // 16))); devices: CPU
    devices to split a population over (0 = all).
    """

    layout: Layout = Layout()
    n_save: int = 512
    max_steps: int = 20000
    fast: bool = True
    lanes: int = 128
    devices: int = 0


def static_of(cfg, *, n_save: int | None = None) -> Static:
    so = cfg.solver
    return Static(layout_of(cfg), int(n_save or so.n_save), int(so.max_steps), fast=bool(getattr(so, "fast", True)),
                  lanes=int(getattr(so, "lanes", 128)), devices=int(getattr(so, "devices", 0)))


class Outcome(NamedTuple):
    """How an individual's thrust phase ended (what the metrics need besides the save grid)."""

    event_out: jnp.ndarray  # the outward 5.2 AU event fired
    event_in: jnp.ndarray  # the sun-dive event fired
    ok: jnp.ndarray  # solver finished (successfully or by an event)
    n_steps: jnp.ndarray
    n_accepted: jnp.ndarray
    n_rejected: jnp.ndarray


def outcome_of(sol) -> Outcome:
    return Outcome(sol.event_mask[0], sol.event_mask[1], diffrax.is_okay(sol.result), sol.stats["num_steps"],
                   sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"])


def _events(params: ModelParams):
    r_out, r_in = params.r_jupiter_AU, params.r_sundive_AU

    def outward(t, y, args, **kw):
        return jnp.sqrt(y[0] ** 2 + y[1] ** 2) - r_out

    def sundive(t, y, args, **kw):
        return jnp.sqrt(y[0] ** 2 + y[1] ** 2) - r_in

    return diffrax.Event(
        (outward, sundive), root_finder=optx.Newton(rtol=1e-12, atol=1e-12), direction=(True, False)
    )


def solve_thrust_phase(static: Static, params: ModelParams, genome, *, save_ts=None, vector_field=rhs,
                       adjoint=None):
    """Integrate one individual's thrust phase.

    Returns (craft, controller, ts, ys, sol): ``ts``/``ys`` are the save grid
    (n_save uniform points from t = 0) up to termination, then the final (event or
    t_thrust) state, then inf padding.
    """
    ctrl = Controller.from_genome(static.layout, genome)
    craft, y0 = make_craft(params, genome)
    t1 = params.t_thrust / TU
    if save_ts is None:
        save_ts = jnp.linspace(0.0, t1, static.n_save + 1)[:-1]
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field),
        diffrax.Dopri5(),
        t0=0.0,
        t1=t1,
        dt0=1e-3,
        y0=y0,
        args=(craft, ctrl),
        saveat=diffrax.SaveAt(ts=save_ts, t1=True),
        stepsize_controller=diffrax.PIDController(rtol=params.rtol, atol=params.atol),
        event=_events(params),
        max_steps=static.max_steps,
        throw=False,
        **({} if adjoint is None else {"adjoint": adjoint}),
    )
    return craft, ctrl, sol.ts, sol.ys, sol


def _hermite_extremum(t0, t1, y0, y1, d0, d1, n_iter: int = 48):
    """Extremum of the cubic Hermite interpolant on [t0, t1] (bracketed: d0 * d1 <= 0).

    Returns (s in [0,1], t*, value of the interpolant at t*).
    """
    h = t1 - t0
    c0, c1 = y0, h * d0
    c2 = 3.0 * (y1 - y0) - 2.0 * h * d0 - h * d1
    c3 = 2.0 * (y0 - y1) + h * d0 + h * d1
    dp = lambda s: c1 + 2.0 * c2 * s + 3.0 * c3 * s * s  # noqa: E731
    sign0 = jnp.sign(dp(0.0))

    def bisect(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        same = jnp.sign(dp(mid)) == sign0
        return jnp.where(same, mid, lo), jnp.where(same, hi, mid)

    lo, hi = jax.lax.fori_loop(0, n_iter, bisect, (0.0, 1.0))
    s = 0.5 * (lo + hi)
    return s, t0 + s * h, c0 + c1 * s + c2 * s * s + c3 * s**3


def _hermite_state(t0, t1, y0, y1, d0, d1, s):
    """Cubic Hermite interpolation of a whole state vector at fraction s of [t0, t1]."""
    h = t1 - t0
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1


def _grid_thrust(ys, craft: Craft, ctrl, fast: bool):
    """Thrust (N) at every save-grid state (n, 9)."""
    if not fast:
        return jax.vmap(lambda y: thrust(y, craft, ctrl))(ys).thrust_N
    net = net_of_controller(ctrl)
    net = LaneNet(tuple(w[..., None] for w in net.weights), tuple(b[..., None] for b in net.biases))
    return thrust_lanes(ys.T, craft, net).thrust_N


def _metrics(static: Static, params: ModelParams, genome, craft: Craft, ctrl, ts, ys, out: Outcome, *,
             fast: bool = False):
    """All reported quantities of one individual (SI / AU / yr), plus the fitness.

    ts, ys: the save grid up to the end of the thrust phase, then the final state,
    then inf padding (diffrax's SaveAt(ts=..., t1=True) layout).
    """
    nan = jnp.nan
    valid = jnp.isfinite(ts)
    # after an event diffrax writes the final state right after the last used grid
    # slot and fills the rest with inf
    last = jnp.sum(valid) - 1
    yf = ys[last]
    tf = ts[last]
    r = jnp.where(valid, jnp.sqrt(ys[:, 0] ** 2 + ys[:, 1] ** 2), nan)
    rdot = jnp.where(valid, (ys[:, 0] * ys[:, 2] + ys[:, 1] * ys[:, 3]) / r, nan)
    idx = jnp.arange(ts.shape[0])
    pair = valid[:-1] & valid[1:]
    # a pair (i, i+1) brackets a maximum when rdot changes sign from + to -
    up = pair & (rdot[:-1] > 0.0) & (rdot[1:] <= 0.0)
    n_max = jnp.sum(up)
    has_max = n_max >= 1
    i_max = jnp.argmax(up)
    after_max = valid & (idx > i_max) & has_max
    r_after = jnp.where(after_max, r, jnp.inf)
    i_min = jnp.argmin(r_after)
    r_min_grid = r_after[i_min]
    down = pair & (rdot[:-1] < 0.0) & (rdot[1:] >= 0.0) & (idx[:-1] > i_max) & has_max
    has_bracket = jnp.any(down)
    k = jnp.argmax(down)

    args = (craft, ctrl)
    d_k, d_k1 = rhs(ts[k], ys[k], args), rhs(ts[k + 1], ys[k + 1], args)
    s_p, t_p, r_herm = _hermite_extremum(ts[k], ts[k + 1], r[k], r[k + 1], rdot[k], rdot[k + 1])
    r_min = jnp.where(has_bracket, jnp.minimum(r_herm, r_min_grid), r_min_grid)
    r_min = jnp.where(jnp.isfinite(r_min) & has_max, r_min, nan)
    # refine the aphelion value the same way
    ka = i_max
    _, _, r_ap = _hermite_extremum(ts[ka], ts[ka + 1], r[ka], r[ka + 1], rdot[ka], rdot[ka + 1])
    r_aphelion = jnp.where(has_max, jnp.maximum(r_ap, jnp.maximum(r[ka], r[ka + 1])), nan)
    after_min = valid & (idx >= i_min) & has_max
    r_max_after = jnp.where(jnp.any(after_min), jnp.max(jnp.where(after_min, r, -jnp.inf)), nan)

    # thrust diagnostics on the grid and at the interpolated perihelion
    th_grid = _grid_thrust(jnp.where(valid[:, None], ys, ys[0]), craft, ctrl, fast)
    y_p = _hermite_state(ts[k], ts[k + 1], ys[k], ys[k + 1], d_k, d_k1, s_p)
    th_p = thrust(y_p, craft, ctrl)
    thrust_grid = jnp.where(valid, th_grid, 0.0)
    max_thrust = jnp.maximum(jnp.max(thrust_grid), jnp.where(has_bracket, th_p.thrust_N, 0.0))
    p_rmin = craft.P0 * jnp.minimum(r_min ** (-craft.kappa), craft.cap_rel)

    # masses
    m0 = craft.m0
    m_f = yf[4] * m0
    propellant = m0 - m_f
    structure = params.mu_s * m0
    eps_mass = craft.mu_eps * m0
    payload = m_f - structure - eps_mass

    # thrust-phase end state, flyby, coast
    pos, vel = to_si(yf)
    r_f_AU = jnp.sqrt(yf[0] ** 2 + yf[1] ** 2)
    reached = out.event_out & (r_f_AU >= params.r_jupiter_AU * (1.0 - 1e-9))
    sundive = out.event_in
    do_flyby = reached & (params.flyby > 0.5)
    vel_fb = jupiter_flyby(pos, vel, params.flyby_rp_RJ * R_JUPITER)
    vel_post = jnp.where(do_flyby, vel_fb, vel)
    speed_pre = jnp.sqrt(jnp.sum(vel**2))
    speed_post = jnp.sqrt(jnp.sum(vel_post**2))
    energy_post = specific_energy(pos, vel_post)
    hyperbolic = energy_post > 0.0
    tof = hyperbolic_time_to_radius(pos, vel_post, params.r_target_AU * AU)
    t_200 = (tf * TU + tof) / YEAR
    v_inf = jnp.where(hyperbolic, jnp.sqrt(2.0 * jnp.maximum(energy_post, 0.0)), nan)

    pos0, vel0 = to_si(ys[0])
    e_launch = specific_energy(pos0, vel0)
    e_ep = yf[7] * V_EARTH**2
    e_jga = jnp.where(do_flyby, 0.5 * (speed_post**2 - speed_pre**2), nan)
    dv_ep = yf[5] * V_EARTH
    dv_tsi = G0 * params.isp * jnp.log(m0 / m_f)
    v_spiral = jnp.maximum(dv_ep - V_EARTH, 0.0)
    e_spiral = 0.5 * v_spiral**2 + GM_SUN / (2.0 * AU)

    m = dict(
        payload_kg=payload,
        propellant_kg=propellant,
        eps_mass_kg=eps_mass,
        structure_mass_kg=structure,
        launch_mass_kg=m0,
        final_mass_kg=m_f,
        P0_kW=craft.P0 / 1e3,
        P_at_rmin_kW=p_rmin / 1e3,
        max_thrust_N=max_thrust,
        r_min_AU=r_min,
        r_aphelion_AU=r_aphelion,
        r_max_after_rmin_AU=r_max_after,
        r_final_AU=r_f_AU,
        r_mean_AU=yf[8] / tf,
        n_local_max=n_max,
        t_perihelion_yr=jnp.where(has_bracket, t_p * TU / YEAR, nan),
        t_end_thrust_yr=tf * TU / YEAR,
        dv_ep_ms=dv_ep,
        dv_tsiolkovsky_ms=dv_tsi,
        dv_jga_ms=jnp.where(do_flyby, speed_post - speed_pre, nan),
        speed_end_thrust_ms=speed_pre,
        speed_after_flyby_ms=jnp.where(do_flyby, speed_post, nan),
        v_esc_final_ms=jnp.sqrt(2.0 * GM_SUN / (r_f_AU * AU)),
        t_200AU_yr=t_200,
        v_inf_AU_per_yr=v_inf / AU_PER_YR,
        energy_gain_ep_J_per_kg=e_ep,
        energy_gain_jga_J_per_kg=e_jga,
        energy_gain_analytic_J_per_kg=energy_post - e_launch,
        oberth_leverage=e_ep / e_spiral,
        reached_5p2AU=reached,
        sun_dive=sundive,
        hyperbolic=hyperbolic,
        solver_ok=out.ok,
        n_steps=out.n_steps,
        n_accepted=out.n_accepted,
        n_rejected=out.n_rejected,
        c3_km2_s2=jnp.where(params.ic_fixed[0] > 0.5, params.ic_value[0], genome[0]),
        launch_angle_rad=jnp.where(params.ic_fixed[1] > 0.5, params.ic_value[1], genome[1]),
        mu_pp=jnp.where(params.ic_fixed[2] > 0.5, params.ic_value[2], genome[2]),
    )
    m["fitness"], m["fitness_stages"], m["som_candidate"] = staged_fitness(m, params, craft)
    return m


def evaluate_one(static: Static, params: ModelParams, genome, **solve_kw):
    """Metrics of one genome (L,) as a dict of scalars (solve_kw: see solve_thrust_phase)."""
    craft, ctrl, ts, ys, sol = solve_thrust_phase(static, params, genome, **solve_kw)
    return _metrics(static, params, genome, craft, ctrl, ts, ys, outcome_of(sol))


METRICS_BATCH = 256  # genomes per vectorised metrics block (bounds the memory of big populations)
MIN_LANES = 64  # lane-pool width for shares below 16 x 64 genomes per device (measured best)


def _evaluate_pool(static: Static, params: ModelParams, genomes):
    """Fast path on one device: lane-pool thrust phases, then the metrics of every genome."""
    # narrower pools for smaller shares: the tail (the last, slowest trajectories) then costs less
    width = min(static.lanes, max(MIN_LANES, genomes.shape[0] // 16))
    out, stats = integrate_population(static.layout, static.n_save, static.max_steps, params, genomes,
                                      width=width)
    n_save = static.n_save
    grid_ts = jnp.linspace(0.0, params.t_thrust / TU, n_save + 1)[:-1]
    idx = jnp.arange(n_save + 1)

    def one(args):
        genome, grid, n_grid, t_f, y_f, ev, ok, n_steps, n_acc = args
        # the layout of diffrax's SaveAt(ts=grid, t1=True): grid, final state, inf
        ts = jnp.where(idx < n_grid, jnp.append(grid_ts, 0.0), jnp.where(idx == n_grid, t_f, jnp.inf))
        # components the pool does not keep on the grid are NaN: _metrics reads them only at the end
        grid_full = jnp.full((n_save + 1, 9), jnp.nan).at[:n_save, GRID_COMPONENTS].set(grid)
        ys = jnp.where((idx < n_grid)[:, None], grid_full, jnp.where((idx == n_grid)[:, None], y_f, jnp.inf))
        craft, _ = make_craft(params, genome)
        ctrl = Controller.from_genome(static.layout, genome)
        outcome = Outcome(ev[0], ev[1], ok, n_steps, n_acc, n_steps - n_acc)
        return _metrics(static, params, genome, craft, ctrl, ts, ys, outcome, fast=True)

    m = jax.lax.map(one, (genomes, out.grid, out.n_grid, out.t_final, out.y_final, out.event_mask, out.ok,
                          out.n_steps, out.n_accepted), batch_size=min(METRICS_BATCH, genomes.shape[0]))
    return m, stats.lane_steps[None]


def _host_devices(static: Static, n: int):
    devs = jax.devices()
    if devs[0].platform != "cpu":
        return devs[:1]
    k = len(devs) if static.devices <= 0 else min(static.devices, len(devs))
    return devs[: max(1, min(k, n))]


def _evaluate(static: Static, params: ModelParams, genomes):
    """(metrics, lane-steps paid per device; zeros on the published path)."""
    if not static.fast:
        m = jax.vmap(evaluate_one, in_axes=(None, None, 0))(static, params, genomes)
        return m, jnp.zeros(1, jnp.int32)
    n = genomes.shape[0]
    devs = _host_devices(static, n)
    if len(devs) == 1:
        return _evaluate_pool(static, params, genomes)
    # one lane pool per device, each on an equal share (padded with copies of the last genome);
    # device d takes genomes d, d + k, ... so that a population ordered by cost still balances
    k = len(devs)
    per = -(-n // k)
    padded = jnp.concatenate([genomes, jnp.broadcast_to(genomes[-1:], (per * k - n, genomes.shape[1]))])
    dealt = padded.reshape(per, k, -1).swapaxes(0, 1).reshape(per * k, -1)
    mesh = Mesh(np.asarray(devs), ("pop",))
    sharded = jax.shard_map(partial(_evaluate_pool, static), mesh=mesh, in_specs=(P(), P("pop")),
                            out_specs=(P("pop"), P("pop")), check_vma=False)
    m, lane_steps = sharded(params, dealt)
    def undeal(v):
        return v.reshape((k, per) + v.shape[1:]).swapaxes(0, 1).reshape((k * per,) + v.shape[1:])[:n]

    return {key: undeal(v) for key, v in m.items()}, lane_steps


# LLVM may use 512-bit vectors on CPUs that have them (XLA's default prefers 256): ~10 % faster
_CPU_OPTIONS = {"xla_cpu_prefer_vector_width": 512}


@partial(jax.jit, static_argnums=0, compiler_options=_CPU_OPTIONS)
def evaluate_batch(static: Static, params: ModelParams, genomes):
    """The whole population (N, L) in one compiled call; returns name -> (N,) arrays."""
    return _evaluate(static, params, genomes)[0]


@partial(jax.jit, static_argnums=0, compiler_options=_CPU_OPTIONS)
def evaluate_batch_stats(static: Static, params: ModelParams, genomes):
    """:func:`evaluate_batch` plus the lane-steps each device's pool paid (for benchmarks)."""
    return _evaluate(static, params, genomes)


def check_genomes(layout: Layout, genomes) -> np.ndarray:
    g = np.asarray(genomes, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or g.shape[1] != layout.length:
        raise GenomeError(
            f"genomes have shape {g.shape}; the controller (hidden_width={layout.hidden_width}, "
            f"n_hidden_layers={layout.n_hidden_layers}) needs (N, {layout.length})"
        )
    return g


def evaluate_population(cfg, genomes, *, rtol: float | None = None, atol: float | None = None,
                        params: ModelParams | None = None) -> dict[str, np.ndarray]:
    """Evaluate genomes (N, L) under config `cfg`; returns name -> numpy array of shape (N,).

    ``fitness_stages`` has shape (N, 5). Quantities that do not exist for an
    individual (e.g. t_200AU of a bound orbit) are inf / NaN.
    """
    validate(cfg)
    static = static_of(cfg)
    g = check_genomes(static.layout, genomes)
    p = make_params(cfg, rtol=rtol, atol=atol) if params is None else params
    out = evaluate_batch(static, p, jnp.asarray(g))
    return {k: np.asarray(v) for k, v in out.items()}


@partial(jax.jit, static_argnums=0)
def _dense(static: Static, params: ModelParams, genome):
    craft, ctrl, ts, ys, sol = solve_thrust_phase(static, params, genome)
    valid = jnp.isfinite(ts)
    ys_safe = jnp.where(valid[:, None], ys, ys[0])
    th = jax.vmap(lambda y: thrust(y, craft, ctrl))(ys_safe)
    return ts, ys, th


def dense_trajectory(cfg, genome, *, n_points: int | None = None, rtol=None, atol=None) -> dict[str, np.ndarray]:
    """Time series of one individual's thrust phase (for CSV and plots), SI / AU / yr."""
    validate(cfg)
    static = static_of(cfg, n_save=n_points or cfg.solver.dense_points)
    g = check_genomes(static.layout, genome)[0]
    params = make_params(cfg, rtol=rtol, atol=atol)
    ts, ys, th = (np.asarray(a) if not isinstance(a, tuple) else a for a in _dense(static, params, jnp.asarray(g)))
    ok = np.isfinite(ts)
    # drop the duplicate last grid point when the run ended exactly on it
    ts, ys = ts[ok], ys[ok]
    th = jax.tree_util.tree_map(lambda a: np.asarray(a)[ok], th)
    craft, _ = make_craft(params, jnp.asarray(g))
    m0 = float(craft.m0)
    return {
        "t_yr": ts * TU / YEAR,
        "x_AU": ys[:, 0],
        "y_AU": ys[:, 1],
        "r_AU": np.hypot(ys[:, 0], ys[:, 1]),
        "v_kms": np.hypot(ys[:, 2], ys[:, 3]) * V_EARTH / 1e3,
        "mass_kg": ys[:, 4] * m0,
        "throttle": th.throttle,
        "theta_rad": th.theta,
        "thrust_N": th.thrust_N,
        "power_kW": th.power_W / 1e3,
        "in_r_AU": th.inputs[:, 0],
        "in_angle_rev": th.inputs[:, 1],
        "in_phi_rad": th.inputs[:, 2],
        "in_v_over_vE": th.inputs[:, 3],
        "dv_ms": ys[:, 5] * V_EARTH,
        "energy_gain_ep_J_per_kg": ys[:, 7] * V_EARTH**2,
    }


__all__ = ["Outcome", "Static", "evaluate_population", "evaluate_batch", "evaluate_one", "dense_trajectory",
           "static_of"]
