"""Patched-conic flybys of Jupiter: the published one at the 5.2 AU crossing (MODEL.md section 4)
and the one about Jupiter's real velocity (sky=real)."""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from .constants import GM_JUPITER, V_JUPITER


def turn_angle(v_inf2: jnp.ndarray, r_periapsis: jnp.ndarray) -> jnp.ndarray:
    """Turn angle (rad) of a hyperbolic flyby of Jupiter: 2 asin(1 / (1 + r_p v_inf^2 / GM_J)),
    SI (v_inf^2 m^2/s^2, r_p m)."""
    return 2.0 * jnp.arcsin(1.0 / (1.0 + r_periapsis * v_inf2 / GM_JUPITER))


class Flyby(NamedTuple):
    """A patched-conic flyby about Jupiter's velocity (SI)."""

    vel_out: jnp.ndarray  # (2,) m/s heliocentric after the flyby
    v_inf_in: jnp.ndarray  # (2,) m/s relative to Jupiter before
    v_inf_out: jnp.ndarray  # (2,) m/s relative to Jupiter after
    delta: jnp.ndarray  # rad, turn angle (unsigned)


def patched_conic(vel: jnp.ndarray, v_jup: jnp.ndarray, r_periapsis: jnp.ndarray, side) -> Flyby:
    """Turn v_inf = vel - v_jup (m/s) by side * delta (r_periapsis m; side +1 turns it
    counter-clockwise); |v_inf| is kept."""
    v_in = vel - v_jup
    delta = turn_angle(jnp.sum(v_in**2), r_periapsis)
    c, s = jnp.cos(side * delta), jnp.sin(side * delta)
    v_out = jnp.stack([c * v_in[0] - s * v_in[1], s * v_in[0] + c * v_in[1]])
    return Flyby(v_out + v_jup, v_in, v_out, delta)


def jupiter_flyby(
    pos: jnp.ndarray, vel: jnp.ndarray, r_periapsis: float | jnp.ndarray
) -> jnp.ndarray:
    """Velocity (m/s) after the published flyby: favourable phasing, Jupiter on its circular
    orbit at pos (m), v_rel turned counter-clockwise; vel (m/s), r_periapsis (m)."""
    r = jnp.sqrt(pos[0] ** 2 + pos[1] ** 2)
    v_jup = V_JUPITER * jnp.stack([-pos[1], pos[0]]) / r
    return patched_conic(vel, v_jup, r_periapsis, 1.0).vel_out
