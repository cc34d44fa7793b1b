"""Batched evaluation of a population: thrust phases, then :func:`model.metrics.compute_metrics`.

:func:`evaluate_batch` evaluates a population of any size N with one compiled program,
:func:`evaluate_core`, of fixed shape (``Static.bucket``, L): the genomes are padded to a
multiple of the bucket (copies of the last genome) and evaluated bucket by bucket; a traced
``n_valid`` tells the core how many rows of a bucket are real, and on the fast path the padding
rows cost no integration and no metrics (the published path runs every row of its smaller
chunks, see ``PUBLISHED_BUCKET``). The static layout (controller layout, number of save
points, step budget, solver path, bucket) is the jit cache key; every model number and the
population size are traced or handled outside the compiled program, so sweeps, GA generations
and optimisers that change their population size reuse the compiled evaluator.

Two solver paths give the same numbers (``Static.fast``, config ``solver.fast``):

- published settings (``fast=False``): ``vmap`` of :func:`.diffrax_path.evaluate_one`,
  i.e. ``diffrax.diffeqsolve`` with Dopri5, the PID controller and the two terminal
  events on the MODEL.md right-hand side, exactly as specified;
- fast (``fast=True``, the default): the same Dopri5 method, step-size control
  and events driven by :mod:`.lane_pool` (refilled lanes instead of a vmap that
  waits for its slowest member) on the vectorised right-hand side
  ``model.dynamics.rhs_lanes``, with the population split over the devices of JAX's
  default backend (the host's CPU devices, see ``app/host.py``, or the GPUs), one lane pool
  each. The metrics are computed by the same code (``compute_metrics``) from the same save grid.

The pool's width and the metric blocks follow the platform (solve/devices.py: the CPU's
measured numbers, a GPU's wide pools). Each device's pool runs its own while loops inside
``shard_map``: their predicates read only that device's lanes and queue, and no collective
runs inside a loop, so a device whose share is done stops while the others go on (the results
are gathered once, after every loop).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh
from jax.sharding import PartitionSpec as P

from ..model.constants import TU
from ..model.controller import Controller
from ..model.genome import GenomeError, Layout
from ..model.metrics import Metrics, Outcome, compute_metrics
from ..model.params import ModelParams
from .devices import split_devices, tuning
from .diffrax_path import evaluate_one
from .diffrax_path3d import evaluate_one_3d
from .lane_pool import integrate_population, kind_of
from .static import Static, check_power_form, check_sky

# the published path (a vmap: every row, padding included, runs as long as the slowest one)
# evaluates chunks of min(bucket, PUBLISHED_BUCKET) rows. Measured (2 cores, shared): N = 21,
# chunks of 32 / 64 / 256: 188 / 308 / 1005 ms per call; N = 256: 169 / 183 / 201 traj/s; and a
# NaN genome runs it to max_steps, which with 2048 rows took minutes
PUBLISHED_BUCKET = 32


def bucket_rows(static: Static) -> int:
    """Rows of one compiled call: static.bucket (fast path), min(bucket, PUBLISHED_BUCKET)."""
    return static.bucket if static.fast else min(static.bucket, PUBLISHED_BUCKET)


def pool_width(static: Static, share: int, platform: str | None = None) -> int:
    """Lane-pool width for a device holding ``share`` rows of a bucket (a compile-time number)
    on ``platform`` (default: JAX's default backend's).

    min(lanes, max(min_lanes, share // lane_share)) with the platform's numbers
    (solve/devices.py): on a CPU min(lanes, max(64, share // 32)), 64 lanes for the default
    bucket on 1 or 2 devices; on a GPU min(lanes, share). A population smaller than the bucket
    leaves the rows from n_valid on idle; once its queue is empty the last live lanes run in
    the compacted pool (a quarter of the width, solve/lane_pool.py), so a small population
    pays little for the wide pool.
    """
    t = tuning(jax.devices()[0].platform if platform is None else platform)
    return min(static.lanes, max(t.min_lanes, share // t.lane_share))


def _metrics_rows(static: Static, params: ModelParams, genomes, out, n_valid, batch: int):
    """compute_metrics of rows 0 ... n_valid - 1 (vectorised blocks of ``batch`` genomes, the
    platform's metrics_batch; the rest stay 0)."""
    n, n_save = genomes.shape[0], static.n_save
    kind = kind_of(static.layout)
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
        grid_full = jnp.full((n_save + 1, kind.n_state), jnp.nan).at[:n_save, kind.grid].set(grid)
        ys = jnp.where(
            (idx < n_grid)[:, None], grid_full, jnp.where((idx == n_grid)[:, None], y_f, jnp.inf)
        )
        craft, _ = kind.make_craft(params, genome)
        ctrl = Controller.from_genome(static.layout, genome)
        r_out = ev[2] if ev.shape[0] > 2 else None  # sky=real JGA: 5.2 AU before an encounter
        outcome = Outcome(ev[0], ev[1], ok, n_steps, n_acc, n_steps - n_acc, event_r_out=r_out)
        return compute_metrics(
            params, genome, craft, ctrl, ts, ys, outcome, fast=True, power_form=static.power_form
        )

    rows = (
        genomes,
        out.grid,
        out.n_grid,
        out.t_final,
        out.y_final,
        out.event_mask,
        out.ok,
        out.n_steps,
        out.n_accepted,
    )
    blk = min(batch, n)

    def block(start):
        # a start past n - blk is clamped by dynamic_slice (and the same by the update below):
        # the last block then recomputes some rows of the one before, with the same numbers
        return jax.tree.map(lambda a: jax.lax.dynamic_slice_in_dim(a, start, blk), rows)

    shapes = jax.eval_shape(jax.vmap(one), block(0))
    init = jax.tree.map(lambda s: jnp.zeros((n,) + s.shape[1:], s.dtype), shapes)

    def body(i, m):
        start = i * blk
        new = jax.vmap(one)(block(start))
        return jax.tree.map(
            lambda a, v: jax.lax.dynamic_update_slice_in_dim(a, v, start, 0), m, new
        )

    n_blocks = (jnp.minimum(n_valid, n) + blk - 1) // blk
    return jax.lax.fori_loop(0, n_blocks, body, init)


def _evaluate_pool(static: Static, params: ModelParams, genomes, n_valid, platform: str):
    """Fast path on one device of ``platform``: lane-pool thrust phases of rows 0 ...
    n_valid - 1, their metrics. Everything here is that device's own (under shard_map: its
    share, its n_valid), so its while loops stop on its own lanes."""
    width = pool_width(static, genomes.shape[0], platform)
    out, stats = integrate_population(
        static.layout,
        static.n_save,
        static.max_steps,
        params,
        genomes,
        n_valid,
        width=width,
        power_form=static.power_form,
    )
    batch = tuning(platform).metrics_batch
    return _metrics_rows(static, params, genomes, out, n_valid, batch), stats.lane_steps[None]


def host_devices(static: Static, n: int) -> list[jax.Device]:
    """The devices a batch of n rows is split over: those of JAX's default backend (the CPU
    devices, or the GPUs; at most solver.devices of them where > 0), at most n."""
    devs = split_devices(static.devices)
    return devs[: max(1, min(len(devs), n))]


def _evaluate(static: Static, params: ModelParams, genomes, n_valid):
    """(metrics, lane-steps paid per device; zeros on the published path)."""
    if not static.fast:
        # every row is integrated (a vmap runs all rows for the slowest one's steps anyway)
        one = evaluate_one_3d if static.layout.dynamics == "3d" else evaluate_one
        m = jax.vmap(one, in_axes=(None, None, 0))(static, params, genomes)
        return m, jnp.zeros(1, jnp.int32)
    n = genomes.shape[0]
    devs = host_devices(static, n)
    platform = devs[0].platform
    if len(devs) == 1:
        return _evaluate_pool(static, params, genomes, n_valid, platform)
    # one lane pool per device, each on an equal share (padded with copies of the last genome);
    # device d takes genomes d, d + k, ... so that a population ordered by cost still balances.
    # Inside shard_map each device traces _evaluate_pool on its share alone: the pool's loop
    # predicates are local and nothing in it communicates, so the devices do not step in lockstep
    k = len(devs)
    per = -(-n // k)
    padded = jnp.concatenate(
        [genomes, jnp.broadcast_to(genomes[-1:], (per * k - n, genomes.shape[1]))]
    )
    dealt = padded.reshape(per, k, -1).swapaxes(0, 1).reshape(per * k, -1)
    # device d holds rows d, d + k, ... < n_valid: the first ceil((n_valid - d) / k) of its share
    valid_d = jnp.clip(-((jnp.arange(k, dtype=jnp.int32) - n_valid) // k), 0, per)
    mesh = Mesh(np.asarray(devs), ("pop",))
    sharded = jax.shard_map(
        lambda p, g, v: _evaluate_pool(static, p, g, v[0], platform),
        mesh=mesh,
        in_specs=(P(), P("pop"), P("pop")),
        out_specs=(P("pop"), P("pop")),
        check_vma=False,
    )
    m, lane_steps = sharded(params, dealt, valid_d)

    def undeal(v):
        return (
            v.reshape((k, per) + v.shape[1:]).swapaxes(0, 1).reshape((k * per,) + v.shape[1:])[:n]
        )

    return jax.tree.map(undeal, m), lane_steps


# LLVM may use 512-bit vectors on CPUs that have them (XLA's default prefers 256): ~10 % faster.
# (a field of XLA's DebugOptions, which every backend's compile options carry; only the CPU
# compiler reads it)
_CPU_OPTIONS = {"xla_cpu_prefer_vector_width": 512}


@partial(jax.jit, static_argnums=0, compiler_options=_CPU_OPTIONS)
def evaluate_core(
    static: Static, params: ModelParams, genomes: jax.Array, n_valid: jax.Array
) -> tuple[Metrics, jax.Array]:
    """One compiled bucket: genomes (B, L) (B = bucket_rows(static) from evaluate_batch), of which
    rows 0 ... n_valid - 1 (int32 scalar, traced) are real; returns (Metrics of (B,) arrays,
    lane-steps paid per device).

    On the fast path the rows from n_valid on are not integrated and their metrics are zeros;
    on the published path every row is evaluated. Pass n_valid as an int32 array (np.int32 /
    jnp.int32): a Python int is weakly typed and would compile a second program.
    """
    check_sky(static, params)
    return _evaluate(static, params, genomes, jnp.asarray(n_valid, jnp.int32))


def _evaluate_traced(
    static: Static, params: ModelParams, genomes: jax.Array, n_valid: jax.Array
) -> tuple[Metrics, jax.Array]:
    """evaluate_core's body, for a caller that traces evaluate_batch into its own program."""
    return _evaluate(static, params, genomes, jnp.asarray(n_valid, jnp.int32))


Core = Callable[[Static, ModelParams, jax.Array, jax.Array], tuple[Metrics, jax.Array]]


def evaluate_batch_stats(
    static: Static, params: ModelParams, genomes: jax.Array, *, core: Core | None = None
) -> tuple[Metrics, jax.Array]:
    """:func:`evaluate_batch` plus the lane-steps each device's pool paid, summed over buckets
    (for benchmarks). core: the bucket evaluator (default :func:`evaluate_core`; e.g. an AOT
    compiled one wrapped as ``lambda s, p, g, v: compiled(p, g, v)``).

    Concrete genomes are padded and the rows put back together in numpy (nothing compiles per
    population size); tracers (a caller's jit / vmap) take the same steps in jax.numpy, with the
    core's body inlined into the caller's program (a nested jit may not carry compiler options).
    """
    check_power_form(static, params)
    traced = isinstance(genomes, jax.core.Tracer)
    if core is None:
        core = _evaluate_traced if traced else evaluate_core
    xp = jnp if traced else np
    g = xp.asarray(genomes)
    n, length = g.shape
    b = bucket_rows(static)
    n_chunks = max(1, -(-n // b))
    if n_chunks * b > n:
        fill = g[-1:] if n else xp.zeros((1, length), g.dtype)
        g = xp.concatenate([g, xp.broadcast_to(fill, (n_chunks * b - n, length))])
    # every bucket is dispatched before any result is read (they queue on the devices)
    parts = [
        core(static, params, g[c * b : (c + 1) * b], np.int32(min(b, n - c * b)))
        for c in range(n_chunks)
    ]
    lane_steps = parts[0][1]
    for _, s in parts[1:]:
        lane_steps = lane_steps + s
    if n_chunks * b == n and n_chunks == 1:
        return parts[0][0], lane_steps
    if traced:
        m = jax.tree.map(lambda *v: jnp.concatenate(v)[:n], *(m for m, _ in parts))
    else:
        m = jax.tree.map(
            lambda *v: jnp.asarray(np.concatenate([np.asarray(x) for x in v])[:n]),
            *(m for m, _ in parts),
        )
    return m, lane_steps


def evaluate_batch(static: Static, params: ModelParams, genomes: jax.Array) -> Metrics:
    """The population (N, L), any N, through one compiled program per Static (see
    :func:`evaluate_core`); returns Metrics of (N,) arrays."""
    return evaluate_batch_stats(static, params, genomes)[0]


def _cache_size() -> int:
    """Programs compiled so far for :func:`evaluate_batch` (one per Static), as jax.jit's."""
    return evaluate_core._cache_size()


# callers (tests) count compiles as with the jitted function evaluate_batch used to be
evaluate_batch._cache_size = _cache_size  # type: ignore[attr-defined]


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
