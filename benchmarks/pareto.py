"""Pareto fronts at equal evaluation budgets: mode=pareto (one run per algorithm) against an
epsilon-constraint sweep of the case's default single-objective strategy.

    python benchmarks/pareto.py --budget 25600 --seeds 1-2            # a small check (minutes)
    python benchmarks/pareto.py --budget 256000 --seeds 1-10          # the measurement (hours)
    python benchmarks/pareto.py --report-only                         # tables from the JSON

For each seed and a total budget B:

- ``pareto`` runs: ``mode=pareto pareto.algorithm=A pareto.budget_evals=B`` for each algorithm
  (app/modes/pareto.py main); the hypervolume after each generation from its history.csv;
- the epsilon-constraint sweep: the case's default strategy (evolution/strategy of the case's
  config: portfolio for direct, portfolio_wide for JGA) at K flight-time caps
  (``mission.t_target_yr`` = 17.5, 20, ..., 40 yr), B / K evaluations each, one after the
  other through optimize mode's API (setup / generation / finish); every evaluation of every cap
  is recorded by a wrapper around the evaluator, and every feasible one (the pareto constraints,
  t_200AU in pareto.t_range_yr) is pooled into one front, updated after each evaluator call.

Both sides start alike: the pareto runs seed jittered copies of the case's best-known genome
(pareto.seed_genomes default), every cap of the sweep starts from it (init.genome); ``--cold``
starts both cold. Every run gets ``--set`` (default: the settings of docs/sweeps.md's
sweep_t_target, the table the payloads are compared with: thrust floors 0,
mission.r_min_tol_AU=0.02).

One fixed reference point and normalisation for every method: payload in tonnes (negated) and
t_200AU in years, reference (0 kg, 40 yr), the hypervolume in t x yr (app/modes/pareto.py
DEFAULT_REFERENCE). The report prints per method the hypervolume at 25 / 50 / 100 % of the budget
(median / best / worst over seeds), in how many seeds its final hypervolume beats the
epsilon-constraint sweep's of the same seed, the front size, the wall time and the payload regret
at 20 / 25 / 30 / 35 yr against the single-objective table (SWEEP_T_TARGET: the sweep's optimum
minus the front's best payload with t_200AU <= t, at the screening tolerance). Results (one JSON
per run) stay under ``--out``; a finished run is not run again.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time
from pathlib import Path

import numpy as np

from sombrero_jax import configure_cpu_devices

configure_cpu_devices()

from sombrero_jax.app.adapters import spec_of  # noqa: E402
from sombrero_jax.app.modes import optimize, pareto  # noqa: E402
from sombrero_jax.app.schema import best_genome_path, load_config  # noqa: E402
from sombrero_jax.model.metrics import Metrics  # noqa: E402
from sombrero_jax.search import pareto as pa  # noqa: E402
from sombrero_jax.solve.batch import evaluate_batch  # noqa: E402

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "pareto"
ALGORITHMS = ("nsga2", "smsemoa", "nsga3")
CAPS_YR = tuple(17.5 + 2.5 * k for k in range(10))  # 17.5, 20, ..., 40
SWEEP_SETTINGS = ("cutoffs.m_min_frac=0", "cutoffs.m_min_kg=0", "mission.r_min_tol_AU=0.02")
NAMES = ("payload_kg", "t_200AU_yr")
T_RANGE = (15.0, 40.0)
REF_F = np.array([0.0, 40.0])  # (payload 0 kg, 40 yr) in F (t negated, yr)
FRACTIONS = (0.25, 0.5, 1.0)


def _seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def _front_record(arc: pa.Archive) -> dict:
    t = arc.values[:, pa.VALUE_FIELDS.index("t_200AU_yr")]
    p = arc.values[:, pa.VALUE_FIELDS.index("payload_kg")]
    return dict(front_size=len(t), front_t_yr=t.tolist(), front_payload_kg=p.tolist())


def run_pareto(out: Path, case: str, algorithm: str, seed: int, budget: int, sets: list) -> dict:
    """One mode=pareto run (in this process)."""
    d = out / "runs" / f"{algorithm}_{case}_s{seed}"
    res = d / "result.json"
    if res.is_file() and json.loads(res.read_text()).get("budget") == budget:
        return json.loads(res.read_text())
    d.mkdir(parents=True, exist_ok=True)
    cfg = load_config(
        case,
        [
            "mode=pareto",
            f"pareto.algorithm={algorithm}",
            f"pareto.budget_evals={budget}",
            f"seed={seed}",
            "pareto.progress=false",
            "checkpoint_every=100000",
            *sets,
        ],
    )
    t0 = time.perf_counter()
    ctx, st = pareto.setup(cfg, d)
    while not pareto.done(ctx, st):
        pareto.generation(ctx, st)
    wall = time.perf_counter() - t0
    hist = np.asarray(st.history, dtype=np.float64)
    cols = pareto.HISTORY_COLUMNS
    rec = dict(
        method=algorithm, case=case, seed=seed, budget=budget, evaluations=st.evals, wall_s=wall,
        trace=list(zip(hist[:, cols.index("evaluations")].tolist(),
                       hist[:, cols.index("hypervolume")].tolist())),
        **_front_record(st.archive),
    )  # fmt: skip
    res.write_text(json.dumps(rec))
    return rec


class Recorder:
    """An evaluator that pools every feasible evaluation into one archive (the pareto
    constraints and objectives of its Metrics) and records the hypervolume after each call."""

    def __init__(self, n_genes: int):
        self.archive = pa.Archive.empty(n_genes, len(NAMES))
        self.evals = 0
        self.trace: list[tuple[float, float]] = []

    def __call__(self, static, params, genomes):
        m = evaluate_batch(static, params, genomes)
        mn = Metrics(*(np.asarray(x) for x in m))
        F, G, values = pa.objectives_and_constraints(mn, params, NAMES, T_RANGE)
        self.archive = pa.update_archive(
            self.archive, np.asarray(genomes), F, values, pa.feasible(G), self.evals
        )
        self.evals += len(F)
        self.trace.append((float(self.evals), pa.hypervolume(self.archive.F, REF_F)))
        return m


def run_sweep(out: Path, case: str, seed: int, budget: int, sets: list, cold: bool) -> dict:
    """The epsilon-constraint sweep: the default strategy at every cap of CAPS_YR, B / K each."""
    d = out / "runs" / f"eps_{case}_s{seed}"
    res = d / "result.json"
    if res.is_file() and json.loads(res.read_text()).get("budget") == budget:
        return json.loads(res.read_text())
    per = budget // len(CAPS_YR)
    rec_eval = None
    t0 = time.perf_counter()
    for cap in CAPS_YR:
        ov = [
            f"mission.t_target_yr={cap}",
            f"evolution.budget_evals={per}",
            f"seed={seed}",
            "evolution.report=false",
            "evolution.progress=false",
            "checkpoint_every=100000",
            *sets,
        ]
        if not cold:
            ov.append(f"init.genome={best_genome_path(case)}")
        cfg = load_config(case, ov)
        if rec_eval is None:
            rec_eval = Recorder(spec_of(cfg).length)
        ctx, rs = optimize.setup(cfg, d / f"cap_{cap:g}", rec_eval)
        while not optimize.done(ctx, rs):
            rs = optimize.generation(ctx, rs)
        optimize.finish(ctx, rs, interrupted=False)
    wall = time.perf_counter() - t0
    rec = dict(
        method="eps", case=case, seed=seed, budget=budget, evaluations=rec_eval.evals,
        wall_s=wall, trace=rec_eval.trace, **_front_record(rec_eval.archive),
    )  # fmt: skip
    res.write_text(json.dumps(rec))
    return rec


def _hv_at(trace: list, evals: float) -> float:
    """The hypervolume after the last record at or before ``evals`` evaluations."""
    hv = [h for e, h in trace if e <= evals + 1e-9]
    return hv[-1] if hv else 0.0


def _attained(rec: dict, t: float) -> float:
    return pa.attainment(np.asarray(rec["front_t_yr"]), np.asarray(rec["front_payload_kg"]), t)


def _mbw(xs: list[float], fmt: str = "{:.3f}", lower_is_better: bool = False) -> str:
    """median (best / worst)."""
    xs = [x for x in xs if math.isfinite(x)]
    if not xs:
        return "-"
    best, worst = (min(xs), max(xs)) if lower_is_better else (max(xs), min(xs))
    return f"{fmt.format(statistics.median(xs))} ({fmt.format(best)} / {fmt.format(worst)})"


def report(records: list[dict], budget: int) -> None:
    methods = list(dict.fromkeys(r["method"] for r in records))
    for case in sorted({r["case"] for r in records}):
        table = pareto.SWEEP_T_TARGET[case]
        print(f"\n{case}, budget {budget} evaluations, hypervolume in t x yr (reference 0 kg, "
              "40 yr): median (best / worst) over seeds")  # fmt: skip
        head = ["method", "seeds"] + [f"HV @ {int(f * 100)} %" for f in FRACTIONS]
        head += ["beats eps", "front size", "wall s"]
        head += [f"regret {t:g} yr (kg)" for t, _ in table]
        eps_hv = {
            r["seed"]: _hv_at(r["trace"], budget)
            for r in records
            if r["method"] == "eps" and r["case"] == case
        }
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for m in methods:
            rs = [r for r in records if r["method"] == m and r["case"] == case]
            if not rs:
                continue
            row = [m, str(len(rs))]
            row += [_mbw([_hv_at(r["trace"], f * budget) for r in rs]) for f in FRACTIONS]
            paired = [r for r in rs if r["seed"] in eps_hv]
            wins = sum(_hv_at(r["trace"], budget) > eps_hv[r["seed"]] for r in paired)
            row += ["-" if m == "eps" or not paired else f"{wins} / {len(paired)}"]
            row += [_mbw([float(r["front_size"]) for r in rs], "{:.0f}")]
            row += [_mbw([r["wall_s"] for r in rs], "{:.0f}", lower_is_better=True)]
            for t, ref in table:
                reg = [ref - _attained(r, t) for r in rs]
                reg = [x if math.isfinite(x) else ref for x in reg]
                row.append(_mbw(reg, "{:.0f}", lower_is_better=True))
            print("| " + " | ".join(row) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=["direct"], choices=["direct", "jga"])
    ap.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    ap.add_argument("--no-sweep", action="store_true", help="skip the epsilon-constraint sweep")
    ap.add_argument("--seeds", default="1-10", help="e.g. 1-10 or 1,3,5-7")
    ap.add_argument("--budget", type=int, default=256_000, help="evaluations per method and seed")
    ap.add_argument("--cold", action="store_true", help="no seed genome on either side")
    ap.add_argument(
        "--set", nargs="*", default=list(SWEEP_SETTINGS), metavar="KEY=VALUE",
        help="overrides of every run (default: the sweep_t_target settings)",
    )  # fmt: skip
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--report-only", action="store_true", help="only tabulate finished runs")
    args = ap.parse_args()
    sets = list(args.set) + (["pareto.seed_genomes=[]"] if args.cold else [])
    records = []
    if args.report_only:
        for p in sorted((args.out / "runs").glob("*/result.json")):
            rec = json.loads(p.read_text())
            if rec["budget"] == args.budget:
                records.append(rec)
    else:
        for case in args.cases:
            for seed in _seeds(args.seeds):
                for alg in args.algorithms:
                    records.append(run_pareto(args.out, case, alg, seed, args.budget, sets))
                    print(f"{alg} {case} seed {seed}: done ({records[-1]['wall_s']:.0f} s)",
                          flush=True)  # fmt: skip
                if not args.no_sweep:
                    eps_sets = [s for s in sets if not s.startswith("pareto.")]
                    records.append(
                        run_sweep(args.out, case, seed, args.budget, eps_sets, args.cold)
                    )
                    print(f"eps {case} seed {seed}: done ({records[-1]['wall_s']:.0f} s)",
                          flush=True)  # fmt: skip
    report(records, args.budget)


if __name__ == "__main__":
    main()
