"""Planar heliocentric two-body + SEP thrust dynamics on the scaled state (MODEL.md section 2).

Scaled state y (9,): x, y (AU), vx, vy (v_E), m (m0), delta-v integral (v_E),
unwrapped polar angle (rad), EP energy gain (v_E^2), integral of r dt (AU TU).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from ..controller import Controller
from .constants import AU, G0, MU_SCALED, TU, TWO_PI, V_EARTH
from .launch import initial_state, launch_mass

N_STATE = 9


class Craft(NamedTuple):
    """Per-individual numbers derived from the genome's launch genes and the parameters."""

    m0: jnp.ndarray  # kg
    mu_eps: jnp.ndarray  # EPS mass fraction of m0
    P0: jnp.ndarray  # W, power at 1 AU
    acc0: jnp.ndarray  # scaled acceleration at full throttle, 1 AU, m = m0
    mdot0: jnp.ndarray  # scaled mass flow at full throttle, 1 AU
    cap_rel: jnp.ndarray  # power cap / P0
    p_min_rel: jnp.ndarray  # thrust off below this P / P0
    m_floor: jnp.ndarray  # scaled mass below which thrust is off
    kappa: jnp.ndarray
    r_cut: jnp.ndarray  # AU


class Thrust(NamedTuple):
    """What the controller and the thruster do at one state."""

    inputs: jnp.ndarray  # (4,) r (AU), angle / 2 pi, flight-path angle (rad), |v| / v_E
    theta: jnp.ndarray  # rad, relative to the velocity, 0 = prograde
    throttle: jnp.ndarray  # in [0, 1], after the cut-offs
    f: jnp.ndarray  # thrust in units of the full-throttle thrust at 1 AU
    thrust_N: jnp.ndarray
    power_W: jnp.ndarray  # available power P(r) (after the cap)


def launch_genes(params, genome):
    """C3, launch angle, mu_pp after applying the config's fixed initial conditions."""
    g = jnp.where(params.ic_fixed > 0.5, params.ic_value, genome[:3])
    return g[0], g[1], g[2]


def make_craft(params, genome) -> tuple[Craft, jnp.ndarray]:
    """Derive the craft numbers and the scaled initial state y0 (9,)."""
    c3, angle, mu_pp = launch_genes(params, genome)
    m0 = launch_mass(c3, params.m0_max, params.gamma)
    mu_eps = 1.0 - params.mu_s - mu_pp
    P0 = params.alpha_EPS * mu_eps * m0
    F0 = 2.0 * params.eta * P0 / (G0 * params.isp)  # N at full throttle, 1 AU
    craft = Craft(
        m0=m0, mu_eps=mu_eps, P0=P0,
        acc0=F0 / m0 * TU / V_EARTH,
        mdot0=F0 / (G0 * params.isp) * TU / m0,
        cap_rel=params.p_cap / P0,
        p_min_rel=params.cut_p_frac * params.r_SOM ** (-params.kappa),
        m_floor=params.mu_s + mu_eps + jnp.maximum(params.cut_m_kg / m0, params.cut_m_frac),
        kappa=params.kappa,
        r_cut=params.cut_r_AU,
    )
    pv = initial_state(c3, angle)
    y0 = jnp.concatenate([pv, jnp.asarray([1.0, 0.0, 0.0, 0.0, 0.0])])
    return craft, y0


def thrust(y, craft: Craft, ctrl: Controller) -> Thrust:
    """Controller inputs, steering and thrust magnitude at the scaled state y."""
    x, yy, vx, vy, m, _, ang = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    r = jnp.sqrt(x * x + yy * yy)
    v = jnp.sqrt(vx * vx + vy * vy)
    # signed angle from v_hat to r_hat; both vectors' lengths cancel in atan2
    phi = jnp.arctan2(vx * yy - vy * x, vx * x + vy * yy)
    inputs = jnp.stack([r, ang / TWO_PI, phi, v])
    theta, u = ctrl(inputs)
    p_rel = jnp.minimum(r ** (-craft.kappa), craft.cap_rel)
    on = (r <= craft.r_cut) & (m >= craft.m_floor) & (p_rel >= craft.p_min_rel)
    throttle = jnp.where(on, u, 0.0)
    f = throttle * p_rel
    return Thrust(inputs, theta, throttle, f, f * craft.acc0 * craft.m0 * V_EARTH / TU, p_rel * craft.P0)


def rhs(t, y, args):
    """dy/dt of the scaled state; args = (craft, controller)."""
    craft, ctrl = args
    x, yy, vx, vy, m = y[0], y[1], y[2], y[3], y[4]
    th = thrust(y, craft, ctrl)
    r2 = x * x + yy * yy
    r = jnp.sqrt(r2)
    v = jnp.sqrt(vx * vx + vy * vy)
    f = th.f
    a = f * craft.acc0 / m
    c, s = jnp.cos(th.theta), jnp.sin(th.theta)
    # the velocity direction turned by theta (counter-clockwise), times |v|
    ux, uy = c * vx - s * vy, c * vy + s * vx
    g = -MU_SCALED / (r2 * r)
    return jnp.stack([
        vx,
        vy,
        g * x + a * ux / v,
        g * yy + a * uy / v,
        -f * craft.mdot0,
        a,
        (x * vy - yy * vx) / r2,
        a * v * c,
        r,
    ])


def to_si(y):
    """Position (m), velocity (m/s) of a scaled state."""
    return y[..., 0:2] * AU, y[..., 2:4] * V_EARTH
