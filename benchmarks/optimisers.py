"""Optimisers at equal evaluation budgets: strategies x cases x seeds, the real CLI per run.

    python benchmarks/optimisers.py                                   # everything (hours)
    python benchmarks/optimisers.py --strategies cmaes --cases direct --seeds 1-10 --jobs 2
    python benchmarks/optimisers.py --report-only                     # tables, JSON, plot
    python benchmarks/optimisers.py --strategies cmaes --label cmaes-centre \
        --set evolution.cmaes.init_mean=centre --cases direct_free --seeds 1-10   # a variant

Each run is ``python -m sombrero_jax.run +case=C evolution/strategy=S seed=K
evolution.budget_evals=B`` (ga / islands: ``evolution.generations`` = B / (N / 2), so that their
schedule spans the budget) in its own process on one CPU device, ``--jobs`` at a time; its
run dir, log and a result JSON stay under ``--out`` (default benchmarks/results/optimisers), so
the benchmark runs in parts and a finished run is not run again. ``--set`` adds config overrides
to every run of the call and ``--label`` names that variant in the tables (default: the
strategy). Every evaluation counts: the
initial population, continuation re-evaluations, restarts (the run's own ``evaluations``).

Cases: ``direct`` and ``jga`` in the published setting (C3 = 0, launch angle = 0; mu_pp
evolved), ``direct_free`` with all three launch genes evolved (the main command).
The report re-evaluates every run's best genome at rtol = atol = 1e-9 and prints per strategy
and case: median / best / worst payload, the basin each run ended in, the success rate on a
ladder of target payloads, the expected evaluations to each target (ERT: evaluations spent by
all runs until they first reached the target at the screening tolerance, or their whole budget,
divided by the number that reached it) and wall times; it writes ``optimisers.json`` (the rows
and the runs) and ``optimisers.png`` (the share of runs at the case's goal, 2,150 kg direct /
3,500 kg JGA, vs evaluations).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "optimisers"
STRATEGIES = ("cmaes", "portfolio", "ga", "islands")
CASES = {
    "direct": ("direct", ["initial.c3=0", "initial.launch_angle=0"]),
    "jga": ("jga", ["initial.c3=0", "initial.launch_angle=0"]),
    "direct_free": ("direct", []),
}
TARGETS_KG = {
    "direct": (1551.0, 2000.0, 2150.0, 2180.0),
    "direct_free": (1551.0, 2000.0, 2150.0, 2180.0),
    "jga": (3110.0, 3400.0, 3500.0, 3600.0),
}
# basins seen in the runs so far, by final payload (kg) at rtol 1e-9 (lower edges, best first);
# mu_pp and C3 are printed beside them
BASINS_KG = {
    "direct": ((2100.0, "A"), (1600.0, "B"), (0.0, "C")),
    "direct_free": ((2100.0, "A"), (1600.0, "B"), (0.0, "C")),
    "jga": ((3450.0, "A"), (3200.0, "B"), (0.0, "C")),
}
POPULATION = 512  # ga / islands (their strategy groups' population)


def _seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def _run_dir(out: Path, label: str, case: str, seed: int) -> Path:
    return out / "runs" / f"{label}_{case}_s{seed}"


def run_one(
    out: Path,
    strategy: str,
    case: str,
    seed: int,
    budget: int,
    label: str | None = None,
    overrides: tuple[str, ...] = (),
) -> dict:
    """One optimisation through the CLI (skipped when its result exists); returns its record."""
    label = label or strategy
    d = _run_dir(out, label, case, seed)
    result = d / "result.json"
    if result.is_file():
        rec = json.loads(result.read_text())
        if rec.get("budget") == budget:
            return rec
    d.mkdir(parents=True, exist_ok=True)
    cfg_case, extra = CASES[case]
    args = [
        f"+case={cfg_case}",
        f"evolution/strategy={strategy}",
        f"seed={seed}",
        f"evolution.budget_evals={budget}",
        "evolution.report=false",
        "evolution.progress=false",
        "checkpoint_every=200",
        f"hydra.run.dir={d}",
        *extra,
        *overrides,
    ]
    if strategy in ("ga", "islands"):
        args.append(f"evolution.generations={budget // (POPULATION // 2)}")
    env = dict(os.environ, SOMBRERO_CPU_DEVICES="1")
    t = time.perf_counter()
    with open(d / "run.log", "w") as log:
        rc = subprocess.call(
            [sys.executable, "-m", "sombrero_jax.run", *args],
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
        )
    wall = time.perf_counter() - t
    if rc != 0:
        raise RuntimeError(f"{d.name} failed (exit {rc}); see {d / 'run.log'}")
    best = json.loads((d / "best_genome.json").read_text())
    trace = _trace(d)
    rec = dict(
        strategy=label,
        base_strategy=strategy,
        case=case,
        seed=seed,
        budget=budget,
        evaluations=int(best["evaluations"]),
        wall_s=wall,
        genome=best["genome"],
        payload_screen_kg=best.get("payload_screen_kg"),
        trace=trace,
        args=args,
    )
    result.write_text(json.dumps(rec))
    return rec


def _trace(run_dir: Path) -> list[tuple[float, float]]:
    """(evaluations, best screening payload kg) per generation of a run's history.csv; NaN while
    a continuation band is open (release > 0): those payloads are of a relaxed problem (C3 / angle
    released), not of the case's."""
    with open(run_dir / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    return [
        (
            float(r["evaluations"]),
            float(r["best_payload_kg"]) if float(r["release"]) == 0 else math.nan,
        )
        for r in rows
    ]


def _final_payloads(records: list[dict]) -> None:
    """Adds payload_kg, t_200AU_yr, C3, mu_pp at rtol = atol = 1e-9 to every record."""
    import numpy as np

    from sombrero_jax import evaluate_population, load_config

    for case, (cfg_case, _) in CASES.items():
        recs = [r for r in records if r["case"] == case]
        if not recs:
            continue
        # the genomes carry the launch genes they were evaluated with (genes 0-2 as used)
        cfg = load_config(cfg_case, [])
        g = np.asarray([r["genome"] for r in recs], dtype=np.float64)
        m = evaluate_population(cfg, g, rtol=1e-9, atol=1e-9)
        for i, r in enumerate(recs):
            feasible = bool(m.fitness[i] >= 4.0)
            r["payload_kg"] = float(m.payload_kg[i]) if feasible else None
            r["t_200AU_yr"] = float(m.t_200AU_yr[i])
            # the trajectory's shape tells the basins apart (docs/optimiser.md): the first
            # aphelion and the perihelion time
            r["r_aphelion_AU"] = float(m.r_aphelion_AU[i])
            r["t_perihelion_yr"] = float(m.t_perihelion_yr[i])
            r["C3_km2_s2"], r["launch_angle_rad"], r["mu_pp"] = (float(x) for x in g[i, :3])
            pay = r["payload_kg"] or 0.0
            r["basin"] = next(lbl for lo, lbl in BASINS_KG[case] if pay >= lo)


def _evals_to(trace: list, target: float) -> float | None:
    for e, p in trace:
        if p == p and p >= target:
            return e
    return None


def summarise(records: list[dict]) -> list[dict]:
    """One row per (strategy, case): the statistics the module docstring lists."""
    rows = []
    for strategy in sorted({r["strategy"] for r in records}):
        for case in CASES:
            recs = sorted(
                (r for r in records if r["strategy"] == strategy and r["case"] == case),
                key=lambda r: r["seed"],
            )
            if not recs:
                continue
            pays = [r["payload_kg"] or 0.0 for r in recs]
            row = dict(
                strategy=strategy,
                case=case,
                runs=len(recs),
                seeds=[r["seed"] for r in recs],
                budget=recs[0]["budget"],
                median_kg=statistics.median(pays),
                best_kg=max(pays),
                worst_kg=min(pays),
                basins="".join(r["basin"] for r in recs),
                mu_pp=[round(r["mu_pp"], 3) for r in recs],
                C3=[round(r["C3_km2_s2"], 2) for r in recs],
                r_aphelion_AU=[round(r["r_aphelion_AU"], 2) for r in recs],
                wall_median_s=statistics.median(r["wall_s"] for r in recs),
                wall_total_s=sum(r["wall_s"] for r in recs),
                targets={},
            )
            for target in TARGETS_KG[case]:
                hit = [_evals_to(r["trace"], target) for r in recs]
                final_ok = [p >= target for p in pays]
                n_ok = sum(final_ok)
                spent = sum(h if h is not None else r["evaluations"] for h, r in zip(hit, recs))
                n_hit = sum(h is not None for h in hit)
                row["targets"][f"{target:.0f}"] = dict(
                    success=n_ok / len(recs), ert_evals=spent / n_hit if n_hit else math.inf
                )
            rows.append(row)
    return rows


def print_table(rows: list[dict]) -> None:
    for case in CASES:
        sub = [r for r in rows if r["case"] == case]
        if not sub:
            continue
        targets = list(sub[0]["targets"])
        print(f"\n{case}  (budget {sub[0]['budget']} evaluations; payload at rtol 1e-9)")
        head = (
            f"{'strategy':14s} {'runs':>4s} {'median':>8s} {'best':>8s} {'worst':>8s}  "
            f"{'basins':12s}" + "".join(f" {'>=' + t:>12s}" for t in targets) + f" {'wall/run':>9s}"
        )
        print(head)
        for r in sub:
            cells = "".join(
                f" {r['targets'][t]['success']:4.0%} {_ert(r['targets'][t]['ert_evals']):>7s}"
                for t in targets
            )
            print(
                f"{r['strategy']:14s} {r['runs']:4d} {r['median_kg']:8.1f} {r['best_kg']:8.1f} "
                f"{r['worst_kg']:8.1f}  {r['basins']:12s}{cells} {r['wall_median_s']:8.0f}s"
            )
        for r in sub:
            print(
                f"  {r['strategy']}: mu_pp {r['mu_pp']}, C3 {r['C3']}, "
                f"aphelion (AU) {r['r_aphelion_AU']}"
            )
    total = sum(r["wall_total_s"] for r in rows)
    print(
        f"\nsuccess rate and ERT (evaluations) per target; total cost {total / 3600:.2f} "
        "CPU-core hours"
    )


def _ert(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x / 1e3:.0f}k"


# the target each case's panel of the figure shows (the case's payload goal)
PLOT_TARGET_KG = {"direct": 2150.0, "direct_free": 2150.0, "jga": 3500.0}


def plot(records: list[dict], path: Path) -> None:
    """Share of runs whose screening payload reached the case's goal (PLOT_TARGET_KG) vs
    evaluations: one panel per case, one line per strategy label (its run count in the legend)."""
    from matplotlib.figure import Figure

    cases = [c for c in CASES if any(r["case"] == c for r in records)]
    fig = Figure(figsize=(5.5 * len(cases), 4.2), layout="constrained")
    axes = fig.subplots(1, len(cases), squeeze=False)[0]
    for ax, case in zip(axes, cases):
        target = PLOT_TARGET_KG[case]
        for strategy in sorted({r["strategy"] for r in records}):
            recs = [r for r in records if r["strategy"] == strategy and r["case"] == case]
            if not recs:
                continue
            budget = recs[0]["budget"]
            grid = [budget * k / 200 for k in range(201)]
            hits = [_evals_to(r["trace"], target) for r in recs]
            rate = [sum(h is not None and h <= e for h in hits) / len(recs) for e in grid]
            ax.plot(grid, rate, label=f"{strategy} ({len(recs)} runs)")
        ax.set_title(f"{case}: payload >= {target:.0f} kg")
        ax.set_xlabel("evaluations")
        ax.set_ylabel("share of runs at the target")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--strategies", nargs="+", default=list(STRATEGIES), choices=STRATEGIES)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--seeds", default="1-10", help="e.g. 1-10 or 1,3,5-7")
    ap.add_argument("--budget", type=int, default=640_000, help="evaluations per run")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (one CPU device each)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--report-only", action="store_true", help="only tabulate finished runs")
    ap.add_argument("--label", help="the variant's name in the tables (one strategy per call)")
    ap.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", help="config overrides")
    a = ap.parse_args()
    if (a.label or a.set) and len(a.strategies) != 1:
        ap.error("--label / --set apply to one strategy: give --strategies NAME")
    a.out.mkdir(parents=True, exist_ok=True)
    if not a.report_only:
        todo = [(s, c, k) for s in a.strategies for c in a.cases for k in _seeds(a.seeds)]
        with ThreadPoolExecutor(a.jobs) as pool:
            run = lambda t: run_one(a.out, *t, a.budget, a.label, tuple(a.set))  # noqa: E731
            for rec in pool.map(run, todo):
                print(
                    f"{rec['strategy']} {rec['case']} seed {rec['seed']}: screening payload "
                    f"{rec['payload_screen_kg']} kg, {rec['evaluations']} evaluations, "
                    f"{rec['wall_s']:.0f} s",
                    flush=True,
                )
    records = []
    for p in sorted(a.out.glob("runs/*/result.json")):
        rec = json.loads(p.read_text())
        if (p.parent / "history.csv").is_file():  # results written before _trace masked the band
            rec["trace"] = _trace(p.parent)
        records.append(rec)
    if not records:
        sys.exit(f"no finished runs under {a.out}")
    _final_payloads(records)
    rows = summarise(records)
    print_table(rows)
    runs = [{k: v for k, v in r.items() if k not in ("genome", "trace")} for r in records]
    (a.out / "optimisers.json").write_text(json.dumps(dict(rows=rows, runs=runs), indent=1))
    plot(records, a.out / "optimisers.png")
    print(f"wrote {a.out / 'optimisers.json'} and {a.out / 'optimisers.png'}")


if __name__ == "__main__":
    main()
