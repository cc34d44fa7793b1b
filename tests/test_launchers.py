"""Hydra launchers: a multirun's jobs in other processes (hydra-submitit-launcher's
submitit_local, hydra-joblib-launcher's joblib, the project's presets in
sombrero_jax/conf/hydra/launcher/) give the collected sweep of the basic launcher, byte for byte.

The sweep is a real optimisation at the smallest budget that runs every stage of mode=optimize:
the GA on 8 genomes for 2 generations from the published direct genome flown at 180 W/kg (where
it arrives late, J < 4), seeds 1 and 2, then the re-simulation at rtol 1e-9 and the report files.
Every process gets one XLA CPU device (SOMBRERO_CPU_DEVICES=1): another device count can move
a result by ~1e-6 relative (docs/cluster.md), and two jobs at once on a 2-core machine fit one
core each.
The processes share a JAX compilation cache, so only the basic sweep compiles.
"""

from __future__ import annotations

import csv
import importlib.util
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from sombrero_jax.app.collect import main as collect_main
from sombrero_jax.app.paths import CONF_DIR
from sombrero_jax.app.schema import register_configs

SWEEP = [
    "-m",
    "+case=direct",
    "mode=optimize",
    "evolution/strategy=ga",
    "evolution.population_size=8",
    "evolution.generations=2",
    "init.genome=genome_direct.json",
    "spacecraft.alpha_EPS=180",
    "seed=1,2",
    "solver.dense_points=200",
]
SUBMITIT = importlib.util.find_spec("hydra_plugins.hydra_submitit_launcher") is not None
JOBLIB = importlib.util.find_spec("hydra_plugins.hydra_joblib_launcher") is not None
needs_submitit = pytest.mark.skipif(
    not SUBMITIT, reason="hydra-submitit-launcher is not installed (pip install -e '.[test]')"
)
needs_joblib = pytest.mark.skipif(
    not JOBLIB, reason="hydra-joblib-launcher is not installed (pip install -e '.[test]')"
)


def run_sweep(tmp: Path, name: str, launcher: list[str], env: dict | None = None) -> Path:
    """The sweep through ``launcher`` (hydra overrides) into tmp/name; returns the multirun
    dir."""
    sweep_dir = tmp / name
    env = {
        **os.environ,
        "SOMBRERO_CPU_DEVICES": "1",
        # the jobs' processes load the basic sweep's compiled programs instead of compiling
        # (the same programs: the same numbers)
        "JAX_COMPILATION_CACHE_DIR": str(tmp / "jax_cache"),
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
        **(env or {}),
    }
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "sombrero_jax.run",
            *SWEEP,
            *launcher,
            f"hydra.sweep.dir={sweep_dir}",
        ],
        cwd=tmp,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, (p.stdout[-2000:], p.stderr[-3000:])
    return sweep_dir


def collected(sweep_dir: Path) -> str:
    """sweep.csv as ``python -m sombrero_jax.collect SWEEP_DIR --no-plots`` writes it."""
    assert collect_main([str(sweep_dir), "--no-plots"]) == 0
    return (sweep_dir / "sweep.csv").read_text()


@pytest.fixture(scope="module")
def basic(tmp_path_factory):
    """The sweep through hydra's basic launcher (both jobs in this one process): its dir and
    its sweep.csv."""
    tmp = tmp_path_factory.mktemp("launchers")
    sweep_dir = run_sweep(tmp, "basic", [])
    return tmp, collected(sweep_dir)


def _rows(text: str) -> list[dict]:
    return list(csv.DictReader(text.splitlines()))


def test_basic_sweep_is_a_real_optimisation_per_seed(basic):
    """The comparison is not vacuous: the two seeds end on different genomes, both flown to
    200 AU past the sweet spot of the published genome (5.2 AU reached, late at 180 W/kg)."""
    _, text = basic
    rows = _rows(text)
    assert [r["seed"] for r in rows] == ["1", "2"]
    assert all(r["status"] == "ok" and r["reached_5p2AU"] == "True" for r in rows)
    assert all(3.0 < float(r["fitness"]) < 4.0 for r in rows)  # late: stage 4 not passed
    assert all(float(r["t_200AU_yr"]) > 25.0 for r in rows)
    assert rows[0]["payload_kg"] != rows[1]["payload_kg"]


@needs_submitit
def test_submitit_local_collects_the_basic_launchers_sweep(basic):
    tmp, want = basic
    sweep_dir = run_sweep(tmp, "submitit_local", ["hydra/launcher=submitit_local"])
    assert collected(sweep_dir) == want
    # each job ran in a submitit process of its own, with its log
    logs = sorted(p.name for p in (sweep_dir / ".submitit").rglob("*_log.out"))
    assert len(logs) == 2


@needs_joblib
def test_joblib_collects_the_basic_launchers_sweep(basic):
    tmp, want = basic
    sweep_dir = run_sweep(tmp, "joblib", ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"])
    assert collected(sweep_dir) == want


def _composed(overrides: list[str]):
    register_configs()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            return compose(
                "config", overrides=["+case=direct", *overrides], return_hydra_config=True
            )
    finally:
        GlobalHydra.instance().clear()


@pytest.mark.parametrize(
    ("preset", "target", "devices", "settings"),
    [
        ("slurm", "SlurmLauncher", "4", {"timeout_min": 240, "cpus_per_task": 4, "mem_gb": 8}),
        ("local", "LocalLauncher", "1", {"timeout_min": 1440}),
        ("per_core", "JoblibLauncher", "1", {"n_jobs": -1}),
    ],
)
def test_launcher_presets_set_the_launcher_and_the_devices_per_job(
    preset, target, devices, settings
):
    needed = JOBLIB if preset == "per_core" else SUBMITIT
    if not needed:
        pytest.skip(f"the launcher package of hydra/launcher={preset} is not installed")
    cfg = _composed([f"hydra/launcher={preset}"])
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith(target)
    for key, value in settings.items():
        assert launcher[key] == value
    # the jobs' XLA CPU devices (app/host.py reads SOMBRERO_CPU_DEVICES in the job's process)
    assert cfg.hydra.job.env_set["SOMBRERO_CPU_DEVICES"] == devices
    if preset == "slurm":  # the devices follow the cores asked for
        cfg = _composed(["hydra/launcher=slurm", "hydra.launcher.cpus_per_task=16"])
        assert cfg.hydra.job.env_set["SOMBRERO_CPU_DEVICES"] == "16"
        assert cfg.hydra.launcher.array_parallelism == 64


# ----------------------------------------------------------------------------- SLURM, faked

FAKE_SBATCH = r'''#!{python}
"""sbatch: record the script, answer with a job id, then run the array's tasks one after
another in a detached process, each once submitit has written its pickle."""
import os, re, subprocess, sys, time
script = open(sys.argv[-1]).read()
open(os.environ["FAKE_SLURM_LOG"], "a").write(script + "\n=====\n")
m = re.search(r"#SBATCH --array=(\d+)-(\d+)", script)
folder = re.search(r"submitit\.core\._submit (\S+)", script).group(1)
job = "4242"
if os.fork() == 0:
    os.setsid()
    null = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(null, fd)
    for i in range(int(m.group(1)), int(m.group(2)) + 1):
        task = f"{{job}}_{{i}}"
        pickle = os.path.join(folder.replace("%j", task), f"{{task}}_submitted.pkl")
        for _ in range(600):
            if os.path.exists(pickle):
                break
            time.sleep(0.1)
        env = dict(os.environ, SLURM_JOB_ID=f"{{job}}{{i}}", SLURM_ARRAY_JOB_ID=job,
                   SLURM_ARRAY_TASK_ID=str(i), SLURM_NTASKS="1", SLURM_JOB_NUM_NODES="1",
                   SLURM_NODEID="0", SLURM_JOB_NODELIST="localhost", SLURM_PROCID="0",
                   SLURM_LOCALID="0")
        subprocess.run(["bash", sys.argv[-1]], env=env)
    os._exit(0)
print(f"Submitted batch job {{job}}")
'''
FAKE_SRUN = r'''#!{python}
"""srun: run the command with --output / --error expanded (%A %a %j %t)."""
import os, subprocess, sys
args, out, err = sys.argv[1:], None, None
while args and args[0].startswith("--"):
    flag = args.pop(0)
    if flag in ("--output", "--error"):
        path = args.pop(0)
        for k, v in (("%A", os.environ.get("SLURM_ARRAY_JOB_ID", "")),
                     ("%a", os.environ.get("SLURM_ARRAY_TASK_ID", "")),
                     ("%j", os.environ["SLURM_JOB_ID"]), ("%t", "0")):
            path = path.replace(k, v)
        if flag == "--output":
            out = path
        else:
            err = path
with open(out, "a") as fo, open(err or out, "a") as fe:
    sys.exit(subprocess.run(args, stdout=fo, stderr=fe).returncode)
'''
FAKE_SACCT = """#!{python}
print("JobID|State|NodeList")  # no state yet: submitit waits for the result files
"""


@pytest.mark.slow
@needs_submitit
def test_slurm_preset_runs_a_job_array_and_collects_the_basic_launchers_sweep(basic):
    """hydra/launcher=slurm through fake sbatch / srun / sacct on PATH that run the array's
    tasks here: the sbatch script asks for the preset's resources, and the collected sweep is
    the basic launcher's."""
    tmp, want = basic
    bin_dir = tmp / "fake_slurm"
    bin_dir.mkdir(exist_ok=True)
    for name, text in (("sbatch", FAKE_SBATCH), ("srun", FAKE_SRUN), ("sacct", FAKE_SACCT)):
        f = bin_dir / name
        f.write_text(text.format(python=sys.executable))
        f.chmod(f.stat().st_mode | stat.S_IXUSR)
    log = tmp / "sbatch_scripts.txt"
    env = {"PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "FAKE_SLURM_LOG": str(log)}
    sweep_dir = run_sweep(
        tmp, "slurm", ["hydra/launcher=slurm", "hydra.launcher.cpus_per_task=1"], env=env
    )
    script = log.read_text()
    for flag in ("--array=0-1%2", "--cpus-per-task=1", "--time=240", "--mem=8GB"):
        assert f"#SBATCH {flag}" in script
    assert collected(sweep_dir) == want
