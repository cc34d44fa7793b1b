"""The mission numbers of the 3D dynamics (mission.dynamics=3d): the launch declination and the
B-plane genes, the launch asymptote in Earth's equatorial frame (DLA, RLA), the orbit's
inclination.

A 3D genome is ``[C3, launch angle, mu_pp, layers..., launch declination, mission genes]``
(model/genome.py Layout3D): the declination gene sits just before the sky=real mission genes
(launch day, r_p, B-plane angle), which stay the genome's last N_MISSION, so that
``sky.mission_genes`` reads them as it does a planar genome (its "side" is the sign of the B-plane
gene there; the 3D flyby reads the angle itself from ``space_genes``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from .ephemeris import OBLIQUITY_J2000
from .genome import N_MISSION

if TYPE_CHECKING:
    from .params import ModelParams

_COS_EPS = math.cos(OBLIQUITY_J2000)
_SIN_EPS = math.sin(OBLIQUITY_J2000)


class SpaceGenes(NamedTuple):
    """The decoded 3D genes of one genome (after the config's fixed values and bounds)."""

    dec_rad: jnp.ndarray  # launch excess out of Earth's orbit plane (+ towards its north normal)
    bplane_rad: jnp.ndarray  # the flyby's B-plane angle (sky=real; 0 under sky=ideal)


def dec_gene_index(params: ModelParams) -> int:
    """Index from the genome's end of the launch-declination gene (-1 under sky=ideal, where a 3D
    genome has no mission genes, -1 - N_MISSION under sky=real)."""
    return -1 - (N_MISSION if params.sky is not None else 0)


def space_genes(params: ModelParams, genome: jnp.ndarray) -> SpaceGenes:
    """Launch declination and B-plane angle of a 3D genome (params.space set)."""
    sp = params.space
    dec = jnp.where(sp.dec_fixed > 0.5, sp.dec_value, genome[dec_gene_index(params)])
    dec = jnp.clip(dec, -sp.dec_max_rad, sp.dec_max_rad)
    if params.sky is None:
        return SpaceGenes(dec, jnp.zeros_like(dec))
    b = jnp.where(sp.bplane_fixed > 0.5, sp.bplane_value, genome[-1])
    return SpaceGenes(dec, jnp.clip(b, sp.bplane_lo_rad, sp.bplane_hi_rad))


def ecliptic_to_equatorial(v: jnp.ndarray) -> jnp.ndarray:
    """(..., 3) ecliptic-J2000 vectors in Earth's mean equator and equinox of J2000 (the inverse of
    ephemeris.equatorial_to_ecliptic)."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return jnp.stack([x, _COS_EPS * y - _SIN_EPS * z, _SIN_EPS * y + _COS_EPS * z], axis=-1)


def dla_rla_deg(direction_ecl: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Declination and right ascension (deg; RLA in [0, 360)) of the launch asymptote along the
    ecliptic direction (..., 3) (any length), in Earth's equatorial frame of J2000."""
    u = ecliptic_to_equatorial(direction_ecl)
    rho = jnp.sqrt(u[..., 0] ** 2 + u[..., 1] ** 2)
    dla = jnp.degrees(jnp.arctan2(u[..., 2], rho))
    rla = jnp.mod(jnp.degrees(jnp.arctan2(u[..., 1], u[..., 0])), 360.0)
    return dla, rla


def inclination_deg(pos: jnp.ndarray, vel: jnp.ndarray) -> jnp.ndarray:
    """Inclination (deg, [0, 180]) to the ecliptic of the orbit through (pos, vel) (..., 3)."""
    h = jnp.cross(pos, vel, axis=-1)
    return jnp.degrees(jnp.arctan2(jnp.sqrt(h[..., 0] ** 2 + h[..., 1] ** 2), h[..., 2]))


def direction_of(lon_rad: jnp.ndarray, lat_rad: jnp.ndarray) -> jnp.ndarray:
    """Unit vector (..., 3) at ecliptic longitude and latitude (rad)."""
    c = jnp.cos(lat_rad)
    return jnp.stack([c * jnp.cos(lon_rad), c * jnp.sin(lon_rad), jnp.sin(lat_rad)], axis=-1)


def angle_between(u: jnp.ndarray, w: jnp.ndarray) -> jnp.ndarray:
    """Angle (rad, [0, pi]) between directions u and w (..., 3), any lengths (atan2 form)."""
    c = jnp.cross(u, w, axis=-1)
    return jnp.arctan2(jnp.sqrt(jnp.sum(c * c, axis=-1)), jnp.sum(u * w, axis=-1))
