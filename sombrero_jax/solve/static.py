"""The static layout of an evaluation: what fixes array shapes and the compiled program
(a jit key)."""

from __future__ import annotations

from dataclasses import dataclass

from ..model.genome import N_MISSION, Layout

SKIES = ("ideal", "real")  # mission.sky

DEFAULT_LANES = 128  # lane-pool width per CPU device (solver.lanes)
DEFAULT_BUCKET = 1024  # genomes per compiled evaluator call (solver.bucket; docs/performance.md)
DT0 = 1e-3  # TU, the first step both solver paths try


@dataclass(frozen=True)
class Static:
    """Everything that fixes array shapes / the compiled program.

    fast: solve with the lane pool (solve/batch.py; false: vmap of diffeqsolve,
    solve/diffrax_path.py); lanes: its largest width per device (solve/batch.py:pool_width);
    devices: CPU devices to split a population over (0 = all); bucket: genomes per compiled
    call (a population of any size is padded to a multiple of it and evaluated bucket by
    bucket, so that one compile serves every population size; the published path uses
    chunks of at most solve/batch.py:PUBLISHED_BUCKET).
    """

    layout: Layout = Layout()
    n_save: int = 512
    max_steps: int = 20000
    fast: bool = True
    lanes: int = DEFAULT_LANES
    devices: int = 0
    bucket: int = DEFAULT_BUCKET
    sky: str = "ideal"

    def __post_init__(self) -> None:
        want = N_MISSION if self.sky == "real" else 0
        if self.sky not in SKIES or self.layout.n_mission != want:
            raise ValueError(
                f"Static(sky={self.sky!r}) needs a layout with n_mission={want} "
                f"(got {self.layout.n_mission}); sky is one of {SKIES}"
            )
        if self.layout.inputs == "phasing" and self.sky != "real":
            raise ValueError("Static: a controller.inputs=phasing layout needs sky='real'")


def check_sky(static: Static, params) -> None:
    """Refuse parameters of the other sky (``params.sky`` is None exactly under sky=ideal)."""
    if (params.sky is None) != (static.sky == "ideal"):
        raise ValueError(
            f"Static(sky={static.sky!r}) with ModelParams.sky "
            f"{'unset' if params.sky is None else 'set'}: build both from the same config"
        )
