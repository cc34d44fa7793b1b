"""The real sky (``mission.sky=real``): launch from Earth's ephemeris state, the Jupiter encounter
at its real position, the patched-conic flyby about its real velocity, the exit direction.

Frame: ecliptic J2000, planar (the x, y of model/ephemeris.py's heliocentric ecliptic vectors);
scaled units as the ODE state (the project's AU, v_E, TU). ODE time t (TU) runs from the launch:
JD(t) = launch JD + t TU / 86400 s. The dynamics themselves (model/dynamics.py) are unchanged:
they are invariant under a rotation of the frame, and the accumulated polar-angle input still
starts at 0 at the launch (it is the angle swept since the launch, not an ecliptic longitude).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp

from . import fastmath
from .constants import MU_SCALED, NOSE_LAT_DEG, NOSE_LON_DEG, TU, V_EARTH
from .ephemeris import DAY_S, heliocentric_ecliptic, planar, to_model_units
from .genome import N_MISSION

if TYPE_CHECKING:
    from .params import SkyParams

N_COAST_GRID = 128  # points of the closed-form coast searched for the encounter
N_ROOT = 32  # bisection steps of the coast encounter time (2^-32 of a grid interval: < 1 ms)
N_KEPLER = 6  # Laguerre-Conway iterations of the universal Kepler equation (from Vallado's guess)
_COS_NOSE_LAT = math.cos(math.radians(NOSE_LAT_DEG))
NOSE_LON_RAD = math.radians(NOSE_LON_DEG)
NOSE_LAT_RAD = math.radians(NOSE_LAT_DEG)
# the nose's unit vector (ecliptic J2000)
NOSE_UNIT = (
    _COS_NOSE_LAT * math.cos(NOSE_LON_RAD),
    _COS_NOSE_LAT * math.sin(NOSE_LON_RAD),
    math.sin(NOSE_LAT_RAD),
)


class MissionGenes(NamedTuple):
    """The decoded mission genes of one genome (after the config's fixed values and bounds)."""

    launch_jd: jnp.ndarray  # JD TDB
    rp_RJ: jnp.ndarray  # flyby periapsis, Jupiter radii
    side: jnp.ndarray  # +1: v_inf turned counter-clockwise, -1: clockwise


def mission_genes(sky: SkyParams, genome: jnp.ndarray) -> MissionGenes:
    """Launch JD, r_p and side from the last N_MISSION genes (clipped to their bounds)."""
    g = jnp.where(sky.mission_fixed > 0.5, sky.mission_value, genome[-N_MISSION:])
    day = jnp.clip(g[0], 0.0, sky.window_days)
    rp = jnp.clip(g[1], sky.rp_min_RJ, sky.rp_max_RJ)
    return MissionGenes(sky.jd_window_start + day, rp, jnp.where(g[2] >= 0.0, 1.0, -1.0))


def jd_at(launch_jd: jnp.ndarray, t_TU: jnp.ndarray) -> jnp.ndarray:
    """JD TDB at ODE time t (TU after the launch)."""
    return launch_jd + t_TU * (TU / DAY_S)


def body_state(sky: SkyParams, body: str, jd: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Planar heliocentric position (AU) and velocity (v_E) of "emb" or "jupiter": (..., 2) each."""
    return to_model_units(*planar(sky.eph, body, jd))


def body_state_3d(sky: SkyParams, body: str, jd: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Heliocentric ecliptic-J2000 position (AU) and velocity (v_E) of "emb" or "jupiter" with
    their z components (mission.dynamics=3d): (..., 3) each; x, y are body_state's."""
    return to_model_units(*heliocentric_ecliptic(sky.eph, body, jd))


def soi_gap_3d(sky: SkyParams, launch_jd, t_TU, pos) -> jnp.ndarray:
    """soi_gap in 3D: r_SOI - distance (AU) from pos (..., 3) to Jupiter's 3D position."""
    pj, _ = body_state_3d(sky, "jupiter", jd_at(launch_jd, t_TU))
    return sky.r_soi_AU - jnp.sqrt(jnp.sum((pos - pj) ** 2, axis=-1))


def launch_state(
    sky: SkyParams, launch_jd: jnp.ndarray, c3: jnp.ndarray, launch_angle: jnp.ndarray
) -> jnp.ndarray:
    """Scaled (x, y, vx, vy): Earth's (EMB) state plus v_inf = sqrt(C3) along Earth's velocity
    turned counter-clockwise by the launch angle (model/launch.py's convention, whose Earth sits at
    (1, 0) moving along +y)."""
    pos, vel = body_state(sky, "emb", launch_jd)
    v_inf = jnp.sqrt(jnp.maximum(c3, 0.0)) * 1000.0 / V_EARTH
    u = vel / jnp.sqrt(jnp.sum(vel**2))
    c, s = jnp.cos(launch_angle), jnp.sin(launch_angle)
    excess = v_inf * jnp.stack([c * u[0] - s * u[1], s * u[0] + c * u[1]])
    return jnp.concatenate([pos, vel + excess])


def soi_gap(sky: SkyParams, launch_jd, t_TU, x, y) -> jnp.ndarray:
    """r_SOI - distance to Jupiter (AU): crosses zero upwards when the craft enters the SOI."""
    pj, _ = body_state(sky, "jupiter", jd_at(launch_jd, t_TU))
    return sky.r_soi_AU - jnp.sqrt((x - pj[..., 0]) ** 2 + (y - pj[..., 1]) ** 2)


# --- closed-form Kepler propagation (the thrust-off coast) ------------------------------------


def _stumpff(z):
    """Stumpff functions C(z), S(z) (series near 0)."""
    small = jnp.abs(z) < 1e-3
    zs = jnp.where(small, 1.0, z)
    sq = jnp.sqrt(jnp.abs(zs))
    # one sincos and one exp per call (every conic evaluates both branches)
    reduced = jnp.mod(jnp.where(zs > 0.0, sq, 0.0) + jnp.pi, 2.0 * jnp.pi) - jnp.pi
    sin_q, cos_q = fastmath.sincos(reduced)
    e = jnp.exp(jnp.where(zs > 0.0, 0.0, sq))
    cosh_q, sinh_q = 0.5 * (e + 1.0 / e), 0.5 * (e - 1.0 / e)
    c_pos, s_pos = (1.0 - cos_q) / zs, (sq - sin_q) / sq**3
    c_neg, s_neg = (cosh_q - 1.0) / (-zs), (sinh_q - sq) / sq**3
    c = jnp.where(zs > 0.0, c_pos, c_neg)
    s = jnp.where(zs > 0.0, s_pos, s_neg)
    c_ser = 0.5 - z / 24.0 + z * z / 720.0
    s_ser = 1.0 / 6.0 - z / 120.0 + z * z / 5040.0
    return jnp.where(small, c_ser, c), jnp.where(small, s_ser, s)


def kepler_propagate(pos, vel, dt):
    """Two-body state (scaled) after dt (TU, any shape): (pos (..., 2), vel (..., 2)).

    Universal variable chi, solved by Laguerre-Conway iterations (convergent for every conic).
    """
    mu = MU_SCALED
    sqmu = math.sqrt(mu)
    r0 = jnp.sqrt(jnp.sum(pos**2))
    sigma0 = jnp.sum(pos * vel) / sqmu
    alpha = 2.0 / r0 - jnp.sum(vel**2) / mu  # 1 / a
    dt = jnp.asarray(dt)
    # starting guesses (Vallado, Fundamentals of Astrodynamics, algorithm 8): elliptic sqrt(mu) dt
    # alpha; hyperbolic from the asymptotic growth chi ~ sqrt(-a) ln(...), sqrt(mu) dt / r0 where
    # that logarithm has no positive argument (short times)
    neg_a = -1.0 / jnp.where(alpha < 0.0, alpha, -1.0)
    sgn = jnp.where(dt >= 0.0, 1.0, -1.0)
    arg = (-2.0 * mu * alpha * dt) / (
        sigma0 * sqmu + sgn * jnp.sqrt(mu * neg_a) * (1.0 - r0 * alpha)
    )
    chi_hyp = sgn * jnp.sqrt(neg_a) * jnp.log(jnp.where(arg > 1.0, arg, 1.0))
    chi0 = jnp.where(
        alpha > 0.0,
        sqmu * dt * alpha,
        jnp.where(arg > 1.0, chi_hyp, sqmu * dt / r0),
    )

    def terms(chi):
        z = alpha * chi * chi
        c, s = _stumpff(z)
        f = sigma0 * chi * chi * c + (1.0 - alpha * r0) * chi**3 * s + r0 * chi - sqmu * dt
        df = sigma0 * chi * (1.0 - z * s) + (1.0 - alpha * r0) * chi * chi * c + r0
        ddf = sigma0 * (1.0 - z * c) + (1.0 - alpha * r0) * chi * (1.0 - z * s)
        return f, df, ddf, c, s

    def laguerre(_, chi):
        f, df, ddf, _, _ = terms(chi)
        n = 5.0
        root = jnp.sqrt(jnp.abs((n - 1.0) ** 2 * df * df - n * (n - 1.0) * f * ddf))
        den = df + jnp.where(df >= 0.0, root, -root)
        return chi - n * f / jnp.where(den != 0.0, den, 1.0)

    chi = jax.lax.fori_loop(0, N_KEPLER, laguerre, chi0)
    _, r, _, c, s = terms(chi)
    f = 1.0 - chi * chi * c / r0
    g = dt - chi**3 * s / sqmu
    fd = sqmu / (r * r0) * chi * (alpha * chi * chi * s - 1.0)
    gd = 1.0 - chi * chi * c / r
    p = f[..., None] * pos + g[..., None] * vel
    v = fd[..., None] * pos + gd[..., None] * vel
    return p, v


class Encounter(NamedTuple):
    """The coast's Jupiter encounter (closed-form two-body motion after the thrust phase)."""

    found: jnp.ndarray  # the SOI was entered before the horizon
    t: jnp.ndarray  # TU after the launch (the horizon when not found)
    pos: jnp.ndarray  # (2,) AU at t ((3,) for a 3D coast)
    vel: jnp.ndarray  # (2,) v_E at t ((3,) for a 3D coast)
    d_min_AU: jnp.ndarray  # closest approach to Jupiter on the coast grid (up to the encounter)


def coast_encounter(
    sky: SkyParams, launch_jd, t0, pos0, vel0, n_grid: int = N_COAST_GRID
) -> Encounter:
    """The first SOI entry of the thrust-off coast from (t0, pos0, vel0) up to the horizon.

    The distance is sampled on n_grid uniform points, the first entry then bisected. An SOI pass
    that starts and ends between two points (a grazing chord of < (horizon - t0) / n_grid) is
    missed; the parabolic closest approach of the grid stands in for it. pos0, vel0: (2,) for the
    planar model, (3,) for the 3D one (mission.dynamics=3d: the 3D distance to Jupiter).
    """
    if pos0.shape[-1] == 3:

        def gap_at(t, p):
            return soi_gap_3d(sky, launch_jd, t, p)

    else:

        def gap_at(t, p):
            return soi_gap(sky, launch_jd, t, p[..., 0], p[..., 1])

    t_hz = sky.t_horizon_s / TU
    ts = t0 + (t_hz - t0) * jnp.linspace(0.0, 1.0, n_grid)
    p, _ = kepler_propagate(pos0, vel0, ts - t0)
    gap = gap_at(ts, p)
    enter = (gap[:-1] <= 0.0) & (gap[1:] > 0.0)
    found = jnp.any(enter) | (gap[0] > 0.0)
    k = jnp.where(gap[0] > 0.0, 0, jnp.argmax(enter))

    def bisect(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        pm, _ = kepler_propagate(pos0, vel0, mid - t0)
        inside = gap_at(mid, pm) > 0.0
        return jnp.where(inside, lo, mid), jnp.where(inside, mid, hi)

    _, hi = jax.lax.fori_loop(0, N_ROOT, bisect, (ts[k], ts[jnp.minimum(k + 1, n_grid - 1)]))
    t_enc = jnp.where(gap[0] > 0.0, t0, hi)
    t_enc = jnp.where(found, t_enc, t_hz)
    pe, ve = kepler_propagate(pos0, vel0, t_enc - t0)
    before = jnp.where(found, jnp.arange(n_grid) <= k, True)
    d = sky.r_soi_AU - gap
    return Encounter(found, t_enc, pe, ve, min_parabolic(jnp.where(before, d, jnp.inf)))


def min_parabolic(d: jnp.ndarray) -> jnp.ndarray:
    """Minimum of uniformly sampled distances d (inf = excluded), refined by a parabola through
    d^2 at the smallest sample and its neighbours (d^2 is quadratic near a flyby-less closest
    approach)."""
    n = d.shape[0]
    k = jnp.argmin(d)
    km, kp = jnp.maximum(k - 1, 0), jnp.minimum(k + 1, n - 1)
    a, b, c = d[km] ** 2, d[k] ** 2, d[kp] ** 2
    interior = (k > 0) & (k < n - 1) & jnp.isfinite(a) & jnp.isfinite(c)
    curv = a - 2.0 * b + c
    vertex = b - (c - a) ** 2 / (8.0 * jnp.where(curv > 0.0, curv, 1.0))
    refined = jnp.where(interior & (curv > 0.0), jnp.sqrt(jnp.clip(vertex, 0.0, b)), d[k])
    return jnp.minimum(refined, d[k])


# --- the flyby and the exit direction --------------------------------------------------------


def exit_longitude(pos: jnp.ndarray, vel: jnp.ndarray, mu: float) -> jnp.ndarray:
    """Longitude (rad, [0, 2 pi)) of the outgoing asymptote of the heliocentric hyperbola through
    (pos, vel) (any consistent units with mu); NaN for a bound orbit."""
    r = jnp.sqrt(jnp.sum(pos**2))
    v2 = jnp.sum(vel**2)
    rv = jnp.sum(pos * vel)
    e_vec = ((v2 - mu / r) * pos - rv * vel) / mu
    e = jnp.sqrt(jnp.sum(e_vec**2))
    h = pos[0] * vel[1] - pos[1] * vel[0]
    hyperbolic = (0.5 * v2 - mu / r > 0.0) & (e > 1.0)
    nu_inf = jnp.arccos(-1.0 / jnp.where(hyperbolic, e, 2.0))
    lon = jnp.arctan2(e_vec[1], e_vec[0]) + jnp.where(h >= 0.0, nu_inf, -nu_inf)
    return jnp.where(hyperbolic, jnp.mod(lon, 2.0 * jnp.pi), jnp.nan)


def angle_to_nose(lon: jnp.ndarray) -> jnp.ndarray:
    """Angle (rad) between the planar direction at ecliptic longitude lon and the nose
    (NOSE_LON_DEG, NOSE_LAT_DEG)."""
    return jnp.arccos(jnp.clip(_COS_NOSE_LAT * jnp.cos(lon - NOSE_LON_RAD), -1.0, 1.0))


def angular_distance(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """|a - b| wrapped to [0, pi] (rad)."""
    return jnp.abs(jnp.mod(a - b + jnp.pi, 2.0 * jnp.pi) - jnp.pi)


# --- the exit direction in 3D (mission.dynamics=3d) -----------------------------------------


class ExitDirection(NamedTuple):
    """The outgoing asymptote of a heliocentric hyperbola (NaN for a bound orbit)."""

    direction: jnp.ndarray  # (..., 3) unit vector, ecliptic J2000
    longitude_deg: jnp.ndarray  # ecliptic longitude, [0, 360)
    latitude_deg: jnp.ndarray  # ecliptic latitude, [-90, 90]
    angle_to_nose_deg: jnp.ndarray  # the 3D angle to the nose (NOSE_LON_DEG, NOSE_LAT_DEG)


def exit_asymptote_3d(pos: jnp.ndarray, vel: jnp.ndarray, mu: float) -> jnp.ndarray:
    """Unit vector (..., 3) of the outgoing asymptote (the direction of v_inf) of the hyperbola
    through (pos, vel) (..., 3) about a centre of gravitational parameter mu (any consistent
    units); NaN for a bound orbit.

    With the eccentricity vector e_vec = ((v^2 - mu / r) r_vec - (r_vec . v_vec) v_vec) / mu, e =
    |e_vec|, the unit angular momentum h_hat = r x v / |r x v| and nu_inf = arccos(-1 / e) (the
    true anomaly of the asymptote):

        v_inf_hat = cos(nu_inf) e_hat + sin(nu_inf) (h_hat x e_hat)
                  = -(1 / e) e_hat + (sqrt(e^2 - 1) / e) (h_hat x e_hat),

    the perifocal direction (cos nu, sin nu, 0) at nu = nu_inf. In the ecliptic plane (z = v_z =
    0) its longitude is exit_longitude's.
    """
    r = jnp.sqrt(jnp.sum(pos * pos, axis=-1, keepdims=True))
    v2 = jnp.sum(vel * vel, axis=-1, keepdims=True)
    rv = jnp.sum(pos * vel, axis=-1, keepdims=True)
    e_vec = ((v2 - mu / r) * pos - rv * vel) / mu
    e = jnp.sqrt(jnp.sum(e_vec * e_vec, axis=-1, keepdims=True))
    h = jnp.cross(pos, vel, axis=-1)
    hn = jnp.sqrt(jnp.sum(h * h, axis=-1, keepdims=True))
    hyperbolic = (0.5 * v2 - mu / r > 0.0) & (e > 1.0) & (hn > 0.0)
    e_safe = jnp.where(hyperbolic, e, 2.0)
    e_hat = e_vec / jnp.where(hyperbolic, e, 1.0)
    q_hat = jnp.cross(h / jnp.where(hyperbolic, hn, 1.0), e_hat, axis=-1)
    u = (-e_hat + jnp.sqrt((e_safe - 1.0) * (e_safe + 1.0)) * q_hat) / e_safe
    return jnp.where(hyperbolic, u, jnp.nan)


def lon_lat_deg(u: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Ecliptic longitude ([0, 360) deg) and latitude ([-90, 90] deg) of the direction u (..., 3)
    (any length)."""
    lon = jnp.mod(jnp.degrees(jnp.arctan2(u[..., 1], u[..., 0])), 360.0)
    lat = jnp.degrees(jnp.arctan2(u[..., 2], jnp.sqrt(u[..., 0] ** 2 + u[..., 1] ** 2)))
    return lon, lat


def angle_to_nose_3d(u: jnp.ndarray) -> jnp.ndarray:
    """Angle (rad, [0, pi]) between the direction u (..., 3) (any length) and the nose
    (NOSE_LON_DEG, NOSE_LAT_DEG); for u in the ecliptic plane it is angle_to_nose of u's
    longitude, and at least NOSE_LAT_DEG."""
    nose = jnp.asarray(NOSE_UNIT, dtype=u.dtype)
    cross = jnp.cross(u, jnp.broadcast_to(nose, u.shape), axis=-1)
    return jnp.arctan2(jnp.sqrt(jnp.sum(cross * cross, axis=-1)), jnp.sum(u * nose, axis=-1))


def exit_direction_3d(pos: jnp.ndarray, vel: jnp.ndarray, mu: float) -> ExitDirection:
    """The outgoing asymptote of (pos, vel) (..., 3) (exit_asymptote_3d), its ecliptic longitude
    and latitude and its angle to the nose, in degrees; NaN fields for a bound orbit."""
    u = exit_asymptote_3d(pos, vel, mu)
    lon, lat = lon_lat_deg(u)
    return ExitDirection(u, lon, lat, jnp.degrees(angle_to_nose_3d(u)))
