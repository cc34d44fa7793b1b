"""sombrero_jax: a JAX-vectorised batch optimiser for solar-electric solar-Oberth trajectories."""

import jax

# The dynamics need float64 (MODEL.md section 10); set before any array is made.
jax.config.update("jax_enable_x64", True)

from .config import ConfigError, load_config  # noqa: E402
from .evaluate import dense_trajectory, evaluate_population  # noqa: E402
from .genome import GenomeError, Layout, load_genome  # noqa: E402

__all__ = [
    "ConfigError", "GenomeError", "Layout", "dense_trajectory", "evaluate_population",
    "load_config", "load_genome",
]
__version__ = "0.1.0"
