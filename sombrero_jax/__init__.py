"""sombrero_jax: a JAX-vectorised batch optimiser for solar-electric solar-Oberth trajectories.

Importing the package only enables float64 (MODEL.md section 10: the dynamics need it, and it
must be set before any array is made). The CPU device count is set by the entry points (the
CLI, the benchmarks) through ``configure_cpu_devices``; a script that wants the population
split over all cores calls it first (see docs/performance.md, "CPU devices").
"""

import jax

jax.config.update("jax_enable_x64", True)

from .app.evaluate import dense_trajectory, evaluate_population  # noqa: E402
from .app.files import load_genome  # noqa: E402
from .app.host import configure_cpu_devices  # noqa: E402
from .app.schema import ConfigError, load_config  # noqa: E402
from .model.genome import GenomeError, Layout  # noqa: E402
from .model.metrics import Metrics  # noqa: E402

__all__ = [
    "ConfigError",
    "GenomeError",
    "Layout",
    "Metrics",
    "configure_cpu_devices",
    "dense_trajectory",
    "evaluate_population",
    "load_config",
    "load_genome",
]
__version__ = "0.1.0"
