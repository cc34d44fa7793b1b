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
    def dynamics(self) -> str:
        """The dynamics the layout's controller steers (mission.dynamics): "planar" here."""
        return "planar"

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
        """Index one past the last network gene (the planar layout's first mission gene)."""
        return N_INITIAL + sum(o + o * i for i, o in self.layer_sizes)

    @property
    def mission_start(self) -> int:
        """Index of the first mission gene (the launch-day gene under sky=real)."""
        return self.length - self.n_mission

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


# mission.dynamics=3d (model/dynamics3d.py): the network reads two more inputs after the planar
# ones (after the phasing inputs where present), z / r (the sine of the ecliptic latitude) and
# v_z / |v| (the sine of the velocity's elevation above the ecliptic), and has a third output,
# the out-of-plane thrust angle beta. The planar Layout and its genome lengths are unchanged.
DYNAMICS = ("planar", "3d")
# the 3D genome has one launch gene more, between the network and the mission genes: the angle
# (rad) of the launch excess out of Earth's orbit plane (model/dynamics3d.py launch_direction)
LAUNCH_DEC_GENE = "launch declination (rad)"
# under 3d the third mission gene is the flyby's B-plane angle (rad, model/flyby.py
# patched_conic_3d) in place of the planar side gene
MISSION_GENES_3D = ("launch day", "flyby r_p (R_J)", "flyby B-plane angle (rad)")
N_INPUTS_OUT_OF_PLANE = 2
# inputs appended to each planar input set: z / r, v_z / |v|, and under phasing a third, where
# Jupiter is in its inclination cycle (sin(Jupiter's longitude - its node), model/dynamics3d.py)
OUT_OF_PLANE_INPUTS = {"published": N_INPUTS_OUT_OF_PLANE, "phasing": N_INPUTS_OUT_OF_PLANE + 1}
N_OUTPUTS_3D = N_OUTPUTS + 1
INPUT_SETS_3D = {k: v + OUT_OF_PLANE_INPUTS[k] for k, v in INPUT_SETS.items()}


@dataclass(frozen=True)
class Layout3D(Layout):
    """Static shape of the controller of the 3D dynamics (a jit key distinct from every planar
    Layout: dataclass equality compares the class).

    The genome is ``[C3, launch_angle, mu_pp, layers..., launch declination, mission genes]``:
    the first layer's fan-in (n_inputs) and the output layer's width (n_outputs) grow, and one
    launch gene (LAUNCH_DEC_GENE, at ``dec_gene`` = network_end) sits before the mission genes,
    which stay the last n_mission (the third is the B-plane angle, MISSION_GENES_3D).
    """

    n_inputs: int = INPUT_SETS_3D["published"]
    n_outputs: int = N_OUTPUTS_3D

    @property
    def dynamics(self) -> str:
        return "3d"

    @property
    def inputs(self) -> str:
        """The input set (its planar inputs, then the out-of-plane ones, OUT_OF_PLANE_INPUTS)."""
        return next((k for k, v in INPUT_SETS_3D.items() if v == self.n_inputs), "custom")

    @property
    def length(self) -> int:
        return self.network_end + 1 + self.n_mission

    @property
    def dec_gene(self) -> int:
        """Index of the launch-declination gene."""
        return self.network_end

    @property
    def n_planar_inputs(self) -> int:
        """Inputs before the out-of-plane ones (those of the planar input set)."""
        name = self.inputs
        return INPUT_SETS[name] if name in INPUT_SETS else self.n_inputs - N_INPUTS_OUT_OF_PLANE


def layout_3d_of(planar: Layout) -> Layout3D:
    """The 3D layout with the planar layout's width, depth, input set and mission genes."""
    return Layout3D(
        hidden_width=planar.hidden_width,
        n_hidden_layers=planar.n_hidden_layers,
        n_inputs=INPUT_SETS_3D.get(planar.inputs, planar.n_inputs + N_INPUTS_OUT_OF_PLANE),
        n_outputs=planar.n_outputs + 1,
        n_mission=planar.n_mission,
    )


def side_to_bplane(side_gene):
    """The B-plane angle (rad) of a planar flyby side gene: side +1 (gene >= 0) is theta_B = 0,
    side -1 is theta_B = pi (model/flyby.py patched_conic_3d)."""
    return np.where(np.asarray(side_gene) >= 0.0, 0.0, np.pi)


def embed_planar_genome(planar: Layout, genome: np.ndarray) -> np.ndarray:
    """A genome of layout_3d_of(planar) that flies the planar genome's controller: zero weights
    from the out-of-plane inputs and a zero beta neuron (beta = 0), launch declination 0, the
    side gene as its B-plane angle (side_to_bplane), every other gene copied.
    ``genome`` (..., planar.length) -> (..., layout_3d_of(planar).length), numpy."""
    g = np.asarray(genome, dtype=np.float64)
    spatial = layout_3d_of(planar)
    out = np.zeros(g.shape[:-1] + (spatial.length,))
    out[..., :N_INITIAL] = g[..., :N_INITIAL]
    layers = zip(split_layers(planar, g), spatial.layer_sizes, spatial.layer_offsets)
    for (b, w), (n_in, n_out), off in layers:
        w3 = np.zeros(w.shape[:-2] + (n_out, n_in))
        w3[..., : w.shape[-2], : w.shape[-1]] = w
        out[..., off : off + b.shape[-1]] = b
        out[..., off + n_out : off + n_out + n_out * n_in] = w3.reshape(w3.shape[:-2] + (-1,))
    out[..., spatial.mission_start :] = g[..., planar.network_end :]
    if planar.n_mission:
        out[..., -1] = side_to_bplane(g[..., -1])
    return out
