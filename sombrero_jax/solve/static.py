"""The static layout of an evaluation: what fixes array shapes and the compiled program
(a jit key)."""

from __future__ import annotations

from dataclasses import dataclass

from ..model.dynamics import POWER_FORMS
from ..model.genome import N_MISSION, Layout
from .devices import AUTO, CPU, backend, check_setting, resolve

SKIES = ("ideal", "real")  # mission.sky

DEFAULT_LANES = CPU.lanes  # lane-pool width per CPU device (solver.lanes=auto on a CPU)
# genomes per compiled evaluator call (solver.bucket=auto on a CPU; docs/performance.md)
DEFAULT_BUCKET = CPU.bucket
DT0 = 1e-3  # TU, the first step both solver paths try


@dataclass(frozen=True)
class Static:
    """Everything that fixes array shapes / the compiled program.

    fast: solve with the lane pool (solve/batch.py; false: vmap of diffeqsolve,
    solve/diffrax_path.py); lanes: its largest width per device (solve/batch.py:pool_width);
    devices: devices of the backend to split a population over (0 = all: the CPU devices, or
    the GPUs); bucket: genomes per compiled call (a population of any size is padded to a
    multiple of it and evaluated bucket by bucket, so that one compile serves every population
    size; the published path uses chunks of at most solve/batch.py:PUBLISHED_BUCKET).

    lanes and bucket may be given as "auto" (solver.lanes=auto, solver.bucket=auto): they are
    resolved here, once, for JAX's default backend and the devices the population is split over
    (solve/devices.py:resolve; the backend starts if it had not). A Static therefore always holds
    integers, and an auto Static equals (and is the same jit key as) the one with the integers it
    resolved to: 128 and 1024 on a CPU.

    power_form: how the fast path's programs compute P(r) / P0 = r^-kappa (model/dynamics.py
    POWER_FORMS): "general" for any kappa, or "kappa=1.5", r^-1.5 alone, ~11 % faster per
    lane-step with bitwise the same metrics at kappa = 1.5 (app/adapters.py:static_of picks it
    for spacecraft.kappa = 1.5; evaluate_batch refuses parameters with another kappa).
    """

    layout: Layout = Layout()
    n_save: int = 512
    max_steps: int = 20000
    fast: bool = True
    lanes: int = DEFAULT_LANES  # or "auto"
    devices: int = 0
    bucket: int = DEFAULT_BUCKET  # or "auto"
    sky: str = "ideal"
    power_form: str = "general"

    def __post_init__(self) -> None:
        if self.power_form not in POWER_FORMS:
            raise ValueError(
                f"Static(power_form={self.power_form!r}): must be one of {POWER_FORMS}"
            )
        check_setting("lanes", self.lanes)
        check_setting("bucket", self.bucket)
        lanes, bucket = self.lanes, self.bucket
        if AUTO in (lanes, bucket):
            lanes, bucket = resolve(lanes, bucket, *backend(self.devices))
        object.__setattr__(self, "lanes", int(lanes))  # frozen: set once, here (plain ints)
        object.__setattr__(self, "bucket", int(bucket))
        want = N_MISSION if self.sky == "real" else 0
        if self.sky not in SKIES or self.layout.n_mission != want:
            raise ValueError(
                f"Static(sky={self.sky!r}) needs a layout with n_mission={want} "
                f"(got {self.layout.n_mission}); sky is one of {SKIES}"
            )
        if self.layout.inputs == "phasing" and self.sky != "real":
            raise ValueError("Static: a controller.inputs=phasing layout needs sky='real'")


def check_power_form(static: Static, params) -> None:
    """Refuse concrete parameters whose kappa the program's power form cannot evaluate (traced
    ones pass: the program then gives NaN power, a failed evaluation, for such a kappa)."""
    if static.power_form != "kappa=1.5":
        return
    try:
        kappa = float(params.kappa)
    except TypeError:  # a tracer (jax's ConcretizationTypeError is a TypeError)
        return
    if kappa != 1.5:
        raise ValueError(
            f"Static(power_form='kappa=1.5') with ModelParams.kappa = {kappa}: "
            "build both from the same config (spacecraft.kappa), or use power_form='general'"
        )


def check_sky(static: Static, params) -> None:
    """Refuse parameters of the other sky (``params.sky`` is None exactly under sky=ideal)."""
    if (params.sky is None) != (static.sky == "ideal"):
        raise ValueError(
            f"Static(sky={static.sky!r}) with ModelParams.sky "
            f"{'unset' if params.sky is None else 'set'}: build both from the same config"
        )
