"""3D heliocentric two-body + SEP thrust dynamics (mission.dynamics=3d): MODEL.md section 2 out
of the ecliptic plane.

Frame: heliocentric ecliptic J2000 (model/sky.py's, with its z components); units: the planar
model's scaled units (AU, v_E, TU = AU / v_E, m0). Scaled state y (11,):

    0-2  x, y, z (AU)           6  m (m0)                      9  EP energy gain (v_E^2)
    3-5  vx, vy, vz (v_E)       7  delta-v integral (v_E)     10  integral of r dt (AU TU)
                                8  accumulated orbit angle (rad)

Components PLANAR_INDEX are those of the planar state (model/dynamics.py), in its order.

Steering: the orbit frame at a state is the velocity direction v_hat, the orbit normal k_hat =
r x v / |r x v| oriented to the ecliptic north (k_z >= 0; +z where r x v = 0) and k_hat x v_hat.
The thrust direction is cos(beta) (cos(theta) v_hat + sin(theta) k_hat x v_hat) + sin(beta)
k_hat: theta is the planar thrust angle (relative to the velocity, in the orbit plane, 0 =
prograde; the planar turn counter-clockwise seen from the north), beta the out-of-plane angle
(+ towards the north-oriented normal). In the ecliptic plane k_hat = +z and beta = 0 give the
planar thrust vector; a state with z = v_z = 0 and beta = 0 stays in the plane exactly.

Controller: the planar inputs (computed in the orbit plane: the flight-path angle is signed by
the north-oriented normal, the phasing inputs use the projection on the ecliptic), then z / r and
v_z / |v| (and under controller.inputs=phasing jupiter_node_phase, where Jupiter is in its
inclination cycle); outputs theta and the throttle by the planar law (model/controller.py
output_law) and sin(beta) = tanh(o2) (beta in (-90, 90) deg, 0 at o2 = 0).

The accumulated angle integrates |r x v| / r^2 with the sign of h_z: the angle swept in the
orbit plane (the true anomaly's rate on a conic), equal to the planar polar-angle rate in the
plane (and of its sign for a retrograde planar orbit).
"""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp

from . import fastmath
from . import sky as sky_model
from .constants import JUPITER_MEAN_MOTION, JUPITER_NODE_RAD, MU_SCALED, TU, TWO_PI, V_EARTH
from .controller import Controller, output_law
from .dynamics import (
    Craft,
    LaneNet,
    launch_genes,
    make_craft,
    materialise,
    mlp_lanes,
    net_of_controller,
    phasing_inputs,
    power_rel,
)
from .genome import INPUT_SETS_3D
from .space import space_genes

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from .params import ModelParams

N_STATE_3D = 11
POS, VEL = slice(0, 3), slice(3, 6)
I_M, I_DV, I_ANG, I_EP, I_RDT = 6, 7, 8, 9, 10
PLANAR_INDEX = (0, 1, 3, 4, I_M, I_DV, I_ANG, I_EP, I_RDT)  # the planar state's 9, in its order


def embed_state(y_planar: jnp.ndarray) -> jnp.ndarray:
    """The 3D state (..., 11) of a planar state (..., 9): z = v_z = 0."""
    y = jnp.asarray(y_planar)
    zero = jnp.zeros_like(y[..., :1])
    return jnp.concatenate([y[..., 0:2], zero, y[..., 2:4], zero, y[..., 4:]], axis=-1)


def planar_part(y: jnp.ndarray) -> jnp.ndarray:
    """The planar state's components (..., 9) of a 3D state (..., 11) (z and v_z dropped)."""
    return jnp.asarray(y)[..., PLANAR_INDEX]


def jupiter_node_phase(t, craft: Craft, sincos) -> jnp.ndarray:
    """sin(Jupiter's ecliptic longitude at ODE time t - its ascending node): the 3D phasing
    input, Jupiter's latitude over its orbit's inclination (sin b = sin i sin(l - node)), with the
    longitude modelled as model/dynamics.py phasing_inputs does (linear from the launch)."""
    lon = craft.jup_lon0 + JUPITER_MEAN_MOTION * t - JUPITER_NODE_RAD
    s, _ = sincos(jnp.mod(lon + jnp.pi, TWO_PI) - jnp.pi)
    return s


def beta_law(o2: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(sin beta, cos beta) of the third raw output: sin beta = tanh(o2), beta in (-pi/2, pi/2)."""
    sb = jnp.tanh(o2)
    return sb, jnp.sqrt((1.0 - sb) * (1.0 + sb))


def orbit_normal(x, y, z, vx, vy, vz):
    """(|r x v| signed by h_z, (k_x, k_y, k_z)): the unit orbit normal oriented to the ecliptic
    north (+z where r x v = 0). Componentwise: arrays of any (common) shape."""
    hx, hy, hz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    hn = jnp.sqrt(hx * hx + hy * hy + hz * hz)
    sgn = jnp.where(hz >= 0.0, 1.0, -1.0)
    ok = hn > 0.0
    den = jnp.where(ok, hn, 1.0)
    k = (
        jnp.where(ok, hx * sgn / den, 0.0),
        jnp.where(ok, hy * sgn / den, 0.0),
        jnp.where(ok, hz * sgn / den, 1.0),
    )
    return sgn * hn, k


def steer_vector(k, vel, v, cos_t, sin_t, cos_b, sin_b):
    """|v| times the unit vector at in-plane angle theta (from the velocity vel, counter-clockwise
    about k) and out-of-plane angle beta (towards k): three components; k from orbit_normal.

    k x v is written as z x v + (k - z) x v: the planar turn, exact as model/dynamics.py writes
    it, then the terms of the orbit plane's tilt (zero in the ecliptic plane)."""
    kx, ky, kz = k
    vx, vy, vz = vel
    kz1 = kz - 1.0
    turned = (
        (cos_t * vx - sin_t * vy) + sin_t * (ky * vz - kz1 * vy),
        (cos_t * vy + sin_t * vx) + sin_t * (kz1 * vx - kx * vz),
        cos_t * vz + sin_t * (kx * vy - ky * vx),
    )
    return tuple(cos_b * q + sin_b * v * kq for q, kq in zip(turned, k))


def launch_direction(pos, vel, angle, dec):
    """Unit vector (3,) of the launch excess: Earth's velocity vel turned by the launch angle
    (counter-clockwise about Earth's north-oriented orbit normal, model/launch.py's convention)
    and raised by dec (rad) towards that normal; pos, vel (3,) Earth's state."""
    _, k = orbit_normal(*pos, *vel)
    v = jnp.sqrt(jnp.sum(vel**2))
    u = steer_vector(k, tuple(vel), v, jnp.cos(angle), jnp.sin(angle), jnp.cos(dec), jnp.sin(dec))
    return jnp.stack(u) / v


def make_craft3d(
    params: ModelParams, genome: jnp.ndarray, launch_dec_rad: float | jnp.ndarray | None = None
) -> tuple[Craft, jnp.ndarray]:
    """The craft numbers (model/dynamics.py make_craft) and the scaled 3D initial state y0 (11,).

    sky=ideal: Earth at (1, 0, 0) AU moving along +y at v_E; sky=real: Earth's (EMB) 3D state at
    the launch date. The excess sqrt(C3) points along launch_direction(launch angle, dec), dec =
    ``launch_dec_rad`` (rad, traced; 0 launches in Earth's orbit plane; None: the genome's
    declination gene, model/space.py space_genes, where params.space is set, else 0). Under
    sky=ideal with dec = 0 the state is the planar y0 with z = v_z = 0.
    """
    if launch_dec_rad is None:
        launch_dec_rad = 0.0 if params.space is None else space_genes(params, genome).dec_rad
    craft, _ = make_craft(params, genome)
    c3, angle, _ = launch_genes(params, genome)
    if params.sky is None:
        pos, vel = jnp.asarray([1.0, 0.0, 0.0]), jnp.asarray([0.0, 1.0, 0.0])
    else:
        pos, vel = sky_model.body_state_3d(params.sky, "emb", craft.launch_jd)
    v_inf = jnp.sqrt(jnp.maximum(c3, 0.0)) * 1000.0 / V_EARTH
    excess = v_inf * launch_direction(pos, vel, angle, jnp.asarray(launch_dec_rad, pos.dtype))
    rest = jnp.asarray([1.0, 0.0, 0.0, 0.0, 0.0])
    return craft, jnp.concatenate([pos, vel + excess, rest])


class Thrust3D(NamedTuple):
    """What the controller and the thruster do at one 3D state."""

    inputs: jnp.ndarray  # (n_inputs,) the planar inputs, then z / r, v_z / |v|
    theta: jnp.ndarray  # rad, in-plane angle from the velocity, 0 = prograde
    beta: jnp.ndarray  # rad, out-of-plane angle, + towards the north-oriented orbit normal
    throttle: jnp.ndarray  # in [0, 1], after the cut-offs
    f: jnp.ndarray  # thrust in units of the full-throttle thrust at 1 AU
    thrust_N: jnp.ndarray
    power_W: jnp.ndarray  # available power P(r) (after the cap)
    direction: jnp.ndarray  # (3,) unit thrust direction (ecliptic J2000)


class _Math(NamedTuple):
    """The elementary functions of one kernel: library calls (the published path) or the
    vectorised fast ones (the lane pool)."""

    atan2: Callable
    sincos: Callable
    power_rel: Callable
    materialise: Callable
    lanes: bool  # the lane kernel's operation order (model/dynamics.py rhs_lanes)


def _sincos_lib(a):
    return jnp.sin(a), jnp.cos(a)


def _power_rel_lib(r, craft: Craft):
    return jnp.minimum(r ** (-craft.kappa), craft.cap_rel)


_LIB = _Math(jnp.arctan2, _sincos_lib, _power_rel_lib, lambda *xs: xs, False)
_FAST = _Math(fastmath.atan2, fastmath.sincos, power_rel, materialise, True)


def _fast(form: str) -> _Math:
    """The lane kernels' functions with power_rel's form (model/dynamics.py POWER_FORMS)."""
    return _FAST._replace(power_rel=lambda r, craft: power_rel(r, craft, form))


def _steer(y, craft: Craft, raw: Callable, n_inputs: int, t, math: _Math, law=None) -> dict:
    """Controller inputs, steering and thrust magnitude at the state y (a sequence of 11 arrays
    of a common shape). raw: inputs (sequence) -> the three raw network outputs; law: demand ->
    throttle (None: min(demand, 1); a smoothed controller's throttle_law, search/refine.py)."""
    x, yy, z, vx, vy, vz, m, ang = (y[i] for i in (0, 1, 2, 3, 4, 5, I_M, I_ANG))
    r2 = x * x + yy * yy + z * z
    r = jnp.sqrt(r2)
    v = jnp.sqrt(vx * vx + vy * vy + vz * vz)
    h_signed, k = orbit_normal(x, yy, z, vx, vy, vz)
    # in the plane the planar expressions themselves (the same bits as model/dynamics.py)
    in_plane = (yy * vz - z * vy == 0.0) & (z * vx - x * vz == 0.0)
    h_signed = jnp.where(in_plane, x * vy - yy * vx, h_signed)
    # the signed angle from v_hat to r_hat in the orbit plane (planar: det[v_hat; r_hat] = -h_z)
    det = jnp.where(in_plane, vx * yy - vy * x, -h_signed)
    phi = math.atan2(det, vx * x + vy * yy + vz * z)
    planar = [r, ang / TWO_PI, phi, v]
    extra = [z / r, vz / v]
    if n_inputs == INPUT_SETS_3D["phasing"]:
        rho = jnp.sqrt(x * x + yy * yy)
        planar += list(phasing_inputs(t, x, yy, rho, craft, math.sincos))
        extra.append(jupiter_node_phase(t, craft, math.sincos))
    inputs = math.materialise(*planar, *extra)
    o = raw(inputs)
    e, demand = output_law(o[0], o[1])  # theta = -pi e
    sin_t, cos_t = math.sincos(-jnp.pi * e)
    sin_b, cos_b = beta_law(o[2])
    p_rel = math.power_rel(r, craft)
    on = (r <= craft.r_cut) & (m >= craft.m_floor) & (p_rel >= craft.p_min_rel)
    throttle = jnp.where(on, jnp.minimum(demand, 1.0) if law is None else law(demand), 0.0)
    f, sin_t, cos_t, sin_b, cos_b = math.materialise(throttle * p_rel, sin_t, cos_t, sin_b, cos_b)
    return dict(
        r=r,
        r2=r2,
        v=v,
        h_signed=h_signed,
        k=k,
        inputs=inputs,
        e=e,
        throttle=throttle,
        p_rel=p_rel,
        f=f,
        trig=(cos_t, sin_t, cos_b, sin_b),
        lanes=math.lanes,
    )


def _derivative(y, craft: Craft, s: dict) -> tuple:
    """dy/dt (11 arrays) of the state y given its steering s (_steer)."""
    x, yy, z, vx, vy, vz, m = (y[i] for i in range(7))
    r, r2, v, f = s["r"], s["r2"], s["v"], s["f"]
    cos_t, sin_t, cos_b, sin_b = s["trig"]
    ux, uy, uz = steer_vector(s["k"], (vx, vy, vz), v, cos_t, sin_t, cos_b, sin_b)
    a = f * craft.acc0 / m
    g = -MU_SCALED / (r2 * r)
    if s["lanes"]:  # the operation order of rhs_lanes, else of rhs (bit for bit in the plane)
        av = a / v
        acc = tuple(g * q + av * u for q, u in ((x, ux), (yy, uy), (z, uz)))
    else:
        acc = tuple(g * q + a * u / v for q, u in ((x, ux), (yy, uy), (z, uz)))
    return (
        vx,
        vy,
        vz,
        *acc,
        -f * craft.mdot0,
        a,
        s["h_signed"] / r2,
        a * v * cos_t * cos_b,
        r,
    )


def _raw_of(ctrl: Controller) -> Callable:
    """The raw outputs of ctrl at a sequence of inputs, with the planar network's operations on
    the planar inputs and outputs: the first layer's out-of-plane columns are a separate product
    added to the planar one, beta's neuron a separate row. In the plane (z = v_z = 0, zero
    beta neuron) every operation of the planar network is repeated bit for bit, so the 3D
    right-hand side is the planar one to the last bit (the solver's error estimate, a difference
    of nearly equal stage sums, turns last-bit differences into different step sizes)."""
    n_p = ctrl.layout.n_planar_inputs
    ctrl = getattr(ctrl, "base", ctrl)  # a wrapped controller (search/refine.py): its network

    def raw(inputs):
        h = jnp.stack(inputs)
        for k, (w, b) in enumerate(zip(ctrl.weights[:-1], ctrl.biases[:-1])):
            h = jnp.tanh((w[:, :n_p] @ h[:n_p] + w[:, n_p:] @ h[n_p:]) + b if k == 0 else w @ h + b)
        w, b = ctrl.weights[-1], ctrl.biases[-1]
        return jnp.concatenate([w[:-1] @ h + b[:-1], w[-1:] @ h + b[-1:]])

    return raw


def _law_of(ctrl) -> Callable | None:
    """The throttle law of a controller that smooths it (search/refine.py SmoothController)."""
    return getattr(ctrl, "throttle_law", None)


def _raw_lanes(net: LaneNet) -> Callable:
    """The raw outputs of a LaneNet at a sequence of input arrays: model/dynamics.py's unrolled
    lane MLP (mlp_lanes), whose first layer and output rows accumulate in the planar order."""
    return partial(mlp_lanes, net)


def _thrust3d(y, craft: Craft, s: dict) -> Thrust3D:
    cos_t, sin_t, cos_b, sin_b = s["trig"]
    vel = tuple(y[i] for i in range(3, 6))
    u = steer_vector(s["k"], vel, s["v"], cos_t, sin_t, cos_b, sin_b)
    return Thrust3D(
        jnp.stack(s["inputs"]),
        -jnp.pi * s["e"],
        jnp.arcsin(sin_b),
        s["throttle"],
        s["f"],
        s["f"] * craft.acc0 * craft.m0 * V_EARTH / TU,
        s["p_rel"] * craft.P0,
        jnp.stack(u) / s["v"],
    )


def thrust3d(
    y: jnp.ndarray, craft: Craft, ctrl: Controller, t: float | jnp.ndarray | None = None
) -> Thrust3D:
    """Controller inputs, steering and thrust at the scaled 3D state y (11,) at ODE time t (TU;
    read by the phasing inputs only); ctrl of a Layout3D."""
    s = _steer(y, craft, _raw_of(ctrl), ctrl.layout.n_inputs, t, _LIB, _law_of(ctrl))
    return _thrust3d(y, craft, s)


def rhs3d(t: float | jnp.ndarray, y: jnp.ndarray, args: tuple[Craft, Controller]) -> jnp.ndarray:
    """dy/dt (11,) of the scaled 3D state; args = (craft, controller of a Layout3D)."""
    craft, ctrl = args
    s = _steer(y, craft, _raw_of(ctrl), ctrl.layout.n_inputs, t, _LIB, _law_of(ctrl))
    return jnp.stack(_derivative(y, craft, s))


# --- the fast right-hand side (lane axes trailing, as model/dynamics.py rhs_lanes) ----------


def thrust3d_lanes(
    y: jnp.ndarray | Sequence[jnp.ndarray], craft: Craft, net: LaneNet, t=None, form="general"
):
    """thrust3d at lane states y (11 x B) and times t (B): Thrust3D fields of shape B (inputs
    (n_inputs, *B), direction (3, *B)); form: power_rel's."""
    s = _steer(y, craft, _raw_lanes(net), net.weights[0].shape[1], t, _fast(form))
    return _thrust3d(y, craft, s)


def rhs3d_lanes(
    y: jnp.ndarray | Sequence[jnp.ndarray], craft: Craft, net: LaneNet, t=None, form="general"
) -> tuple:
    """dy/dt of the lane states y (11 x B) at the lane times t (B, TU; read by the phasing inputs
    only) as a tuple of 11 arrays of shape B; the network is a LaneNet of a Layout3D; form:
    power_rel's."""
    return _derivative(
        y, craft, _steer(y, craft, _raw_lanes(net), net.weights[0].shape[1], t, _fast(form))
    )


def rhs3d_fast(
    t: float | jnp.ndarray, y: jnp.ndarray, args: tuple[Craft, Controller]
) -> jnp.ndarray:
    """rhs3d through the fast kernels: a drop-in diffrax vector field; args = (craft, ctrl)."""
    craft, ctrl = args
    return jnp.stack(rhs3d_lanes(y, craft, net_of_controller(ctrl), t))
