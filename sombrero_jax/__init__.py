"""sombrero_jax: a JAX-vectorised batch optimiser for solar-electric solar-Oberth trajectories."""

import jax

# The dynamics need float64 (MODEL.md section 10); set before any array is made.
jax.config.update("jax_enable_x64", True)

from .host import configure_cpu_devices  # noqa: E402

# One XLA CPU device per core (the fast evaluator splits a population over them);
# must happen before the backend starts. SOMBRERO_CPU_DEVICES=1 keeps a single device.
configure_cpu_devices()

from .config import ConfigError, load_config  # noqa: E402
from .evaluate import dense_trajectory, evaluate_population  # noqa: E402
from .genome import GenomeError, Layout, load_genome  # noqa: E402

__all__ = [
    "ConfigError", "GenomeError", "Layout", "dense_trajectory", "evaluate_population",
    "load_config", "load_genome",
]
__version__ = "0.1.0"
