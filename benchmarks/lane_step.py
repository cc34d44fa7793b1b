"""Where one lane-step's time goes: the right-hand side and its parts, the Dopri5 stages, the
lane pool's bookkeeping, against the number of lanes.

    python benchmarks/lane_step.py                       # widths 64, 128, 256, 512, 1024
    python benchmarks/lane_step.py --widths 64,128 --repeats 7 --json lane_step.json

One CPU device (one core), float64, the direct case at the screening tolerance. Every part is
compiled on its own as a ``fori_loop`` of K evaluations over W lanes (each iteration feeds its
result back into its input, so XLA can neither hoist nor drop it); the time per lane and
evaluation is the minimum over ``--repeats`` calls divided by K x W:

- ``tanh x20``: the 20 hidden-neuron tanh of one network evaluation;
- ``network``: the MLP (4-20-2: 80 + 40 multiply-adds, 20 tanh) on given inputs;
- ``rhs``: the whole right-hand side (inputs, network, output law, thrust, gravity);
- ``stages``: the six new Dopri5 stages of a step (6 rhs plus the stage combinations);
- ``pool step``: one lane-step of ``integrate_population`` (stages, error norm, step size,
  events, save grid, result scatters, refill, while-loop), from the wall time of a whole
  population (``--genomes``, default 1024: a bucket on one device, from the population of
  ``benchmarks/throughput.py``) divided by the lane-steps paid; every output is returned, so
  XLA cannot drop the save grid;
- ``no save``: the same pool with ``save_grid=False`` (no save-grid points written), so
  ``pool step - no save`` is what the save grid costs.

The flop counts of one right-hand side and of one step's six stages are counted from their
jaxprs: every elementwise arithmetic primitive counts 1 per lane, a transcendental 1, so the
figures are a floor for the arithmetic, not for the cycles.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
K_EVALS = 400  # right-hand-side evaluations per timed call (fori_loop trip count)


def _timed(fn, *args, repeats: int) -> float:
    """Minimum wall time (s) over repeats calls of a compiled fn (after one warm-up)."""
    import jax

    jax.block_until_ready(fn(*args))
    best = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best.append(time.perf_counter() - t0)
    return min(best)


def count_flops(fn, *args) -> dict[str, int]:
    """Elementwise arithmetic and transcendental primitives per lane in fn's jaxpr (all
    arguments with a trailing lane axis of 1)."""
    import math

    import jax
    import jax.extend

    # integer_pow (x**2 in the output law) and square count one, as the multiply they are
    arith = {"add", "sub", "mul", "div", "neg", "max", "min", "abs", "sqrt", "rsqrt", "sign"}
    arith |= {"integer_pow", "square"}
    transc = {"tanh", "exp", "log", "pow", "atan2", "sin", "cos", "exp2", "logistic"}
    counts = {"arithmetic": 0, "transcendental": 0, "select/compare": 0}

    def walk(jaxpr):
        for eq in jaxpr.eqns:
            name = eq.primitive.name
            size = 1
            for v in eq.outvars:
                shape = getattr(v.aval, "shape", ())
                size = max(size, math.prod(shape) if shape else 1)
            if name in arith:
                counts["arithmetic"] += size
            elif name in transc:
                counts["transcendental"] += size
            elif name in {"select_n", "lt", "le", "gt", "ge", "eq", "ne", "and", "or", "not"}:
                counts["select/compare"] += size
        for sub in jax.extend.core.subjaxprs(jaxpr):
            walk(sub)

    walk(jax.make_jaxpr(fn)(*args).jaxpr)
    return counts


def profile_width(width: int, repeats: int, n_pop: int = 1024, seed: int = 0) -> dict:
    """One table row: ns per lane and evaluation of each part at ``width`` lanes."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    sys.path.insert(0, str(HERE))
    from throughput import benchmark_population

    from sombrero_jax import load_config
    from sombrero_jax.app.adapters import make_params, static_of
    from sombrero_jax.model.dynamics import lane_net, make_craft, materialise, mlp_lanes, rhs_lanes
    from sombrero_jax.solve import lane_pool

    cfg = load_config("direct")
    static = static_of(cfg)
    params = make_params(cfg, rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol)
    genomes = jnp.asarray(benchmark_population(n_pop, seed, "direct"))
    g = genomes[:width]
    crafts, y0 = jax.vmap(make_craft, in_axes=(None, 0))(params, g)
    y0 = y0.T
    net = lane_net(static.layout, g.T)
    opts = {"xla_cpu_prefer_vector_width": 512}  # as solve/batch.py compiles the evaluator
    form = static.power_form  # P(r) as the evaluator computes it (r^-1.5 alone at kappa = 1.5)
    rhs = functools.partial(rhs_lanes, form=form)

    def compiled(f, *a):
        return jax.jit(f).lower(*a).compile(opts)

    def loop_rhs(y):
        def body(_, y):
            f = jnp.stack(rhs(tuple(y), crafts, net, jnp.zeros(width)))
            return y + 1e-12 * f

        return jax.lax.fori_loop(0, K_EVALS, body, y)

    def loop_net(x):
        def body(_, x):
            o = mlp_lanes(net, materialise(*x))
            return x + 1e-12 * (o[0] + o[1])

        return jax.lax.fori_loop(0, K_EVALS, body, x)

    def loop_tanh(h):
        return jax.lax.fori_loop(0, K_EVALS, lambda _, h: jnp.tanh(h) + 0.5, h)

    f0 = jnp.stack(rhs(tuple(y0), crafts, net, jnp.zeros(width)))
    h0 = jnp.full(width, 1e-3)

    def loop_stages(y):
        def body(_, c):
            y, f = c
            ks, f1 = lane_pool._stages(y, f, jnp.zeros(width), h0, crafts, net, rhs)
            return y + 1e-12 * ks[:, -1], f1

        return jax.lax.fori_loop(0, K_EVALS // 6, body, (y, f0))[0]

    inputs = jnp.stack([y0[0] + 0.01, y0[6] * 0.1, y0[2], y0[3]])
    hid = jnp.linspace(-2.0, 2.0, 20 * width).reshape(20, width)
    t = {
        "tanh x20": _timed(compiled(loop_tanh, hid), hid, repeats=repeats) / K_EVALS,
        "network": _timed(compiled(loop_net, inputs), inputs, repeats=repeats) / K_EVALS,
        "rhs": _timed(compiled(loop_rhs, y0), y0, repeats=repeats) / K_EVALS,
        "stages": _timed(compiled(loop_stages, y0), y0, repeats=repeats) / (K_EVALS // 6),
    }

    for name, save in (("pool step", True), ("no save", False)):

        def pool(p, gs, save=save):
            return lane_pool.integrate_population(
                static.layout,
                static.n_save,
                static.max_steps,
                p,
                gs,
                width=width,
                save_grid=save,
                power_form=form,
            )

        run = compiled(pool, params, genomes)
        wall = _timed(run, params, genomes, repeats=max(2, repeats // 2))
        out, stats = run(params, genomes)
        t[name] = wall / float(stats.lane_steps) * width
        if save:  # the share of the lanes' steps that advance a live trajectory
            useful = float(np.sum(out.n_steps)) / float(stats.lane_steps)
    row = {k: v / width * 1e9 for k, v in t.items()}  # ns per lane and evaluation
    row["width"] = width
    row["useful"] = useful
    row["rhs x6 / pool step"] = 6 * row["rhs"] / row["pool step"]
    c1, n1 = _first(crafts), _first(net)
    row["flops_rhs"] = count_flops(
        lambda y: jnp.stack(rhs(tuple(y), c1, n1, jnp.zeros(1))), y0[:, :1]
    )
    row["flops_stages"] = count_flops(
        lambda y, f: lane_pool._stages(y, f, jnp.zeros(1), h0[:1], c1, n1, rhs)[0],
        y0[:, :1],
        f0[:, :1],
    )
    return row


def _first(tree):
    import jax

    return jax.tree.map(lambda a: a[..., :1], tree)


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--widths", default="64,128,256,512,1024")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--genomes", type=int, default=1024, help="population of the pool timings")
    p.add_argument("--json", default=None)
    p.add_argument("--worker", type=int, default=0, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        print(json.dumps(profile_width(args.worker, args.repeats, args.genomes)))
        return []
    import subprocess

    rows = []
    env = dict(os.environ, SOMBRERO_CPU_DEVICES="1", JAX_NUM_CPU_DEVICES="1")
    for w in [int(s) for s in args.widths.split(",") if s.strip()]:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(w)]
        cmd += ["--repeats", str(args.repeats), "--genomes", str(args.genomes)]
        res = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if res.returncode != 0:
            raise RuntimeError(f"worker for width {w} failed:\n{res.stderr[-4000:]}")
        rows.append(json.loads(res.stdout.strip().splitlines()[-1]))
    parts = ("tanh x20", "network", "rhs", "stages", "pool step", "no save")
    head = (
        f"{'lanes':>6} "
        + " ".join(f"{k:>10}" for k in parts)
        + f" {'6 rhs/step':>10} {'useful':>6}"
    )
    print("ns per lane and evaluation (one core)")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r['width']:>6} "
            + " ".join(f"{r[k]:>10.1f}" for k in parts)
            + f" {r['rhs x6 / pool step']:>10.2f} {r['useful']:>6.2f}"
        )
    print("right-hand side, per lane:", rows[0]["flops_rhs"])
    print("six stages of a step, per lane:", rows[0]["flops_stages"])
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
