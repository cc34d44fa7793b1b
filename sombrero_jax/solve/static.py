"""The static layout of an evaluation: what fixes array shapes and the compiled program
(a jit key)."""

from __future__ import annotations

from dataclasses import dataclass

from ..model.genome import Layout

DEFAULT_LANES = 128  # lane-pool width per CPU device (solver.lanes)
DT0 = 1e-3  # TU, the first step both solver paths try


@dataclass(frozen=True)
class Static:
    """Everything that fixes array shapes / the compiled program.

    fast: solve with the lane pool (solve/batch.py; false: vmap of diffeqsolve,
    solve/diffrax_path.py); lanes: its largest width per device (a share of n genomes uses
    min(lanes, max(MIN_LANES, n // 16)), solve/batch.py); devices: CPU devices to split a
    population over (0 = all).
    """

    layout: Layout = Layout()
    n_save: int = 512
    max_steps: int = 20000
    fast: bool = True
    lanes: int = DEFAULT_LANES
    devices: int = 0
