"""Radiative equilibrium of a flat solar array facing the Sun: the temperature limit's radius.

An array absorbing alpha_net of the irradiance I0 / r^2 (the rest reflected or converted to
power) and radiating from both sides is at equilibrium when

    alpha_net I0 / r^2 = (eps_front + eps_rear) sigma T^4,

so r(T) = sqrt(alpha_net / (eps_front + eps_rear) * I0 / sigma) / T^2 (r in AU, I0 at 1 AU) and
T(r) = (alpha_net / (eps_front + eps_rear) * I0 / sigma)^(1/4) / sqrt(r). The formulas work on
floats and on JAX arrays alike.
"""

from __future__ import annotations

import jax.numpy as jnp

from .constants import I0_SUN, SIGMA_SB, ZERO_C_K
from .params import ModelParams

LIMITS = ("hard", "tilt")  # what the arrays do inside r(T_max): forbid it | tilt off the Sun
# the symmetric case alpha_net = eps_front = eps_rear
# (only the ratio alpha_net / (eps_front + eps_rear) enters)
ALPHA_NET_DEFAULT = 0.9
EPS_DEFAULT = 0.9
ABS_ZERO_C = -ZERO_C_K  # degC


def _flux_K4(alpha_net, eps_front, eps_rear):
    """alpha_net / (eps_front + eps_rear) * I0 / sigma (K^4 at 1 AU)."""
    return alpha_net / (eps_front + eps_rear) * I0_SUN / SIGMA_SB


def r_of_T(
    T_K: float | jnp.ndarray,
    alpha_net: float | jnp.ndarray,
    eps_front: float | jnp.ndarray,
    eps_rear: float | jnp.ndarray,
) -> float | jnp.ndarray:
    """Distance (AU) at which the array's equilibrium temperature is T_K (K)."""
    return _flux_K4(alpha_net, eps_front, eps_rear) ** 0.5 / T_K**2


def T_of_r(
    r_AU: float | jnp.ndarray,
    alpha_net: float | jnp.ndarray,
    eps_front: float | jnp.ndarray,
    eps_rear: float | jnp.ndarray,
) -> float | jnp.ndarray:
    """Equilibrium temperature (K) of the array at r_AU (AU)."""
    return _flux_K4(alpha_net, eps_front, eps_rear) ** 0.25 / r_AU**0.5


def kelvin(T_C: float | jnp.ndarray) -> float | jnp.ndarray:
    """K of a temperature in degC."""
    return T_C + ZERO_C_K


def celsius(T_K: float | jnp.ndarray) -> float | jnp.ndarray:
    """degC of a temperature in K."""
    return T_K - ZERO_C_K


def r_limit_AU(params: ModelParams) -> jnp.ndarray:
    """r(T_max) (AU) of the parameters; NaN without a limit (T_max_K = NaN)."""
    return r_of_T(params.T_max_K, params.alpha_net, params.eps_front, params.eps_rear)


def array_T_K(r_AU: jnp.ndarray, params: ModelParams) -> jnp.ndarray:
    """Array temperature (K) at r_AU (AU): the equilibrium one,
    held at T_max where the arrays tilt."""
    temp_K = T_of_r(r_AU, params.alpha_net, params.eps_front, params.eps_rear)
    tilted = (params.limit_tilt > 0.5) & (temp_K > params.T_max_K)
    return jnp.where(tilted, params.T_max_K, temp_K)
