"""The CLI as a user runs it: simulate mode's files, and clear errors before any compile."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from sombrero_jax.app.files import read_csv
from sombrero_jax.model.reference import CONVERGED


def _run(args, cwd, env=None):
    return subprocess.run(
        [sys.executable, "-m", "sombrero_jax.run", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )


def _cache_env(path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    return {**env, "SOMBRERO_COMPILE_CACHE": str(path)}


@pytest.fixture(scope="module")
def jga_run(tmp_path_factory):
    """mode=simulate of the JGA case, compiling into an empty compilation cache."""
    d = tmp_path_factory.mktemp("cli")
    p = _run(["+case=jga", "mode=simulate", f"hydra.run.dir={d}/run"], d, _cache_env(d / "xla"))
    assert p.returncode == 0, p.stderr
    return d / "run", p.stdout


def test_simulate_writes_summary_with_all_keys(jga_run):
    run_dir, stdout = jga_run
    s = json.loads((run_dir / "summary.json").read_text())
    keys = [
        "payload_kg",
        "propellant_kg",
        "eps_mass_kg",
        "structure_mass_kg",
        "launch_mass_kg",
        "P0_kW",
        "P_at_rmin_kW",
        "max_thrust_N",
        "r_min_AU",
        "dv_ep_ms",
        "dv_tsiolkovsky_ms",
        "dv_jga_ms",
        "speed_after_flyby_ms",
        "t_200AU_yr",
        "v_inf_AU_per_yr",
        "fitness",
        "fitness_stages",
        "energy_gain_ep_J_per_kg",
        "energy_gain_jga_J_per_kg",
        "energy_gain_analytic_J_per_kg",
        "oberth_leverage",
        "reached_5p2AU",
    ]
    assert not [k for k in keys if k not in s]
    assert len(s["fitness_stages"]) == 5 and s["reached_5p2AU"] is True
    assert s["payload_kg"] == pytest.approx(CONVERGED["jga"]["payload_kg"], rel=3e-3)
    assert "payload" in stdout and "converged" in stdout and "3110" in stdout


def test_a_second_run_loads_its_programs_from_the_compilation_cache_with_the_same_results(
    jga_run,
):
    """The CLI keeps its compiled programs in SOMBRERO_COMPILE_CACHE; the same command again
    reads them (no new entry) and writes the same summary, bitwise."""
    run_dir, _ = jga_run
    cache = run_dir.parent / "xla"
    before = sorted(f.name for f in cache.iterdir())
    assert any(n.startswith("jit_evaluate_core") for n in before)
    p = _run(
        ["+case=jga", "mode=simulate", f"hydra.run.dir={run_dir.parent}/again"],
        run_dir.parent,
        _cache_env(cache),
    )
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in cache.iterdir()) == before
    again = run_dir.parent / "again" / "summary.json"
    assert again.read_bytes() == (run_dir / "summary.json").read_bytes()


def test_the_compilation_cache_goes_where_the_environment_says(monkeypatch, tmp_path):
    from sombrero_jax.app import host

    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    monkeypatch.delenv(host.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert host.compile_cache_dir() == tmp_path / "xdg" / "sombrero_jax" / "xla"
    monkeypatch.setenv(host.CACHE_ENV, str(tmp_path / "mine"))
    assert host.compile_cache_dir() == tmp_path / "mine"
    for off in ("off", "OFF", "0", "none"):
        monkeypatch.setenv(host.CACHE_ENV, off)
        assert host.compile_cache_dir() is None and host.configure_compile_cache() is None
    monkeypatch.setenv(host.CACHE_ENV, str(tmp_path / "mine"))
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jax"))
    assert host.configure_compile_cache() is None  # JAX's own setting is left in charge
    assert not (tmp_path / "mine").exists()


def test_simulate_writes_trajectory_csv_and_plots(jga_run):
    run_dir, _ = jga_run
    t = read_csv(run_dir / "trajectory.csv")
    for col in (
        "t_yr",
        "x_AU",
        "y_AU",
        "r_AU",
        "v_kms",
        "mass_kg",
        "throttle",
        "theta_rad",
        "thrust_N",
        "in_r_AU",
        "in_angle_rev",
        "in_phi_rad",
        "in_v_over_vE",
        "dv_ms",
        "energy_gain_ep_J_per_kg",
    ):
        assert col in t
    # fine enough to resolve the perihelion pass: r within 0.5 % of r_min on the grid
    assert t["r_AU"].min() == pytest.approx(0.3078, rel=5e-3)
    assert t["r_AU"][-1] == pytest.approx(5.2, rel=1e-9)
    assert t["mass_kg"][0] == pytest.approx(15189.0) and (t["mass_kg"][-1] < t["mass_kg"][0])
    for name in ("trajectory.png", "controller.png"):
        assert (run_dir / name).stat().st_size > 20_000


@pytest.mark.parametrize(
    "arg, needle",
    [
        ("spacecraft.alpha_EPS=-3", "spacecraft.alpha_EPS=-3.0 is invalid: allowed (0.0, inf)"),
        ("mission.r_SOM=0.1", "mission.r_SOM=0.1 is invalid"),
        ("genome=/nonexistent.json", "no such file"),
    ],
)
def test_bad_input_fails_fast_with_a_clear_message(tmp_path, arg, needle):
    p = _run(["+case=direct", "mode=simulate", arg, f"hydra.run.dir={tmp_path}/r"], tmp_path)
    assert p.returncode == 2
    assert needle in p.stderr
    assert "Traceback" not in p.stderr


def test_unknown_case_is_rejected(tmp_path):
    p = _run(["+case=venus", "mode=simulate", f"hydra.run.dir={tmp_path}/r"], tmp_path)
    assert p.returncode != 0
    assert "case" in p.stderr and "direct" in p.stderr


def test_every_mode_has_exactly_one_driver():
    """The mode names validation accepts are the keys of the one driver table, each importable
    with a main(cfg, run_dir)."""
    import importlib

    from sombrero_jax.app.cli import MODE_DRIVERS
    from sombrero_jax.app.schema import MODES

    assert tuple(MODE_DRIVERS) == MODES
    assert all(callable(importlib.import_module(m).main) for m in MODE_DRIVERS.values())


def test_a_launcher_whose_plugin_is_missing_is_refused_with_the_package_to_install(monkeypatch):
    from sombrero_jax.app import cli

    real = cli.importlib.util.find_spec
    monkeypatch.setattr(
        cli.importlib.util,
        "find_spec",
        lambda name, *a: None if name.startswith("hydra_plugins.hydra_joblib") else real(name, *a),
    )
    why = cli.missing_launcher(["-m", "+case=direct", "hydra/launcher=per_core"])
    assert "hydra/launcher=per_core needs hydra-joblib-launcher" in why
    assert 'pip install "sombrero_jax[cluster]"' in why
    # an installed one (the test extra has submitit), and no launcher at all, pass
    assert cli.missing_launcher(["hydra/launcher=submitit_local"]) is None
    assert cli.missing_launcher(["+case=direct", "seed=1,2"]) is None
