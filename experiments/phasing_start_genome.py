"""Write a controller.inputs=phasing start genome from a published-input (4-input) genome file.

The two new input columns of the input layer get small weights N(0, sigma^2) (seeded); the rest of
the network is the file's, and the mission genes are appended as mode=window pads a sky=ideal
genome (launch day 0, r_p = mission.flyby_rp_min_RJ, side +1). Zero weights would stay zero: the
GA's mutation is multiplicative (search/ga.py mutate). Used by docs/windows.md (phasing
inputs) to start a phasing map from the same network as a published-input one:

    python experiments/phasing_start_genome.py OUT.json [--genome cold_jga.json] [--sigma 0.01]
"""

from __future__ import annotations

import argparse

import numpy as np

from sombrero_jax import load_config
from sombrero_jax.app.adapters import layout_of
from sombrero_jax.app.files import load_genome, save_genome
from sombrero_jax.app.paths import CONF_DIR
from sombrero_jax.model.genome import Layout


def widen(genome: np.ndarray, extra: np.ndarray) -> np.ndarray:
    """A 4-input network genome with the (hidden_width, 2) input weights ``extra`` inserted."""
    (n_in, n_out), off = Layout().layer_sizes[0], Layout().layer_offsets[0]
    w = genome[off + n_out : off + n_out + n_out * n_in].reshape(n_out, n_in)
    w6 = np.concatenate([w, extra], axis=1).ravel()
    return np.concatenate([genome[: off + n_out], w6, genome[off + n_out + n_out * n_in :]])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--genome", default=str(CONF_DIR / "genomes" / "cold_jga.json"))
    ap.add_argument("--case", default="jga")
    ap.add_argument("--sigma", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    g4, _ = load_genome(a.genome, Layout())
    extra = a.sigma * np.random.default_rng(a.seed).standard_normal((Layout().hidden_width, 2))
    cfg = load_config(
        a.case,
        [
            "mission.sky=real",
            "mission.launch_window=[2030-01-01,2031-02-01]",
            "controller.inputs=phasing",
        ],
    )
    mission = [0.0, float(cfg.mission.flyby_rp_min_RJ), 1.0]
    g6 = np.concatenate([widen(g4, extra), mission])
    note = f"{a.genome} with phasing input weights N(0, {a.sigma}^2) (seed {a.seed})"
    save_genome(a.out, g6, layout_of(cfg), case=a.case, note=note)
    print(f"wrote {a.out}: {g6.size} genes ({note})")


if __name__ == "__main__":
    main()
