"""The thrust phase as a user would write it without JAX: numpy right-hand side + scipy solve_ivp.

An independent implementation of MODEL.md (sections 1-5; it shares no code with
sombrero_jax), used as the throughput baseline of ``benchmarks/throughput.py``
and as a cross-check of the published payloads. One genome at a time, scalar
float64 numpy, scipy's RK45 (Dormand-Prince 5(4)) with terminal events at the
outward 5.2 AU crossing and at 0.15 AU, on the state scaled to AU, v_E, AU/v_E
and m0 so that one rtol = atol means the same for every component.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

AU = 1.496e11  # m
GM_SUN = 1.327e20  # m^3/s^2
V_E = 29.78e3  # m/s
G0 = 9.81  # m/s^2
YEAR = 365.25 * 86400.0  # s
GM_J, R_J, V_J = 1.26686534e17, 71492e3, 13060.0
TU = AU / V_E  # s
MU = GM_SUN / (AU * V_E**2)


@dataclass(frozen=True)
class Mission:
    """MODEL.md defaults (direct case); flyby=True for the JGA case."""

    m0_max: float = 15189.0
    gamma: float = 0.02165
    mu_s: float = 0.30
    alpha_eps: float = 200.0
    kappa: float = 1.5
    isp: float = 6000.0
    eta: float = 0.75
    r_som: float = 0.30
    t_thrust: float = 141_912_000.0
    r_out: float = 5.2
    r_in: float = 0.15
    cut_r: float = 5.2
    cut_m_kg: float = 250.0
    cut_m_frac: float = 0.1
    cut_p_frac: float = 0.01
    flyby: bool = False
    flyby_rp_rj: float = 1.34
    r_target: float = 200.0
    t_target_yr: float = 25.0
    hidden: int = 20


def unpack(genome, hidden: int = 20):
    """(C3, launch angle, mu_pp, [(W, b), ...]) of a flat genome with one hidden layer."""
    g = np.asarray(genome, dtype=np.float64)
    layers, k = [], 3
    for n_in, n_out in ((4, hidden), (hidden, 2)):
        b = g[k : k + n_out]
        w = g[k + n_out : k + n_out + n_out * n_in].reshape(n_out, n_in)
        layers.append((w, b))
        k += n_out + n_out * n_in
    return g[0], g[1], g[2], layers


def evaluate(genome, mission: Mission = Mission(), rtol: float = 1e-7, atol: float = 1e-7) -> dict:
    """Payload (kg), t_200AU (yr) and the end of the thrust phase of one genome."""
    c3, angle, mu_pp, layers = unpack(genome, mission.hidden)
    (w1, b1), (w2, b2) = layers
    m0 = mission.m0_max * math.exp(-mission.gamma * c3)
    mu_eps = 1.0 - mission.mu_s - mu_pp
    p0 = mission.alpha_eps * mu_eps * m0  # W at 1 AU
    thrust0 = 2.0 * mission.eta * p0 / (G0 * mission.isp)  # N at full throttle, 1 AU
    acc0 = thrust0 / m0 * TU / V_E  # scaled
    mdot0 = thrust0 / (G0 * mission.isp) * TU / m0
    p_min = mission.cut_p_frac * mission.r_som ** (-mission.kappa)
    m_floor = mission.mu_s + mu_eps + max(mission.cut_m_kg / m0, mission.cut_m_frac)

    def rhs(t, s):
        x, y, vx, vy, m, _, ang = s
        r = math.hypot(x, y)
        v = math.hypot(vx, vy)
        phi = math.atan2(vx * y - vy * x, vx * x + vy * y)
        h = np.tanh(w1 @ np.array([r, ang / (2.0 * math.pi), phi, v]) + b1)
        o = w2 @ h + b2
        theta = -math.pi * math.exp(-(o[0] ** 2))
        u = min((1.0 - math.exp(-5.0 * o[1] ** 2)) / 0.8, 1.0)
        p = r ** (-mission.kappa)
        on = r <= mission.cut_r and m >= m_floor and p >= p_min and p0 > 0.0
        f = u * p if on else 0.0
        a = f * acc0 / m
        # thrust (-sin theta, cos theta) in the frame whose +y is the velocity, rotated into
        # the heliocentric frame by atan2(vy, vx) - pi/2
        rot = math.atan2(vy, vx) - 0.5 * math.pi
        tx, ty = -math.sin(theta), math.cos(theta)
        ax = a * (math.cos(rot) * tx - math.sin(rot) * ty)
        ay = a * (math.sin(rot) * tx + math.cos(rot) * ty)
        g = -MU / r**3
        return [vx, vy, g * x + ax, g * y + ay, -f * mdot0, a, (x * vy - y * vx) / r**2]

    def outward(t, s):
        return math.hypot(s[0], s[1]) - mission.r_out

    def sundive(t, s):
        return math.hypot(s[0], s[1]) - mission.r_in

    outward.terminal, outward.direction = True, 1.0
    sundive.terminal, sundive.direction = True, -1.0
    v_inf = math.sqrt(max(c3, 0.0)) * 1000.0 / V_E
    s0 = [1.0, 0.0, -math.sin(angle) * v_inf, math.cos(angle) * v_inf + 1.0, 1.0, 0.0, 0.0]
    sol = solve_ivp(
        rhs,
        (0.0, mission.t_thrust / TU),
        s0,
        method="RK45",
        rtol=rtol,
        atol=atol,
        events=(outward, sundive),
    )
    t_f, s_f = sol.t[-1], sol.y[:, -1]
    reached = sol.t_events[0].size > 0
    dived = sol.t_events[1].size > 0
    pos, vel = s_f[0:2] * AU, s_f[2:4] * V_E
    r_f = math.hypot(*pos)
    if reached and mission.flyby:
        vel = _flyby(pos, vel, mission.flyby_rp_rj * R_J)
    payload = s_f[4] * m0 - mission.mu_s * m0 - mu_eps * m0
    t200 = (t_f * TU + _time_to_radius(pos, vel, mission.r_target * AU)) / YEAR
    return dict(
        payload_kg=payload,
        t_200AU_yr=t200,
        reached_5p2AU=reached,
        sun_dive=dived,
        r_final_AU=r_f / AU,
        n_rhs=int(sol.nfev),
        status=int(sol.status),
    )


def _flyby(pos, vel, rp):
    r = math.hypot(*pos)
    v_jup = V_J * np.array([-pos[1], pos[0]]) / r
    rel = vel - v_jup
    delta = 2.0 * math.asin(1.0 / (1.0 + rp * float(rel @ rel) / GM_J))
    c, s = math.cos(delta), math.sin(delta)
    return np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]]) + v_jup


def _time_to_radius(pos, vel, r_target):
    """Keplerian time of flight (s) to r_target on a hyperbola (inf if bound)."""
    r = math.hypot(*pos)
    energy = 0.5 * float(vel @ vel) - GM_SUN / r
    if energy <= 0.0:
        return math.inf
    if r >= r_target:
        return 0.0
    a = GM_SUN / (2.0 * energy)
    h = pos[0] * vel[1] - pos[1] * vel[0]
    e = math.sqrt(1.0 + 2.0 * energy * h * h / GM_SUN**2)
    anomaly = lambda rr: math.acosh(max((1.0 + rr / a) / e, 1.0))  # noqa: E731
    f0 = anomaly(r) * (1.0 if float(pos @ vel) >= 0.0 else -1.0)
    f1 = anomaly(r_target)
    kepler = lambda f: e * math.sinh(f) - f  # noqa: E731
    return (kepler(f1) - kepler(f0)) * math.sqrt(a**3 / GM_SUN)


def time_per_trajectory(
    genomes, mission: Mission = Mission(), rtol: float = 1e-7, atol: float = 1e-7
):
    """(seconds per trajectory, results) of evaluating genomes one after another."""
    t0 = time.perf_counter()
    out = [evaluate(g, mission, rtol, atol) for g in genomes]
    return (time.perf_counter() - t0) / max(len(out), 1), out
