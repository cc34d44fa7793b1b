"""optimize mode: outputs, warm start, Ctrl-C, and resume after SIGKILL
(bitwise the same best genome)."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import interrupted_at_call

from sombrero_jax import evaluate_population, load_config, load_genome
from sombrero_jax.app.adapters import spec_of
from sombrero_jax.app.files import read_csv
from sombrero_jax.app.modes import optimize
from sombrero_jax.app.schema import ConfigError, published_genome_path

# one small run shared by the in-process tests and the subprocess (kill / resume) test
RUN = [
    "evolution/strategy=ga",
    "evolution.population_size=16",
    "evolution.generations=12",
    "checkpoint_every=2",
    "seed=3",
    "evolution.report=false",
    "initial.c3=0",
    "evolution.continuation_fraction=0",
]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("opt_a")
    out = optimize.main(load_config("direct", RUN), run_dir)
    return run_dir, out


def _checkpoint_generation(run_dir: Path) -> int:
    with np.load(run_dir / optimize.CHECKPOINT) as z:
        return int(z["generation"])


def test_small_run_writes_outputs_and_never_loses_the_best(small_run, cfg_direct):
    run_dir, out = small_run
    for name in (
        "best_genome.json",
        "history.csv",
        "history.png",
        "checkpoint.npz",
        "optimize_config.yaml",
    ):
        assert (run_dir / name).is_file(), name
    hist = read_csv(run_dir / "history.csv")
    np.testing.assert_array_equal(hist["generation"], np.arange(13))
    assert np.all(
        np.diff(hist["best_rank"]) >= 0.0
    )  # elitism (on what the GA ranks by) with the real evaluator
    assert np.all(hist["mean_rank"] <= hist["best_rank"])
    genome, meta = load_genome(run_dir / "best_genome.json", spec_of(cfg_direct).layout)
    assert (
        meta["fitness_screen"]
        == out["fitness_screen"]
        == pytest.approx(hist["best_J"][-1], rel=1e-9)
    )
    assert meta["ranking"] == "shaped" and meta["rank_screen"] == pytest.approx(
        hist["best_rank"][-1], rel=1e-12
    )
    assert genome[0] == 0.0 and meta["fixed_initial_conditions"]["C3_km2_s2"] == 0.0  # the C3 used
    assert _checkpoint_generation(run_dir) == 12
    # the reported fitness is the genome's: re-evaluate it at the screening tolerance
    cfg = load_config(
        "direct", ["initial.c3=0", "mission.t_target_yr=24.99"]
    )  # ranked with a 0.01 yr margin
    again = evaluate_population(
        cfg, genome[None, :], rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol
    )
    assert again.fitness[0] == pytest.approx(meta["fitness_screen"], rel=1e-12, abs=1e-300)


def test_ctrl_c_writes_checkpoint_and_outputs_then_resume_matches(small_run, tmp_path):
    run_dir_a, _ = small_run
    # two calls for the initial population, then one per generation: interrupted in generation 5
    out = optimize.main(load_config("direct", RUN), tmp_path, evaluate=interrupted_at_call(2 + 5))
    assert out["interrupted"] and out["generation"] == 4
    assert _checkpoint_generation(tmp_path) == 4
    meta = json.loads((tmp_path / "best_genome.json").read_text())
    assert meta["interrupted"] is True and meta["generation"] == 4
    assert len(read_csv(tmp_path / "history.csv")["generation"]) == 5
    out = optimize.main(load_config("direct", RUN + [f"resume={tmp_path}"]), tmp_path / "unused")
    assert not out["interrupted"] and out["generation"] == 12
    assert (tmp_path / "best_genome.json").read_bytes() == (
        run_dir_a / "best_genome.json"
    ).read_bytes()
    np.testing.assert_array_equal(
        read_csv(tmp_path / "history.csv")["best_J"], read_csv(run_dir_a / "history.csv")["best_J"]
    )


def _cli(args, log: Path, env) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "sombrero_jax.run", "+case=direct", *args]
    return subprocess.Popen(
        cmd, cwd=log.parent, stdout=open(log, "w"), stderr=subprocess.STDOUT, env=env
    )


def test_resume_after_sigkill_gives_bitwise_the_same_best_genome(small_run, tmp_path):
    run_dir_a, _ = small_run
    env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=str(tmp_path / "jax_cache"))
    killed = tmp_path / "killed"
    proc = _cli(RUN + [f"hydra.run.dir={killed}"], tmp_path / "killed.log", env)
    deadline = time.monotonic() + 240
    try:
        while True:
            assert proc.poll() is None, (
                "the run ended before it could be killed:\n" + (tmp_path / "killed.log").read_text()
            )
            assert time.monotonic() < deadline, "no checkpoint after generation 0 appeared"
            if (killed / optimize.CHECKPOINT).is_file() and _checkpoint_generation(killed) >= 2:
                break
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    g_kill = _checkpoint_generation(killed)
    assert 2 <= g_kill < 12 and not (killed / "best_genome.json").exists()
    resumed = _cli(
        [f"resume={killed}", f"hydra.run.dir={tmp_path / 'resumed'}"], tmp_path / "resumed.log", env
    )
    assert resumed.wait(timeout=240) == 0, (tmp_path / "resumed.log").read_text()
    log = (tmp_path / "resumed.log").read_text()
    assert f"resumed at generation {g_kill}" in log
    assert (killed / "best_genome.json").read_bytes() == (
        run_dir_a / "best_genome.json"
    ).read_bytes()


def test_warm_start_from_published_genome_is_feasible_and_converged(tmp_path, published_genomes):
    """One exact copy of the published genome (the rest random): J >= 4 from generation 0; its
    payload at the converged tolerance is within 0.1 % of the screening one."""
    cfg = load_config(
        "direct",
        [
            "evolution/strategy=ga",
            "evolution.population_size=16",
            "evolution.generations=0",
            "init.copy_fraction=0",
            "evolution.report=true",
            f"init.genome={published_genome_path('direct')}",
        ],
    )
    out = optimize.main(cfg, tmp_path)
    assert out["fitness_screen"] >= 5.55
    genome, _meta = load_genome(tmp_path / "best_genome.json")
    np.testing.assert_array_equal(genome, published_genomes["direct"])
    assert out["payload_kg"] == pytest.approx(1551.27, abs=0.1)
    assert abs(out["payload_rel_diff_screen"]) < 1e-3
    assert (tmp_path / "summary.json").is_file() and (tmp_path / "trajectory.png").is_file()


def test_bad_resume_and_init_paths_fail_before_compiling(tmp_path):
    with pytest.raises(ConfigError, match="resume="):
        optimize.main(load_config("direct", [f"resume={tmp_path / 'nothing'}"]), tmp_path)
    with pytest.raises(ConfigError, match="genome="):
        optimize.main(load_config("direct", ["init.genome=no_such_genome.json"]), tmp_path)


def _never(static, params, genomes):
    raise AssertionError("evaluated (compiled) although the checkpoint should have been refused")


def test_old_or_foreign_checkpoint_is_refused_before_compiling(small_run, tmp_path):
    """resume= of a version-1 checkpoint (best_payload instead of best, no continuation), of one
    that lacks a field, and of files that are no .npz: a ConfigError naming resume= and what is
    wrong."""
    run_dir_a, _ = small_run
    with np.load(run_dir_a / optimize.CHECKPOINT) as z:
        current = {k: z[k] for k in z.files}
    v1 = {k: v for k, v in current.items() if k not in ("best", "continuation")}
    v1.update(best_payload=current["best"][0], version=np.int64(1))
    no_continuation = {k: v for k, v in current.items() if k != "continuation"}
    ckpt = (run_dir_a / optimize.CHECKPOINT).read_bytes()

    def npy(p):
        with open(p, "wb") as fh:
            np.save(fh, np.zeros(3))

    cases = {
        "v1": (
            lambda p: np.savez(p, **v1),
            "checkpoint format version 1; this sombrero_jax reads version 3",
        ),
        "lacks": (
            lambda p: np.savez(p, **no_continuation),
            "(version 3) lacks continuation: a damaged or foreign",
        ),
        "foreign": (
            lambda p: np.savez(p, x=np.zeros(3)),
            "not an optimize checkpoint (no version field; it holds x)",
        ),
        "text": (
            lambda p: p.write_text("not a checkpoint\n"),
            "not an optimize checkpoint (no .npz archive)",
        ),
        "truncated": (
            lambda p: p.write_bytes(ckpt[:200]),
            "not an optimize checkpoint (a damaged .npz archive",
        ),
        "npy": (npy, "not an optimize checkpoint (a single .npy array)"),
    }
    for name, (write, message) in cases.items():
        d = tmp_path / name
        d.mkdir()
        (d / optimize.CONFIG_FILE).write_bytes((run_dir_a / optimize.CONFIG_FILE).read_bytes())
        write(d / optimize.CHECKPOINT)
        where = re.escape(f"resume={str(d)!r}: checkpoint.npz")
        with pytest.raises(ConfigError, match=f"^{where} .*{re.escape(message)}"):
            optimize.main(
                load_config("direct", [f"resume={d}"]), tmp_path / "unused", evaluate=_never
            )


CONT = [
    "evolution/strategy=ga",
    "evolution.population_size=16",
    "evolution.generations=12",
    "checkpoint_every=3",
    "seed=5",
    "evolution.report=false",
    "initial.c3=0",
    "initial.launch_angle=0",
    "evolution.continuation_fraction=0.5",
    "evolution.continuation_steps=3",
]


def test_continuation_releases_then_fixes_the_launch_genes_and_resumes_exactly(tmp_path, capsys):
    """Continuation (fixed C3 / angle released, narrowed back by generation 6 in 3 steps): the final
    best genome has exactly the configured C3 = 0 and angle = 0, the best is reset at each step and
    never lost after the last one, and a run interrupted between two steps resumes to bitwise the
    same result."""
    out = optimize.main(load_config("direct", CONT), tmp_path / "a")
    log = capsys.readouterr().out
    for g, w in ((2, "0.667"), (4, "0.333"), (6, "0.000")):
        assert f"continuation before generation {g}: band w = {w}" in log
    genome, meta = load_genome(tmp_path / "a" / "best_genome.json")
    assert genome[0] == 0.0 and genome[1] == 0.0 and meta["generation"] == 12
    hist = read_csv(tmp_path / "a" / "history.csv")
    assert np.all(np.diff(hist["best_rank"][6:]) >= 0.0)  # elitism from the last step on
    with np.load(tmp_path / "a" / optimize.CHECKPOINT) as z:
        assert bool(z["continuation"]) and np.all(z["population"][:, :2] == 0.0)
    cfg = load_config(
        "direct", ["initial.c3=0", "initial.launch_angle=0", "mission.t_target_yr=24.99"]
    )
    again = evaluate_population(
        cfg, genome[None, :], rtol=cfg.evolution.screen_rtol, atol=cfg.evolution.screen_atol
    )
    assert again.fitness[0] == pytest.approx(out["fitness_screen"], rel=1e-12, abs=1e-300)

    # 2 calls for generation 0, 1 each for generations 1 and 3, 3 (step + offspring) for 2 and 4
    b = tmp_path / "b"
    stop = interrupted_at_call(2 + 1 + 3 + 1 + 3 + 1)
    assert optimize.main(load_config("direct", CONT), b, evaluate=stop)["generation"] == 4
    optimize.main(load_config("direct", CONT + [f"resume={b}"]), tmp_path / "unused")
    assert (b / "best_genome.json").read_bytes() == (
        tmp_path / "a" / "best_genome.json"
    ).read_bytes()
    # a warm start is not continued: it already solves the constrained problem
    assert "with continuation (C3, launch angle released" in capsys.readouterr().out
    w = optimize.main(
        load_config(
            "direct",
            CONT + ["evolution.generations=1", f"init.genome={published_genome_path('direct')}"],
        ),
        tmp_path / "w",
    )
    log = capsys.readouterr().out
    assert "with continuation" not in log and "continuation before" not in log
    with np.load(tmp_path / "w" / optimize.CHECKPOINT) as z:
        assert not bool(z["continuation"])
    assert w["fitness_screen"] >= 5.5
