"""Analytic Jupiter gravity assist at the 5.2 AU crossing (MODEL.md section 4)."""

from __future__ import annotations

import jax.numpy as jnp

from .constants import GM_JUPITER, V_JUPITER


def jupiter_flyby(
    pos: jnp.ndarray, vel: jnp.ndarray, r_periapsis: float | jnp.ndarray
) -> jnp.ndarray:
    """Velocity (m/s) after an unpowered flyby with favourable phasing.

    pos, vel: heliocentric position (m) and velocity (m/s), shape (2,);
    r_periapsis: flyby periapsis radius (m). v_rel is turned counter-clockwise.
    """
    r = jnp.sqrt(pos[0] ** 2 + pos[1] ** 2)
    v_jup = V_JUPITER * jnp.stack([-pos[1], pos[0]]) / r
    v_rel = vel - v_jup
    delta = 2.0 * jnp.arcsin(1.0 / (1.0 + r_periapsis * jnp.sum(v_rel**2) / GM_JUPITER))
    c, s = jnp.cos(delta), jnp.sin(delta)
    turned = jnp.stack([c * v_rel[0] - s * v_rel[1], s * v_rel[0] + c * v_rel[1]])
    return turned + v_jup
