"""Launch model and mass budget (MODEL.md section 1)."""

from __future__ import annotations

import jax.numpy as jnp

from .constants import V_EARTH


def launch_mass(c3: jnp.ndarray, m0_max: jnp.ndarray, gamma: jnp.ndarray) -> jnp.ndarray:
    """Launch mass m0 (kg) for C3 (km^2/s^2): m0 = m0_max exp(-gamma C3)."""
    return m0_max * jnp.exp(-gamma * c3)


def initial_state(c3: jnp.ndarray, launch_angle: jnp.ndarray) -> jnp.ndarray:
    """Scaled (x, y, vx, vy) at 1 AU: v_inf = sqrt(C3) km/s rotated by the launch angle,
    plus v_E."""
    v_inf = jnp.sqrt(jnp.maximum(c3, 0.0)) * 1000.0 / V_EARTH
    return jnp.stack(
        [1.0, 0.0, -jnp.sin(launch_angle) * v_inf, jnp.cos(launch_angle) * v_inf + 1.0]
    )
