"""Where an optimiser generation's time goes: the batch evaluation, the ranking, the strategy's
ask and tell, and the rest of the driver, over the first generations of the main command.

    python benchmarks/generation_split.py                        # 128,000 evaluations, seed 0
    python benchmarks/generation_split.py --budget 64000 --seed 3 --set evolution/strategy=ga

Runs the real driver (app/modes/optimize.py) of ``+case=direct`` in this process, on every CPU
device, with the evaluator and the strategy's ask / tell wrapped in timers that wait for their
results. Prints the median and mean milliseconds per generation of each part (the first two
generations, which compile, left out) and the run's history digest, so that two checkouts
(``PYTHONPATH=<checkout>``) can be compared for time and for identical results.
"""

from __future__ import annotations

import argparse
import hashlib
import tempfile
import time
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--budget", type=int, default=128_000, help="evolution.budget_evals")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", help="config overrides")
    args = ap.parse_args(argv)

    from sombrero_jax.app import host

    host.configure_cpu_devices()
    import jax

    from sombrero_jax.app import adapters
    from sombrero_jax.app.modes import optimize
    from sombrero_jax.app.schema import load_config
    from sombrero_jax.solve.batch import evaluate_batch

    cfg = load_config(
        "direct",
        [
            f"evolution.budget_evals={args.budget}",
            "evolution.report=false",
            "evolution.progress=false",
            f"seed={args.seed}",
            *args.set,
        ],
    )
    parts = ("generation", "driver evaluate", "evaluate", "ask", "tell")
    times: dict[str, list[float]] = {k: [] for k in parts}

    def timed(name, f):
        def wrapped(*a, **k):
            t = time.perf_counter()
            out = f(*a, **k)
            jax.block_until_ready(jax.tree.leaves(out)[0])
            times[name].append(time.perf_counter() - t)
            return out

        return wrapped

    build = adapters.strategy_of

    def strategy_of(c, spec):
        s = build(c, spec)
        object.__setattr__(s, "ask", timed("ask", s.ask))
        object.__setattr__(s, "tell", timed("tell", s.tell))
        return s

    optimize.strategy_of = strategy_of
    optimize.generation = timed("generation", optimize.generation)
    optimize._evaluate = timed("driver evaluate", optimize._evaluate)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        optimize.main(cfg, Path(d), evaluate=timed("evaluate", evaluate_batch))
        wall = time.perf_counter() - t0
        digest = hashlib.sha256((Path(d) / "best_genome.json").read_bytes()).hexdigest()[:12]
        hist = (Path(d) / "history.csv").read_text().splitlines()
    cols = hist[0].split(",")
    keep = [i for i, c in enumerate(cols) if c not in ("evals_per_s", "elapsed_s")]
    rows = "\n".join(",".join(r.split(",")[i] for i in keep) for r in hist)
    hist_digest = hashlib.sha256(rows.encode()).hexdigest()[:12]
    med = {k: 1e3 * float(np.median(v[2:])) for k, v in times.items()}
    mean = {k: 1e3 * float(np.mean(v[2:])) for k, v in times.items()}
    med["ranking and driver"] = med["driver evaluate"] - med["evaluate"]
    mean["ranking and driver"] = mean["driver evaluate"] - mean["evaluate"]
    n = len(times["generation"])
    print(f"{n} generations, {wall:.1f} s in all (compilation included)")
    print(f"{'part':<20} {'median ms':>10} {'mean ms':>10}")
    for k in ("generation", "evaluate", "ranking and driver", "ask", "tell"):
        print(f"{k:<20} {med[k]:>10.2f} {mean[k]:>10.2f}")
    rest = med["generation"] - med["driver evaluate"] - med["ask"] - med["tell"]
    print(f"{'rest (median)':<20} {rest:>10.2f}")
    print(f"best genome sha256 {digest}, history sha256 {hist_digest}")
    return dict(median_ms=med, mean_ms=mean, wall_s=wall, genome=digest, history=hist_digest)


if __name__ == "__main__":
    main()
