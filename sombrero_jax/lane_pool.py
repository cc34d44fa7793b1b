"""The thrust phases of a whole population with diffrax's Dopri5 on a pool of refilled lanes.

A plain ``vmap(diffeqsolve)`` runs every member for as many steps as the slowest
one (step counts of a random population range from ~30 to ~1500), so most
lane-steps are idle. Here a fixed number of lanes integrate at once; a lane whose
trajectory ends (event, t_thrust, failure) is refilled with the next genome of
the queue, so nearly every lane-step is useful until the queue runs dry. The tail
(queue empty, lanes finishing one by one) is cut by compacting the live lanes
into a pool of half the width, repeatedly.

The numerical method is diffrax's: the Dopri5 tableau and its dense-output
coefficients, the PID controller's defaults (I-control, safety 0.9, factors
0.2 / 10, RMS norm of the error scaled by atol + rtol max(|y0|, |y1|)), diffrax's
end-point clipping and its event semantics (the sign-change tests of
diffrax.Event and a root find on the dense interpolant). Only the driver is
batched by hand: state arrays keep the lane axis last, so every operation is
elementwise over contiguous lanes. Step sequences equal those of
``evaluate.solve_thrust_phase`` up to rounding.

One addition: a lane whose step size collapses below ``1e-12 * t_thrust``
(only a NaN right-hand side does that) stops as a solver failure at once,
instead of spinning to max_steps; its fitness is 0 either way.
"""

from __future__ import annotations

from typing import NamedTuple

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from .genome import Layout
from .physics.constants import TU
from .physics.dynamics import Craft, lane_net, make_craft, rhs_lanes

_TABLEAU = diffrax.Dopri5.tableau
_A = tuple(tuple(float(v) for v in row) for row in _TABLEAU.a_lower)
_B_ERR = tuple(float(v) for v in _TABLEAU.b_error)
_C_MID = tuple(float(v) for v in diffrax.Dopri5.interpolation_cls.c_mid)
_PID = diffrax.PIDController(rtol=1.0, atol=1.0)
_ERROR_ORDER = 5.0  # diffrax: Dopri5().error_order(ODETerm) (order 4 embedded method + 1)
DT0 = 1e-3  # initial step (TU), as in evaluate.solve_thrust_phase
STUCK_FRACTION = 1e-12
N_NEWTON = 8


class Lanes(NamedTuple):
    """Integration state of the W lanes: arrays (W,), genes (L, W); y, f are tuples of 9 (W,)."""

    gid: jnp.ndarray  # genome index; N = idle
    t0: jnp.ndarray  # TU, current time
    t1: jnp.ndarray  # TU, end of the step to try
    y: tuple  # state at t0
    f: tuple  # dy/dt at (t0, y) (first same as last)
    ev0: jnp.ndarray  # event functions at (t0, y): r - r_out
    ev1: jnp.ndarray  # r - r_in
    save_i: jnp.ndarray  # next save-grid index
    n_steps: jnp.ndarray  # int32
    n_acc: jnp.ndarray
    genes: jnp.ndarray  # (L, W)
    craft: Craft


class PoolOut(NamedTuple):
    """Per-genome outcome of the thrust phase (genome axis first)."""

    grid: jnp.ndarray  # (N, n_save, 9) states on the save grid, inf where not reached
    n_grid: jnp.ndarray  # (N,) grid points saved
    t_final: jnp.ndarray  # (N,) TU
    y_final: jnp.ndarray  # (N, 9)
    event_mask: jnp.ndarray  # (N, 2) which terminal event fired (outward 5.2 AU, sun dive)
    ok: jnp.ndarray  # (N,) finished successfully or by an event
    n_steps: jnp.ndarray  # (N,)
    n_accepted: jnp.ndarray  # (N,)


class PoolStats(NamedTuple):
    lane_steps: jnp.ndarray  # lane-steps paid (iterations x width, summed over phases)
    iterations: jnp.ndarray


def _combine(y, terms):
    """y + sum_j a_j k_j for states stored as tuples of components (zero coefficients skipped)."""
    out = list(y)
    for coef, k in terms:
        if coef != 0.0:
            out = [o + coef * kc for o, kc in zip(out, k)]
    return tuple(out)


def _interp_coeffs(y0, y1, ks):
    """diffrax's Dopri5 dense output, per component, as polynomial coefficients in s in [0, 1]."""
    ymid = _combine(y0, zip(_C_MID, ks))
    coeffs = []
    for c0, c1, cm, f0, f1 in zip(y0, y1, ymid, ks[0], ks[-1]):
        a = 2.0 * (f1 - f0) - 8.0 * (c1 + c0) + 16.0 * cm
        b = 5.0 * f0 - 3.0 * f1 + 18.0 * c0 + 14.0 * c1 - 32.0 * cm
        c = f1 - 4.0 * f0 - 11.0 * c0 - 5.0 * c1 + 16.0 * cm
        coeffs.append((a, b, c, f0, c0))
    return coeffs


def _interp(coeffs, s):
    a, b, c, f0, y0 = coeffs
    return (((a * s + b) * s + c) * s + f0) * s + y0


def _interp_dot(coeffs, s):
    a, b, c, f0, _ = coeffs
    return ((4.0 * a * s + 3.0 * b) * s + 2.0 * c) * s + f0


def _event_root(coeffs, g0, g1, radius):
    """Fraction s in [0, 1] of the step where |position(s)| = radius (Newton from the secant guess)."""
    s = jnp.clip(g0 / jnp.where(g0 != g1, g0 - g1, 1.0), 0.0, 1.0)
    for _ in range(N_NEWTON):
        px, py = _interp(coeffs[0], s), _interp(coeffs[1], s)
        dx, dy = _interp_dot(coeffs[0], s), _interp_dot(coeffs[1], s)
        r = jnp.sqrt(px * px + py * py)
        dr = (px * dx + py * dy) / r
        s = jnp.clip(s - (r - radius) / jnp.where(dr != 0.0, dr, 1.0), 0.0, 1.0)
    return s


def _take(tree, idx):
    """Columns idx (W,) of arrays whose last axis is the genome axis."""
    return jax.tree_util.tree_map(lambda a: jnp.take(a, idx, axis=-1, mode="clip"), tree)


def _select(mask, new, old):
    return jax.tree_util.tree_map(lambda a, b: jnp.where(mask, a, b), new, old)


def _prev_floats(x, n: int = 100):
    for _ in range(n):
        x = jnp.nextafter(x, -jnp.inf)
    return x


def integrate_population(layout: Layout, n_save: int, max_steps: int, params, genomes, *,
                         width: int = 256, min_width: int = 16, save_chunk: int = 8):
    """Thrust phases of genomes (N, L); returns (PoolOut, PoolStats).

    width: lanes integrated at once; once the queue is empty the live lanes are
    compacted into pools of width/2, width/4, ... (not below min_width).
    """
    n = genomes.shape[0]
    width = int(max(1, min(width, n)))
    t_end = params.t_thrust / TU
    t_floor = _prev_floats(t_end)
    grid_ts = jnp.linspace(0.0, t_end, n_save + 1)[:-1]
    r_out, r_in = params.r_jupiter_AU, params.r_sundive_AU
    rtol, atol = params.rtol, params.atol

    # everything a lane needs when it picks up genome q, for all q at once
    crafts, y0s = jax.vmap(make_craft, in_axes=(None, 0))(params, genomes)
    genes_all = genomes.T  # (L, N)
    y0s = tuple(y0s[:, i] for i in range(y0s.shape[1]))
    f0s = rhs_lanes(y0s, crafts, lane_net(layout, genes_all))
    r0 = jnp.sqrt(y0s[0] ** 2 + y0s[1] ** 2)
    queue = dict(y=y0s, f=f0s, ev0=r0 - r_out, ev1=r0 - r_in, genes=genes_all, craft=crafts)

    def load(q):
        """Fresh lanes for genome ids q (W,) (ids >= N give idle lanes)."""
        src = _take(queue, q)
        zero_i = jnp.zeros(q.shape, jnp.int32)
        return Lanes(gid=jnp.where(q < n, q, n).astype(jnp.int32), t0=jnp.zeros(q.shape),
                     t1=jnp.full(q.shape, jnp.minimum(DT0, t_end)), y=src["y"], f=src["f"], ev0=src["ev0"],
                     ev1=src["ev1"], save_i=zero_i, n_steps=zero_i, n_acc=zero_i, genes=src["genes"],
                     craft=src["craft"])

    out = PoolOut(
        grid=jnp.full((n, n_save, 9), jnp.inf), n_grid=jnp.zeros(n, jnp.int32), t_final=jnp.zeros(n),
        y_final=jnp.zeros((n, 9)), event_mask=jnp.zeros((n, 2), bool), ok=jnp.zeros(n, bool),
        n_steps=jnp.zeros(n, jnp.int32), n_accepted=jnp.zeros(n, jnp.int32),
    )

    def step(lanes: Lanes, out: PoolOut, next_q):
        """One Dopri5 step of every lane, then saving, termination and refill."""
        active = lanes.gid < n
        net = lane_net(layout, lanes.genes)
        h = lanes.t1 - lanes.t0
        y0 = lanes.y
        ks = [tuple(h * fc for fc in lanes.f)]
        for row in _A:
            yi = _combine(y0, zip(row, ks))
            f1 = rhs_lanes(yi, lanes.craft, net)
            ks.append(tuple(h * fc for fc in f1))
        y1 = yi  # the last stage is evaluated at the 5th-order solution: f1 = f(t1, y1) (FSAL)
        y_err = _combine([jnp.zeros_like(h)] * len(y0), zip(_B_ERR, ks))

        # diffrax.PIDController.adapt_step_size with the default (I-control) coefficients
        y1_nan = jnp.zeros(h.shape, bool)
        for c in y1:
            y1_nan = y1_nan | jnp.isnan(c)
        sq = jnp.zeros_like(h)
        for e, c0, c1 in zip(y_err, y0, y1):
            e = jnp.where(jnp.isnan(e), jnp.inf, e)
            sq = sq + (e / (atol + rtol * jnp.maximum(jnp.abs(c0), jnp.abs(jnp.where(y1_nan, c0, c1))))) ** 2
        err = jnp.sqrt(sq / len(y0))
        keep = err < 1.0
        factor = jnp.clip(_PID.safety * (1.0 / err) ** (1.0 / _ERROR_ORDER),
                          jnp.where(keep, 1.0, _PID.factormin), jnp.where(keep, _PID.factormax, _PID.safety))
        dt = h * factor
        t0n = jnp.where(keep, lanes.t1, lanes.t0)
        t1n = t0n + dt
        t0n = jnp.minimum(t0n, t_end)
        t1n = jnp.where(t1n > t_floor, jnp.where(keep, t_end, t0n + 0.5 * (t_end - t0n)), t1n)

        # terminal events (diffrax.Event sign tests: outward crossing, then sun dive)
        r1 = jnp.sqrt(y1[0] ** 2 + y1[1] ** 2)
        ev0n, ev1n = r1 - r_out, r1 - r_in
        ev_out = keep & (jnp.sign(lanes.ev0) <= 0) & (jnp.sign(ev0n) > 0)
        ev_in = keep & (jnp.sign(lanes.ev1) > 0) & (jnp.sign(ev1n) <= 0) & ~ev_out
        fired = ev_out | ev_in
        coeffs = _interp_coeffs(y0, y1, ks)

        def root():
            g0 = jnp.where(ev_out, lanes.ev0, lanes.ev1)
            g1 = jnp.where(ev_out, ev0n, ev1n)
            return _event_root(coeffs, g0, g1, jnp.where(ev_out, r_out, r_in))

        s_ev = jax.lax.cond(jnp.any(fired & active), root, lambda: jnp.ones_like(h))
        t_ev = lanes.t0 + s_ev * h

        # save-grid points inside the accepted step (up to the event time)
        t_lim = jnp.where(fired, t_ev, lanes.t1)
        n_le = jnp.searchsorted(grid_ts, t_lim, side="right").astype(jnp.int32)
        pending = jnp.where(keep & active, jnp.maximum(n_le - lanes.save_i, 0), 0)
        inv_h = 1.0 / jnp.where(h != 0.0, h, 1.0)
        j = jnp.arange(save_chunk, dtype=jnp.int32)[:, None]

        def save_body(c):
            grid, save_i, pend = c
            idx = save_i[None, :] + j  # (K, W)
            s = (grid_ts[jnp.minimum(idx, n_save - 1)] - lanes.t0[None, :]) * inv_h[None, :]
            vals = jnp.stack([_interp(tuple(q[None, :] for q in cf), s) for cf in coeffs], axis=-1)
            rows = jnp.where(j < pend[None, :], lanes.gid[None, :], n)
            grid = grid.at[rows, idx].set(vals, mode="drop")
            taken = jnp.minimum(pend, save_chunk)
            return grid, save_i + taken, pend - taken

        grid, save_i, _ = jax.lax.while_loop(lambda c: jnp.any(c[2] > 0), save_body,
                                             (out.grid, lanes.save_i, pending))

        n_steps = lanes.n_steps + 1
        n_acc = lanes.n_acc + keep.astype(jnp.int32)
        y_new = _select(keep, y1, y0)
        reached_end = t0n >= t_end
        stuck = ~reached_end & (dt <= STUCK_FRACTION * t_end)
        done = active & (fired | reached_end | (n_steps >= max_steps) | stuck)
        rows = jnp.where(done, lanes.gid, n)
        t_fin = jnp.where(fired, t_ev, t0n)
        y_fin = jnp.stack([jnp.where(fired, _interp(cf, s_ev), c) for cf, c in zip(coeffs, y_new)], axis=-1)
        out = PoolOut(
            grid=grid,
            n_grid=out.n_grid.at[rows].set(save_i, mode="drop"),
            t_final=out.t_final.at[rows].set(t_fin, mode="drop"),
            y_final=out.y_final.at[rows].set(y_fin, mode="drop"),
            event_mask=out.event_mask.at[rows].set(jnp.stack([ev_out, ev_in], axis=-1), mode="drop"),
            ok=out.ok.at[rows].set(fired | reached_end, mode="drop"),
            n_steps=out.n_steps.at[rows].set(n_steps, mode="drop"),
            n_accepted=out.n_accepted.at[rows].set(n_acc, mode="drop"),
        )
        lanes = Lanes(gid=lanes.gid, t0=t0n, t1=t1n, y=y_new, f=_select(keep, f1, lanes.f),
                      ev0=jnp.where(keep, ev0n, lanes.ev0), ev1=jnp.where(keep, ev1n, lanes.ev1),
                      save_i=save_i, n_steps=n_steps, n_acc=n_acc, genes=lanes.genes, craft=lanes.craft)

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
            return (live > 0) & ((next_q < n) | (live >= stop_live))

        def body(c):
            lanes, out, next_q, it = c
            lanes, out, next_q = step(lanes, out, next_q)
            return lanes, out, next_q, it + 1

        lanes, out, next_q, it = jax.lax.while_loop(cond, body, (lanes, out, next_q, jnp.int32(0)))
        return lanes, out, next_q, it, it * w

    lanes = load(jnp.arange(width, dtype=jnp.int32))
    next_q = jnp.int32(width)
    iters, paid = jnp.int32(0), jnp.int32(0)
    w = width
    while True:
        half = w // 2
        last = half < min_width
        lanes, out, next_q, it, lane_steps = run_phase(lanes, out, next_q, 1 if last else half)
        iters, paid = iters + it, paid + lane_steps
        if last:
            break
        # compact: the (fewer than half) live lanes go first, into a pool of width half
        order = jnp.argsort(lanes.gid >= n, stable=True)[:half]
        lanes = jax.tree_util.tree_map(lambda a: jnp.take(a, order, axis=-1), lanes)
        w = half
    return out, PoolStats(lane_steps=paid, iterations=iters)
