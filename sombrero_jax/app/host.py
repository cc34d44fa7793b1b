"""XLA host devices: one per usable CPU core, so the fast evaluator runs a lane pool on each.

XLA runs a single CPU computation on one thread; splitting the population over
several host devices (``evaluate_batch`` shards it with ``shard_map``) is what
uses more than one core. The device count must be fixed before JAX starts its
CPU backend, so the entry points (the CLI's ``main``, the benchmarks, the test
suite's conftest) call :func:`configure_cpu_devices` first; importing the package does not. It
leaves the count alone when the user already chose one (``JAX_NUM_CPU_DEVICES`` or
``--xla_force_host_platform_device_count`` in ``XLA_FLAGS``) or when the backend is already running
(with a warning where that leaves fewer devices than asked for);
``SOMBRERO_CPU_DEVICES=n`` overrides the default (n = 1: one device, one core).

The CLI also keeps JAX's persistent compilation cache (:func:`configure_compile_cache`): the
compiled evaluator and optimiser steps are written to ``~/.cache/sombrero_jax/xla`` (or
``$XDG_CACHE_HOME/sombrero_jax/xla``; ``SOMBRERO_COMPILE_CACHE=PATH`` elsewhere,
``SOMBRERO_COMPILE_CACHE=off`` not at all), so that a second run of the same configuration
loads its programs instead of compiling them (~25 s of the main command's 4 min). JAX's own
``JAX_COMPILATION_CACHE_DIR``, when set, is left in charge.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import jax

from .schema import ConfigError

ENV = "SOMBRERO_CPU_DEVICES"
CACHE_ENV = "SOMBRERO_COMPILE_CACHE"
CACHE_OFF = ("off", "0", "false", "no", "none")


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def configure_cpu_devices() -> int | None:
    """Set jax_num_cpu_devices (before the backend starts); returns the count set, or None."""
    if (
        "JAX_NUM_CPU_DEVICES" in os.environ
        or "xla_force_host_platform_device_count" in os.environ.get("XLA_FLAGS", "")
    ):
        return None
    raw = os.environ.get(ENV, "").strip()
    try:
        n = int(raw) if raw else usable_cores()
    except ValueError:
        raise ConfigError(
            f"{ENV}={raw!r} is invalid: allowed an integer >= 1 (CPU devices)"
        ) from None
    if n < 1:
        raise ConfigError(f"{ENV}={raw!r} is invalid: allowed an integer >= 1 (CPU devices)")
    try:
        jax.config.update("jax_num_cpu_devices", n)
    except RuntimeError:  # the backend is already initialised: keep its devices
        _warn_if_fewer(n)
        return None
    return n


def _warn_if_fewer(n: int) -> None:
    """A running CPU backend with fewer devices than asked for: say so, since the population
    then runs on fewer cores (evosax's algorithms start the backend when they are imported)."""
    if jax.default_backend() != "cpu" or len(jax.devices()) >= n:
        return
    warnings.warn(
        f"{ENV}: JAX's CPU backend already runs with {len(jax.devices())} device(s), so the "
        f"{n} asked for cannot be set; call configure_cpu_devices() before the first JAX "
        "computation and before importing sombrero_jax.search's strategies (evosax starts the "
        "backend at import)",
        RuntimeWarning,
        stacklevel=2,
    )


def compile_cache_dir() -> Path | None:
    """Where the CLI keeps compiled programs (None: SOMBRERO_COMPILE_CACHE=off)."""
    raw = os.environ.get(CACHE_ENV, "").strip()
    if raw.lower() in CACHE_OFF:
        return None
    if raw:
        return Path(raw).expanduser()
    base = Path(os.environ.get("XDG_CACHE_HOME") or "~/.cache").expanduser()
    return base / "sombrero_jax" / "xla"


def configure_compile_cache() -> Path | None:
    """Point JAX's persistent compilation cache at :func:`compile_cache_dir`, every program
    included (the many small ones add ~10 s to a run); returns the directory, or None (off, JAX's
    own JAX_COMPILATION_CACHE_DIR in charge, or the directory cannot be created: then every run
    compiles, as without a cache). The results are the same either way: a cached program is the
    one the compiler would build (JAX keys it by the program, the compiler options, the backend
    and its version)."""
    path = compile_cache_dir()
    if path is None or os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return None
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return path
