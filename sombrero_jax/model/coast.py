"""Closed-form Keplerian coast to the target radius (MODEL.md section 5)."""

from __future__ import annotations

import jax.numpy as jnp

from .constants import GM_SUN


def specific_energy(pos: jnp.ndarray, vel: jnp.ndarray) -> jnp.ndarray:
    """Specific orbital energy (J/kg) of a heliocentric state in SI units."""
    r = jnp.sqrt(jnp.sum(pos**2))
    return 0.5 * jnp.sum(vel**2) - GM_SUN / r


def hyperbolic_time_to_radius(
    pos: jnp.ndarray, vel: jnp.ndarray, r_target: float | jnp.ndarray
) -> jnp.ndarray:
    """Time of flight (s) from the state (pos m, vel m/s, (2,) or (3,)) to radius r_target (m),
    outbound.

    Uses the hyperbolic Kepler equation M = e sinh F - F; an inbound state first
    passes perihelion. Returns inf for a bound (or parabolic) orbit.
    """
    mu = GM_SUN
    r = jnp.sqrt(jnp.sum(pos**2))
    energy = specific_energy(pos, vel)
    hyperbolic = energy > 0.0
    en = jnp.where(hyperbolic, energy, 1.0)
    a = mu / (2.0 * en)  # |semi-major axis|
    if pos.shape[-1] == 3:  # |r x v| (mission.dynamics=3d); the planar expression in the plane
        h2 = jnp.sum(jnp.cross(pos, vel) ** 2)
    else:
        h2 = (pos[0] * vel[1] - pos[1] * vel[0]) ** 2
    e = jnp.sqrt(1.0 + 2.0 * en * h2 / mu**2)
    rdot_sign = jnp.where(jnp.sum(pos * vel) >= 0.0, 1.0, -1.0)

    def anomaly(rr):
        return jnp.arccosh(jnp.maximum((1.0 + rr / a) / e, 1.0))

    f0 = rdot_sign * anomaly(r)
    f1 = anomaly(r_target)
    mean = lambda f: e * jnp.sinh(f) - f  # noqa: E731
    tof = (mean(f1) - mean(f0)) * jnp.sqrt(a**3 / mu)
    return jnp.where(hyperbolic & (r < r_target), tof, jnp.where(hyperbolic, 0.0, jnp.inf))
