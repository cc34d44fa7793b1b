"""``python -m sombrero_jax.collect MULTIRUN_DIR``: aggregate a hydra multirun (see
:mod:`sombrero_jax.app.collect`)."""

import sys

from sombrero_jax.app.collect import main

if __name__ == "__main__":
    sys.exit(main())
