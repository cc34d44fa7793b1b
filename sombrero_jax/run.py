"""Hydra entry point: ``python -m sombrero_jax.run +case=direct [mode=simulate|optimize|sensitivity|refine]``."""

from __future__ import annotations

import importlib
import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

import sombrero_jax  # noqa: F401  (enables float64 before anything is traced)

from .config import CONF_DIR, ConfigError, register_configs, resolve_genome_path, validate, validate_launch_genes
from .genome import GenomeError, load_genome
from .params import layout_of
from .report import print_summary, write_report

# mode -> module whose main(cfg, run_dir) runs it
MODES = {
    "optimize": "sombrero_jax.optimize",
    "sensitivity": "sombrero_jax.sensitivity",
    "refine": "sombrero_jax.refine",
}


def simulate(cfg: DictConfig, run_dir: Path) -> dict:
    """Hot-start a genome file: print the results table and write the report files."""
    path = resolve_genome_path(cfg)
    genome, _ = load_genome(path, layout_of(cfg))
    validate_launch_genes(cfg, genome, source=f"genome={path.name}")
    print(f"simulating {path} ({cfg.case}, rtol = atol = {cfg.solver.rtol:g})", flush=True)
    summary = write_report(cfg, genome, run_dir)
    published = path.parent.resolve() == (CONF_DIR / "genomes").resolve()
    print_summary(summary, cfg.case, reference=published and _published_settings(cfg))
    print(f"wrote summary.json, trajectory.csv, trajectory.png, controller.png to {run_dir}", flush=True)
    return summary


def _published_settings(cfg) -> bool:
    """True when the config is the published model (reference columns are meaningful)."""
    from .config import Config

    d = Config()
    sc, la, mi = cfg.spacecraft, cfg.launcher, cfg.mission
    return (
        sc.alpha_EPS == d.spacecraft.alpha_EPS and sc.mu_s == d.spacecraft.mu_s
        and sc.kappa == d.spacecraft.kappa and sc.isp == d.spacecraft.isp and sc.eta == d.spacecraft.eta
        and sc.p_cap is None and la.m0_max == d.launcher.m0_max and mi.r_SOM == d.mission.r_SOM
        and mi.t_target_yr == d.mission.t_target_yr
    )


def dispatch(cfg: DictConfig, run_dir: Path) -> dict:
    validate(cfg)
    if cfg.case is None:
        raise ConfigError("case=None is invalid: allowed one of ('direct', 'jga') (add +case=direct or +case=jga)")
    if cfg.mode == "simulate":
        return simulate(cfg, run_dir)
    module = importlib.import_module(MODES[cfg.mode])
    return module.main(cfg, run_dir)


register_configs()


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base=None)
def main(cfg: DictConfig) -> float | None:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    for noisy in ("jax", "matplotlib"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    try:
        out = dispatch(cfg, run_dir)
    except (ConfigError, GenomeError) as exc:
        print(f"sombrero_jax: error: {exc}", file=sys.stderr, flush=True)
        sys.exit(2)
    # hydra sweepers (e.g. optuna) can use the returned objective
    if isinstance(out, dict) and isinstance(out.get("fitness"), (int, float)):
        return float(out["fitness"])
    return None


if __name__ == "__main__":
    main()
