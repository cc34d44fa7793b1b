"""Which runs a portfolio keeps at each halving, and where each would have gone: the main command
(``python -m sombrero_jax.run +case=direct seed=S``) in this process, on the CLI's CPU devices,
recording every run's best genome when a halving step is due and at the end of the budget.

    python benchmarks/halving_trace.py --seed 3
    python benchmarks/halving_trace.py --seed 1 --set 'evolution.portfolio.halve_at=[0.2,0.4,0.6]'
    python benchmarks/halving_trace.py --seed 3 --keep-worse-at 2  # 2nd halving: the worse half

``--keep-worse-at k`` makes the k-th halving keep the runs it would drop (the others as usual): a
run's samples do not depend on which others survive, so this shows where the dropped runs go.

The run takes the same path as the CLI's (the recording only reads the genomes and J told to the
strategy). Afterwards each recorded genome is re-simulated at rtol 1e-9 and printed per halving:
run id, its best J, payload, perihelion time, P0, mu_pp, first aphelion, t_200AU, and whether it
survived. ``--json`` writes the records (with the genomes).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from sombrero_jax.app.host import configure_cpu_devices

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "halving_trace"


def _recording_tell(portfolio_cls, finite_fitness, snaps: list[dict]):
    """Portfolio.tell, wrapped: keeps each run's best (J, genome) and records the surviving runs'
    bests when the tell halves or spends the budget."""
    told = portfolio_cls.tell
    best: dict[int, tuple[float, np.ndarray]] = {}

    def tell(self, state, genomes, fitness):
        K, M, _ = state.last_x.shape
        fit = np.asarray(finite_fitness(fitness)).reshape(K, M)
        rows = np.asarray(genomes).reshape(K, M, -1)
        ids = [int(i) for i in np.asarray(state.ids)]
        for k, i in enumerate(ids):
            j = int(fit[k].argmax())
            if i not in best or fit[k, j] > best[i][0]:
                best[i] = (float(fit[k, j]), rows[k, j].copy())
        halvings = int(state.halvings)
        new = told(self, state, genomes, fitness)
        if int(new.halvings) > halvings or int(new.evaluations) >= self.budget:
            snaps.append(
                dict(
                    evaluations=int(new.evaluations),
                    ids=ids,
                    J=[best[i][0] for i in ids],
                    genomes=[best[i][1].tolist() for i in ids],
                    survivors=[int(i) for i in np.asarray(new.ids)],
                )
            )
        return new

    return tell


def _worse_half_at(halve, k: int):
    """The portfolio's halve, except that its k-th call keeps the runs it would have dropped."""
    calls = [0]

    def worse(state, keep=None):
        if keep is not None:  # a checkpoint's template, not a halving step
            return halve(state, keep)
        calls[0] += 1
        if calls[0] != k:
            return halve(state, keep)
        out = halve(state._replace(run_best=-state.run_best), keep)  # the worst J first
        rows = np.searchsorted(np.asarray(state.ids), np.asarray(out.ids))  # ids ascend
        return out._replace(run_best=state.run_best[rows])

    return worse


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--case", default="direct")
    ap.add_argument("--out", type=Path, default=OUT, help="the run's directory goes under here")
    ap.add_argument("--json", type=Path, default=None, help="write the records here")
    ap.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", help="config overrides")
    ap.add_argument("--keep-worse-at", type=int, default=0, metavar="K", help="flip halving K")
    args = ap.parse_args(argv)
    configure_cpu_devices()  # before anything starts JAX's backend (evosax does at import)

    from omegaconf import OmegaConf

    from sombrero_jax.app import cli
    from sombrero_jax.app.evaluate import evaluate_population
    from sombrero_jax.search import portfolio as pf

    snaps: list[dict] = []
    pf.Portfolio.tell = _recording_tell(pf.Portfolio, pf.finite_fitness, snaps)
    if args.keep_worse_at:
        pf.halve = _worse_half_at(pf.halve, args.keep_worse_at)
    run_dir = args.out / f"{args.case}_s{args.seed}"
    sys.argv = [
        "sombrero_jax.run",
        f"+case={args.case}",
        f"seed={args.seed}",
        *args.set,
        f"hydra.run.dir={run_dir}",
    ]
    cli.main()
    if not snaps:
        raise SystemExit("no portfolio halving was recorded: is evolution.strategy a portfolio?")
    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    print(f"\n{args.case}, seed {args.seed}: each run's best genome, re-simulated at rtol 1e-9")
    print(
        f"{'run':>4} {'J':>8} {'payload kg':>11} {'t_peri yr':>9} {'P0 kW':>7} {'mu_pp':>6} "
        f"{'aphelion AU':>11} {'t_200AU yr':>10} kept"
    )
    for s in snaps:
        m = evaluate_population(cfg, np.asarray(s["genomes"]), rtol=1e-9)
        print(f"-- at {s['evaluations']:,} evaluations")
        s["metrics"] = []
        for k, i in enumerate(s["ids"]):
            row = dict(
                payload_kg=float(m.payload_kg[k]),
                t_perihelion_yr=float(m.t_perihelion_yr[k]),
                P0_kW=float(m.P0_kW[k]),
                mu_pp=float(s["genomes"][k][2]),
                r_aphelion_AU=float(m.r_aphelion_AU[k]),
                t_200AU_yr=float(m.t_200AU_yr[k]),
            )
            s["metrics"].append(row)
            print(
                f"{i:>4} {s['J'][k]:>8.4f} {row['payload_kg']:>11.1f} "
                f"{row['t_perihelion_yr']:>9.3f} {row['P0_kW']:>7.1f} {row['mu_pp']:>6.3f} "
                f"{row['r_aphelion_AU']:>11.2f} {row['t_200AU_yr']:>10.2f} "
                f"{'yes' if i in s['survivors'] else ''}"
            )
    if args.json:
        args.json.write_text(json.dumps(snaps, indent=1))
    return snaps


if __name__ == "__main__":
    main()
