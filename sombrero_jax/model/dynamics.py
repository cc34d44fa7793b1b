"""Planar heliocentric two-body + SEP thrust dynamics on the scaled state (MODEL.md section 2).

Scaled state y (9,): x, y (AU), vx, vy (v_E), m (m0), delta-v integral (v_E),
unwrapped polar angle (rad), EP energy gain (v_E^2), integral of r dt (AU TU).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp

from . import fastmath
from . import sky as sky_model
from .constants import AU, G0, JUPITER_MEAN_MOTION, MU_SCALED, TU, TWO_PI, V_EARTH
from .controller import Controller, output_law
from .genome import N_INPUTS_PHASING, Layout
from .launch import initial_state, launch_mass
from .thermal import r_limit_AU

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .params import ModelParams

N_STATE = 9


class Craft(NamedTuple):
    """Per-individual numbers derived from the genome's launch genes and the parameters."""

    m0: jnp.ndarray  # kg
    mu_eps: jnp.ndarray  # EPS mass fraction of m0
    P0: jnp.ndarray  # W, power at 1 AU
    acc0: jnp.ndarray  # scaled acceleration at full throttle, 1 AU, m = m0
    mdot0: jnp.ndarray  # scaled mass flow at full throttle, 1 AU
    cap_rel: (
        jnp.ndarray
    )  # power cap / P0 (spacecraft.p_cap, and r(T_max)^-kappa with tilted arrays)
    p_min_rel: jnp.ndarray  # thrust off below this P / P0
    m_floor: jnp.ndarray  # scaled mass below which thrust is off
    kappa: jnp.ndarray
    r_cut: jnp.ndarray  # AU
    launch_jd: jnp.ndarray | None = None  # JD TDB of the launch (sky=real; None under sky=ideal)
    # rad, Jupiter's DE421 ecliptic longitude at the launch (sky=real; the phasing inputs)
    jup_lon0: jnp.ndarray | None = None


class Thrust(NamedTuple):
    """What the controller and the thruster do at one state."""

    inputs: jnp.ndarray  # (4,) r (AU), angle / 2 pi, flight-path angle (rad), |v| / v_E;
    # (6,) under controller.inputs=phasing: then sin, cos of (Jupiter's longitude - polar angle)
    theta: jnp.ndarray  # rad, relative to the velocity, 0 = prograde
    throttle: jnp.ndarray  # in [0, 1], after the cut-offs
    f: jnp.ndarray  # thrust in units of the full-throttle thrust at 1 AU
    thrust_N: jnp.ndarray
    power_W: jnp.ndarray  # available power P(r) (after the cap)


def launch_genes(
    params: ModelParams, genome: jnp.ndarray
) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """C3, launch angle, mu_pp after applying the config's fixed initial conditions."""
    g = jnp.where(params.ic_fixed > 0.5, params.ic_value, genome[:3])
    return g[0], g[1], g[2]


def make_craft(params: ModelParams, genome: jnp.ndarray) -> tuple[Craft, jnp.ndarray]:
    """Derive the craft numbers and the scaled initial state y0 (9,).

    Under sky=real (``params.sky`` set) the launch is from Earth's ephemeris state at the launch
    date of the mission genes (model/sky.py); the accumulated polar angle still starts at 0.
    """
    c3, angle, mu_pp = launch_genes(params, genome)
    m0 = launch_mass(c3, params.m0_max, params.gamma)
    mu_eps = 1.0 - params.mu_s - mu_pp
    P0 = params.alpha_EPS * mu_eps * m0
    F0 = 2.0 * params.eta * P0 / (G0 * params.isp)  # N at full throttle, 1 AU
    # a genome with mu_pp >= 1 - mu_s has no power: its thruster stays off (instead of
    # NaN thrust, which made the solver reject every step up to max_steps)
    powered = P0 > 0.0
    capped = jnp.isfinite(params.p_cap)
    # tilted arrays hold the power at P(r(T_max)) inside r(T_max): a cap relative to P0 (inf
    # otherwise, and without a limit, where r(T_max) is NaN: cap_rel is then bitwise the p_cap one)
    r_T = r_limit_AU(params)
    tilt_rel = jnp.where(
        (params.limit_tilt > 0.5) & jnp.isfinite(r_T), r_T ** (-params.kappa), jnp.inf
    )
    craft = Craft(
        m0=m0,
        mu_eps=mu_eps,
        P0=P0,
        acc0=F0 / m0 * TU / V_EARTH,
        mdot0=F0 / (G0 * params.isp) * TU / m0,
        # "no cap" is p_cap = inf; dividing inf by P0 would make d(cap_rel)/d(mu_pp) NaN
        cap_rel=jnp.minimum(
            jnp.where(
                powered & capped,
                jnp.where(capped, params.p_cap, 1.0) / jnp.where(powered, P0, 1.0),
                jnp.inf,
            ),
            tilt_rel,
        ),
        p_min_rel=params.cut_p_frac * params.r_SOM ** (-params.kappa),
        m_floor=jnp.where(
            powered,
            params.mu_s + mu_eps + jnp.maximum(params.cut_m_kg / m0, params.cut_m_frac),
            jnp.inf,
        ),
        kappa=params.kappa,
        r_cut=params.cut_r_AU,
    )
    if params.sky is None:
        pv = initial_state(c3, angle)
    else:
        launch_jd = sky_model.mission_genes(params.sky, genome).launch_jd
        pj, _ = sky_model.body_state(params.sky, "jupiter", launch_jd)
        craft = craft._replace(launch_jd=launch_jd, jup_lon0=jnp.arctan2(pj[1], pj[0]))
        pv = sky_model.launch_state(params.sky, launch_jd, c3, angle)
    y0 = jnp.concatenate([pv, jnp.asarray([1.0, 0.0, 0.0, 0.0, 0.0])])
    return craft, y0


def _sincos_lib(a):
    return jnp.sin(a), jnp.cos(a)


def phasing_inputs(t, x, yy, r, craft: Craft, sincos=_sincos_lib):
    """sin, cos of (Jupiter's ecliptic longitude at ODE time t (TU) - the craft's polar angle
    atan2(y, x)), the controller.inputs=phasing inputs (sky=real).

    Jupiter's longitude is modelled as linear in time from its DE421 longitude at the launch
    (``craft.jup_lon0``) at the mean motion 2 pi / JUPITER_PERIOD_YR: a network input, not physics
    (its error is the change of Jupiter's equation of centre since the launch: at most 2 x 2e =
    11 deg at e = 0.048, 6.3 deg 4.5 yr after a 2039-12-27 launch). ``sincos``: the published
    path's library functions, the fast path's fastmath.sincos.
    """
    if craft.jup_lon0 is None:
        raise ValueError("controller.inputs=phasing needs mission.sky=real (Jupiter's longitude)")
    lon = craft.jup_lon0 + JUPITER_MEAN_MOTION * t
    s_j, c_j = sincos(jnp.mod(lon + jnp.pi, TWO_PI) - jnp.pi)
    # sin(l - a) = sin l cos a - cos l sin a, cos(l - a) = cos l cos a + sin l sin a, with
    # cos a = x / r and sin a = y / r
    return (s_j * x - c_j * yy) / r, (c_j * x + s_j * yy) / r


def thrust(
    y: jnp.ndarray, craft: Craft, ctrl: Controller, t: float | jnp.ndarray | None = None
) -> Thrust:
    """Controller inputs, steering and thrust magnitude at the scaled state y (at ODE time t, TU,
    which only the phasing inputs read)."""
    x, yy, vx, vy, m, _, ang = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
    r = jnp.sqrt(x * x + yy * yy)
    v = jnp.sqrt(vx * vx + vy * vy)
    # signed angle from v_hat to r_hat; both vectors' lengths cancel in atan2
    phi = jnp.arctan2(vx * yy - vy * x, vx * x + vy * yy)
    if ctrl.layout.n_inputs == N_INPUTS_PHASING:
        inputs = jnp.stack([r, ang / TWO_PI, phi, v, *phasing_inputs(t, x, yy, r, craft)])
    else:
        inputs = jnp.stack([r, ang / TWO_PI, phi, v])
    theta, u = ctrl(inputs)
    p_rel = jnp.minimum(r ** (-craft.kappa), craft.cap_rel)
    on = (r <= craft.r_cut) & (m >= craft.m_floor) & (p_rel >= craft.p_min_rel)
    throttle = jnp.where(on, u, 0.0)
    f = throttle * p_rel
    return Thrust(
        inputs, theta, throttle, f, f * craft.acc0 * craft.m0 * V_EARTH / TU, p_rel * craft.P0
    )


def rhs(t: float | jnp.ndarray, y: jnp.ndarray, args: tuple[Craft, Controller]) -> jnp.ndarray:
    """dy/dt of the scaled state; args = (craft, controller)."""
    craft, ctrl = args
    x, yy, vx, vy, m = y[0], y[1], y[2], y[3], y[4]
    th = thrust(y, craft, ctrl, t)
    r2 = x * x + yy * yy
    r = jnp.sqrt(r2)
    v = jnp.sqrt(vx * vx + vy * vy)
    f = th.f
    a = f * craft.acc0 / m
    c, s = jnp.cos(th.theta), jnp.sin(th.theta)
    # the velocity direction turned by theta (counter-clockwise), times |v|
    ux, uy = c * vx - s * vy, c * vy + s * vx
    g = -MU_SCALED / (r2 * r)
    return jnp.stack(
        [
            vx,
            vy,
            g * x + a * ux / v,
            g * yy + a * uy / v,
            -f * craft.mdot0,
            a,
            (x * vy - yy * vx) / r2,
            a * v * c,
            r,
        ]
    )


def to_si(y: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Position (m), velocity (m/s) of a scaled state."""
    return y[..., 0:2] * AU, y[..., 2:4] * V_EARTH


# --- the fast right-hand side -------------------------------------------------
#
# Same model as `thrust` / `rhs`, written for a batch of individuals with the batch
# ("lane") axes *trailing*: the state is a sequence of 9 arrays of shape B (a (9, *B)
# array works too), every Craft field has shape B, and the controller is a LaneNet.
# Every operation is then elementwise over contiguous lanes (vectorised by XLA), the
# network is unrolled multiply-adds (no batched matvec), atan2 / sin / cos / r^-1.5
# avoid the scalar float64 library calls, and the derivative comes back as a tuple
# of 9 arrays: stacking it would let XLA recompute the shared network outputs once
# per component. With B = () `rhs_fast` is a drop-in single-individual vector field.


class LaneNet(NamedTuple):
    """Controller weights with trailing lane axes: weights[i] (n_out, n_in, *B), biases[i]
    (n_out, *B)."""

    weights: tuple
    biases: tuple


def lane_net(layout: Layout, genomes_t: jnp.ndarray) -> LaneNet:
    """LaneNet of genomes stored gene-major, (L, *B) (a single genome (L,) gives B = ())."""
    ws, bs = [], []
    for (n_in, n_out), off in zip(layout.layer_sizes, layout.layer_offsets):
        bs.append(genomes_t[off : off + n_out])
        w = genomes_t[off + n_out : off + n_out + n_out * n_in]
        ws.append(w.reshape((n_out, n_in) + w.shape[1:]))
    return LaneNet(tuple(ws), tuple(bs))


def net_of_controller(ctrl: Controller) -> LaneNet:
    return LaneNet(tuple(ctrl.weights), tuple(ctrl.biases))


def mlp_lanes(net: LaneNet, inputs):
    """Raw outputs (n_out arrays of shape B) of the MLP for a sequence of n_in input arrays (B)."""
    h = inputs
    n = len(net.weights)
    for li, (w, b) in enumerate(zip(net.weights, net.biases)):
        if li < n - 1:
            out = b
            for k in range(w.shape[1]):
                out = out + w[:, k] * h[k]
            h = jnp.tanh(out)
        else:
            outs = []
            for j in range(w.shape[0]):
                acc = b[j]
                for k in range(w.shape[1]):
                    acc = acc + w[j, k] * h[k]
                outs.append(acc)
            h = materialise(*outs)
    return h


# the forms of P(r) / P0 a compiled program can hold (Static.power_form): "general" for any
# traced kappa; "kappa=1.5" only r^-1.5, without the exp / log that a select between the two
# evaluates anyway (~11 % of a lane-step; docs/performance.md)
POWER_FORMS = ("general", "kappa=1.5")


def power_rel(r, craft: Craft, form: str = "general"):
    """min((1 AU / r)^kappa, cap): r^-1.5 by sqrt for the default kappa, exp/log otherwise.
    form "kappa=1.5": r^-1.5 alone, and NaN (a failed evaluation, never a silently wrong power)
    for a lane whose kappa is not 1.5; its values are those of "general" bit for bit."""
    r15 = 1.0 / (r * jnp.sqrt(r))
    if form == "kappa=1.5":
        return jnp.minimum(jnp.where(craft.kappa == 1.5, r15, jnp.nan), craft.cap_rel)
    if form != "general":
        raise ValueError(f"power form {form!r} is not one of {POWER_FORMS}")
    general = jnp.exp(-craft.kappa * jnp.log(r))
    return jnp.minimum(jnp.where(craft.kappa == 1.5, r15, general), craft.cap_rel)


def materialise(*xs):
    """The arrays xs, each computed once. Without the barrier XLA fuses a cheap-looking
    producer (the atan2 polynomial, an output neuron) into every consumer: 20 times per
    lane into the hidden layer, once per derivative component after it (2x slower)."""
    stacked = jax.lax.optimization_barrier(jnp.stack(xs))
    return tuple(stacked[i] for i in range(len(xs)))


def _steer_lanes(y, craft: Craft, net: LaneNet, t=None, form: str = "general"):
    """Everything the controller and thruster decide at the lane states y (9 x B) at the lane
    times t (B, TU; only the phasing inputs read it); form: power_rel's."""
    x, yy, vx, vy, m, ang = y[0], y[1], y[2], y[3], y[4], y[6]
    r2 = x * x + yy * yy
    r = jnp.sqrt(r2)
    v = jnp.sqrt(vx * vx + vy * vy)
    phi = fastmath.atan2(vx * yy - vy * x, vx * x + vy * yy)
    if net.weights[0].shape[1] == N_INPUTS_PHASING:
        sc = phasing_inputs(t, x, yy, r, craft, fastmath.sincos)
        inputs = materialise(r, ang / TWO_PI, phi, v, *sc)
    else:
        inputs = materialise(r, ang / TWO_PI, phi, v)
    o = mlp_lanes(net, inputs)
    e, demand = output_law(o[0], o[1])  # theta = -pi e
    u = jnp.minimum(demand, 1.0)
    p_rel = power_rel(r, craft, form)
    on = (r <= craft.r_cut) & (m >= craft.m_floor) & (p_rel >= craft.p_min_rel)
    throttle = jnp.where(on, u, 0.0)
    return dict(
        r=r, r2=r2, v=v, inputs=inputs, e=e, throttle=throttle, p_rel=p_rel, f=throttle * p_rel
    )


def thrust_lanes(
    y: jnp.ndarray | Sequence[jnp.ndarray], craft: Craft, net: LaneNet, t=None, form="general"
) -> Thrust:
    """`thrust` at lane states y (9 x B) and times t (B); Thrust fields have shape B (inputs
    (n_inputs, *B)); form: power_rel's."""
    s = _steer_lanes(y, craft, net, t, form)
    return Thrust(
        jnp.stack(s["inputs"]),
        -jnp.pi * s["e"],
        s["throttle"],
        s["f"],
        s["f"] * craft.acc0 * craft.m0 * V_EARTH / TU,
        s["p_rel"] * craft.P0,
    )


def rhs_lanes(
    y: jnp.ndarray | Sequence[jnp.ndarray], craft: Craft, net: LaneNet, t=None, form="general"
) -> tuple:
    """dy/dt of the lane states y (9 x B) at the lane times t (B, TU; read by the phasing inputs
    only) as a tuple of 9 arrays of shape B; form: power_rel's (POWER_FORMS)."""
    x, yy, vx, vy, m = y[0], y[1], y[2], y[3], y[4]
    s = _steer_lanes(y, craft, net, t, form)
    r, r2, v, f = s["r"], s["r2"], s["v"], s["f"]
    sin_a, c = fastmath.sincos(jnp.pi * s["e"])  # theta = -pi e: sin(theta) = -sin_a
    f, sin_a, c = materialise(f, sin_a, c)
    a = f * craft.acc0 / m
    # the velocity direction turned by theta (counter-clockwise), times |v|
    ux, uy = c * vx + sin_a * vy, c * vy - sin_a * vx
    g = -MU_SCALED / (r2 * r)
    av = a / v
    return (
        vx,
        vy,
        g * x + av * ux,
        g * yy + av * uy,
        -f * craft.mdot0,
        a,
        (x * vy - yy * vx) / r2,
        a * v * c,
        r,
    )


def rhs_fast(t: float | jnp.ndarray, y: jnp.ndarray, args: tuple[Craft, Controller]) -> jnp.ndarray:
    """`rhs` through the fast kernels: a drop-in diffrax vector field; args =
    (craft, controller)."""
    craft, ctrl = args
    return jnp.stack(rhs_lanes(y, craft, net_of_controller(ctrl), t))
