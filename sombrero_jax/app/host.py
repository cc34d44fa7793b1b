"""XLA host devices: one per usable CPU core, so the fast evaluator runs a lane pool on each.

XLA runs a single CPU computation on one thread; splitting the population over
several host devices (``evaluate_batch`` shards it with ``shard_map``) is what
uses more than one core. The device count must be fixed before JAX starts its
CPU backend, so the entry points (the CLI's ``main``, the benchmarks, the test
suite's conftest) call :func:`configure_cpu_devices` first; importing the package does not. It
leaves the count alone when the user already chose one (``JAX_NUM_CPU_DEVICES`` or
``--xla_force_host_platform_device_count`` in ``XLA_FLAGS``) or when the backend is already running;
``SOMBRERO_CPU_DEVICES=n`` overrides the default (n = 1: one device, one core).
"""

from __future__ import annotations

import os

import jax

from .schema import ConfigError

ENV = "SOMBRERO_CPU_DEVICES"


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
        return None
    return n
