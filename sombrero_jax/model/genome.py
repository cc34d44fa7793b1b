"""Flat genome layout (MODEL.md section 3); genome files are read and written by app/files.py.

A genome is ``[C3, launch_angle, mu_pp, layer_1, ..., layer_out]`` where each
layer is its bias vector (n_out) followed by its weight matrix (n_out x n_in,
row-major: row j holds the incoming weights of neuron j). A *node* is one
neuron: its bias and its weight row, which are not contiguous in the layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Iterator

    import jax

N_INITIAL = 3  # C3 (km^2/s^2), launch angle (rad), mu_pp
LAUNCH_GENES = ("C3", "launch angle", "mu_pp")  # names of genes 0-2
C3_MAX_KM2_S2 = 400.0  # largest launch C3 (km^2/s^2) a genome or config may ask for
# (lo, hi) of the launch genes: C3 (km^2/s^2), launch angle (rad), mu_pp (whose upper end is
# 1 - mu_s, not 1: the structure takes mu_s of the launch mass)
LAUNCH_GENE_BOUNDS = ((0.0, C3_MAX_KM2_S2), (-math.pi, math.pi), (0.0, 1.0))
N_INPUTS = 4
N_OUTPUTS = 2
# controller.inputs -> the network's number of inputs: "published" = r, polar angle / 2 pi,
# flight-path angle, |v| / v_E; "phasing" (sky=real) appends sin and cos of Jupiter's ecliptic
# longitude minus the craft's polar angle (model/dynamics.py phasing_inputs)
INPUT_SETS = {"published": N_INPUTS, "phasing": N_INPUTS + 2}
N_INPUTS_PHASING = INPUT_SETS["phasing"]
# sky=real appends mission genes after the network genes (the network's offsets, and so the
# sky=ideal genome files, are unchanged): launch day (days after mission.launch_window's start),
# flyby periapsis (R_J) and flyby side (the sign of a gene in [-1, 1]: + turns v_inf
# counter-clockwise)
MISSION_GENES = ("launch day", "flyby r_p (R_J)", "flyby side")
N_MISSION = len(MISSION_GENES)


class MissionBox(NamedTuple):
    """Bounds, random-initialisation box and mutation floor of one mission gene (search/)."""

    lo: float
    hi: float
    init_lo: float
    init_hi: float
    floor: float  # below this |gene| a mutation step is floor * N(0, sigma) (search/ga.py)


class GenomeError(ValueError):
    """A genome file or array that does not fit the controller layout."""


@dataclass(frozen=True)
class Layout:
    """Static shape of the controller: hashable, used as a jit cache key."""

    hidden_width: int = 20
    n_hidden_layers: int = 0
    n_inputs: int = N_INPUTS
    n_outputs: int = N_OUTPUTS
    n_mission: int = 0  # mission genes after the network (N_MISSION under sky=real, else 0)

    @property
    def inputs(self) -> str:
        """The input set (controller.inputs) of n_inputs."""
        return next((k for k, v in INPUT_SETS.items() if v == self.n_inputs), "custom")

    @property
    def layer_sizes(self) -> tuple[tuple[int, int], ...]:
        """(n_in, n_out) of every Linear layer, input to output."""
        h = self.hidden_width
        sizes = [(self.n_inputs, h)] + [(h, h)] * self.n_hidden_layers + [(h, self.n_outputs)]
        return tuple(sizes)

    @property
    def length(self) -> int:
        return self.network_end + self.n_mission

    @property
    def network_end(self) -> int:
        """Index one past the last network gene (= the first mission gene)."""
        return N_INITIAL + sum(o + o * i for i, o in self.layer_sizes)

    @property
    def n_nodes(self) -> int:
        return sum(o for _, o in self.layer_sizes)

    @cached_property
    def layer_offsets(self) -> tuple[int, ...]:
        offs, k = [], N_INITIAL
        for i, o in self.layer_sizes:
            offs.append(k)
            k += o + o * i
        return tuple(offs)

    @cached_property
    def node_index(self) -> np.ndarray:
        """(n_nodes, 1 + max_fan_in) gene indices of each neuron: bias, then its weights.

        Rows of neurons with a smaller fan-in are padded with -1.
        """
        width = 1 + max(i for i, _ in self.layer_sizes)
        rows = []
        for (n_in, n_out), off in zip(self.layer_sizes, self.layer_offsets):
            for j in range(n_out):
                w0 = off + n_out + j * n_in
                row = [off + j] + list(range(w0, w0 + n_in))
                rows.append(row + [-1] * (width - len(row)))
        return np.asarray(rows, dtype=np.int32)

    @cached_property
    def gene_node(self) -> np.ndarray:
        """(length,) node id of every gene; -1 for the initial-condition and mission genes."""
        out = np.full(self.length, -1, dtype=np.int32)
        for n, row in enumerate(self.node_index):
            out[row[row >= 0]] = n
        return out

    @cached_property
    def fan_in(self) -> np.ndarray:
        """(length,) fan-in of the layer each network gene belongs to (0 for initial and mission
        genes)."""
        out = np.zeros(self.length, dtype=np.int32)
        for (n_in, n_out), off in zip(self.layer_sizes, self.layer_offsets):
            out[off : off + n_out + n_out * n_in] = n_in
        return out


def split_layers(
    layout: Layout, genome: np.ndarray | jax.Array
) -> Iterator[tuple[np.ndarray | jax.Array, np.ndarray | jax.Array]]:
    """Yield (bias (n_out,), weight (n_out, n_in)) of each layer from a flat genome
    (numpy or jax)."""
    for (n_in, n_out), off in zip(layout.layer_sizes, layout.layer_offsets):
        b = genome[..., off : off + n_out]
        w = genome[..., off + n_out : off + n_out + n_out * n_in]
        yield b, w.reshape(w.shape[:-1] + (n_out, n_in))
