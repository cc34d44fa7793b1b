"""Closed-form pieces against independent numerics: coast time, flyby geometry, launch model."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sombrero_jax.model.coast import hyperbolic_time_to_radius, specific_energy
from sombrero_jax.model.constants import AU, GM_JUPITER, GM_SUN, R_JUPITER, V_JUPITER, YEAR
from sombrero_jax.model.flyby import jupiter_flyby
from sombrero_jax.model.launch import launch_mass


def _two_body_time_to(pos, vel, r_target):
    def f(t, s):
        r = np.hypot(s[0], s[1])
        return [s[2], s[3], -GM_SUN * s[0] / r**3, -GM_SUN * s[1] / r**3]

    ev = lambda t, s: np.hypot(s[0], s[1]) - r_target  # noqa: E731
    ev.terminal, ev.direction = True, 1
    sol = solve_ivp(
        f, (0, 60 * YEAR), np.r_[pos, vel], events=ev, rtol=1e-11, atol=1e-3, method="DOP853"
    )
    return sol.t_events[0][0]


@pytest.mark.parametrize("inbound", [False, True])
def test_hyperbolic_time_of_flight_matches_integration(inbound):
    pos = np.array([3.0 * AU, 1.0 * AU])
    vel = np.array([2.0e4, 3.5e4]) * (-1 if inbound else 1)
    assert float(specific_energy(jnp.asarray(pos), jnp.asarray(vel))) > 0
    tof = float(hyperbolic_time_to_radius(jnp.asarray(pos), jnp.asarray(vel), 200 * AU))
    assert tof == pytest.approx(_two_body_time_to(pos, vel, 200 * AU), rel=1e-6)


def test_bound_orbit_never_arrives():
    pos = jnp.asarray([AU, 0.0])
    vel = jnp.asarray([0.0, 35e3])  # below the 42.1 km/s escape speed at 1 AU
    assert math.isinf(float(hyperbolic_time_to_radius(pos, vel, 200 * AU)))


def test_flyby_conserves_relative_speed_and_turns_by_delta():
    pos = jnp.asarray([5.2 * AU, 0.0])
    vel = jnp.asarray([12e3, 20e3])
    rp = 1.34 * R_JUPITER
    new = np.asarray(jupiter_flyby(pos, vel, rp))
    vj = np.array([0.0, V_JUPITER])
    a, b = np.asarray(vel) - vj, new - vj
    assert np.linalg.norm(a) == pytest.approx(np.linalg.norm(b), rel=1e-12)
    turn = math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)
    delta = 2 * math.asin(1 / (1 + rp * (a @ a) / GM_JUPITER))
    assert turn == pytest.approx(delta, rel=1e-10) and turn > 0  # counter-clockwise


def test_launch_mass_model():
    assert float(launch_mass(0.0, 15189.0, 0.02165)) == 15189.0
    assert float(launch_mass(20.0, 15189.0, 0.02165)) == pytest.approx(15189.0 * math.exp(-0.433))
