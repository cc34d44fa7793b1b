"""The package installs like any other: a wheel built from this repo, installed (non-editable)
into a fresh virtual environment, runs the CLI and its console scripts (``sombrero``,
``sombrero-collect``) from an empty directory (configs and published genomes shipped as package
data), runs the main command's default optimiser, and explains itself with ``--help``; every
module the modes import comes from the wheel's core dependencies, so a plain ``pip install`` with
no extra runs them.

Offline: the wheel is built with the test environment's setuptools (``--no-build-isolation``,
``--no-index``; ``pip install -e ".[test]"`` provides setuptools >= 77) from a copy of the
sources, so nothing is written into the repo. The fresh venv has no pip and gets the wheel via
``pip --python``; its dependencies (jax, hydra, ...) come from the test environment through a
``.pth`` line, which adds that site-packages directory to ``sys.path`` without running its
``.pth`` files, so the editable install of this repo is not picked up.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGE_DATA = ("*.yaml", "*.json", "*.md")  # what pyproject.toml ships from sombrero_jax/conf/


def _run(cmd, *, cwd, env=None, timeout=300):
    return subprocess.run(
        [str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def _check(proc, what):
    assert proc.returncode == 0, (
        f"{what} failed (rc {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    )
    return proc


def _conf_files() -> set[str]:
    conf = REPO / "sombrero_jax" / "conf"
    return {
        p.relative_to(REPO).as_posix()
        for pattern in PACKAGE_DATA
        for p in conf.rglob(pattern)
        if "__pycache__" not in p.parts
    }


def build_wheel(src_root: Path, out: Path) -> Path:
    """A wheel of the sources under src_root, built offline into out."""
    import setuptools

    major = int(setuptools.__version__.split(".")[0])
    assert major >= 77, (
        f"setuptools {setuptools.__version__} < 77 (pyproject's build-system): "
        "pip install -e '.[test]'"
    )
    _check(
        _run(
            [
                sys.executable,
                "-m",
                "pip",
                "wheel",
                src_root,
                "--no-deps",
                "--no-build-isolation",
                "--no-index",
                "--disable-pip-version-check",
                "-q",
                "-w",
                out,
            ],
            cwd=out,
        ),
        "pip wheel",
    )
    (wheel,) = out.glob("sombrero_jax-*.whl")
    return wheel


def copy_sources(dst: Path) -> Path:
    """What the build needs (pyproject.toml, README.md, sombrero_jax/), without caches."""
    dst.mkdir(parents=True)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, dst / name)
    shutil.copytree(
        REPO / "sombrero_jax",
        dst / "sombrero_jax",
        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"),
    )
    return dst


def fresh_env(root: Path, wheel: Path) -> tuple[Path, dict]:
    """A new venv holding the wheel (non-editable) + the test environment's dependencies."""
    venv.EnvBuilder(with_pip=False, clear=True).create(root)
    py = root / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    _check(
        _run(
            [
                sys.executable,
                "-m",
                "pip",
                "--python",
                py,
                "install",
                "--no-deps",
                "--no-index",
                "--disable-pip-version-check",
                "-q",
                wheel,
            ],
            cwd=root,
        ),
        "pip install of the wheel",
    )
    site = _run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=root)
    # dependencies only: a plain path line, so the outer site-packages' .pth files (the editable
    # finder of this repo among them) are not run
    Path(_check(site, "venv sysconfig").stdout.strip(), "_test_env_deps.pth").write_text(
        sysconfig.get_paths()["purelib"] + "\n"
    )
    env = {
        k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")
    }
    env["PYTHONNOUSERSITE"] = "1"
    return py, env


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel")
    (tmp / "dist").mkdir()
    return build_wheel(copy_sources(tmp / "src"), tmp / "dist")


@pytest.fixture(scope="module")
def installed(tmp_path_factory, wheel):
    """(python of the fresh venv, its env, an empty working directory, the venv root)."""
    tmp = tmp_path_factory.mktemp("install")
    py, env = fresh_env(tmp / "venv", wheel)
    empty = tmp / "empty"
    empty.mkdir()
    return py, env, empty, tmp / "venv"


def test_wheel_declares_the_console_scripts(wheel):
    zf = zipfile.ZipFile(wheel)
    (ep,) = [n for n in zf.namelist() if n.endswith(".dist-info/entry_points.txt")]
    text = zf.read(ep).decode()
    assert "sombrero = sombrero_jax.app.cli:main" in text, text
    assert "sombrero-collect = sombrero_jax.app.collect:main" in text, text


def test_wheel_ships_the_configs(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = _conf_files()
    assert "sombrero_jax/conf/config.yaml" in expected
    assert "sombrero_jax/conf/genomes/genome_direct.json" in expected
    assert "sombrero_jax/conf/hydra/help/sombrero.yaml" in expected
    assert not expected - names, f"missing from the wheel: {sorted(expected - names)}"


def test_installed_package_simulates_from_an_empty_dir(installed):
    py, env, empty, root = installed
    where = _check(
        _run([py, "-c", "import sombrero_jax; print(sombrero_jax.__file__)"], cwd=empty, env=env),
        "import sombrero_jax",
    )
    pkg = Path(where.stdout.strip()).resolve()
    assert pkg.is_relative_to(root.resolve()), (
        f"sombrero_jax imported from {pkg}, not the fresh venv"
    )
    assert not pkg.is_relative_to(REPO), f"sombrero_jax imported from the repo ({pkg})"

    run_dir = empty.parent / "run"
    proc = _check(
        _run(
            [
                py,
                "-m",
                "sombrero_jax.run",
                "+case=direct",
                "mode=simulate",
                f"hydra.run.dir={run_dir}",
            ],
            cwd=empty,
            env=env,
        ),
        "python -m sombrero_jax.run +case=direct mode=simulate",
    )
    out = proc.stdout
    # the published genome comes from the installed package data
    sim = next(line for line in out.splitlines() if line.startswith("simulating "))
    genome = Path(sim.split()[1]).resolve()
    assert genome.is_relative_to(root.resolve()) and genome.name == "genome_direct.json", sim
    # the published results table
    payload = next(line for line in out.splitlines() if line.startswith("payload"))
    assert "1551" in payload, out
    assert "fitness J" in out and "feasible (J >= 4): True" in out, out
    assert (run_dir / "summary.json").is_file()
    assert list(empty.iterdir()) == [], "the run wrote into the working directory"


def test_help_explains_the_cli(installed):
    from sombrero_jax.app.schema import CASES, MODES

    py, env, empty, _ = installed
    proc = _check(
        _run([py, "-m", "sombrero_jax.run", "--help"], cwd=empty, env=env, timeout=120),
        "python -m sombrero_jax.run --help",
    )
    text = proc.stdout
    assert text.startswith("sombrero_jax: a JAX-vectorised batch optimiser"), text[:300]
    lines = text.splitlines()
    # one line per mode and per case, in their sections
    modes = lines[
        lines.index("== Modes (mode=...) ==") : lines.index("== Cases (+case=..., required) ==")
    ]
    cases = lines[
        lines.index("== Cases (+case=..., required) ==") : lines.index("== Main commands ==")
    ]
    for mode in MODES:
        assert any(line.split()[:1] == [mode] for line in modes), (
            f"mode {mode!r} not listed:\n{text}"
        )
    for case in CASES:
        assert any(line.split()[:1] == [case] for line in cases), (
            f"case {case!r} not listed:\n{text}"
        )
    for cmd in (
        "python -m sombrero_jax.run +case=direct",
        "python -m sombrero_jax.run -m +case=direct",
        "python -m sombrero_jax.collect MULTIRUN_DIR",
        "+experiment=sweep_alpha_mu_s",
    ):
        assert cmd in text, f"{cmd!r} not in --help"
    # hydra's generated parts: the config groups and the composed config
    assert "case: direct, jga" in text and "spacecraft:" in text and "alpha_EPS: 200.0" in text


def _script(root: Path, name: str) -> Path:
    """A console script of the fresh venv."""
    return (
        root
        / ("Scripts" if os.name == "nt" else "bin")
        / (name + (".exe" if os.name == "nt" else ""))
    )


def test_console_script_runs_the_main_command_from_an_empty_dir(installed):
    """``sombrero +case=direct`` (= ``python -m sombrero_jax.run +case=direct``) runs the default
    optimiser of the case, the evosax CMA-ES portfolio, at a small budget; its report balances
    the launch mass."""
    _, env, empty, root = installed
    run_dir = empty.parent / "main"
    proc = _check(
        _run(
            [
                _script(root, "sombrero"),
                "+case=direct",
                "evolution.budget_evals=2048",
                f"hydra.run.dir={run_dir}",
            ],
            cwd=empty,
            env=env,
            timeout=600,
        ),
        "sombrero +case=direct",
    )
    assert "portfolio" in proc.stdout, proc.stdout[:2000]
    assert "best J" in proc.stdout and "after" in proc.stdout, proc.stdout[-2000:]
    s = json.loads((run_dir / "summary.json").read_text())
    parts = [s[k] for k in ("payload_kg", "propellant_kg", "structure_mass_kg", "eps_mass_kg")]
    assert s["fitness"] > 0 and all(math.isfinite(x) and x >= 0 for x in parts), s
    assert math.isclose(sum(parts), s["launch_mass_kg"], rel_tol=1e-9), s
    # the propellant spent gives the thrust's delta-v (rocket equation at the model's Isp)
    assert math.isclose(s["dv_ep_ms"], s["dv_tsiolkovsky_ms"], rel_tol=1e-3), s
    assert (run_dir / "best_genome.json").is_file()
    assert list(empty.iterdir()) == [], "the run wrote into the working directory"


def test_collect_console_script_reports_a_bad_dir_with_status_2(installed):
    _, env, empty, root = installed
    proc = _run([_script(root, "sombrero-collect"), str(empty / "nope")], cwd=empty, env=env)
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "sombrero_jax.collect: error" in proc.stderr, proc.stderr
    proc = _check(_run([_script(root, "sombrero-collect"), "--help"], cwd=empty, env=env), "--help")
    assert "multirun_dir" in proc.stdout


def _imported_top_level(wheel: Path) -> dict[str, str]:
    """Top-level module -> the first file importing it, over every ``import`` statement (at
    module level or inside a function: lazy imports count) of the wheel's Python files, less the
    standard library and the package itself."""
    import ast

    found: dict[str, str] = {}
    with zipfile.ZipFile(wheel) as zf:
        for name in zf.namelist():
            if not name.endswith(".py"):
                continue
            for node in ast.walk(ast.parse(zf.read(name), filename=name)):
                if isinstance(node, ast.Import):
                    mods = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                    mods = [node.module]
                else:
                    continue
                for m in mods:
                    top = m.split(".")[0]
                    if top not in sys.stdlib_module_names and top != "sombrero_jax":
                        found.setdefault(top, name)
    return found


def _core_requirements(wheel: Path) -> set[str]:
    """The wheel's Requires-Dist names without an extra marker (normalised)."""
    from packaging.requirements import Requirement

    with zipfile.ZipFile(wheel) as zf:
        (meta,) = [n for n in zf.namelist() if n.endswith(".dist-info/METADATA")]
        lines = zf.read(meta).decode().splitlines()
    reqs = [
        Requirement(x.split(":", 1)[1].strip()) for x in lines if x.startswith("Requires-Dist:")
    ]
    return {_norm(r.name) for r in reqs if r.marker is None or "extra" not in str(r.marker)}


def _norm(name: str) -> str:
    return name.lower().replace("_", "-").replace(".", "-")


def test_every_package_the_code_imports_is_a_core_dependency(wheel):
    """A plain install (no extra) suffices: each third-party module that any module of the wheel
    imports (the CLI, every mode, the collector, the exporter, every strategy, lazy imports
    included) belongs to a distribution the wheel requires without an extra."""
    from importlib.metadata import packages_distributions

    dists = packages_distributions()
    core = _core_requirements(wheel)
    imported = _imported_top_level(wheel)
    missing = {
        top: (where, sorted(dists.get(top, ["?"])))
        for top, where in imported.items()
        if not {_norm(d) for d in dists.get(top, [])} & core
    }
    assert missing == {}, (
        f"imported but not a core dependency (module: file, distributions): {missing}"
    )
    for dep in ("evosax", "oem", "spiceypy", "pymoo", "moocore", "jax", "diffrax", "hydra-core"):
        assert dep in core, dep
    assert {"evosax", "oem", "spiceypy", "pymoo", "moocore"} <= set(imported), sorted(imported)
