"""The packaged DE421 excerpt (``conf/ephemeris/de421_excerpt.npz``) read into a model Ephemeris.

The file is written by ``experiments/make_ephemeris_excerpt.py``; the evaluation lives in
:mod:`sombrero_jax.model.ephemeris`.
"""

from __future__ import annotations

import functools
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ..model.ephemeris import Chebyshev, Ephemeris, make_ephemeris
from .paths import CONF_DIR

DEFAULT_PATH = CONF_DIR / "ephemeris" / "de421_excerpt.npz"
SEGMENT_NAMES = ("sun", "emb", "jupiter")
METADATA_KEYS = ("source", "segments", "date_range", "frame", "units")


@functools.lru_cache(maxsize=4)
def load_ephemeris(path: str | Path | None = None) -> Ephemeris:
    """The ephemeris tables in ``path`` (default: the packaged DE421 excerpt), read once per
    path."""
    p = DEFAULT_PATH if path is None else Path(path)
    with np.load(p, allow_pickle=False) as data:
        segments = []
        for name in SEGMENT_NAMES:
            coef = np.asarray(data[f"{name}_coef"], dtype=np.float64)
            if coef.ndim != 3 or coef.shape[1] != 3:
                raise ValueError(f"{p}: {name}_coef has shape {coef.shape}, expected (n, 3, k)")
            segments.append(
                Chebyshev(
                    init_jd=jnp.asarray(float(data[f"{name}_init_jd"]), dtype=jnp.float64),
                    interval_days=jnp.asarray(
                        float(data[f"{name}_interval_days"]), dtype=jnp.float64
                    ),
                    coef=jnp.asarray(coef),
                )
            )
    return make_ephemeris(*segments)


def load_ephemeris_metadata(path: str | Path | None = None) -> dict[str, str]:
    """The provenance strings stored with the tables (source, segment ids, dates, frame, units)."""
    p = DEFAULT_PATH if path is None else Path(path)
    with np.load(p, allow_pickle=False) as data:
        return {k: str(data[k]) for k in METADATA_KEYS if k in data.files}


def ephemeris_span(path: str | Path | None = None) -> tuple[float, float]:
    """(first, last) JD TDB the tables in ``path`` cover (host floats)."""
    eph = load_ephemeris(path)
    return float(eph.jd_min), float(eph.jd_max)
