"""What ``solver.lanes=auto`` and ``solver.bucket=auto`` mean on the backend JAX runs on, the
devices a population is split over, and the platform's lane-pool tuning (solve/batch.py).

The lane pool (solve/lane_pool.py) advances every lane by one Dopri5 step per iteration of a
while loop, one loop per device. A good width depends on what an iteration costs:

- **CPU.** XLA runs one computation on one thread, so an iteration costs in proportion to its
  lanes. The numbers below are the ones measured on 2 cores (docs/performance.md): at most 128
  lanes per device, buckets of 1024 genomes, narrower pools for small shares (a device's share
  of a bucket / 32 lanes, at least 64) and metrics in blocks of 32 genomes. ``auto`` resolves to
  exactly these on a CPU, so its results and compiled programs are those of the integers.
- **GPU** (every platform other than the CPU). The host launches the kernels of every
  iteration and reads the loop's predicate back: tens of microseconds per iteration whatever
  the width, while one lane-step of arithmetic costs nanoseconds. A trajectory takes 30 to
  1,500 steps, so a bucket costs about as many launches as its slowest trajectory has steps,
  and only 1e4 to 1e5 lanes in flight per call make the arithmetic, not the launches, set the
  time. ``auto``: 16384 lanes per device, a bucket of lanes x devices (each device's share
  fills its pool at once), a pool as wide as the share (narrowing only pays on a CPU) and
  metrics in blocks of 4096 genomes (blocks of 32 would be 512 sequential rounds of launches
  per bucket). These are a choice by that reasoning, not a measurement:
  benchmarks/device_check.sh measures them.

:func:`resolve` is a pure function of the requested values, the platform and the device count,
so that it is tested without a GPU; :func:`split_devices` reads the devices from JAX.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import jax

AUTO = "auto"  # solver.lanes / solver.bucket: the platform's value (resolve)


@dataclass(frozen=True)
class Tuning:
    """A platform's evaluator numbers: the ``auto`` values and the lane-pool tuning."""

    lanes: int  # solver.lanes=auto: the widest lane pool per device
    bucket: int | None  # solver.bucket=auto: genomes per compiled call; None: lanes x devices
    min_lanes: int  # batch.pool_width: the narrowest pool
    lane_share: int  # batch.pool_width: at most share // lane_share lanes for a device's share
    metrics_batch: int  # genomes per vectorised metrics block (batch._metrics_rows)


# CPU (measured, docs/performance.md): 128 lanes beat 64, 192, 256 and 512 for 2048 genomes per
# device, 64 lanes are x1.1-1.5 faster for shares of 256-512 (one device, bucket 2048: 64 lanes 9 %
# faster than 128 at N = 256, 3.5 % slower at N = 4096), so a share holds at least 32 times its
# width; bucket 1024 has the smallest worst case of 512 / 1024 / 2048; metric blocks of 32 took
# half the CPU time of 256 (512 genomes on one device: 38 vs 80 ms; 16: 43, 64: 49 ms), and a
# small population computes at most 31 padding rows
CPU = Tuning(lanes=128, bucket=1024, min_lanes=64, lane_share=32, metrics_batch=32)
# GPU (by the launch-overhead reasoning above; not measured yet)
GPU = Tuning(lanes=16384, bucket=None, min_lanes=64, lane_share=1, metrics_batch=4096)


def tuning(platform: str) -> Tuning:
    """CPU for platform "cpu", GPU for every other one (gpu, cuda, rocm, tpu)."""
    return CPU if platform == "cpu" else GPU


def check_setting(name: str, value) -> None:
    """Refuse a solver.lanes / solver.bucket that is neither an integer >= 1 nor "auto"."""
    if value == AUTO:
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"Static({name}={value!r}): allowed an integer >= 1 or {AUTO!r}")


def resolve(lanes: int | str, bucket: int | str, platform: str, n_devices: int) -> tuple[int, int]:
    """(lanes, bucket) for the requested values (integers are kept; "auto": the platform's) on
    ``n_devices`` devices of ``platform``. On a CPU, auto is 128 lanes and 1024 genomes whatever
    the device count; on a GPU, 16384 lanes and a bucket of lanes x n_devices (the resolved lanes,
    so an explicit solver.lanes sets the auto bucket too)."""
    check_setting("lanes", lanes)
    check_setting("bucket", bucket)
    if n_devices < 1:
        raise ValueError(f"resolve(n_devices={n_devices}): allowed an integer >= 1")
    t = tuning(platform)
    lanes_n = t.lanes if lanes == AUTO else int(lanes)
    if bucket != AUTO:
        return lanes_n, int(bucket)
    return lanes_n, t.bucket if t.bucket is not None else lanes_n * n_devices


def split_devices(devices: int = 0) -> list[jax.Device]:
    """The devices of JAX's default backend a population is split over: all of them (devices
    <= 0, solver.devices=0) or the first ``devices``: the CPU devices (app/host.py sets one per
    core), or the GPUs."""
    devs = jax.devices()
    return devs if devices <= 0 else devs[: min(devices, len(devs))]


def backend(devices: int = 0) -> tuple[str, int]:
    """(platform, number of devices a population is split over) of JAX's default backend."""
    devs = split_devices(devices)
    return devs[0].platform, len(devs)
