"""Planetary ephemeris in JAX: the Earth-Moon barycentre and Jupiter from DE421 Chebyshev tables.

The tables are an excerpt of JPL's DE421 (SPK type-2 segments SSB->Sun (0, 10), SSB->EMB
(0, 3) and SSB->Jupiter barycentre (0, 5)), copied coefficient for coefficient, so within the
table this module reproduces DE421 to rounding (about 1e-13 AU). They are read by
:func:`sombrero_jax.app.ephemeris_data.load_ephemeris`; this module does no file access.

Conventions
-----------
* Time: Julian date in TDB (barycentric dynamical time), a float64 scalar or array. Dates outside
  the table (``Ephemeris.jd_min`` .. ``jd_max``) give NaN, not a clipped or extrapolated value.
* Frame: DE421 is ICRF/J2000 equatorial. :func:`heliocentric_ecliptic` returns vectors relative
  to the Sun's centre (body - Sun, both barycentric) rotated to the ecliptic of J2000 about x by
  the IAU 1976 obliquity, 84381.448 arcsec. This is the "ecliptic and mean equinox of J2000"
  frame of JPL Horizons.
* Units: DE421's coefficients are in km (km/day for rates); they are converted with the IAU
  2012 astronomical unit ``AU_M = 1.495978707e11 m`` (exact by definition). The
  project's model constant :data:`sombrero_jax.model.constants.AU` = 1.496e11 m (MODEL.md's
  reference value) differs from it by 1.4e-5 relative (about 2,100 km per AU); to feed the
  model's scaled state use :func:`to_model_units` with the project's AU, never mix the two.

Everything here is a pure function of pytrees of arrays: ``jax.jit``, ``jax.vmap`` and
``jax.grad`` (in time) all apply. ``body`` arguments are Python strings (static under jit).
Calendar helpers (:func:`iso_to_jd_tdb`, :func:`jd_tdb_to_iso`) are plain Python.
"""

from __future__ import annotations

import math
from datetime import datetime, timedelta
from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from . import constants

if TYPE_CHECKING:
    from jax.typing import ArrayLike

AU_KM = 1.495978707e8  # km, IAU 2012 (used for the DE421 conversion only)
AU_M = AU_KM * 1e3  # m
DAY_S = 86400.0  # s
OBLIQUITY_J2000_ARCSEC = 84381.448  # IAU 1976 obliquity of the ecliptic at J2000
OBLIQUITY_J2000 = math.radians(OBLIQUITY_J2000_ARCSEC / 3600.0)  # rad
JD_J2000 = 2451545.0  # 2000-01-01T12:00:00 TDB
BODIES = ("emb", "jupiter")

_COS_EPS = math.cos(OBLIQUITY_J2000)
_SIN_EPS = math.sin(OBLIQUITY_J2000)
_EPOCH_J2000 = datetime(2000, 1, 1, 12, 0, 0)


class Chebyshev(NamedTuple):
    """One SPK type-2 segment; ``coef[i]`` is the interval from ``init_jd + i * interval_days``.

    ``coef`` is (n_intervals, 3, n_coef) in km (x, y, z of the segment's frame), the polynomial's
    argument being the time in the interval mapped to [-1, 1].
    """

    init_jd: jnp.ndarray  # () JD TDB of the start of the first interval
    interval_days: jnp.ndarray  # () days
    coef: jnp.ndarray  # (n, 3, k) km


class Ephemeris(NamedTuple):
    """Barycentric segments of the Sun, the Earth-Moon barycentre and Jupiter's barycentre.

    ``jd_min`` .. ``jd_max`` (JD TDB) is the span all three segments cover.
    """

    sun: Chebyshev
    emb: Chebyshev
    jupiter: Chebyshev
    jd_min: jnp.ndarray
    jd_max: jnp.ndarray


def segment_span(segment: Chebyshev) -> tuple[float, float]:
    """(first, last) JD TDB a segment covers (host floats)."""
    start = float(segment.init_jd)
    return start, start + float(segment.interval_days) * segment.coef.shape[0]


def make_ephemeris(sun: Chebyshev, emb: Chebyshev, jupiter: Chebyshev) -> Ephemeris:
    """An :class:`Ephemeris` whose ``jd_min``/``jd_max`` is the span the three segments share."""
    spans = [segment_span(s) for s in (sun, emb, jupiter)]
    jd_min = jnp.asarray(max(a for a, _ in spans), dtype=jnp.float64)
    jd_max = jnp.asarray(min(b for _, b in spans), dtype=jnp.float64)
    return Ephemeris(sun, emb, jupiter, jd_min, jd_max)


def position_velocity(segment: Chebyshev, jd_tdb: ArrayLike) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Position (km) and velocity (km/day) of a segment at ``jd_tdb`` (any shape): (..., 3) each.

    Clenshaw's recurrence for the Chebyshev series and its derivative. Outside the segment the
    interval index is clipped (the result is then an extrapolation; :func:`heliocentric_ecliptic`
    masks it to NaN).
    """
    jd = jnp.asarray(jd_tdb, dtype=jnp.float64)
    n = segment.coef.shape[0]
    elapsed = jd - segment.init_jd
    index = jnp.clip(jnp.floor(elapsed / segment.interval_days), 0, n - 1).astype(jnp.int32)
    s = 2.0 * (elapsed - index * segment.interval_days) / segment.interval_days - 1.0  # in [-1, 1]
    s = s[..., None]  # broadcast over x, y, z
    c = segment.coef[index]  # (..., 3, k)
    k = c.shape[-1]
    # b_j = c_j + 2 s b_{j+1} - b_{j+2};  f = c_0 + s b_1 - b_2
    # d_j = 2 b_{j+1} + 2 s d_{j+1} - d_{j+2};  f' = b_1 + s d_1 - d_2   (f' = df/ds)
    b1 = b2 = jnp.zeros_like(c[..., 0])
    d1 = d2 = jnp.zeros_like(c[..., 0])
    for j in range(k - 1, 0, -1):
        b1, b2, d1, d2 = c[..., j] + 2.0 * s * b1 - b2, b1, 2.0 * b1 + 2.0 * s * d1 - d2, d1
    value = c[..., 0] + s * b1 - b2
    dvalue_ds = b1 + s * d1 - d2
    return value, dvalue_ds * (2.0 / segment.interval_days)


def equatorial_to_ecliptic(v: ArrayLike) -> jnp.ndarray:
    """(..., 3) ICRF/J2000 equatorial vectors in the ecliptic of J2000 (IAU 1976 obliquity)."""
    v = jnp.asarray(v)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return jnp.stack([x, _COS_EPS * y + _SIN_EPS * z, -_SIN_EPS * y + _COS_EPS * z], axis=-1)


def _segment_of(eph: Ephemeris, body: str) -> Chebyshev:
    if body == "emb":
        return eph.emb
    if body == "jupiter":
        return eph.jupiter
    raise ValueError(f"body must be one of {BODIES}, got {body!r}")


def heliocentric_ecliptic(
    eph: Ephemeris, body: str, jd_tdb: ArrayLike
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Heliocentric ecliptic-J2000 position (AU) and velocity (AU/day) of ``body`` at ``jd_tdb``.

    ``body`` is ``"emb"`` (Earth-Moon barycentre) or ``"jupiter"`` (Jupiter's system barycentre),
    static. ``jd_tdb`` of any shape gives (..., 3) arrays; dates outside ``eph.jd_min`` ..
    ``eph.jd_max`` give NaN (with a zero gradient: test the value, not the gradient, for NaN).
    Differentiable in ``jd_tdb``: the derivative of the position is the returned velocity.
    """
    segment = _segment_of(eph, body)
    jd = jnp.asarray(jd_tdb, dtype=jnp.float64)
    r_body, v_body = position_velocity(segment, jd)
    r_sun, v_sun = position_velocity(eph.sun, jd)
    r = equatorial_to_ecliptic(r_body - r_sun) / AU_KM
    v = equatorial_to_ecliptic(v_body - v_sun) / AU_KM
    inside = ((jd >= eph.jd_min) & (jd <= eph.jd_max))[..., None]
    return jnp.where(inside, r, jnp.nan), jnp.where(inside, v, jnp.nan)


def planar(eph: Ephemeris, body: str, jd_tdb: ArrayLike) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(x, y) position (AU) and (vx, vy) velocity (AU/day) in the ecliptic plane: (..., 2) each.

    The z components (out of the ecliptic; Jupiter's reach 0.12 AU) are dropped, not projected
    along the orbit.
    """
    r, v = heliocentric_ecliptic(eph, body, jd_tdb)
    return r[..., :2], v[..., :2]


def au_per_day_to_m_per_s(v: ArrayLike) -> jnp.ndarray:
    """AU/day (the ephemeris' AU, :data:`AU_M`) to m/s."""
    return jnp.asarray(v) * (AU_M / DAY_S)


def velocity_m_per_s(eph: Ephemeris, body: str, jd_tdb: ArrayLike) -> jnp.ndarray:
    """Heliocentric ecliptic-J2000 velocity of ``body`` in m/s: (..., 3)."""
    return au_per_day_to_m_per_s(heliocentric_ecliptic(eph, body, jd_tdb)[1])


def to_model_units(
    pos_au: ArrayLike,
    vel_au_per_day: ArrayLike,
    model_au_m: float = constants.AU,
    speed_unit_m_s: float = constants.V_EARTH,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Ephemeris AU and AU/day to the model's scaled units: the project's AU, and v_E for speeds.

    ``model_au_m`` is the project's AU (default :data:`sombrero_jax.model.constants.AU`, 1.496e11 m,
    which is 1.4e-5 larger than the IAU AU the ephemeris is expressed in); ``speed_unit_m_s`` the
    scaled speed unit (default :data:`constants.V_EARTH`).
    """
    pos = jnp.asarray(pos_au) * (AU_M / model_au_m)
    vel = jnp.asarray(vel_au_per_day) * (AU_M / DAY_S / speed_unit_m_s)
    return pos, vel


def iso_to_jd_tdb(text: str) -> float:
    """Julian date of an ISO 8601 date or date-time read as TDB (a bare date is 00:00 TDB).

    Accepts ``YYYY-MM-DD``, ``YYYY-MM-DDTHH:MM[:SS[.ffffff]]`` (``T`` or a space), optionally
    followed by `` TDB``. A time-zone offset is refused (TDB is not a civil time zone).
    """
    s = text.strip()
    if s.upper().endswith("TDB"):
        s = s[:-3].rstrip()
    try:
        t = datetime.fromisoformat(s)
    except ValueError as exc:
        raise ValueError(f"not an ISO date / date-time: {text!r}") from exc
    if t.tzinfo is not None:
        raise ValueError(f"a time-zone offset has no meaning for TDB: {text!r}")
    delta = t - _EPOCH_J2000
    return JD_J2000 + delta.days + (delta.seconds + delta.microseconds * 1e-6) / DAY_S


def jd_tdb_to_iso(jd_tdb: float) -> str:
    """``YYYY-MM-DDTHH:MM:SS`` (TDB) of a Julian date, rounded to the nearest second."""
    days = float(jd_tdb) - JD_J2000  # exact: both near 2.45e6
    whole = math.floor(days)
    seconds = round((days - whole) * DAY_S)
    return (_EPOCH_J2000 + timedelta(days=whole, seconds=seconds)).isoformat(timespec="seconds")
