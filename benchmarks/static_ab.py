"""Two or more evaluator layouts side by side in one process: alternating calls, paired ratios.

    python benchmarks/static_ab.py --variant power_form=general --variant power_form=kappa=1.5
    python benchmarks/static_ab.py --size 256 --variant bucket=256,power_form=general \
        --variant bucket=256,power_form=kappa=1.5 --rounds 40    # an optimiser's generation

On a shared machine whose speed drifts by tens of percent within a minute, one process per
variant (benchmarks/throughput.py) compares codes only over many alternating runs. Here every
variant (``Static`` fields set with ``--variant field=value[,field=value]``) is compiled in the
same process, then the timed calls alternate, variant after variant, ``--rounds`` times, so
drift reaches all variants alike. The table gives each variant's median trajectories/s, and the
median over rounds of its time relative to the first variant (the paired ratio; < 1 is faster).
The population is benchmarks/throughput.py's (seeded), at the screening tolerance; every
variant's metrics are hashed, so the table also says whether they are bitwise the same.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _value(field, text: str):
    """A --variant value as the Static field's type (int fields; "auto" and strings kept)."""
    if field.type in ("int", int) and text.lstrip("-").isdigit():
        return int(text)
    return text


def main(argv=None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--variant", action="append", required=True, help="Static field=value")
    p.add_argument("--size", type=int, default=4096, help="population (default 4096)")
    p.add_argument("--rounds", type=int, default=10)
    p.add_argument("--case", default="direct", choices=("direct", "jga"))
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)

    sys.path.insert(0, str(HERE))
    from throughput import benchmark_population

    from sombrero_jax import configure_cpu_devices, load_config

    configure_cpu_devices()
    import jax
    import jax.numpy as jnp
    import numpy as np

    from sombrero_jax.app.adapters import make_params, static_of
    from sombrero_jax.solve.batch import evaluate_batch
    from sombrero_jax.solve.static import Static

    cfg = load_config(args.case)
    base = static_of(cfg)
    fields = {f.name: f for f in dataclasses.fields(Static)}
    statics = []
    for v in args.variant:
        changes = {}
        for item in v.split(","):
            name, _, text = item.partition("=")
            if name not in fields:
                p.error(f"--variant {v!r}: {name!r} is not a Static field ({', '.join(fields)})")
            changes[name] = _value(fields[name], text)
        statics.append(dataclasses.replace(base, **changes))
    params = make_params(cfg, rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol)
    genomes = jnp.asarray(benchmark_population(args.size, args.seed, args.case))

    digests, compile_s = [], []
    for s in statics:
        t0 = time.perf_counter()
        m = jax.block_until_ready(evaluate_batch(s, params, genomes))
        compile_s.append(time.perf_counter() - t0)
        h = hashlib.sha1()
        for leaf in jax.tree.leaves(m):
            h.update(np.asarray(leaf).tobytes())
        digests.append(h.hexdigest()[:12])
    times = [[] for _ in statics]
    for _ in range(args.rounds):
        for i, s in enumerate(statics):
            t0 = time.perf_counter()
            jax.block_until_ready(evaluate_batch(s, params, genomes))
            times[i].append(time.perf_counter() - t0)

    t = np.asarray(times)
    rows = []
    print(
        f"N = {args.size}, {args.case}, {len(jax.devices())} CPU devices, {args.rounds} rounds "
        f"(python benchmarks/static_ab.py {' '.join(argv if argv is not None else sys.argv[1:])})"
    )
    print(
        f"{'variant':40s} {'traj/s median':>14s} {'min / max':>17s} {'paired ratio':>13s} "
        f"{'first call s':>13s}  metrics"
    )
    for i, v in enumerate(args.variant):
        rate = args.size / t[i]
        ratio = float(np.median(t[i] / t[0]))
        rows.append(
            dict(variant=v, rate_median=float(np.median(rate)), ratio=ratio, digest=digests[i])
        )
        print(
            f"{v:40s} {np.median(rate):14,.0f} {rate.min():8,.0f} / {rate.max():6,.0f} "
            f"{ratio:13.3f} {compile_s[i]:13.1f}  {digests[i]}"
        )
    return rows


if __name__ == "__main__":
    main()
