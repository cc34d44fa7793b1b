"""Evaluator throughput: trajectories per second against population size, and a scipy baseline.

    python benchmarks/throughput.py                      # sizes 16 ... 16384, fast path
    python benchmarks/throughput.py --sizes 1024,4096 --json throughput.json
    python benchmarks/throughput.py --published-settings --sizes 256  # MODEL.md's vmap(diffeqsolve)
    python benchmarks/throughput.py --devices 1          # one CPU device (one core)
    python benchmarks/throughput.py --bucket 2048 --sizes 256,4096  # another solver.bucket

Each size runs in a fresh worker process (its own compile, its own peak memory):
compile (the one bucket program of ``solve.batch.evaluate_core``, shape (solver.bucket, L),
whatever the size), one warm-up call, then ``--repeats`` timed calls of ``evaluate_batch``
(the population padded to a multiple of the bucket, evaluated bucket by bucket) at the
optimiser's screening tolerance (evolution.screen_rtol). The population is fixed and
seeded: half random genomes (the GA's initialisation), a quarter mutants of the published
direct genome and a quarter of the JGA one (exploration mutation, p_m = sigma_m = 0.1),
evaluated under the direct case. The baseline is
benchmarks/scipy_baseline.py (numpy right-hand side, scipy RK45, one genome at a
time) timed in the same run on an evenly spaced subset of the same population.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_SIZES = (16, 64, 256, 1024, 4096, 16384)


def benchmark_population(n: int, seed: int = 0, case: str = "direct"):
    """(n, L) genomes: random ones mixed with mutants of both published genomes (numpy)."""
    import jax
    import numpy as np

    from sombrero_jax import load_config, load_genome
    from sombrero_jax.app.adapters import spec_of
    from sombrero_jax.app.schema import published_genome_path
    from sombrero_jax.search import ga as ev

    cfg = load_config(case)
    spec = spec_of(cfg)
    key = jax.random.PRNGKey(seed)
    k_rand, k_d, k_j, k_perm = jax.random.split(key, 4)
    n_rand = n - n // 2
    n_d = (n - n_rand) // 2
    n_j = n - n_rand - n_d
    parts = [np.asarray(ev.random_genomes(k_rand, spec, n_rand))]
    for k, c, m in ((k_d, "direct", n_d), (k_j, "jga", n_j)):
        if m:
            g = np.asarray(load_genome(published_genome_path(c))[0])
            parts.append(np.asarray(ev.mutate(k, spec, np.broadcast_to(g, (m, g.size)), 0.1, 0.1)))
    pop = np.concatenate(parts)
    return pop[np.asarray(jax.random.permutation(k_perm, n))]


def _worker(args) -> dict:
    """Measure one population size in this process; returns a table row."""
    import resource

    import jax
    import numpy as np

    from sombrero_jax import configure_cpu_devices, load_config
    from sombrero_jax.app.adapters import make_params, static_of
    from sombrero_jax.model.fitness import FEASIBLE_J
    from sombrero_jax.solve.batch import (
        bucket_rows,
        evaluate_batch_stats,
        evaluate_core,
        host_devices,
    )

    configure_cpu_devices()  # SOMBRERO_CPU_DEVICES (set from --devices), else one device per core
    n = args.worker
    cfg = load_config(
        args.case,
        [f"solver.fast={'false' if args.published_settings else 'true'}"]
        + ([f"solver.lanes={args.lanes}"] if args.lanes else [])
        + ([f"solver.bucket={args.bucket}"] if args.bucket else []),
    )
    static = static_of(cfg)
    rtol = cfg.evolution.screen_rtol if args.rtol is None else args.rtol
    params = make_params(
        cfg, rtol=rtol, atol=cfg.evolution.screen_atol if args.rtol is None else args.rtol
    )
    genomes = jax.numpy.asarray(benchmark_population(n, args.seed, args.case))
    t0 = time.perf_counter()  # compile time includes tracing
    if (
        args.fast_rhs
    ):  # lever check: the published vmap(diffeqsolve) driver on the fast right-hand side
        from functools import partial

        from sombrero_jax.model.dynamics import rhs_fast
        from sombrero_jax.solve.diffrax_path import evaluate_one

        one = partial(evaluate_one, static, vector_field=rhs_fast)
        kernel = jax.jit(
            lambda p, g: (jax.vmap(one, in_axes=(None, 0))(p, g), jax.numpy.zeros(1, "int32"))
        )
        compiled = kernel.lower(params, genomes).compile()
        run = compiled
    else:  # the bucket program, then the population through it (padding and buckets in Python)
        one_bucket = jax.numpy.zeros((bucket_rows(static), genomes.shape[1]))
        compiled = evaluate_core.lower(static, params, one_bucket, np.int32(0)).compile()

        def run(p, g):
            return evaluate_batch_stats(static, p, g, core=lambda _s, p, c, v: compiled(p, c, v))

    compile_s = time.perf_counter() - t0
    mem = compiled.memory_analysis()
    xla_bytes = None
    if mem is not None:
        xla_bytes = sum(
            int(getattr(mem, f, 0) or 0)
            for f in ("argument_size_in_bytes", "output_size_in_bytes", "temp_size_in_bytes")
        )
    m, lane_steps = run(params, genomes)  # warm-up
    jax.block_until_ready(m)
    walls, cpus = [], []
    for _ in range(args.repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        m, lane_steps = run(params, genomes)
        jax.block_until_ready(m)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    n_steps = np.asarray(m.n_steps, dtype=np.float64)
    if (
        args.published_settings or args.fast_rhs
    ):  # a vmapped loop runs as long as its slowest member
        useful = float(n_steps.mean() / max(n_steps.max(), 1.0))
    else:
        useful = float(n_steps.sum() / max(float(np.sum(lane_steps)), 1.0))
    rates = sorted(n / w for w in walls)
    return dict(
        population_size=n,
        path="vmap + fast RHS"
        if args.fast_rhs
        else ("published" if args.published_settings else "fast"),
        devices=len(host_devices(static, static.bucket))
        if static.fast and not args.fast_rhs
        else 1,
        bucket=None if args.fast_rhs else bucket_rows(static),
        rtol=rtol,
        trajectories_per_s=statistics.median(rates),
        trajectories_per_s_min=rates[0],
        trajectories_per_s_max=rates[-1],
        wall_s=statistics.median(walls),
        cpu_s=statistics.median(cpus),
        mean_accepted=float(np.mean(m.n_accepted)),
        mean_rejected=float(np.mean(m.n_rejected)),
        useful_fraction=useful,
        compile_s=compile_s,
        peak_rss_gib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
        xla_buffers_gib=None if xla_bytes is None else xla_bytes / 2**30,
        feasible_fraction=float(np.mean(np.asarray(m.fitness) >= FEASIBLE_J)),
    )


def _run_worker(args, n: int) -> dict:
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--worker",
        str(n),
        "--repeats",
        str(args.repeats),
        "--seed",
        str(args.seed),
        "--case",
        args.case,
    ]
    if args.published_settings:
        cmd.append("--published-settings")
    if args.rtol is not None:
        cmd += ["--rtol", repr(args.rtol)]
    if args.lanes:
        cmd += ["--lanes", str(args.lanes)]
    if args.bucket:
        cmd += ["--bucket", str(args.bucket)]
    if args.fast_rhs:
        cmd.append("--fast-rhs")
    env = dict(os.environ)
    if args.devices:
        env["SOMBRERO_CPU_DEVICES"] = str(args.devices)
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise RuntimeError(f"worker for population {n} failed:\n{res.stderr[-4000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def scipy_rate(args, n_genomes: int) -> tuple[float, int]:
    """Baseline trajectories/s on n_genomes evenly spaced members of the benchmark population."""
    import numpy as np

    sys.path.insert(0, str(HERE))
    import scipy_baseline as sb

    from sombrero_jax import load_config

    cfg = load_config(args.case)
    rtol = cfg.evolution.screen_rtol if args.rtol is None else args.rtol
    pop = benchmark_population(max(n_genomes, 256), args.seed, args.case)
    pick = pop[np.linspace(0, len(pop) - 1, n_genomes).astype(int)]
    mission = sb.Mission(flyby=bool(cfg.mission.flyby))
    sec, _ = sb.time_per_trajectory(pick, mission, rtol, rtol)
    return 1.0 / sec, n_genomes


def _fmt(rows, scipy: float | None) -> str:
    head = (
        f"{'N':>6} {'traj/s (min / median / max)':>30} {'x scipy':>8} "
        f"{'accepted':>8} {'rejected':>8} "
        f"{'useful':>6} {'compile s':>9} {'peak GiB':>8} {'CPU/wall':>8}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        ratio = f"{r['trajectories_per_s'] / scipy:8.0f}" if scipy else f"{'':>8}"
        lines.append(
            f"{r['population_size']:>6} {r['trajectories_per_s_min']:>9.0f} / "
            f"{r['trajectories_per_s']:>7.0f} / {r['trajectories_per_s_max']:>7.0f} {ratio} "
            f"{r['mean_accepted']:>8.1f} {r['mean_rejected']:>8.1f} "
            f"{r['useful_fraction']:>6.2f} {r['compile_s']:>9.1f} {r['peak_rss_gib']:>8.2f} "
            f"{r['cpu_s'] / r['wall_s']:>8.2f}"
        )
    return "\n".join(lines)


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--sizes",
        default=",".join(map(str, DEFAULT_SIZES)),
        help="comma-separated population sizes",
    )
    p.add_argument("--json", default=None, help="also write the rows as JSON to this path")
    p.add_argument(
        "--repeats", type=int, default=3, help="timed calls per size (after one warm-up)"
    )
    p.add_argument(
        "--published-settings",
        action="store_true",
        help="time MODEL.md's path (vmap of diffrax.diffeqsolve) instead of the fast one",
    )
    p.add_argument(
        "--devices",
        type=int,
        default=0,
        help="CPU devices (SOMBRERO_CPU_DEVICES); 0 = one per core",
    )
    p.add_argument("--lanes", type=int, default=0, help="solver.lanes (0 = config default)")
    p.add_argument("--bucket", type=int, default=0, help="solver.bucket (0 = config default)")
    p.add_argument(
        "--fast-rhs",
        action="store_true",
        help="lever check: the published vmap(diffeqsolve) driver on the fast right-hand side",
    )
    p.add_argument(
        "--rtol", type=float, default=None, help="rtol = atol (default: evolution.screen_rtol)"
    )
    p.add_argument("--case", default="direct", choices=("direct", "jga"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--scipy-genomes",
        type=int,
        default=32,
        help="genomes timed with the scipy baseline (0 = skip)",
    )
    p.add_argument("--worker", type=int, default=0, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(args)))
        return []
    try:
        sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    except ValueError:
        p.error(f"--sizes={args.sizes!r}: allowed comma-separated integers >= 1")
    if not sizes or min(sizes) < 1:
        p.error(f"--sizes={args.sizes!r}: allowed comma-separated integers >= 1")
    if args.repeats < 1:
        p.error("--repeats must be >= 1")
    rows = []
    for n in sizes:
        rows.append(_run_worker(args, n))
        r = rows[-1]
        print(
            f"N={n}: {r['trajectories_per_s']:.0f} trajectories/s "
            f"({r['path']}, {r['devices']} devices, bucket {r.get('bucket')}, "
            f"compile {r['compile_s']:.1f} s)",
            flush=True,
        )
    scipy = None
    if args.scipy_genomes > 0:
        scipy, k = scipy_rate(args, args.scipy_genomes)
        print(
            f"scipy baseline (numpy RHS + solve_ivp RK45, one genome at a time, same rtol): "
            f"{scipy:.1f} trajectories/s on {k} genomes of the same population"
        )
        for r in rows:
            r["scipy_trajectories_per_s"] = scipy
            r["ratio_vs_scipy"] = r["trajectories_per_s"] / scipy
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"\n{rows[0]['path']} path, {rows[0]['devices']} CPU devices, "
        f"rtol = atol = {rows[0]['rtol']:g}, "
        f"load average at the end {load:.1f}"
    )
    print(_fmt(rows, scipy))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return rows


if __name__ == "__main__":
    main()
