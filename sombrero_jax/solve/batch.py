"""Batched evaluation of a population: thrust phases, then :func:`model.metrics.compute_metrics`.

One call of :func:`evaluate_batch` evaluates the whole population in one jitted
call. The static shape (controller layout, number of save points, step budget,
solver path) is the jit cache key; every model number is a traced parameter, so
sweeps and GA generations reuse the compiled evaluator.

Two solver paths give the same numbers (``Static.fast``, config ``solver.fast``):

- published settings (``fast=False``): ``vmap`` of :func:`.diffrax_path.evaluate_one`,
  i.e. ``diffrax.diffeqsolve`` with Dopri5, the PID controller and the two terminal
  events on the MODEL.md right-hand side, exactly as specified;
- fast (``fast=True``, the default): the same Dopri5 method, step-size control
  and events driven by :mod:`.lane_pool` (refilled lanes instead of a vmap that
  waits for its slowest member) on the vectorised right-hand side
  ``model.dynamics.rhs_lanes``, with the population split over the host's
  CPU devices (see ``app/host.py``). The metrics are computed by the same code
  (``compute_metrics``) from the same save grid.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from ..model.constants import TU
from ..model.controller import Controller
from ..model.dynamics import make_craft
from ..model.genome import GenomeError, Layout
from ..model.metrics import Metrics, Outcome, compute_metrics
from ..model.params import ModelParams
from .diffrax_path import evaluate_one
from .lane_pool import GRID_COMPONENTS, integrate_population
from .static import Static

METRICS_BATCH = 256  # genomes per vectorised metrics block (bounds the memory of big populations)
MIN_LANES = 64  # lane-pool width for shares below 16 x 64 genomes per device (measured best)


def _evaluate_pool(static: Static, params: ModelParams, genomes):
    """Fast path on one device: lane-pool thrust phases, then the metrics of every genome."""
    # narrower pools for smaller shares: the tail (the last, slowest trajectories) then costs less
    width = min(static.lanes, max(MIN_LANES, genomes.shape[0] // 16))
    out, stats = integrate_population(
        static.layout, static.n_save, static.max_steps, params, genomes, width=width
    )
    n_save = static.n_save
    grid_ts = jnp.linspace(0.0, params.t_thrust / TU, n_save + 1)[:-1]
    idx = jnp.arange(n_save + 1)

    def one(args):
        genome, grid, n_grid, t_f, y_f, ev, ok, n_steps, n_acc = args
        # the layout of diffrax's SaveAt(ts=grid, t1=True): grid, final state, inf
        ts = jnp.where(
            idx < n_grid, jnp.append(grid_ts, 0.0), jnp.where(idx == n_grid, t_f, jnp.inf)
        )
        # components the pool does not keep on the grid are NaN:
        # compute_metrics reads them only at the end
        grid_full = jnp.full((n_save + 1, 9), jnp.nan).at[:n_save, GRID_COMPONENTS].set(grid)
        ys = jnp.where(
            (idx < n_grid)[:, None], grid_full, jnp.where((idx == n_grid)[:, None], y_f, jnp.inf)
        )
        craft, _ = make_craft(params, genome)
        ctrl = Controller.from_genome(static.layout, genome)
        outcome = Outcome(ev[0], ev[1], ok, n_steps, n_acc, n_steps - n_acc)
        return compute_metrics(params, genome, craft, ctrl, ts, ys, outcome, fast=True)

    m = jax.lax.map(
        one,
        (
            genomes,
            out.grid,
            out.n_grid,
            out.t_final,
            out.y_final,
            out.event_mask,
            out.ok,
            out.n_steps,
            out.n_accepted,
        ),
        batch_size=min(METRICS_BATCH, genomes.shape[0]),
    )
    return m, stats.lane_steps[None]


def host_devices(static: Static, n: int) -> list[jax.Device]:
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
    devs = host_devices(static, n)
    if len(devs) == 1:
        return _evaluate_pool(static, params, genomes)
    # one lane pool per device, each on an equal share (padded with copies of the last genome);
    # device d takes genomes d, d + k, ... so that a population ordered by cost still balances
    k = len(devs)
    per = -(-n // k)
    padded = jnp.concatenate(
        [genomes, jnp.broadcast_to(genomes[-1:], (per * k - n, genomes.shape[1]))]
    )
    dealt = padded.reshape(per, k, -1).swapaxes(0, 1).reshape(per * k, -1)
    mesh = Mesh(np.asarray(devs), ("pop",))
    sharded = jax.shard_map(
        partial(_evaluate_pool, static),
        mesh=mesh,
        in_specs=(P(), P("pop")),
        out_specs=(P("pop"), P("pop")),
        check_vma=False,
    )
    m, lane_steps = sharded(params, dealt)

    def undeal(v):
        return (
            v.reshape((k, per) + v.shape[1:]).swapaxes(0, 1).reshape((k * per,) + v.shape[1:])[:n]
        )

    return jax.tree.map(undeal, m), lane_steps


# LLVM may use 512-bit vectors on CPUs that have them (XLA's default prefers 256): ~10 % faster
_CPU_OPTIONS = {"xla_cpu_prefer_vector_width": 512}


@partial(jax.jit, static_argnums=0, compiler_options=_CPU_OPTIONS)
def evaluate_batch(static: Static, params: ModelParams, genomes: jax.Array) -> Metrics:
    """The whole population (N, L) in one compiled call; returns Metrics of (N,) arrays."""
    return _evaluate(static, params, genomes)[0]


@partial(jax.jit, static_argnums=0, compiler_options=_CPU_OPTIONS)
def evaluate_batch_stats(
    static: Static, params: ModelParams, genomes: jax.Array
) -> tuple[Metrics, jax.Array]:
    """:func:`evaluate_batch` plus the lane-steps each device's pool paid (for benchmarks)."""
    return _evaluate(static, params, genomes)


def check_genomes(layout: Layout, genomes: np.ndarray | jax.Array) -> np.ndarray:
    g = np.asarray(genomes, dtype=np.float64)
    if g.ndim == 1:
        g = g[None, :]
    if g.ndim != 2 or g.shape[1] != layout.length:
        raise GenomeError(
            f"genomes have shape {g.shape}; the controller (hidden_width={layout.hidden_width}, "
            f"n_hidden_layers={layout.n_hidden_layers}) needs (N, {layout.length})"
        )
    return g
