"""Hydra entry point: ``python -m sombrero_jax.run +case=direct
[mode=simulate|optimize|sensitivity|refine|window|pareto]``."""

from __future__ import annotations

import importlib
import importlib.util
import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from ..model.genome import GenomeError
from .host import configure_compile_cache, configure_cpu_devices
from .schema import CASES, CONF_DIR, ConfigError, register_configs, validate

# mode -> module whose main(cfg, run_dir) runs it (the names are schema.MODES; imported on use so
# that --help and a config error do not pay for loading the others)
MODE_DRIVERS = {
    "simulate": "sombrero_jax.app.modes.simulate",
    "optimize": "sombrero_jax.app.modes.optimize",
    "sensitivity": "sombrero_jax.app.modes.sensitivity",
    "refine": "sombrero_jax.app.modes.refine",
    "window": "sombrero_jax.app.modes.window",
    "pareto": "sombrero_jax.app.modes.pareto",
}


def dispatch(cfg: DictConfig, run_dir: Path) -> dict:
    """Validate the composed config (once, here) and run its mode's driver."""
    validate(cfg)
    if cfg.case is None:
        raise ConfigError(
            f"case=None is invalid: allowed one of {CASES} (add +case=direct or +case=jga)"
        )
    return importlib.import_module(MODE_DRIVERS[cfg.mode]).main(cfg, run_dir)


register_configs()

# hydra/launcher=NAME (hydra's own names and the presets of conf/hydra/launcher/) -> the plugin
# package it needs, and the pip requirement that provides it
LAUNCHER_PLUGINS = {
    "joblib": ("hydra_plugins.hydra_joblib_launcher", "hydra-joblib-launcher"),
    "per_core": ("hydra_plugins.hydra_joblib_launcher", "hydra-joblib-launcher"),
    "submitit_local": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "submitit_slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "local": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher"),
    "ray": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher"),
}


def missing_launcher(argv: list[str]) -> str | None:
    """The error for a ``hydra/launcher=NAME`` argument whose plugin is not installed (None: it
    is, or no launcher is named)."""
    for arg in argv:
        key, _, name = arg.partition("=")
        if key.lstrip("+~") != "hydra/launcher" or name not in LAUNCHER_PLUGINS:
            continue
        module, requirement = LAUNCHER_PLUGINS[name]
        try:
            found = importlib.util.find_spec(module) is not None
        except ModuleNotFoundError:
            found = False
        if not found:
            extra = (
                "" if name == "ray" else ' (the cluster extra: pip install "sombrero_jax[cluster]")'
            )
            return f"hydra/launcher={name} needs {requirement}, which is not installed{extra}"
    return None


def main() -> float | None:
    """The CLI: refuses a launcher whose plugin is missing, then runs hydra."""
    why = missing_launcher(sys.argv[1:])
    if why is not None:
        print(f"sombrero_jax: error: {why}", file=sys.stderr, flush=True)
        sys.exit(2)
    return _hydra_main()


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base=None)
def _hydra_main(cfg: DictConfig) -> float | None:
    """One hydra job (a run, or one job of a multirun)."""
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    # before JAX starts its CPU backend (SOMBRERO_CPU_DEVICES; default one device per core)
    configure_cpu_devices()
    configure_compile_cache()  # ~/.cache/sombrero_jax/xla (SOMBRERO_COMPILE_CACHE=off: none)
    for noisy in ("jax", "matplotlib", "spiceypy"):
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
