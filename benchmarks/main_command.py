"""Time to solution: the main command, ``python -m sombrero_jax.run +case=direct seed=S``, over
seeds, one run at a time on the whole machine.

    python benchmarks/main_command.py --seeds 1-10                 # warm compilation cache
    python benchmarks/main_command.py --seeds 0 --cache cold       # every run compiles
    python benchmarks/main_command.py --seeds 1-3 --set evolution.budget_evals=64000

Each run is the real CLI in its own process, timed from its start to its exit (imports,
compilation or the cache load, the optimisation, the report at solver.rtol and its plots); the
payload is its summary.json's (re-simulated at rtol 1e-9; a report that is not feasible there,
e.g. late, counts as 0 kg in the statistics). ``--cache warm`` (the default) runs
every seed against one compilation cache under --out, filled first by a short run that is not
counted, as a user's second and later runs are; ``--cache cold`` gives each run an empty cache,
as a first run on a new machine. Prints a table and median / worst / best; ``--json`` writes
the records. To compare two checkouts, run each with ``PYTHONPATH=<checkout>``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from optimisers import _seeds as seeds_of  # the same --seeds syntax (a sibling script)

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "main_command"
OPTIMISATION = re.compile(r"after (\d+) generations and (\d+) evaluations, .*\(([\d.]+) s\)")


def run_one(seed: int, run_dir: Path, cache: Path, extra: list[str]) -> dict:
    """One main command; its wall time, optimisation time, payload."""
    shutil.rmtree(run_dir, ignore_errors=True)
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    env["SOMBRERO_COMPILE_CACHE"] = str(cache)
    cmd = [sys.executable, "-m", "sombrero_jax.run", "+case=direct", f"seed={seed}"]
    cmd += [*extra, f"hydra.run.dir={run_dir}"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"seed {seed} failed:\n{p.stderr[-3000:]}")
    m = OPTIMISATION.search(p.stdout)
    summary = json.loads((run_dir / "summary.json").read_text())
    return dict(
        seed=seed,
        wall_s=wall,
        optimisation_s=float(m.group(3)) if m else None,
        generations=int(m.group(1)) if m else None,
        evaluations=int(m.group(2)) if m else None,
        payload_kg=summary.get("payload_kg"),
        feasible=summary.get("feasible"),
        t_200AU_yr=summary.get("t_200AU_yr"),
        # the best genome was not feasible at solver.rtol: the report is of an archived one
        fallback="reporting archived genome" in p.stdout,
    )


def _num(x, width: int, fmt: str = ".1f") -> str:
    """A number for the table, or '-' where there is none (no report, a bound orbit)."""
    return f"{'-':>{width}}" if x is None else f"{x:>{width}{fmt}}"


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seeds", default="1-10", help="e.g. 1-10 or 0,3,5-7")
    ap.add_argument("--cache", choices=("warm", "cold"), default="warm")
    ap.add_argument("--out", type=Path, default=OUT, help="run dirs and the cache")
    ap.add_argument("--json", type=Path, default=None, help="write the records here")
    ap.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", help="config overrides")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    cache = args.out / "xla"
    if args.cache == "warm":  # the programs of the runs below, compiled once (not counted)
        run_one(0, args.out / "warmup", cache, [*args.set, "evolution.budget_evals=2560"])
    rows = []
    print(
        f"{'seed':>4} {'wall s':>8} {'optimisation s':>15} {'payload kg':>11} {'t_200AU yr':>10} "
        "feasible fallback"
    )
    for seed in seeds_of(args.seeds):
        if args.cache == "cold":
            shutil.rmtree(cache, ignore_errors=True)
        r = run_one(seed, args.out / f"seed{seed}", cache, args.set)
        rows.append(r)
        print(
            f"{seed:>4} {r['wall_s']:>8.1f} {_num(r['optimisation_s'], 15)} "
            f"{_num(r['payload_kg'], 11)} {_num(r['t_200AU_yr'], 10, '.3f')} "
            f"{'yes' if r['feasible'] else 'NO':>8} {'yes' if r['fallback'] else '':>8}",
            flush=True,
        )
    walls = [r["wall_s"] for r in rows]
    # a report that is not feasible at solver.rtol (e.g. late) delivers no payload: 0 kg here
    kg = [r["payload_kg"] if r["feasible"] else 0.0 for r in rows]
    print(
        f"wall s: median {statistics.median(walls):.1f}, worst {max(walls):.1f}, "
        f"best {min(walls):.1f}; payload kg: median {statistics.median(kg):.1f}, "
        f"worst {min(kg):.1f}, best {max(kg):.1f}, an infeasible report counted as 0 kg "
        f"({sum(bool(r['feasible']) for r in rows)} of {len(rows)} feasible, cache {args.cache})"
    )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
