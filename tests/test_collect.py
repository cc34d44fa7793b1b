"""The sweep collector on fake and real (tiny) hydra multiruns,
and the warm-start choice of sweep jobs."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from sombrero_jax import load_config
from sombrero_jax.app.collect import collect
from sombrero_jax.app.collect import main as collect_main
from sombrero_jax.app.schema import ConfigError, best_genome_path, published_genome_path
from sombrero_jax.app.sweep import choose_warm_start, find_candidates
from sombrero_jax.model.reference import CONVERGED

REF = CONVERGED["direct"]


def hand_closed_form(alpha, mu_s, ref=REF):
    """m0 (1 - mu_p - mu_s) - P0 / alpha for the published direct trajectory (converged masses)."""
    m0 = ref["launch_mass_kg"]
    return m0 * (1.0 - ref["propellant_kg"] / m0 - mu_s) - 200.0 * ref["eps_mass_kg"] / alpha


def make_job(
    root: Path, num: int, case: str, overrides: dict, summary: dict | None, genome: bool = False
) -> Path:
    """A job dir as hydra's multirun writes it
    (.hydra/config.yaml + overrides.yaml) with a summary.json."""
    job = root / str(num)
    ov = [f"+case={case}"] + ([] if "mode" in overrides else ["mode=optimize"])
    ov += [f"{k}={v}" for k, v in overrides.items()]
    cfg = load_config(case, ov[1:])
    (job / ".hydra").mkdir(parents=True)
    OmegaConf.save(cfg, job / ".hydra" / "config.yaml")
    OmegaConf.save(OmegaConf.create(ov), job / ".hydra" / "overrides.yaml")
    if summary is not None:
        (job / "summary.json").write_text(json.dumps(summary))
    if genome:
        data = json.loads(published_genome_path(case).read_text())
        data["note"] = f"fake optimum of job {num}"
        (job / "best_genome.json").write_text(json.dumps(data))
    return job


def fake_summary(payload, *, fitness=None, t=24.0, case="direct"):
    return {
        "case": case,
        "payload_kg": payload,
        "t_200AU_yr": t,
        "r_min_AU": 0.3,
        "fitness": 4.0 + payload / 1000.0 if fitness is None else fitness,
        "fitness_stages": [1, 1, 1, 1, payload / 1000.0],
        "launch_mass_kg": 15189.0,
        "propellant_kg": 7000.0,
        "eps_mass_kg": 2000.0,
    }


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory):
    """alpha_EPS x mu_s (2 x 2) at r_SOM = 0.3, two jobs at r_SOM = 0.4, one failed job."""
    root = tmp_path_factory.mktemp("multirun") / "grid"
    n = 0
    payloads = {}
    for alpha in (150.0, 200.0):
        for mu_s in (0.25, 0.30):
            payloads[(alpha, mu_s)] = (
                hand_closed_form(alpha, mu_s) + 100.0
            )  # the optimiser gains 100 kg
            make_job(
                root,
                n,
                "direct",
                {"spacecraft.alpha_EPS": alpha, "spacecraft.mu_s": mu_s},
                fake_summary(payloads[(alpha, mu_s)]),
                genome=True,
            )
            n += 1
    for alpha, p in ((150.0, 900.0), (200.0, 1800.0)):
        make_job(
            root,
            n,
            "direct",
            {"spacecraft.alpha_EPS": alpha, "mission.r_SOM": 0.4},
            fake_summary(p),
        )
        n += 1
    make_job(root, n, "direct", {"spacecraft.alpha_EPS": 100.0}, None)  # crashed: no summary.json
    (root / "multirun.yaml").write_text("hydra: {}\n")
    return root, payloads


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_collect_writes_one_row_per_job_with_closed_form(grid_sweep, tmp_path):
    root, payloads = grid_sweep
    rows, files = collect(root, out=tmp_path)
    csv_rows = _read(tmp_path / "sweep.csv")
    assert len(rows) == len(csv_rows) == 7
    assert [r["job"] for r in csv_rows] == [str(i) for i in range(7)]
    by_job = {r["job"]: r for r in csv_rows}
    assert by_job["6"]["status"] == "no summary.json" and by_job["6"]["payload_kg"] == ""
    assert "spacecraft.alpha_EPS=150.0" in by_job["0"]["overrides"]
    for j in ("0", "1", "2", "3"):
        r = by_job[j]
        a, s = float(r["spacecraft.alpha_EPS"]), float(r["spacecraft.mu_s"])
        assert float(r["payload_kg"]) == pytest.approx(payloads[(a, s)])
        assert float(r["closed_form_payload_kg"]) == pytest.approx(
            hand_closed_form(a, s), rel=1e-12
        )
        assert float(r["reopt_minus_closed_form_kg"]) == pytest.approx(100.0)
    # other r_SOM: the closed form (same trajectory) does not apply
    assert by_job["4"]["mission.r_SOM"] == "0.4" and by_job["4"]["closed_form_payload_kg"] == ""
    names = {f.name for f in files}
    assert {"sweep.csv", "payload_vs_r_SOM.png", "reoptimised_vs_closed_form.png"} <= names
    assert "payload_vs_t_target.png" not in names  # t_target_yr does not vary
    for f in files:
        assert f.stat().st_size > 1000


def test_collect_reference_choices(grid_sweep, tmp_path):
    root, _ = grid_sweep
    rows, _ = collect(root, out=tmp_path, reference="sweep", plots=False)
    # the sweep's own job at 200 W/kg, mu_s = 0.30 (fake masses 7000 / 2000 kg) is the reference
    r = next(r for r in rows if r["spacecraft.alpha_EPS"] == 150.0 and r["spacecraft.mu_s"] == 0.25)
    assert r["closed_form_payload_kg"] == pytest.approx(
        15189.0 * (1 - 7000 / 15189 - 0.25) - 400e3 / 150
    )
    assert r["closed_form_reference"] == "sweep job 3"
    summ = tmp_path / "ref_summary.json"
    summ.write_text(
        json.dumps(
            {
                **fake_summary(1000.0),
                "alpha_EPS_W_per_kg": 200.0,
                "mu_s": 0.3,
                "r_SOM_AU": 0.4,
                "t_target_yr": 25.0,
            }
        )
    )
    rows, _ = collect(root, out=tmp_path, reference=str(summ), plots=False)
    assert [r["job"] for r in rows if r["closed_form_payload_kg"] is not None] == ["4", "5"]


def test_collect_t_target_sweep_plot(tmp_path):
    root = tmp_path / "tt"
    for i, (case, tt, p) in enumerate(
        (("direct", 20, 800), ("direct", 30, 2300), ("jga", 20, 2000), ("jga", 30, 3900))
    ):
        make_job(root, i, case, {"mission.t_target_yr": tt}, fake_summary(p, t=tt - 0.1, case=case))
    rows, _files = collect(root)
    assert (root / "payload_vs_t_target.png").is_file()
    assert {r["case"] for r in rows} == {"direct", "jga"}


def test_seed_summary_median_best_over_seeds(tmp_path, capsys):
    root = tmp_path / "seeds"
    jobs = (
        ("direct", 1, 2100.0, None),
        ("direct", 2, 1900.0, None),
        ("direct", 3, 500.0, 3.5),  # 3: infeasible
        ("jga", 1, 3400.0, None),
        ("jga", 2, 3500.0, None),
    )
    for i, (case, seed, p, J) in enumerate(jobs):
        make_job(
            root, i, case, {"seed": seed, "initial.c3": 0}, fake_summary(p, fitness=J, case=case)
        )
    assert collect_main([str(root), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "over seeds" in out
    with open(root / "seeds.csv") as fh:
        by_case = {r["case"]: r for r in csv.DictReader(fh)}
    d, j = by_case["direct"], by_case["jga"]
    assert (d["n_seeds"], d["n_feasible"], d["seeds"]) == ("3", "2", "1 2 3")
    assert float(d["median_payload_kg"]) == 1900.0 and float(d["best_payload_kg"]) == 2100.0
    assert (
        float(d["worst_payload_kg"]) == 0.0
    )  # the infeasible seed carries nothing to 200 AU in time
    assert float(j["median_payload_kg"]) == 3450.0 and j["n_feasible"] == "2"


def test_collect_cli_and_errors(grid_sweep, tmp_path, capsys):
    root, _ = grid_sweep
    assert collect_main([str(root), "--out", str(tmp_path), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "closed form" in out and "wrote" in out
    assert collect_main([str(tmp_path / "missing")]) == 2
    (tmp_path / "empty").mkdir()
    assert collect_main([str(tmp_path / "empty")]) == 2
    assert "no job dirs" in capsys.readouterr().err


# ----------------------------------------------------------------------------- warm start


def test_warm_start_picks_the_nearest_optimum_of_the_case(grid_sweep, tmp_path):
    root, _ = grid_sweep
    cands = find_candidates(root)
    assert len(cands) == 4 and all(c.case == "direct" for c in cands)
    cfg = load_config(
        "direct", ["spacecraft.alpha_EPS=160", "spacecraft.mu_s=0.26", f"sweep.warm_start={root}"]
    )
    assert choose_warm_start(cfg) == root / "0" / "best_genome.json"  # (150, 0.25)
    # a job on the published point (200, 0.30): equal distance, the fitter one wins
    # (job 3: J 5.65 > 5.55)
    cfg = load_config(
        "direct", ["spacecraft.alpha_EPS=230", "mission.r_SOM=0.33", f"sweep.warm_start={root}"]
    )
    assert choose_warm_start(cfg) == root / "3" / "best_genome.json"
    # nearer to the published point than to any job: the published genome
    lone = tmp_path / "lone"
    make_job(
        lone,
        0,
        "direct",
        {"spacecraft.alpha_EPS": 150.0, "spacecraft.mu_s": 0.25},
        fake_summary(900.0),
        genome=True,
    )
    cfg = load_config(
        "direct", ["spacecraft.alpha_EPS=190", "spacecraft.mu_s=0.31", f"sweep.warm_start={lone}"]
    )
    assert choose_warm_start(cfg) == published_genome_path("direct")
    cfg = load_config(
        "direct", ["spacecraft.alpha_EPS=160", "spacecraft.mu_s=0.26", f"sweep.warm_start={lone}"]
    )
    assert choose_warm_start(cfg) == lone / "0" / "best_genome.json"
    # no JGA optimum in the sweep: the JGA published genome
    cfg = load_config("jga", ["spacecraft.alpha_EPS=150", f"sweep.warm_start={root}"])
    assert choose_warm_start(cfg) == published_genome_path("jga")


def test_warm_start_origin_seeds_the_jobs_with_no_nearer_optimum(grid_sweep, tmp_path):
    """sweep.origin=best: the case's best-known genome stands at the published point instead of
    the published genome; a finished job nearer to the sweep point still wins."""
    root, _ = grid_sweep
    near_published = ["spacecraft.alpha_EPS=190", "spacecraft.mu_s=0.31"]
    cfg = load_config("direct", [*near_published, f"sweep.warm_start={root}", "sweep.origin=best"])
    assert choose_warm_start(cfg) == best_genome_path("direct")
    assert best_genome_path("direct").name == "free_direct.json"
    cfg = load_config(
        "jga", ["spacecraft.alpha_EPS=150", f"sweep.warm_start={root}", "sweep.origin=best"]
    )
    assert choose_warm_start(cfg) == best_genome_path("jga")
    assert best_genome_path("jga").name == "portfolio_jga.json"
    cfg = load_config(
        "direct",
        [
            "spacecraft.alpha_EPS=150",
            "spacecraft.mu_s=0.25",
            f"sweep.warm_start={root}",
            "sweep.origin=best",
        ],
    )
    assert choose_warm_start(cfg) == root / "0" / "best_genome.json"  # the job at (150, 0.25)
    cfg = load_config(
        "direct", [*near_published, f"sweep.warm_start={root}", "sweep.origin=cold_direct.json"]
    )
    assert choose_warm_start(cfg).name == "cold_direct.json"
    cfg = load_config(
        "direct", [*near_published, f"sweep.warm_start={root}", "sweep.origin=nope.json"]
    )
    with pytest.raises(ConfigError, match=r"sweep\.origin='nope\.json'"):
        choose_warm_start(cfg)
    with pytest.raises(ConfigError, match=r"sweep\.origin"):
        load_config("direct", ["sweep.origin= "])


def test_warm_start_modes(grid_sweep, tmp_path):
    root, _ = grid_sweep
    assert choose_warm_start(load_config("direct")) is None  # off by default: cold start
    assert choose_warm_start(
        load_config("direct", ["sweep.warm_start=published"])
    ) == published_genome_path("direct")
    # 'sweep': the other finished jobs of this multirun, never the running job itself
    cfg = load_config(
        "direct", ["spacecraft.alpha_EPS=150", "spacecraft.mu_s=0.25", "sweep.warm_start=sweep"]
    )
    assert choose_warm_start(cfg, root / "0") == root / "2" / "best_genome.json"
    with pytest.raises(ConfigError, match="needs the job's run dir"):
        choose_warm_start(cfg)
    f = root / "1" / "best_genome.json"
    assert choose_warm_start(load_config("direct", [f"sweep.warm_start={f}"])) == f.resolve()
    # an explicit init.genome wins
    cfg = load_config("direct", [f"init.genome={f}", "sweep.warm_start=published"])
    assert choose_warm_start(cfg) == f.resolve()
    with pytest.raises(ConfigError, match=r"sweep\.warm_start='/nonexistent'"):
        choose_warm_start(load_config("direct", ["sweep.warm_start=/nonexistent"]))
    with pytest.raises(ConfigError, match=r"sweep\.scale_r_SOM"):
        load_config("direct", ["sweep.scale_r_SOM=-1"])


# ----------------------------------------------------------------------------- a real multirun


def test_collect_real_simulate_multirun(tmp_path):
    """A 2-job hydra multirun (basic launcher) of simulate mode, collected."""
    sweep_dir = tmp_path / "mr"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "sombrero_jax.run",
            "-m",
            "+case=direct",
            "mode=simulate",
            "spacecraft.alpha_EPS=200,150",
            "solver.rtol=1e-7",
            "solver.atol=1e-7",
            "solver.dense_points=200",
            f"hydra.sweep.dir={sweep_dir}",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr[-3000:]
    rows, _files = collect(sweep_dir)
    assert [r["spacecraft.alpha_EPS"] for r in rows] == [200.0, 150.0]
    r200, r150 = rows
    # the published genome at its own point: the closed form is the trajectory's own payload
    assert r200["payload_kg"] == pytest.approx(CONVERGED["direct"]["payload_kg"], rel=1e-3)
    assert r200["closed_form_payload_kg"] == pytest.approx(r200["payload_kg"], rel=1e-3)
    # the same controller with less power flies another (bound-in-time) trajectory
    assert r150["fitness"] < 4.0 and r150["feasible"] is False
    assert (sweep_dir / "reoptimised_vs_closed_form.png").is_file()


def test_collect_sensitivity_jobs(tmp_path):
    """mode=sensitivity jobs: threshold columns, no payload,
    and their maps gathered by case / reference."""
    root = tmp_path / "maps"
    for i, (case, ref, a100) in enumerate(
        (("direct", "paper", 118.72), ("jga", "trajectory", 71.39))
    ):
        job = make_job(root, i, case, {"mode": "sensitivity", "sensitivity.reference": ref}, None)
        (job / "sensitivity.json").write_text(
            json.dumps(
                {
                    "case": case,
                    "alpha_threshold_100kg_W_per_kg": a100,
                    "alpha_threshold_1000kg_W_per_kg": 2 * a100,
                }
            )
        )
        (job / "sensitivity_map.png").write_bytes(b"png" * 500)
    rows, files = collect(root)
    assert [r["status"] for r in rows] == ["sensitivity", "sensitivity"]
    assert rows[1]["sensitivity.alpha_threshold_100kg_W_per_kg"] == 71.39
    assert rows[0]["closed_form_payload_kg"] is None
    assert {f.name for f in files} >= {
        "sensitivity_map_direct_paper.png",
        "sensitivity_map_jga_trajectory.png",
    }
