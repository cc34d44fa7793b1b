"""The metrics of the 3D dynamics (mission.dynamics=3d) that differ from the planar ones: the
published (sky=ideal) flyby in 3D, the exit asymptote in longitude and latitude, the launch
asymptote's declination (DLA), the out-of-plane report fields. model/metrics.py calls these where
the state has 11 components (its real-sky encounter and flyby branch on the state size itself).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from .constants import AU, GM_SUN, R_JUPITER, V_EARTH, V_JUPITER
from .dynamics import launch_genes
from .dynamics3d import POS, VEL
from .fitness import REL_TOL_5P2
from .flyby import patched_conic_3d, turn_angle
from .sky import (
    body_state_3d,
    exit_direction_3d,
    mission_genes,
)
from .space import angle_between, direction_of, dla_rla_deg, inclination_deg, space_genes

if TYPE_CHECKING:
    from .params import ModelParams


def to_si_3d(y: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Position (m) and velocity (m/s) (..., 3) of a scaled 3D state."""
    return y[..., POS] * AU, y[..., VEL] * V_EARTH


def radius_3d(y: jnp.ndarray) -> jnp.ndarray:
    """|position| (AU) of scaled 3D states (..., 11)."""
    return jnp.sqrt(jnp.sum(y[..., POS] ** 2, axis=-1))


class FlybyOutcome(NamedTuple):
    """The encounter, flyby and report fields of a thrust phase (SI unless stated): what
    model/metrics.py's real-sky flyby and ideal_flyby_3d return."""

    reached: jnp.ndarray  # sky=real JGA: the SOI was entered; else the 5.2 AU event fired
    do_flyby: jnp.ndarray
    t_coast0: jnp.ndarray  # TU, start of the closed-form coast to r_target
    pos_post: jnp.ndarray  # (2,) m ((3,) in 3D), its state (after the flyby)
    vel_post: jnp.ndarray  # (2,) m/s ((3,) in 3D)
    speed_enc: jnp.ndarray  # m/s, heliocentric speed entering the flyby (end of thrust without)
    extra: dict  # Metrics fields of the sky and the flyby


def ideal_sky_fields(params: ModelParams, yf, do_flyby) -> dict:
    """The real-sky Metrics fields under sky=ideal: no dates or ephemeris positions; Jupiter (the
    published model's) where the craft crosses 5.2 AU; r_p of the published flyby."""
    nan = jnp.nan
    return dict(
        launch_jd=nan,
        flyby_jd=nan,
        earth_position_at_launch_AU=jnp.full(2, nan),
        jupiter_position_at_flyby_AU=jnp.where(do_flyby, yf[0:2], nan),
        closest_approach_jupiter_AU=nan,
        r_p_RJ=jnp.where(do_flyby, params.flyby_rp_RJ, nan),
    )


def ideal_flyby_3d(params: ModelParams, tf, yf, event_out) -> FlybyOutcome:
    """sky=ideal: the published flyby at the 5.2 AU event (Jupiter on its circular orbit in the
    ecliptic at the craft's position, v_Jup = V_J z_hat x r_hat), turned in 3D with the B-plane
    angle 0: in the plane the published counter-clockwise turn."""
    nan = jnp.nan
    pos, vel = to_si_3d(yf)
    r_f_AU = radius_3d(yf)
    reached = event_out & (r_f_AU >= params.r_jupiter_AU * (1.0 - REL_TOL_5P2))
    do_flyby = reached & (params.flyby > 0.5)
    rho = jnp.sqrt(pos[0] ** 2 + pos[1] ** 2)
    v_jup = V_JUPITER * jnp.stack([-pos[1], pos[0], 0.0 * pos[2]]) / rho
    rp = params.flyby_rp_RJ * R_JUPITER
    fb = patched_conic_3d(vel, v_jup, rp, jnp.zeros(()))
    v2 = jnp.sum(fb.v_inf_in**2)
    extra = dict(
        **ideal_sky_fields(params, yf, do_flyby),
        v_inf_jupiter_ms=jnp.where(do_flyby, jnp.sqrt(v2), nan),
        turn_angle_deg=jnp.where(do_flyby, jnp.degrees(turn_angle(v2, rp)), nan),
        bplane_angle_deg=jnp.where(do_flyby, 0.0, nan),
        jupiter_z_at_flyby_AU=jnp.where(do_flyby, 0.0, nan),
        aim_miss_RJ=nan,
    )
    return FlybyOutcome(
        reached,
        do_flyby,
        tf,
        pos,
        jnp.where(do_flyby, fb.vel_out, vel),
        jnp.sqrt(jnp.sum(vel**2)),
        extra,
    )


class Exit3D(NamedTuple):
    """The exit asymptote and the launch asymptote of a 3D trajectory (Metrics fields)."""

    exit_lon_rad: jnp.ndarray
    angle_to_nose_deg: jnp.ndarray
    in_cone: jnp.ndarray
    fields: dict  # the Metrics fields of the 3D dynamics


def exit_and_launch_3d(params: ModelParams, genome, ys, valid, pos_post, vel_post) -> Exit3D:
    """The outgoing asymptote's longitude, latitude and angle to the nose; the exit cone about
    (mission.exit_longitude_deg, mission.exit_latitude_deg) as a 3D angle (sky=real); the launch
    excess' declination gene, DLA and RLA (sky=real: in Earth's equator of J2000); the
    inclination after the flyby; the largest |z| of the thrust phase."""
    nan = jnp.nan
    ex = exit_direction_3d(pos_post, vel_post, GM_SUN)
    dec = space_genes(params, genome).dec_rad
    z_max = jnp.max(jnp.where(valid, jnp.abs(ys[:, 2]), 0.0))
    fields = dict(
        exit_latitude_deg=ex.latitude_deg,
        inclination_deg=inclination_deg(pos_post, vel_post),
        z_max_AU=z_max,
        launch_dec_deg=jnp.degrees(dec),
    )
    if params.sky is None:
        fields.update(
            exit_offset_deg=nan, launch_dla_deg=nan, launch_rla_deg=nan, in_dla_limit=True
        )
        return Exit3D(jnp.radians(ex.longitude_deg), ex.angle_to_nose_deg, True, fields)
    sky, sp = params.sky, params.space
    axis = direction_of(sky.exit_lon_rad, sp.exit_lat_rad)
    off = angle_between(ex.direction, axis)
    in_cone = jnp.isnan(sky.exit_lon_rad) | (off <= sky.exit_cone_rad)
    jd0 = mission_genes(sky, genome).launch_jd
    _, v_earth = body_state_3d(sky, "emb", jd0)
    excess = ys[0, VEL] - v_earth
    dla, rla = dla_rla_deg(excess)
    c3_zero = launch_genes(params, genome)[0] <= 0.0  # no launch asymptote
    dla, rla = jnp.where(c3_zero, nan, dla), jnp.where(c3_zero, nan, rla)
    in_dla = jnp.isnan(sp.dla_max_rad) | c3_zero | (jnp.abs(jnp.radians(dla)) <= sp.dla_max_rad)
    fields.update(
        exit_offset_deg=jnp.where(jnp.isnan(sky.exit_lon_rad), nan, jnp.degrees(off)),
        launch_dla_deg=dla,
        launch_rla_deg=rla,
        in_dla_limit=in_dla,
    )
    return Exit3D(jnp.radians(ex.longitude_deg), ex.angle_to_nose_deg, in_cone, fields)
