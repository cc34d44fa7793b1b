"""Patched-conic flybys of Jupiter: the published one at the 5.2 AU crossing (MODEL.md section 4),
the one about Jupiter's real velocity (sky=real) and its 3D form (mission.dynamics=3d), turned
about an axis set by a B-plane angle."""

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

    vel_out: jnp.ndarray  # (2,) m/s heliocentric after the flyby ((..., 3) from patched_conic_3d)
    v_inf_in: jnp.ndarray  # (2,) m/s relative to Jupiter before ((..., 3) in 3D)
    v_inf_out: jnp.ndarray  # (2,) m/s relative to Jupiter after ((..., 3) in 3D)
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


# --- the 3D flyby (mission.dynamics=3d) ------------------------------------------------------


def _unit(a: jnp.ndarray) -> jnp.ndarray:
    return a / jnp.sqrt(jnp.sum(a * a, axis=-1, keepdims=True))


def _cross(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    return jnp.cross(a, b, axis=-1)


def bplane_frame(v_inf_in: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """The B-plane frame (S, T, R), unit vectors (..., 3), of the incoming v_inf (..., 3) in the
    ecliptic J2000 frame: S = v_inf_in / |v_inf_in|, T = S x k / |S x k| with k the ecliptic
    north (0, 0, 1), R = S x T. (S, T, R) is right-handed; T lies in the ecliptic plane and, for
    an approach in the ecliptic plane, R = -k (south). An approach along the ecliptic poles
    (|S x k| < 1e-12) takes T = S x x_hat / |S x x_hat| instead (x_hat the vernal equinox)."""
    s = _unit(v_inf_in)
    north = jnp.zeros_like(s).at[..., 2].set(1.0)
    equinox = jnp.zeros_like(s).at[..., 0].set(1.0)
    t_north = _cross(s, north)
    polar = jnp.sqrt(jnp.sum(t_north * t_north, axis=-1, keepdims=True)) < 1e-12
    t = _unit(jnp.where(polar, _cross(s, equinox), t_north))
    return s, t, _cross(s, t)


def patched_conic_3d(
    vel: jnp.ndarray, v_jup: jnp.ndarray, r_periapsis: jnp.ndarray, theta_B: jnp.ndarray
) -> Flyby:
    """The 3D patched-conic flyby: v_inf = vel - v_jup ((..., 3) m/s, ecliptic J2000) turned by
    delta = turn_angle(|v_inf|^2, r_periapsis) (r_periapsis m), |v_inf| kept.

    theta_B (rad) is the B-plane angle of the aim point: the B vector (from Jupiter to where the
    incoming asymptote crosses the B-plane) points along B_hat = cos(theta_B) T + sin(theta_B) R
    of bplane_frame (measured from T towards R). Jupiter pulls the craft towards -B_hat, so

        v_inf_out = |v_inf| (cos(delta) S - sin(delta) B_hat),

    a rotation by +delta about the flyby's angular momentum axis B_hat x S = sin(theta_B) T -
    cos(theta_B) R. For an approach in the ecliptic plane (R = -k): theta_B = 0 is the axis +k,
    the planar counter-clockwise turn (patched_conic side +1, the aim point on the right of the
    approach seen from the north); theta_B = pi is the axis -k, side -1; theta_B = pi / 2 (aim
    point to the south, along R) turns v_inf northwards, theta_B = -pi / 2 southwards.
    """
    v_in = vel - v_jup
    v2 = jnp.sum(v_in * v_in, axis=-1)
    delta = turn_angle(v2, r_periapsis)
    s, t, r = bplane_frame(v_in)
    tb = jnp.asarray(theta_B)[..., None]
    b_hat = jnp.cos(tb) * t + jnp.sin(tb) * r
    d = delta[..., None]
    v_out = jnp.sqrt(v2)[..., None] * (jnp.cos(d) * s - jnp.sin(d) * b_hat)
    return Flyby(v_out + v_jup, v_in, v_out, delta)


def aim_miss(r_rel: jnp.ndarray, v_inf_in: jnp.ndarray, r_periapsis, theta_B) -> jnp.ndarray:
    """Distance (m) in the B-plane between where the approach aims and where the flyby's genes
    put the aim point: r_rel (..., 3) m, the craft's position relative to Jupiter at the SOI
    entry; v_inf_in (..., 3) m/s. The approach's B vector is taken on the straight line through
    r_rel along v_inf_in (B = r_rel - (r_rel . S) S); the genes' aim point is b (cos(theta_B) T +
    sin(theta_B) R) with the impact parameter b = r_p sqrt(1 + 2 GM_J / (r_p v_inf^2)) of the
    periapsis r_periapsis (m). The patched conic flies the genes' flyby from any SOI entry: this
    is the targeting a navigation correction before the encounter has to supply."""
    s, t, r = bplane_frame(v_inf_in)
    b_app = r_rel - jnp.sum(r_rel * s, axis=-1, keepdims=True) * s
    v2 = jnp.sum(v_inf_in * v_inf_in, axis=-1)
    b = r_periapsis * jnp.sqrt(1.0 + 2.0 * GM_JUPITER / (r_periapsis * v2))
    tb = jnp.asarray(theta_B)[..., None]
    b_gene = b[..., None] * (jnp.cos(tb) * t + jnp.sin(tb) * r)
    return jnp.sqrt(jnp.sum((b_app - b_gene) ** 2, axis=-1))
