"""The evaluator on the device JAX finds (a GPU node, or this CPU), written to one JSON file.

    bash benchmarks/device_check.sh                     # $OUT/device_check.json, GPU sizes
    python benchmarks/device_check.py --out check.json  # the same
    python benchmarks/device_check.py --out check.json --sizes 64,256 --budget 2560   # a CPU

What the file holds (rewritten after every stage, so that a run cut short keeps what it measured):

- ``devices``, ``platform``, ``device_kind``, ``jax_version``, ``jaxlib_version``: jax.devices()
  and the versions; ``solver``: what solver.lanes and solver.bucket (``auto`` unless --lanes /
  --bucket say otherwise) resolve to on them (solve/devices.py), and over how many devices a
  population is split;
- ``throughput``: one row per --sizes N from benchmarks/throughput.py's worker, in a fresh
  process per size as there: its seeded population (half random genomes, a quarter mutants of
  each published genome, direct case), compile (tracing included), one warm-up call, then
  --repeats timed calls at the optimiser's screening tolerance (evolution.screen_rtol); the
  median trajectories/s (``trajectories_per_s``, with min and max) and ``compile_s`` apart;
- ``main_command``: ``python -m sombrero_jax.run +case=direct`` with
  evolution.budget_evals = --budget: its wall time, the evaluations it made, and the payload,
  fitness and feasibility of its summary.json.

The stages run one after another in child processes, each with the device to itself (JAX
takes most of a GPU's memory per process). A persistent compilation cache
(JAX_COMPILATION_CACHE_DIR, a fresh temporary folder unless set) lets the later sizes and the
main command load the evaluator that the first size compiled: ``compile_s`` of the first size
is a cold compile, the others are mostly tracing and a cache load.

Time: every stage must end by --deadline-s after the start. A size is skipped when the time it
would take (from the size before: wall time in proportion to N) would leave less than
--main-reserve-s for the main command; the main command is interrupted like a Ctrl-C
(it writes its best genome and its report) --report-reserve-s before the deadline, and killed at
it. Why --budget defaults to a tenth of the main command's 640,000 evaluations: the optimiser
evaluates 256 genomes per generation, and a generation costs about as many loop iterations as
its slowest trajectory has steps (~1,000-1,500), each tens of microseconds or more of kernel
launches on a GPU (solve/devices.py), so 2,500 generations may not fit in the minutes of a check.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GPU_SIZES = (4096, 16384, 65536, 262144)
DEFAULT_BUDGET = 64_000  # evolution.budget_evals of the main command here (its own: 640,000)
FORMAT = "sombrero_jax device check 1"
# "best J 3.8053 after 10 generations and 2560 evaluations, 0m28s (28.3 s)" (app/modes/optimize.py)
_FINISH = re.compile(r"best J \S+ after (\d+) generations and (\d+) evaluations, .*\(([\d.]+) s\)")


def _load_throughput():
    """benchmarks/throughput.py as a module (the benchmarks are scripts, not a package)."""
    sys.path.insert(0, str(HERE))
    import throughput

    return throughput


def _setting(value: str) -> str:
    """--lanes / --bucket: "auto" or an integer >= 1 (as solver.lanes / solver.bucket)."""
    if value == "auto":
        return value
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{value!r}: allowed an integer >= 1 or 'auto'")
    return str(n)


def _overrides(args) -> list[str]:
    return [f"solver.lanes={args.lanes}", f"solver.bucket={args.bucket}"]


def device_info(overrides: list[str]) -> dict:
    """The devices, the versions and the resolved solver settings (run in a child process)."""
    import jax
    import jaxlib

    from sombrero_jax import configure_cpu_devices, load_config
    from sombrero_jax.app.adapters import static_of
    from sombrero_jax.app.schema import SolverConfig
    from sombrero_jax.solve.batch import host_devices, pool_width

    configure_cpu_devices()  # as every entry point (no effect on a GPU's devices)
    devs = jax.devices()
    static = static_of(load_config("direct", overrides))
    split = host_devices(static, static.bucket)
    return dict(
        platform=devs[0].platform,
        device_kind=devs[0].device_kind,
        device_count=len(devs),
        devices=[dict(id=d.id, platform=d.platform, device_kind=d.device_kind) for d in devs],
        default_backend=jax.default_backend(),
        jax_version=jax.__version__,
        jaxlib_version=jaxlib.__version__,
        solver=dict(
            overrides=overrides,
            config_default_lanes=SolverConfig.lanes,
            config_default_bucket=SolverConfig.bucket,
            lanes=static.lanes,
            bucket=static.bucket,
            split_devices=len(split),
            pool_width=pool_width(static, -(-static.bucket // len(split)), devs[0].platform),
        ),
    )


def _child_json(argv: list[str], timeout_s: float) -> dict:
    res = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), *argv],
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed:\n{res.stderr[-4000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def throughput_rows(args, t_start: float, write) -> list[dict]:
    """benchmarks/throughput.py's worker at every size (a fresh process each)."""
    tp = _load_throughput()
    # throughput.py's options for its worker: 0 = the config's default, which is auto
    # (device_info checks that it is, before this runs)
    worker_args = argparse.Namespace(
        repeats=args.repeats,
        seed=args.seed,
        case="direct",
        published_settings=False,
        rtol=None,
        lanes=0 if args.lanes == "auto" else int(args.lanes),
        bucket=0 if args.bucket == "auto" else int(args.bucket),
        fast_rhs=False,
        devices=0,
    )
    rows: list[dict] = []
    last = None  # the last size measured: (N, seconds of its calls, seconds of the rest)
    for n in args.sizes:
        left = args.deadline_s - (time.monotonic() - t_start) - args.main_reserve_s
        # the calls scale with N; start-up and compile as last time (an over-estimate once the
        # compile is cached)
        predicted = 0.0 if last is None else last[1] * n / last[0] + last[2]
        if predicted > left:
            rows.append(dict(population_size=n, skipped=f"deadline ({left:.0f} s left)"))
            write()
            continue
        t0 = time.monotonic()
        try:
            row = tp._run_worker(worker_args, n)  # its worker inherits os.environ (the cache)
        except RuntimeError as exc:
            row = dict(population_size=n, error=str(exc)[-2000:])
        row["process_wall_s"] = time.monotonic() - t0
        rows.append(row)
        write()
        if "error" in row:
            continue
        calls = (args.repeats + 1) * row["wall_s"]  # the warm-up and the timed calls
        last = (n, calls, max(0.0, row["process_wall_s"] - calls))
        print(
            f"N={n}: {row['trajectories_per_s']:.0f} trajectories/s "
            f"(compile {row['compile_s']:.1f} s, process {row['process_wall_s']:.1f} s)",
            flush=True,
        )
    return rows


def main_command(args, t_start: float, out_dir: Path) -> dict:
    """``python -m sombrero_jax.run +case=direct`` with --budget evaluations; its numbers."""
    run_dir = out_dir / "device_check_main_run"
    argv = [
        sys.executable,
        "-m",
        "sombrero_jax.run",
        "+case=direct",
        f"evolution.budget_evals={args.budget}",
        *_overrides(args),
        f"hydra.run.dir={run_dir}",
    ]
    rec: dict = dict(argv=argv[1:], budget_evals=args.budget, run_dir=str(run_dir))
    left = args.deadline_s - (time.monotonic() - t_start)
    t0 = time.monotonic()
    proc = subprocess.Popen(
        argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    interrupted = False
    try:
        stdout, _ = proc.communicate(timeout=max(1.0, left - args.report_reserve_s))
    except subprocess.TimeoutExpired:
        interrupted = True  # as Ctrl-C: the optimiser writes its best genome and the report
        proc.send_signal(signal.SIGINT)
        try:
            stdout, _ = proc.communicate(timeout=max(1.0, args.report_reserve_s - 5.0))
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, _ = proc.communicate()
    rec.update(
        wall_s=time.monotonic() - t0,
        returncode=proc.returncode,
        interrupted_at_deadline=interrupted,
        output_tail=stdout[-3000:],
    )
    m = _FINISH.search(stdout)
    if m:
        rec.update(generations=int(m[1]), evaluations=int(m[2]), optimiser_wall_s=float(m[3]))
    summary = run_dir / "summary.json"
    if summary.is_file():
        s = json.loads(summary.read_text())
        for key in ("payload_kg", "fitness", "feasible", "t_200AU_yr", "infeasible_reason"):
            rec[key] = s.get(key)
    else:
        rec["payload_kg"] = None
    return rec


def run(args, argv_of_run: list[str] | None = None) -> dict:
    """All stages; returns the report (also written to args.out after each stage)."""
    t_start = time.monotonic()
    out = Path(args.out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    # every child (this driver uses no device itself) inherits: the compilation cache, and
    # sombrero_jax from this checkout ahead of any installed copy
    env = os.environ
    fresh_cache = "JAX_COMPILATION_CACHE_DIR" not in env
    if fresh_cache:
        env["JAX_COMPILATION_CACHE_DIR"] = tempfile.mkdtemp(prefix="sombrero_jax_cache_")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    report: dict = dict(
        format=FORMAT,
        date_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        commit=_commit(),
        argv=list(sys.argv[1:]) if argv_of_run is None else argv_of_run,
        compile_cache=dict(dir=env["JAX_COMPILATION_CACHE_DIR"], fresh=fresh_cache),
    )

    def write() -> None:
        report["elapsed_s"] = time.monotonic() - t_start
        tmp = out.with_name(out.name + ".tmp")
        tmp.write_text(json.dumps(report, indent=2, default=_jsonable))
        tmp.replace(out)

    try:
        _stages(args, report, t_start, write, out)
    finally:
        if fresh_cache:  # this run's own cache (one set by the caller is kept)
            shutil.rmtree(env["JAX_COMPILATION_CACHE_DIR"], ignore_errors=True)
    return report


def _stages(args, report: dict, t_start: float, write, out: Path) -> None:
    """The devices, the throughput sizes, the main command; report filled in, written after
    each."""
    try:
        report.update(_child_json(["--info", *_overrides(args)], args.deadline_s))
    except (RuntimeError, subprocess.TimeoutExpired) as exc:  # e.g. no usable device
        report["error"] = str(exc)[-4000:]
        write()
        raise SystemExit(f"device_check: reading the devices failed (see {out}):\n{exc}") from None
    solver = report["solver"]
    for name in ("lanes", "bucket"):
        if getattr(args, name) == "auto" and solver[f"config_default_{name}"] != "auto":
            raise SystemExit(  # throughput.py's worker reaches auto only as the config default
                f"--{name}=auto needs solver.{name}'s default to be auto "
                f"(it is {solver[f'config_default_{name}']!r})"
            )
    print(
        f"{report['device_count']} x {report['device_kind']} ({report['platform']}), "
        f"jax {report['jax_version']}: lanes {solver['lanes']}, bucket {solver['bucket']}, "
        f"{solver['split_devices']} devices",
        flush=True,
    )
    write()
    report["throughput"] = dict(rows=[])
    report["throughput"]["rows"] = throughput_rows(args, t_start, write)
    rows = [r for r in report["throughput"]["rows"] if "trajectories_per_s" in r]
    report["throughput"].update(
        sizes=list(args.sizes),
        rtol=rows[0]["rtol"] if rows else None,
        trajectories_per_s={str(r["population_size"]): r["trajectories_per_s"] for r in rows},
        compile_s=rows[0]["compile_s"] if rows else None,
    )
    write()
    if args.budget > 0:
        report["main_command"] = main_command(args, t_start, out.parent)
        mc = report["main_command"]
        print(
            f"main command: {mc['wall_s']:.1f} s, payload {mc.get('payload_kg')} kg "
            f"(feasible {mc.get('feasible')}, {mc.get('evaluations')} evaluations)",
            flush=True,
        )
    write()


def _commit() -> str | None:
    try:
        res = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    if res.returncode != 0:
        return None
    return res.stdout.strip() or None


def _jsonable(v):
    """numpy scalars and the like (non-finite floats are written as JSON's NaN / Infinity)."""
    try:
        return float(v)
    except (TypeError, ValueError):
        return str(v)


def _sizes(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(s) for s in text.split(",") if s.strip())
    except ValueError:
        sizes = ()
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed comma-separated integers >= 1")
    return sizes


def main(argv=None) -> dict | None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--out",
        default=None,
        help="the JSON file (default: $OUT/device_check.json, else ./device_check.json)",
    )
    p.add_argument(
        "--sizes",
        type=_sizes,
        default=GPU_SIZES,
        help=f"population sizes (default {','.join(map(str, GPU_SIZES))})",
    )
    p.add_argument("--repeats", type=int, default=3, help="timed calls per size, after a warm-up")
    p.add_argument(
        "--budget",
        type=int,
        default=DEFAULT_BUDGET,
        help=f"the main command's evolution.budget_evals (default {DEFAULT_BUDGET}; 0 = skip it)",
    )
    p.add_argument("--lanes", type=_setting, default="auto", help="solver.lanes (default auto)")
    p.add_argument("--bucket", type=_setting, default="auto", help="solver.bucket (default auto)")
    p.add_argument("--seed", type=int, default=0, help="the benchmark population's seed")
    p.add_argument("--deadline-s", type=float, default=450.0, help="every stage ends by then")
    p.add_argument(
        "--main-reserve-s",
        type=float,
        default=150.0,
        help="seconds kept for the main command when deciding whether a size still fits",
    )
    p.add_argument(
        "--report-reserve-s",
        type=float,
        default=60.0,
        help="the main command is interrupted this long before the deadline (its report)",
    )
    p.add_argument("--info", action="store_true", help=argparse.SUPPRESS)
    args, rest = p.parse_known_args(argv)
    if args.info:  # the child that reads the devices; rest: the solver overrides
        print(json.dumps(device_info(rest), default=_jsonable))
        return None
    if rest:
        p.error(f"unrecognised arguments: {' '.join(rest)}")
    if args.repeats < 1:
        p.error(f"--repeats={args.repeats}: allowed an integer >= 1")
    if args.budget < 0:
        p.error(f"--budget={args.budget}: allowed an integer >= 0")
    if args.out is None:
        args.out = str(Path(os.environ.get("OUT", ".")) / "device_check.json")
    report = run(args, list(sys.argv[1:] if argv is None else argv))
    print(f"wrote {args.out}", flush=True)
    return report


if __name__ == "__main__":
    main()
