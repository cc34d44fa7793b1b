"""The thrust phases of a whole population with diffrax's Dopri5 on a pool of refilled lanes.

A plain ``vmap(diffeqsolve)`` runs every member for as many steps as the slowest
one (step counts of a random population range from ~30 to ~1500), so most
lane-steps are idle. Here a fixed number of lanes integrate at once; a lane whose
trajectory ends (event, t_thrust, failure) is refilled with the next genome of
the queue, so nearly every lane-step is useful until the queue runs dry. The tail
(queue empty, lanes finishing one by one) is cut by compacting the live lanes
into a narrower pool (a quarter of the width) once fewer than that are live.

The numerical method is diffrax's: the Dopri5 tableau and its dense-output
coefficients, the PID controller's defaults (I-control, safety 0.9, factors
0.2 / 10, RMS norm of the error scaled by atol + rtol max(|y0|, |y1|)), diffrax's
end-point clipping and its event semantics (the sign-change tests of
diffrax.Event and a root find on the dense interpolant). Only the driver is
batched by hand: state arrays keep the lane axis last, so every operation is
elementwise over contiguous lanes, and the six stages are unrolled (a stage loop
compiles 40 % faster but runs 35 % slower: it round-trips the stage buffer
through memory). Step sequences equal those of ``diffrax_path.solve_thrust_phase`` up
to rounding (which can flip a near-threshold accept/reject at tight tolerances).

One addition: a lane whose step size collapses below ``1e-12 * t_thrust`` or
becomes NaN (only a NaN right-hand side does that) stops as a solver failure at
once, instead of spinning to max_steps; its fitness is 0 either way.
"""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, NamedTuple

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from ..model import sky as sky_model
from ..model.constants import TU
from ..model.dynamics import N_STATE, Craft, lane_net, make_craft, rhs_lanes
from ..model.dynamics3d import N_STATE_3D, make_craft3d, rhs3d_lanes
from ..model.genome import Layout
from .static import DT0

if TYPE_CHECKING:
    from ..model.params import ModelParams

_TABLEAU = diffrax.Dopri5.tableau
_A = tuple(tuple(float(v) for v in row) for row in _TABLEAU.a_lower)
_B_ERR = tuple(float(v) for v in _TABLEAU.b_error)
_C_MID = tuple(float(v) for v in diffrax.Dopri5.interpolation_cls.c_mid)
_C = tuple(float(v) for v in _TABLEAU.c)  # stage times t0 + c_i h (c_i = 1: t1, as diffrax)
_PID = diffrax.PIDController(rtol=1.0, atol=1.0)
_ERROR_ORDER = float(diffrax.Dopri5().error_order(diffrax.ODETerm(lambda t, y, args: y)))
STUCK_FRACTION = 1e-12  # of t_thrust: a smaller step means a NaN right-hand side
N_NEWTON = 8  # event root: Newton from the secant guess (converged to rounding after ~4)
N_BISECT = 48  # sky=real SOI event root: bisection of the step (2^-48 of it)
# state components kept on the save grid: the metrics read position, velocity, mass and the
# polar angle there (the integrals dv, EP energy and r dt only at the final state)
GRID_COMPONENTS = (0, 1, 2, 3, 4, 6)
# the same for the 3D state (model/dynamics3d.py): x, y, z, vx, vy, vz, m, the orbit angle
GRID_COMPONENTS_3D = (0, 1, 2, 3, 4, 5, 6, 8)


class Kind(NamedTuple):
    """What the pool integrates: the planar state (model/dynamics.py) or the 3D one
    (model/dynamics3d.py, mission.dynamics=3d), chosen by the layout's dynamics."""

    n_state: int
    n_pos: int  # position components first (2 or 3)
    grid: tuple[int, ...]  # components kept on the save grid
    make_craft: object  # (params, genome) -> (Craft, y0)
    rhs: object  # lane right-hand side (y sequence, craft, net, t) -> tuple of n_state arrays


PLANAR = Kind(N_STATE, 2, GRID_COMPONENTS, make_craft, rhs_lanes)
SPATIAL = Kind(N_STATE_3D, 3, GRID_COMPONENTS_3D, make_craft3d, rhs3d_lanes)


def kind_of(layout: Layout) -> Kind:
    """PLANAR or SPATIAL (layout.dynamics "3d")."""
    return SPATIAL if layout.dynamics == "3d" else PLANAR


def _radius(p):
    """|position| of a sequence of 2 or 3 components (the planar expression for 2)."""
    if len(p) == 2:
        return jnp.sqrt(p[0] ** 2 + p[1] ** 2)
    return jnp.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2)


class Lanes(NamedTuple):
    """Integration state of the W lanes (lane axis last)."""

    gid: jnp.ndarray  # (W,) genome index; N = idle
    t0: jnp.ndarray  # (W,) TU, current time
    t1: jnp.ndarray  # (W,) TU, end of the step to try
    y: jnp.ndarray  # (S, W) state at t0 (S = 9, or 11 under mission.dynamics=3d)
    f: jnp.ndarray  # (S, W) dy/dt at (t0, y) (first same as last)
    ev: jnp.ndarray  # (E, W) event functions at (t0, y): r - r_out, r - r_in (sky=real:
    # the SOI gap in place of r - r_out for the JGA, and a third, r - r_out; _event_values)
    save_i: jnp.ndarray  # (W,) next save-grid index
    n_steps: jnp.ndarray  # (W,) int32
    n_acc: jnp.ndarray
    genes: jnp.ndarray  # (L, W)
    craft: Craft  # fields (W,)


class PoolOut(NamedTuple):
    """Per-genome outcome of the thrust phase (genome axis first)."""

    grid: jnp.ndarray  # (N, n_save, G) Kind.grid components of the states on the save grid
    n_grid: jnp.ndarray  # (N,) grid points saved
    t_final: jnp.ndarray  # (N,) TU
    y_final: jnp.ndarray  # (N, S)
    event_mask: jnp.ndarray  # (N, E) which terminal event fired (outward 5.2 AU or, sky=real
    # JGA, the SOI entry; sun dive; sky=real: the outward 5.2 AU of the JGA)
    ok: jnp.ndarray  # (N,) finished successfully or by an event
    n_steps: jnp.ndarray  # (N,)
    n_accepted: jnp.ndarray  # (N,)


# the save grid's write: each lane's next save_chunk points as one window of
# (save_chunk, components) at (genome, save index), one index pair per lane (a scatter of single
# points, one index pair per point, made the pool ~9 % slower at 64 lanes: docs/performance.md)
_WINDOW = jax.lax.ScatterDimensionNumbers(
    update_window_dims=(1, 2), inserted_window_dims=(0,), scatter_dims_to_operand_dims=(0, 1)
)


class PoolStats(NamedTuple):
    lane_steps: jnp.ndarray  # lane-steps paid (iterations x width, summed over phases)
    iterations: jnp.ndarray


def _dot_rows(coeffs, k):
    """sum_j coeffs[j] k[:, j] for k (9, S, W), skipping zero coefficients."""
    out = None
    for j, c in enumerate(coeffs):
        if c != 0.0:
            out = c * k[:, j] if out is None else out + c * k[:, j]
    return out


def _interp_coeffs(y0, y1, ks):
    """diffrax's Dopri5 dense output as polynomial coefficients [a, b, c, f0, y0] in s in [0, 1]."""
    ymid = y0 + _dot_rows(_C_MID, ks)
    f0, f1 = ks[:, 0], ks[:, -1]
    a = 2.0 * (f1 - f0) - 8.0 * (y1 + y0) + 16.0 * ymid
    b = 5.0 * f0 - 3.0 * f1 + 18.0 * y0 + 14.0 * y1 - 32.0 * ymid
    c = f1 - 4.0 * f0 - 11.0 * y0 - 5.0 * y1 + 16.0 * ymid
    return a, b, c, f0, y0


def _interp(coeffs, s):
    a, b, c, f0, y0 = coeffs
    return (((a * s + b) * s + c) * s + f0) * s + y0


def _interp_dot(coeffs, s):
    a, b, c, f0, _ = coeffs
    return ((4.0 * a * s + 3.0 * b) * s + 2.0 * c) * s + f0


def _event_root(coeffs, g0, g1, radius, n_pos: int = 2):
    """Fraction s in [0, 1] of the step where |position(s)| = radius
    (Newton from the secant guess)."""
    pos = tuple(q[0:n_pos] for q in coeffs)

    def newton(_, s):
        p, dp = _interp(pos, s), _interp_dot(pos, s)
        r = _radius(p)
        if n_pos == 2:
            dr = (p[0] * dp[0] + p[1] * dp[1]) / r
        else:
            dr = (p[0] * dp[0] + p[1] * dp[1] + p[2] * dp[2]) / r
        return jnp.clip(s - (r - radius) / jnp.where(dr != 0.0, dr, 1.0), 0.0, 1.0)

    s0 = jnp.clip(g0 / jnp.where(g0 != g1, g0 - g1, 1.0), 0.0, 1.0)
    return jax.lax.fori_loop(0, N_NEWTON, newton, s0)


def _soi_gap(sky, launch_jd, t, p):
    """The SOI gap at the position components p (2: planar, 3: the 3D distance to Jupiter)."""
    if len(p) == 2:
        return sky_model.soi_gap(sky, launch_jd, t, p[0], p[1])
    return sky_model.soi_gap_3d(sky, launch_jd, t, jnp.stack(p, axis=-1))


def _event_values(params: ModelParams, t, p, launch_jd):
    """The terminal events' functions (E, ...) at time t (TU) and position p (a sequence of 2 or
    3 arrays, AU), as the events of diffrax_path._events: E = 2 under sky=ideal, 3 under
    sky=real."""
    if len(p) == 2:  # the planar expression (its bits: the published program)
        x, y = p
        r = jnp.sqrt(x * x + y * y)
    else:
        r = _radius(p)
    out_, in_ = r - params.r_jupiter_AU, r - params.r_sundive_AU
    if params.sky is None:
        return jnp.stack([out_, in_])
    sky, flyby = params.sky, params.flyby > 0.5
    gap = _soi_gap(sky, launch_jd, t, tuple(p))
    return jnp.stack([jnp.where(flyby, gap, out_), in_, jnp.where(flyby, out_, -1.0)])


def _soi_root(coeffs, sky, launch_jd, t0, h, n_pos: int = 2):
    """Fraction s in [0, 1] of the step where the SOI gap (sky=real) crosses 0 upwards: bisection
    (N_BISECT halvings), as diffrax_path's event root (Newton wanders off on a grazing entry)."""
    pos = tuple(q[0:n_pos] for q in coeffs)

    def bisect(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        p = _interp(pos, mid)
        inside = _soi_gap(sky, launch_jd, t0 + mid * h, tuple(p[i] for i in range(n_pos))) > 0.0
        return jnp.where(inside, lo, mid), jnp.where(inside, mid, hi)

    _, hi = jax.lax.fori_loop(0, N_BISECT, bisect, (jnp.zeros_like(h), jnp.ones_like(h)))
    return hi


def _take(tree, idx):
    """Columns idx (W,) of arrays whose last axis is the genome axis."""
    return jax.tree_util.tree_map(lambda a: jnp.take(a, idx, axis=-1, mode="clip"), tree)


def _select(mask, new, old):
    return jax.tree_util.tree_map(lambda a, b: jnp.where(mask, a, b), new, old)


def _prev_floats(x, n: int = 100):
    for _ in range(n):
        x = jnp.nextafter(x, -jnp.inf)
    return x


def _count_le(grid, t):
    """Number of points of the uniform grid (from 0) that are <= t: searchsorted(side="right")
    without its binary-search loop (one guess, corrected by one comparison either side)."""
    n = grid.shape[0]
    spacing = grid[1] - grid[0]
    k = jnp.clip(jnp.floor(t / spacing).astype(jnp.int32), 0, n - 1)  # grid[k] ~ t
    k = jnp.where(grid[k] > t, k - 1, k)
    k = jnp.where((k + 1 < n) & (grid[jnp.minimum(k + 1, n - 1)] <= t), k + 1, k)
    return jnp.clip(k + 1, 0, n).astype(jnp.int32)


def _stages(y0, f0, t0, t1, craft, net, rhs=rhs_lanes):
    """The six new Dopri5 stages of the steps t0 -> t1 (W,): (ks (S, 7, W) stage increments
    h f_i, f(t1, y1) (S, W)); rhs: the lane right-hand side (Kind.rhs)."""
    h = t1 - t0
    ks = [h * f0]
    for row, c_i in zip(_A, _C):
        yi = y0
        for a_ij, k in zip(row, ks):
            if a_ij != 0.0:
                yi = yi + a_ij * k
        ti = t1 if c_i == 1.0 else t0 + c_i * h
        f = jnp.stack(rhs(tuple(yi[c] for c in range(yi.shape[0])), craft, net, ti))
        ks.append(h * f)
    return jnp.stack(ks, axis=1), f


def integrate_population(
    layout: Layout,
    n_save: int,
    max_steps: int,
    params: ModelParams,
    genomes: jax.Array,
    n_valid: jax.Array | int | None = None,
    *,
    width: int = 128,
    tail_widths: tuple[int, ...] | None = None,
    save_chunk: int = 8,
    save_grid: bool = True,
    power_form: str = "general",
) -> tuple[PoolOut, PoolStats]:
    """Thrust phases of genomes (N, L); returns (PoolOut, PoolStats).

    n_valid: (traced int32 scalar, default N) only genomes 0 ... n_valid - 1 are integrated;
    the rows from n_valid on are padding: they cost no lane-steps and keep the initial
    PoolOut values (n_grid 0, ok false). width: lanes integrated at once; once the queue
    is empty and fewer than tail_widths[0] lanes are live, they are compacted into a pool
    of that width, and so on. Each width compiles one more copy of the step (~5 s); the default
    is one tail pool of width / 4. save_grid=False skips the save grid (PoolOut.grid stays inf,
    n_grid counts the points it would hold): benchmarks/lane_step.py measures what saving costs.
    power_form: the right-hand side's P(r) (model/dynamics.py POWER_FORMS; Static.power_form).
    """
    kind = kind_of(layout)
    rhs = partial(kind.rhs, form=power_form)
    n_pos, grid_idx = kind.n_pos, np.asarray(kind.grid)
    n = genomes.shape[0]
    n_valid = jnp.int32(n) if n_valid is None else jnp.minimum(jnp.asarray(n_valid, jnp.int32), n)
    width = int(max(1, min(width, n)))
    t_end = params.t_thrust / TU
    t_floor = _prev_floats(t_end)
    grid_ts = jnp.linspace(0.0, t_end, n_save + 1)[:-1]
    r_out, r_in = params.r_jupiter_AU, params.r_sundive_AU
    rtol, atol = params.rtol, params.atol

    # everything a lane needs when it picks up genome q, for all q at once
    crafts, y0s = jax.vmap(kind.make_craft, in_axes=(None, 0))(params, genomes)
    genes_all = genomes.T  # (L, N)
    y0s = y0s.T  # (S, N)
    f0s = jnp.stack(rhs(y0s, crafts, lane_net(layout, genes_all), jnp.zeros(n)))
    ev0s = _event_values(params, jnp.zeros(n), tuple(y0s[:n_pos]), crafts.launch_jd)
    queue = dict(y=y0s, f=f0s, ev=ev0s, genes=genes_all, craft=crafts)
    n_ev = ev0s.shape[0]

    def load(q):
        """Fresh lanes for genome ids q (W,) (ids >= n_valid give idle lanes, gid N)."""
        src = _take(queue, q)
        zero_i = jnp.zeros(q.shape, jnp.int32)
        return Lanes(
            gid=jnp.where(q < n_valid, q, n).astype(jnp.int32),
            t0=jnp.zeros(q.shape),
            t1=jnp.full(q.shape, jnp.minimum(DT0, t_end)),
            y=src["y"],
            f=src["f"],
            ev=src["ev"],
            save_i=zero_i,
            n_steps=zero_i,
            n_acc=zero_i,
            genes=src["genes"],
            craft=src["craft"],
        )

    out = PoolOut(
        # save_chunk rows of padding, so that a window starting at the last point stays in bounds
        grid=jnp.full((n, n_save + save_chunk, len(kind.grid)), jnp.inf),
        n_grid=jnp.zeros(n, jnp.int32),
        t_final=jnp.zeros(n),
        y_final=jnp.zeros((n, kind.n_state)),
        event_mask=jnp.zeros((n, n_ev), bool),
        ok=jnp.zeros(n, bool),
        n_steps=jnp.zeros(n, jnp.int32),
        n_accepted=jnp.zeros(n, jnp.int32),
    )

    def step(lanes: Lanes, out: PoolOut, next_q):
        """One Dopri5 step of every lane, then saving, termination and refill."""
        active = lanes.gid < n
        h = lanes.t1 - lanes.t0
        y0 = lanes.y
        ks, f1 = _stages(
            y0, lanes.f, lanes.t0, lanes.t1, lanes.craft, lane_net(layout, lanes.genes), rhs
        )
        y1 = y0 + _dot_rows(_A[-1], ks)  # the 5th-order solution (where f1 was evaluated: FSAL)
        y_err = _dot_rows(_B_ERR, ks)

        # diffrax.PIDController.adapt_step_size with the default (I-control) coefficients
        y_err = jnp.where(jnp.isnan(y_err), jnp.inf, y_err)
        y1_safe = jnp.where(jnp.any(jnp.isnan(y1), axis=0), y0, y1)
        scale = atol + rtol * jnp.maximum(jnp.abs(y0), jnp.abs(y1_safe))
        if kind.n_state == N_STATE:
            err = jnp.sqrt(jnp.mean((y_err / scale) ** 2, axis=0))
        else:  # the RMS over the planar state's 9 components (solve/diffrax_path3d.py's norm)
            err = jnp.sqrt(jnp.sum((y_err / scale) ** 2, axis=0) / N_STATE)
        keep = err < 1.0
        factor = jnp.clip(
            _PID.safety * (1.0 / err) ** (1.0 / _ERROR_ORDER),
            jnp.where(keep, 1.0, _PID.factormin),
            jnp.where(keep, _PID.factormax, _PID.safety),
        )
        dt = h * factor
        t0n = jnp.where(keep, lanes.t1, lanes.t0)
        t1n = t0n + dt
        t0n = jnp.minimum(t0n, t_end)
        t1n = jnp.where(t1n > t_floor, jnp.where(keep, t_end, t0n + 0.5 * (t_end - t0n)), t1n)

        # terminal events (diffrax.Event sign tests: outward crossing, then sun dive; the first
        # in this order wins, as in diffrax's tuple of events). Under sky=real diffrax_path has
        # one event, the maximum of the terms: it stops at the earliest crossing in the step, so
        # here the crossing with the smallest root wins (a large coast step can cross 5.2 AU and
        # enter Jupiter's SOI)
        ev1 = _event_values(params, lanes.t1, tuple(y1[:n_pos]), lanes.craft.launch_jd)
        c_out = keep & (jnp.sign(lanes.ev[0]) <= 0) & (jnp.sign(ev1[0]) > 0)
        c_in = keep & (jnp.sign(lanes.ev[1]) > 0) & (jnp.sign(ev1[1]) <= 0)
        coeffs = _interp_coeffs(y0, y1, ks)
        if n_ev == 2:
            ev_out, ev_in = c_out, c_in & ~c_out
            fired_mask = (ev_out, ev_in)
            fired = ev_out | ev_in

            def root():
                g0 = jnp.where(ev_out, lanes.ev[0], lanes.ev[1])
                g1 = jnp.where(ev_out, ev1[0], ev1[1])
                return _event_root(coeffs, g0, g1, jnp.where(ev_out, r_out, r_in), n_pos)

            s_ev = jax.lax.cond(jnp.any(fired & active), root, lambda: jnp.ones_like(h))
        else:
            c_stop = keep & (jnp.sign(lanes.ev[2]) <= 0) & (jnp.sign(ev1[2]) > 0)
            fired = c_out | c_in | c_stop

            def roots():
                """Root fractions of the three crossings (1 where a term does not cross)."""
                s_in = _event_root(coeffs, lanes.ev[1], ev1[1], r_in, n_pos)
                s_stop = _event_root(coeffs, lanes.ev[2], ev1[2], r_out, n_pos)
                s_r = _event_root(coeffs, lanes.ev[0], ev1[0], r_out, n_pos)  # the direct case
                soi = c_out & active & (params.flyby > 0.5)
                # the SOI bisection (48 ephemeris evaluations per lane) only in the rare steps
                # where a lane enters it: run in every step with an event it halved the pool's
                # throughput
                s_soi = jax.lax.cond(
                    jnp.any(soi),
                    lambda: _soi_root(
                        coeffs, params.sky, lanes.craft.launch_jd, lanes.t0, h, n_pos
                    ),
                    lambda: jnp.ones_like(h),
                )
                return jnp.where(soi, s_soi, s_r), s_in, s_stop

            ones = jnp.ones_like(h)
            s_o, s_i, s_s = jax.lax.cond(jnp.any(fired & active), roots, lambda: (ones, ones, ones))
            big = jnp.inf
            s_o, s_i, s_s = (
                jnp.where(c, v, big) for c, v in ((c_out, s_o), (c_in, s_i), (c_stop, s_s))
            )
            ev_out = c_out & (s_o <= s_i) & (s_o <= s_s)
            ev_in = c_in & ~ev_out & (s_i <= s_s)
            ev_stop = c_stop & ~ev_out & ~ev_in
            fired_mask = (ev_out, ev_in, ev_stop)
            s_ev = jnp.where(ev_out, s_o, jnp.where(ev_in, s_i, jnp.where(ev_stop, s_s, 1.0)))
        t_ev = lanes.t0 + s_ev * h

        # save-grid points inside the accepted step (up to the event time)
        t_lim = jnp.where(fired, t_ev, lanes.t1)
        n_le = _count_le(grid_ts, t_lim)
        pending = jnp.where(keep & active, jnp.maximum(n_le - lanes.save_i, 0), 0)
        inv_h = 1.0 / jnp.where(h != 0.0, h, 1.0)
        j = jnp.arange(save_chunk, dtype=jnp.int32)[:, None]
        # the saved components, (1, W, G): a lane's K points are one contiguous (K, G) window
        coeffs_k = tuple(jnp.take(q, grid_idx, axis=0).T[None] for q in coeffs)

        def save_window(grid, save_i, pend):
            """Write each lane's next save_chunk points from save_i as one window; the slots past
            its pending ones get inf, which they already hold (points are written in order), and
            a lane with none pending (or idle) writes to row N, which is dropped."""
            idx = save_i[None, :] + j  # (K, W)
            s = (grid_ts[jnp.minimum(idx, n_save - 1)] - lanes.t0[None, :]) * inv_h[None, :]
            vals = _interp(coeffs_k, s[..., None])  # (K, W, G)
            vals = jnp.where((j < pend[None, :])[..., None], vals, jnp.inf)
            start = jnp.stack([jnp.where(pend > 0, lanes.gid, n), save_i], axis=-1)  # (W, 2)
            grid = jax.lax.scatter(
                grid,
                start,
                vals.transpose(1, 0, 2),
                _WINDOW,
                mode=jax.lax.GatherScatterMode.FILL_OR_DROP,
            )
            taken = jnp.minimum(pend, save_chunk)
            return grid, save_i + taken, pend - taken

        if save_grid:
            # one window for every lane, then more only while a step spans more than a window
            grid, save_i, rest = save_window(out.grid, lanes.save_i, pending)
            grid, save_i, _ = jax.lax.while_loop(
                lambda c: jnp.any(c[2] > 0), lambda c: save_window(*c), (grid, save_i, rest)
            )
        else:
            grid, save_i = out.grid, lanes.save_i + pending

        n_steps = lanes.n_steps + 1
        n_acc = lanes.n_acc + keep.astype(jnp.int32)
        y_new = jnp.where(keep, y1, y0)
        reached_end = t0n >= t_end
        stuck = ~reached_end & ~(dt > STUCK_FRACTION * t_end)  # NaN counts as stuck
        done = active & (fired | reached_end | (n_steps >= max_steps) | stuck)
        rows = jnp.where(done, lanes.gid, n)
        t_fin = jnp.where(fired, t_ev, t0n)
        y_fin = jnp.where(fired, _interp(coeffs, s_ev), y_new)
        out = PoolOut(
            grid=grid,
            n_grid=out.n_grid.at[rows].set(save_i, mode="drop"),
            t_final=out.t_final.at[rows].set(t_fin, mode="drop"),
            y_final=out.y_final.at[rows].set(y_fin.T, mode="drop"),
            event_mask=out.event_mask.at[rows].set(jnp.stack(fired_mask, axis=-1), mode="drop"),
            ok=out.ok.at[rows].set(fired | reached_end, mode="drop"),
            n_steps=out.n_steps.at[rows].set(n_steps, mode="drop"),
            n_accepted=out.n_accepted.at[rows].set(n_acc, mode="drop"),
        )
        lanes = Lanes(
            gid=lanes.gid,
            t0=t0n,
            t1=t1n,
            y=y_new,
            f=jnp.where(keep, f1, lanes.f),
            ev=jnp.where(keep, ev1, lanes.ev),
            save_i=save_i,
            n_steps=n_steps,
            n_acc=n_acc,
            genes=lanes.genes,
            craft=lanes.craft,
        )

        # refill finished lanes from the queue, in genome order
        def refill(args):
            lanes, next_q = args
            q = next_q + jnp.cumsum(done, dtype=jnp.int32) - 1
            lanes = _select(done, load(jnp.where(done, q, n)), lanes)
            return lanes, next_q + jnp.sum(done, dtype=jnp.int32)

        lanes, next_q = jax.lax.cond(jnp.any(done), refill, lambda args: args, (lanes, next_q))
        return lanes, out, next_q

    def run_phase(lanes, out, next_q, stop_live):
        """Step until the queue is empty and fewer than stop_live lanes are live."""
        w = lanes.gid.shape[0]

        def cond(c):
            lanes, _, next_q, _ = c
            live = jnp.sum(lanes.gid < n, dtype=jnp.int32)
            return (live > 0) & ((next_q < n_valid) | (live >= stop_live))

        def body(c):
            lanes, out, next_q, it = c
            lanes, out, next_q = step(lanes, out, next_q)
            return lanes, out, next_q, it + 1

        lanes, out, next_q, it = jax.lax.while_loop(cond, body, (lanes, out, next_q, jnp.int32(0)))
        return lanes, out, next_q, it, it * w

    if tail_widths is None:
        tail_widths = (width // 4,) if width >= 8 else ()
    widths = [width] + [w for w in tail_widths if 0 < w < width]
    lanes = load(jnp.arange(width, dtype=jnp.int32))
    next_q = jnp.int32(width)
    iters, paid = jnp.int32(0), jnp.int32(0)
    for k, w in enumerate(widths):
        if k > 0:
            # compact: the (fewer than w) live lanes go first, into a pool of width w
            order = jnp.argsort(lanes.gid >= n, stable=True)[:w]
            # B023: the lambda runs in this iteration, on this iteration's order
            lanes = jax.tree_util.tree_map(lambda a: jnp.take(a, order, axis=-1), lanes)  # noqa: B023
        stop_live = widths[k + 1] if k + 1 < len(widths) else 1
        lanes, out, next_q, it, lane_steps = run_phase(lanes, out, next_q, stop_live)
        iters, paid = iters + it, paid + lane_steps
    return out._replace(grid=out.grid[:, :n_save]), PoolStats(lane_steps=paid, iterations=iters)
