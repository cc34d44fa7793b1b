"""``python -m sombrero_jax.run``: the command-line entry point (see
:mod:`sombrero_jax.app.cli`)."""

from sombrero_jax.app.cli import main

if __name__ == "__main__":
    main()
