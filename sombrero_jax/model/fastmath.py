"""Cheap float64 elementary functions for the hot right-hand side.

XLA on CPU evaluates float64 atan2, sin and cos as scalar library calls
(10-15 ns each, not vectorised) while +, *, / and sqrt vectorise (~1 ns). The
functions here are polynomials after an exact range reduction, accurate to a
few ulp (max error ~2e-16 against numpy) and smooth, so an adaptive solver sees
the same right-hand side as with the library functions.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.polynomial import polynomial as poly

_TAN_PI_8 = math.tan(math.pi / 8.0)
_PI = math.pi
_PI_2 = 0.5 * math.pi
_PI_4 = 0.25 * math.pi


def _atan_coefficients(degree: int = 10) -> tuple[float, ...]:
    """Power-series coefficients of atan(t) / t in s = t^2 on [0, tan(pi/8)^2] (near-minimax)."""
    s_max = _TAN_PI_8**2
    x = np.cos(np.pi * (np.arange(4000) + 0.5) / 4000)  # Chebyshev nodes on [-1, 1]
    s = 0.5 * (x + 1.0) * s_max
    t = np.sqrt(s)
    f = np.where(t > 0, np.arctan(t) / np.where(t > 0, t, 1.0), 1.0)
    in_x = cheb.cheb2poly(cheb.chebfit(x, f, degree))
    # substitute x = 2 s / s_max - 1
    acc, power, lin = np.zeros(1), np.ones(1), np.array([-1.0, 2.0 / s_max])
    for c in in_x:
        acc, power = poly.polyadd(acc, c * power), poly.polymul(power, lin)
    return tuple(float(c) for c in acc)


_ATAN_C = _atan_coefficients()
# Taylor coefficients of sin(a)/a and cos(a) in a^2: enough terms for |a| <= pi/2
_SIN_C = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(11))
_COS_C = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(12))


def _horner(coeffs, x):
    acc = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * x + c
    return acc


def atan2(y: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """atan2(y, x) in (-pi, pi] for float64 arrays (atan2(0, 0) = 0)."""
    ax, ay = jnp.abs(x), jnp.abs(y)
    hi, lo = jnp.maximum(ax, ay), jnp.minimum(ax, ay)
    t = lo / jnp.where(hi > 0.0, hi, 1.0)  # in [0, 1]
    big = t > _TAN_PI_8
    t = jnp.where(big, (t - 1.0) / (t + 1.0), t)  # |t| <= tan(pi/8)
    a = t * _horner(_ATAN_C, t * t) + jnp.where(big, _PI_4, 0.0)
    a = jnp.where(ay > ax, _PI_2 - a, a)
    a = jnp.where(x < 0.0, _PI - a, a)
    return jnp.where(y < 0.0, -a, a)


def sincos(a: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(sin a, cos a) for float64 arrays with |a| <= pi."""
    b = jnp.abs(a)
    flip = b > _PI_2
    c = jnp.where(flip, _PI - b, b)  # in [0, pi/2]
    c2 = c * c
    s = c * _horner(_SIN_C, c2)
    co = _horner(_COS_C, c2)
    return jnp.where(a < 0.0, -s, s), jnp.where(flip, -co, co)
