"""An independent propagation check of the 3D patched-conic Jupiter flyby (mission.dynamics=3d,
mission.sky=real): the model's exit asymptote and v_inf against the same trajectory flown in
the gravity of the Sun and Jupiter, with no patched conic.

For a genome (--genome; a planar one is embedded in 3D by model/genome.py embed_planar_genome)
under --case and --set KEY=VALUE (plus mission.sky=real, mission.dynamics=3d, mode=simulate,
the genome file's launch date):
1. Model: the thrust phase (solve/diffrax_path3d.py solve_outcome_3d at --model-rtol) at
   --samples points and model/dynamics3d.py thrust3d there (the thrust vector history); its SOI
   entry (the event, else model/sky.py coast_encounter); model/flyby.py patched_conic_3d with
   the genome's r_p and B-plane angle about Jupiter's velocity (model/sky.py body_state_3d);
   model/sky.py exit_direction_3d; and app/evaluate.py evaluate_population's Metrics.
2. Flown: scipy's DOP853 (rtol 1e-12), SI, heliocentric ecliptic J2000, from the model's launch
   state. The Sun; Jupiter, a point mass at its system barycentre (DE421 read by jplephem from
   skyfield-data's de421.bsp, tabulated every 6 h and Hermite-interpolated, < 1 m; else the
   packaged excerpt), and its indirect term (the Sun's acceleration towards Jupiter); the thrust:
   a cubic spline of the model's thrust vector over a mass integrated here with the model's mass
   flow |T| / (g0 Isp), off after the model's thrust phase. The closest approach by an event, in
   steps of at most 1 h within 0.5 AU of Jupiter; the asymptote and v_inf of the heliocentric
   osculating hyperbola (this file's formulas) --end-AU from Jupiter. GM_sun and GM_J are
   model/constants.py's: this measures the patched conic, not the constants.
3. Aimed: the model does not make the trajectory pass Jupiter at r_p (any SOI entry counts; r_p
   and the B-plane angle are free genes, a navigation correction implied). Flown as it is, the
   default (a planar genome in 3D) misses by 365 R_J: Jupiter is 0.12 AU north of the ecliptic
   in 2040. So an impulse --lead-days before the SOI entry is solved (Newton on the B vector) for
   the flown flyby to have the genome's closest approach and B-plane angle (of the osculating
   Jovicentric hyperbola there, model/flyby.py bplane_frame's convention), and the patched
   conic is evaluated on the same aimed trajectory (its Sun-only flight to the SOI entry, then
   the model's functions): their difference is the patched conic's error.

Measured (the default, launch 2037-10-11: v_inf at Jupiter 35.9 km/s, r_p 1.35 R_J, turn 60.6
deg, heliocentric v_inf 42.3 km/s; aimed by 325 m/s 400 days before the SOI entry): patched
conic - flown = 0.137 deg (in longitude: in the flyby's plane), -81 m/s in v_inf (-0.19 %); aimed
100, 250 or 600 days before: 0.137-0.143 deg, -81 to -83 m/s. Why: the patched conic turns
v_inf at the SOI entry point and time; the craft turns some 15 days later, 0.32 AU further on,
so that the model's outgoing leg is offset by about 2 r_SOI sin(delta/2) (0.32 AU) at r_J = 5.4
AU from the Sun: its energy by up to GM_sun |offset| / r_J^2, i.e. |dv_inf| <= GM_sun 2 r_SOI
sin(delta/2) / (r_J^2 v_inf) = 230 m/s, the direction by up to that over v_inf, 0.31 deg (the
tests' bound). The error is proportional to r_SOI (mission.r_soi_AU 0.1, 0.2, 0.32, 0.48: 0.042,
0.084, 0.137, 0.213 deg; -31, -54, -81, -118 m/s): the finite SOI, not Jupiter's pull outside
it (which grows as the SOI shrinks) nor the Sun's tide inside (some 30 m/s). The same turn at
Jupiter itself ("point": a zero-radius SOI at the straight-line closest approach; not the
model) is within 0.024 deg and +4 m/s. Smaller: the thrust spline (O(h^2) at the throttle's
saturation kinks: 61 km, 0.002 m/s, 0.2 g after 3 yr with 16384 samples, 970 km with 4096;
the model's exit moves 3e-6 deg); the heliocentric asymptote itself, defined to about 0.01 deg
(it moves 0.008 deg from 2 to 10 AU from Jupiter: Jupiter's pull, the Sun's reflex of 12 m/s).

Usage (about 40 s on 2 shared cores): python benchmarks/threebody_check.py [--genome PATH]
    [--case jga] [--set KEY=VALUE ...] [--lead-days 400] [--end-AU 2] [--out result.json]
"""

from __future__ import annotations

import argparse
import bisect
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from sombrero_jax import load_config, load_genome
from sombrero_jax.app.adapters import make_params, static_of
from sombrero_jax.model import constants, sky
from sombrero_jax.model.constants import AU, GM_JUPITER, GM_SUN, R_JUPITER, TU, V_EARTH
from sombrero_jax.model.dynamics3d import thrust3d
from sombrero_jax.model.flyby import patched_conic_3d
from sombrero_jax.model.genome import Layout, embed_planar_genome
from sombrero_jax.model.space import space_genes
from sombrero_jax.solve.diffrax_path3d import solve_outcome_3d

jax.config.update("jax_enable_x64", True)

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_GENOME = ROOT / "conf" / "genomes" / "nose_jga_2037-10-11.json"
DAY = 86400.0
YEAR_S = 365.25 * DAY
OBLIQUITY_RAD = math.radians(84381.448 / 3600.0)  # IAU 1976, DE421's ICRF -> ecliptic J2000
RTOL = 1e-12
ATOL = (1e-3, 1e-3, 1e-3, 1e-9, 1e-9, 1e-9, 1e-9)  # m, m/s, kg
R_INNER_M = 0.5 * AU  # within this distance of Jupiter the flight takes steps of 1 h at most
GATE_M = 2.0 * AU  # a closest approach farther from Jupiter is not the encounter
INNER_MAX_STEP_S = 3600.0
EPH_STEP_S = 0.25 * DAY
# flyby_geometry's fields reported
KEEP = ("r_p_RJ", "v_inf_kms", "v_inf_in_kms", "bplane_deg", "turn_deg")


# --- Jupiter, read from DE421 independently of model/ephemeris.py ---------------------------


def de421_bsp() -> str | None:
    """Path of DE421 (skyfield-data's de421.bsp, as the tests that use jplephem) or None."""
    try:
        import jplephem.spk  # noqa: F401
        import skyfield_data
    except ImportError:
        return None
    path = os.path.join(os.path.dirname(skyfield_data.__file__), "data", "de421.bsp")
    return path if os.path.isfile(path) else None


class Jupiter:
    """Jupiter's heliocentric ecliptic-J2000 position (m) and velocity (m/s) at t (s after
    jd0), cubic Hermite interpolation of a table every EPH_STEP_S (0.25 m from DE421 at most)."""

    def __init__(self, jd0: float, days: float):
        self.jd0 = jd0
        jd = jd0 + np.arange(0.0, days + 2 * EPH_STEP_S / DAY, EPH_STEP_S / DAY)
        path = de421_bsp()
        if path is not None:
            from jplephem.spk import SPK

            kernel = SPK.open(path)
            try:
                rs, vs = kernel[0, 10].compute_and_differentiate(jd)
                rj, vj = kernel[0, 5].compute_and_differentiate(jd)
            finally:
                kernel.close()
            c, s = math.cos(OBLIQUITY_RAD), math.sin(OBLIQUITY_RAD)
            rot = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
            pos, vel = (rot @ (rj - rs)).T * 1e3, (rot @ (vj - vs)).T * 1e3 / DAY
            self.source = f"DE421 read by jplephem ({path})"
        else:  # the project's packaged excerpt (model/ephemeris.py)
            from sombrero_jax.app.ephemeris_data import load_ephemeris
            from sombrero_jax.model.ephemeris import AU_M, heliocentric_ecliptic

            p, v = heliocentric_ecliptic(load_ephemeris(), "jupiter", jnp.asarray(jd))
            pos, vel = np.asarray(p) * AU_M, np.asarray(v) * AU_M / DAY
            self.source = "the project's DE421 excerpt (model/ephemeris.py heliocentric_ecliptic)"
        if not np.all(np.isfinite(pos)):
            raise ValueError("the flight runs past the end of the ephemeris")
        self.pos, self.vel = pos.tolist(), vel.tolist()
        self.n = len(self.pos)

    def state(self, t: float) -> tuple[list, list]:
        u = t / EPH_STEP_S
        i = min(max(int(u), 0), self.n - 2)
        s = u - i
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, 3 * s2 - 2 * s3, s3 - s2
        d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, 6 * s - 6 * s2, 3 * s2 - 2 * s
        p0, p1, v0, v1 = self.pos[i], self.pos[i + 1], self.vel[i], self.vel[i + 1]
        h = EPH_STEP_S
        pos = [h00 * p0[k] + h * h10 * v0[k] + h01 * p1[k] + h * h11 * v1[k] for k in range(3)]
        vel = [(d00 * p0[k] + d01 * p1[k]) / h + d10 * v0[k] + d11 * v1[k] for k in range(3)]
        return pos, vel


# --- the thrust history and the flight ------------------------------------------------------


class ThrustHistory:
    """The model's thrust vector T(t) (N) as a cubic spline of its samples on [0, t_end] (s)."""

    def __init__(self, t_s: np.ndarray, thrust_N: np.ndarray):
        spline = CubicSpline(t_s, thrust_N, axis=0)
        self.x = spline.x.tolist()
        self.c = np.transpose(spline.c, (1, 0, 2)).tolist()  # (n - 1, 4, 3)
        self.t_end = float(t_s[-1])

    def __call__(self, t: float) -> list:
        i = min(max(bisect.bisect_right(self.x, t) - 1, 0), len(self.c) - 1)
        d = t - self.x[i]
        c0, c1, c2, c3 = self.c[i]
        return [((c0[k] * d + c1[k]) * d + c2[k]) * d + c3[k] for k in range(3)]


@dataclasses.dataclass
class Flight:
    """The equations of motion (SI, heliocentric ecliptic J2000, t in s after the launch):
    state (x, y, z, vx, vy, vz, m); thrust from ``history`` before ``t_cut``."""

    jupiter: Jupiter
    history: ThrustHistory
    isp_s: float
    t_cut: float
    with_jupiter: bool = True

    def rhs(self, t, y):
        x, yy, z, vx, vy, vz, m = y.tolist()
        r2 = x * x + yy * yy + z * z
        g = -GM_SUN / (r2 * math.sqrt(r2))
        ax, ay, az = g * x, g * yy, g * z
        if self.with_jupiter:
            (jx, jy, jz), _ = self.jupiter.state(t)
            dx, dy, dz = x - jx, yy - jy, z - jz
            d2, rj2 = dx * dx + dy * dy + dz * dz, jx * jx + jy * jy + jz * jz
            gd, gi = GM_JUPITER / (d2 * math.sqrt(d2)), GM_JUPITER / (rj2 * math.sqrt(rj2))
            ax -= gd * dx + gi * jx
            ay -= gd * dy + gi * jy
            az -= gd * dz + gi * jz
        mdot = 0.0
        if t < self.t_cut:
            tx, ty, tz = self.history(t)
            mdot = -math.sqrt(tx * tx + ty * ty + tz * tz) / (constants.G0 * self.isp_s)
            ax, ay, az = ax + tx / m, ay + ty / m, az + tz / m
        return [vx, vy, vz, ax, ay, az, mdot]

    def relative(self, t, y):
        """Jovicentric position (m) and velocity (m/s) of the state y at t."""
        pj, vj = self.jupiter.state(t)
        return np.asarray(y[:3]) - pj, np.asarray(y[3:6]) - vj

    def distance(self, t, y) -> float:
        return float(np.linalg.norm(self.relative(t, y)[0]))

    def run(self, t0, y0, t1, events=(), max_step=np.inf):
        """solve_ivp from (t0, y0) towards t1 (split at t_cut, where the thrust stops); returns
        (t, y, the event that stopped it or None, its index)."""
        t, y = t0, np.asarray(y0, dtype=np.float64)
        cuts = [c for c in (self.t_cut,) if min(t0, t1) < c < max(t0, t1)]
        for stop in [*cuts, t1]:
            kw = dict(method="DOP853", rtol=RTOL, atol=ATOL, max_step=max_step)
            sol = solve_ivp(self.rhs, (t, stop), y, events=list(events), **kw)
            if sol.status < 0:
                raise RuntimeError(f"the flight failed at {sol.t[-1] / DAY:.3f} d: {sol.message}")
            t, y = float(sol.t[-1]), sol.y[:, -1]
            for k, te in enumerate(sol.t_events):
                if len(te):
                    return float(te[-1]), sol.y_events[k][-1], k
        return t, y, None


def _event(fn, direction: float):
    ev = lambda t, y: fn(t, y)  # noqa: E731 (a terminal solve_ivp event)
    ev.terminal, ev.direction = True, direction
    return ev


class Flyby(NamedTuple):
    t_peri: float  # s, the closest approach
    y_peri: np.ndarray  # (7,) there
    t_end: float
    y_end: np.ndarray  # at end_m from Jupiter (outbound)


def fly_past(flight: Flight, t0, y0, end_m: float | None, t_max: float) -> Flyby:
    """The flight from (t0, y0) past Jupiter: to R_INNER_M, the closest approach inside it with
    steps of INNER_MAX_STEP_S at most, out to R_INNER_M, then to end_m from Jupiter (None: stop
    at the closest approach). A flight that never comes within R_INNER_M has its closest
    approach outside (the first local minimum of the distance within GATE_M of Jupiter)."""
    dist = lambda t, y: flight.distance(t, y)  # noqa: E731
    radial = _event(lambda t, y: float(np.dot(*flight.relative(t, y))), 1.0)
    inside = _event(lambda t, y: dist(t, y) - R_INNER_M, -1.0)
    t, y, k = t0, np.asarray(y0), 0
    while dist(t0, y0) >= R_INNER_M:
        t, y, k = flight.run(t, y, t_max, (inside, radial))
        if k is None:
            raise RuntimeError("no closest approach to Jupiter before the flight's horizon")
        if k == 0 or dist(t, y) < GATE_M:
            break
        t, y = t + 1.0, flight.run(t, y, t + 1.0)[1]  # past a far local minimum of the distance
    if k == 0:  # inside the inner sphere: its closest approach
        t, y, k = flight.run(t, y, t_max, (radial,), max_step=INNER_MAX_STEP_S)
        if k is None:
            raise RuntimeError("no closest approach inside the inner sphere")
    t_p, y_p = t, y
    if end_m is None:
        return Flyby(t_p, y_p, math.nan, np.full(7, np.nan))
    if dist(t, y) < R_INNER_M:
        out = _event(lambda t, y: dist(t, y) - R_INNER_M, 1.0)
        t, y, _ = flight.run(t, y, t_max, (out,), max_step=INNER_MAX_STEP_S)
    t, y, k = flight.run(t, y, t_max, (_event(lambda t, y: dist(t, y) - end_m, 1.0),))
    if k is None:
        raise RuntimeError(f"the flight did not reach {end_m / AU:.3g} AU from Jupiter")
    return Flyby(t_p, y_p, t, y)


# --- conics, written here (independent of model/sky.py and model/flyby.py) ------------------


class Conic(NamedTuple):
    v_inf: float  # m/s (NaN: bound)
    u_out: np.ndarray  # unit outgoing asymptote (velocity at t -> +inf)
    u_in: np.ndarray  # unit incoming asymptote (velocity at t -> -inf)
    b_vec: np.ndarray  # m, B vector (focus to where the incoming asymptote meets the B-plane)
    r_p: float  # m, periapsis
    e: float


def conic(r: np.ndarray, v: np.ndarray, mu: float) -> Conic:
    """The Kepler conic through (r, v): with h = r x v, the eccentricity vector e = v x h / mu -
    r_hat, P = e_hat, Q = h_hat x P and cos(alpha) = 1 / e, the asymptotes are u_out = -cos(alpha)
    P + sin(alpha) Q and u_in = cos(alpha) P + sin(alpha) Q; B = u_in x h / v_inf."""
    rn = float(np.linalg.norm(r))
    energy = 0.5 * float(v @ v) - mu / rn
    h = np.cross(r, v)
    hn = float(np.linalg.norm(h))
    e_vec = np.cross(v, h) / mu - r / rn
    e = float(np.linalg.norm(e_vec))
    r_p = hn * hn / (mu * (1.0 + e))
    if energy <= 0.0 or e <= 1.0:
        nan3 = np.full(3, np.nan)
        return Conic(math.nan, nan3, nan3, nan3, r_p, e)
    v_inf = math.sqrt(2.0 * energy)
    p_hat = e_vec / e
    q_hat = np.cross(h / hn, p_hat)
    ca, sa = 1.0 / e, math.sqrt(e * e - 1.0) / e
    u_in = ca * p_hat + sa * q_hat
    return Conic(v_inf, -ca * p_hat + sa * q_hat, u_in, np.cross(u_in, h) / v_inf, r_p, e)


def bplane_angle(s: np.ndarray, b_vec: np.ndarray) -> float:
    """The B-plane angle (rad) of B about the approach direction s: atan2(B . R, B . T) with
    T = s x k / |s x k| (k the ecliptic north), R = s x T (model/flyby.py's convention)."""
    t = np.cross(s, [0.0, 0.0, 1.0])
    t /= np.linalg.norm(t)
    return math.atan2(float(b_vec @ np.cross(s, t)), float(b_vec @ t))


def lon_lat(u: np.ndarray) -> tuple[float, float]:
    return math.degrees(math.atan2(u[1], u[0])) % 360.0, math.degrees(math.asin(u[2]))


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b)))


def exit_of(pos: np.ndarray, vel: np.ndarray) -> dict:
    """The heliocentric asymptote of (pos, vel) (SI): lon, lat (deg), v_inf (km/s), unit u."""
    c = conic(np.asarray(pos), np.asarray(vel), GM_SUN)
    lon, lat = lon_lat(c.u_out)
    return dict(lon_deg=lon, lat_deg=lat, v_inf_kms=c.v_inf / 1e3, u=c.u_out.tolist())


def flyby_geometry(flight: Flight, t: float, y: np.ndarray) -> dict:
    """The flown flyby at its closest approach: distance, the osculating Jovicentric hyperbola's
    v_inf, B vector and B-plane angle, turn angle."""
    r, v = flight.relative(t, y)
    c = conic(r, v, GM_JUPITER)
    return dict(
        r_p_RJ=float(np.linalg.norm(r)) / R_JUPITER,
        v_inf_kms=c.v_inf / 1e3,
        v_inf_in_kms=(c.u_in * c.v_inf / 1e3).tolist(),
        bplane_deg=math.degrees(bplane_angle(c.u_in, c.b_vec)),
        turn_deg=angle_deg(c.u_in, c.u_out),
    )


# --- the model's side -----------------------------------------------------------------------


class ModelCase(NamedTuple):
    cfg: object
    static: object  # of a Layout3D
    params: object  # with params.space set
    genome: jnp.ndarray  # 3D
    launch_jd: float
    rp_RJ: float
    bplane_rad: float
    dec_rad: float
    embedded: bool  # the genome file was planar, embedded in 3D


def model_case(genome_path, case: str, overrides: list[str], rtol: float) -> ModelCase:
    """The config (mission.sky=real, mission.dynamics=3d, mode=simulate, the genome file's launch
    date unless set), its 3D layout and parameters at rtol, the genome in 3D."""
    genome, meta = load_genome(genome_path)
    ov = ["mode=simulate", "mission.sky=real", "mission.dynamics=3d", *overrides]
    if meta.get("launch_date") and not any(o.startswith("initial.launch_date=") for o in ov):
        ov.append(f"initial.launch_date={str(meta['launch_date'])[:10]}")
    cfg = load_config(case, ov)
    static, params = static_of(cfg), make_params(cfg, rtol=rtol, atol=rtol)
    lay3 = static.layout
    planar = Layout(
        lay3.hidden_width, lay3.n_hidden_layers, lay3.n_planar_inputs, 2, lay3.n_mission
    )
    embedded = genome.size == planar.length
    if embedded:
        genome = embed_planar_genome(planar, genome)
    elif genome.size != lay3.length:
        raise ValueError(
            f"genome={genome_path}: {genome.size} genes, neither the planar layout's "
            f"{planar.length} nor the 3D layout's {lay3.length}"
        )
    g = jnp.asarray(genome)
    mg, sg = sky.mission_genes(params.sky, g), space_genes(params, g)
    gene = (float(mg.launch_jd), float(mg.rp_RJ), float(sg.bplane_rad), float(sg.dec_rad))
    return ModelCase(cfg, static, params, g, *gene, embedded)


class ThrustPhase(NamedTuple):
    t_s: np.ndarray  # (n,) the save grid and the end
    y: np.ndarray  # (n, 11) scaled
    thrust_N: np.ndarray  # (n, 3) vectors
    m0_kg: float
    isp_s: float
    soi_event: bool  # the thrust phase ended at the SOI entry
    steps: int


def model_thrust_phase(mc: ModelCase, n_save: int) -> ThrustPhase:
    """The model's 3D thrust phase, saved on n_save uniform points from the launch to its end
    (solved twice: the first finds the end)."""

    @jax.jit
    def solve(params, genome, save_ts):
        craft, ctrl, ts, ys, out = solve_outcome_3d(mc.static, params, genome, save_ts=save_ts)
        ok = jnp.isfinite(ts)
        tt, yy = jnp.where(ok, ts, 0.0), jnp.where(ok[:, None], ys, ys[0])
        th = jax.vmap(lambda t, y: thrust3d(y, craft, ctrl, t))(tt, yy)
        return craft.m0, ts, ys, th.thrust_N[:, None] * th.direction, out

    t1 = float(mc.params.t_thrust) / TU
    for _ in range(2):  # the grid stops one interval short of t1, the end follows
        save_ts = jnp.linspace(0.0, t1, n_save + 1)[:-1]
        m0, ts, ys, thrust, out = solve(mc.params, mc.genome, save_ts)
        ts, ok = np.asarray(ts), np.isfinite(np.asarray(ts))
        t1 = float(ts[ok][-1])
    keep = ok & np.concatenate([np.diff(np.where(ok, ts, np.inf)) > 0.0, [True]])
    return ThrustPhase(
        ts[keep] * TU,
        np.asarray(ys)[keep],
        np.asarray(thrust)[keep],
        float(m0),
        float(mc.params.isp),
        bool(out.event_out & ~out.event_r_out),
        int(out.n_steps),
    )


def model_encounter(mc: ModelCase, tp: ThrustPhase):
    """The model's SOI entry (t s, pos m, vel m/s): the thrust phase's SOI event, else its 3D
    coast's (model/sky.py coast_encounter); None without one."""
    t_f, y_f = float(tp.t_s[-1]), tp.y[-1]
    if tp.soi_event:
        return t_f, y_f[0:3] * AU, y_f[3:6] * V_EARTH
    p, jd = mc.params, mc.launch_jd
    enc = sky.coast_encounter(
        p.sky, jd, jnp.asarray(t_f / TU), *map(jnp.asarray, (y_f[:3], y_f[3:6]))
    )
    if not bool(enc.found):
        return None
    return float(enc.t) * TU, np.asarray(enc.pos) * AU, np.asarray(enc.vel) * V_EARTH


def model_flyby(mc: ModelCase, t_s: float, pos_m, vel_ms, fn=None) -> dict:
    """patched_conic_exit (or fn) at the SOI entry t_s after the launch with the genome's genes."""
    fn = fn or patched_conic_exit
    return fn(mc.params.sky, mc.launch_jd + t_s / DAY, pos_m, vel_ms, mc.rp_RJ, mc.bplane_rad)


def patched_conic_exit(sky_params, jd: float, pos_m, vel_ms, rp_RJ: float, bplane_rad: float):
    """model/flyby.py patched_conic_3d at the SOI entry (JD, heliocentric SI state) about
    Jupiter's velocity there (model/sky.py body_state_3d), then model/sky.py exit_direction_3d."""
    _, vj = sky.body_state_3d(sky_params, "jupiter", jnp.asarray(jd))
    fb = patched_conic_3d(
        jnp.asarray(vel_ms), vj * V_EARTH, jnp.asarray(rp_RJ * R_JUPITER), bplane_rad
    )
    ex = sky.exit_direction_3d(jnp.asarray(pos_m), fb.vel_out, GM_SUN)
    v_out = np.asarray(fb.vel_out)
    v_inf = math.sqrt(float(v_out @ v_out) - 2.0 * GM_SUN / float(np.linalg.norm(pos_m)))
    return dict(
        flyby_jd=jd,
        lon_deg=float(ex.longitude_deg),
        lat_deg=float(ex.latitude_deg),
        v_inf_kms=v_inf / 1e3,
        u=np.asarray(ex.direction).tolist(),
        v_inf_jupiter_kms=float(np.linalg.norm(np.asarray(fb.v_inf_in))) / 1e3,
        turn_deg=math.degrees(float(fb.delta)),
    )


def point_patch(sp, jd: float, pos_m, vel_ms, rp_RJ: float, bplane_rad: float) -> dict:
    """For comparison, not the model: patched_conic_exit's turn moved to Jupiter itself (an SOI
    of zero radius): the turned v_inf added to Jupiter's velocity at Jupiter's position, both at
    the straight-line closest approach jd + (r_J - r) . v_inf / v_inf^2 of the SOI entry state
    (JD jd, pos, vel SI; model/sky.py body_state_3d, model/flyby.py patched_conic_3d, model/sky.py
    exit_direction_3d)."""
    pj, vj = (np.asarray(a) for a in sky.body_state_3d(sp, "jupiter", jnp.asarray(jd)))
    rel, v_in = pj * AU - np.asarray(pos_m), np.asarray(vel_ms) - vj * V_EARTH
    jd_p = jd + float(rel @ v_in) / float(v_in @ v_in) / DAY
    pj, vj = (np.asarray(a) for a in sky.body_state_3d(sp, "jupiter", jnp.asarray(jd_p)))
    fb = patched_conic_3d(
        jnp.asarray(v_in), jnp.zeros(3), jnp.asarray(rp_RJ * R_JUPITER), bplane_rad
    )
    v_out = np.asarray(fb.v_inf_out) + vj * V_EARTH
    ex = sky.exit_direction_3d(jnp.asarray(pj * AU), jnp.asarray(v_out), GM_SUN)
    v_inf = math.sqrt(float(v_out @ v_out) - 2.0 * GM_SUN / float(np.linalg.norm(pj * AU)))
    return dict(
        flyby_jd=jd_p,
        lon_deg=float(ex.longitude_deg),
        lat_deg=float(ex.latitude_deg),
        v_inf_kms=v_inf / 1e3,
        u=np.asarray(ex.direction).tolist(),
    )


def model_metrics(mc: ModelCase, rtol: float) -> dict | None:
    """app/evaluate.py evaluate_population's exit numbers (an error message where it fails)."""
    try:
        from sombrero_jax.app.evaluate import evaluate_population

        m = evaluate_population(mc.cfg, np.asarray(mc.genome)[None], rtol=rtol, atol=rtol)
        return dict(
            lon_deg=float(m.exit_longitude_deg[0]),
            lat_deg=float(m.exit_latitude_deg[0]),
            v_inf_kms=float(m.v_inf_AU_per_yr[0]) * constants.AU_PER_YR / 1e3,
            flyby_jd=float(m.flyby_jd[0]),
            r_p_RJ=float(m.r_p_RJ[0]),
        )
    except Exception as exc:  # report, do not stop the check
        return dict(error=f"{type(exc).__name__}: {exc}"[:300])


# --- the check ------------------------------------------------------------------------------


def to_si(y_scaled: np.ndarray, m0_kg: float) -> np.ndarray:
    """(7,) SI state of a scaled 3D model state (11,)."""
    return np.concatenate([y_scaled[0:3] * AU, y_scaled[3:6] * V_EARTH, [y_scaled[6] * m0_kg]])


def soi_entry(flight: Flight, r_soi: float, t0, y0, t_max):
    """The Sun-only flight from (t0, y0) to the SOI entry (Jupiter's distance r_soi m, falling):
    (t, y), or None before t_max."""
    ev = _event(lambda t, y: flight.distance(t, y) - r_soi, -1.0)
    sun_only = dataclasses.replace(flight, with_jupiter=False)
    # steps short enough not to step over the sphere (a chord at 50 km/s takes 4 of them)
    t, y, k = sun_only.run(t0, y0, t_max, (ev,), max_step=0.25 * r_soi / 5e4)
    return (t, y) if k is not None else None


def aim(flight: Flight, t_tcm, y_tcm, target_rp_m, target_bplane, t_max, tol_rel=1e-6):
    """The impulse dv (m/s, (3,)) at t_tcm that gives the flown flyby the closest approach
    target_rp_m and the B-plane angle target_bplane (rad): Newton on the B vector (B . T,
    B . R) of the osculating Jovicentric hyperbola at the closest approach, the least-norm step
    of a forward-difference Jacobian (2 x 3), until |B residual| < tol_rel |B|. Returns (dv,
    iterations, |residual| m)."""

    def b_residual(dv):
        y = np.asarray(y_tcm, dtype=np.float64).copy()
        y[3:6] += dv
        fb = fly_past(flight, t_tcm, y, None, t_max)
        r, v = flight.relative(fb.t_peri, fb.y_peri)
        c = conic(r, v, GM_JUPITER)
        t = np.cross(c.u_in, [0.0, 0.0, 1.0])
        t /= np.linalg.norm(t)
        rr = np.cross(c.u_in, t)
        mu_v2 = GM_JUPITER / c.v_inf**2
        b_star = target_rp_m * math.sqrt(1.0 + 2.0 * mu_v2 / target_rp_m)
        want = b_star * np.array([math.cos(target_bplane), math.sin(target_bplane)])
        return np.array([c.b_vec @ t, c.b_vec @ rr]) - want, b_star

    dv = np.zeros(3)
    res, b_star = b_residual(dv)
    for it in range(1, 13):
        step = 1.0  # m/s
        jac = np.column_stack([(b_residual(dv + step * e)[0] - res) / step for e in np.eye(3)])
        dv = dv - np.linalg.pinv(jac) @ res
        res, b_star = b_residual(dv)
        if np.linalg.norm(res) < tol_rel * b_star:
            return dv, it, float(np.linalg.norm(res))
    raise RuntimeError(f"aiming did not converge: |B residual| {np.linalg.norm(res):.3g} m")


def run_check(
    genome_path=DEFAULT_GENOME,
    case: str = "jga",
    overrides: tuple[str, ...] = (),
    *,
    model_rtol: float = 1e-12,
    n_save: int = 16384,
    lead_days: float = 400.0,
    end_AU: float = 2.0,
    far_AU: float | None = 10.0,
    metrics: bool = True,
    log=print,
) -> dict:
    """The whole check (module docstring); returns the result dict (JSON-ready)."""
    clock = time.perf_counter()
    mc = model_case(genome_path, case, list(overrides), model_rtol)
    tp = model_thrust_phase(mc, n_save)
    t_f, y_f = float(tp.t_s[-1]), tp.y[-1]
    log(f"model thrust phase: {t_f / YEAR_S:.4f} yr, {tp.steps} steps, SOI event {tp.soi_event}")
    enc = model_encounter(mc, tp)
    model = model_flyby(mc, *enc) if enc is not None else None
    # the independent flight
    horizon = t_f + 6.0 * YEAR_S
    jup = Jupiter(mc.launch_jd, horizon / DAY + 1.0)
    flight = Flight(jup, ThrustHistory(tp.t_s, tp.thrust_N), tp.isp_s, t_cut=t_f)
    y0 = to_si(tp.y[0], tp.m0_kg)
    r_soi = float(mc.params.sky.r_soi_AU) * AU
    # 1. the Sun-only flight reproduces the model's thrust phase (and its patched conic)
    y_tf = dataclasses.replace(flight, with_jupiter=False).run(0.0, y0, t_f)[1]
    ym = to_si(y_f, tp.m0_kg)
    repro = dict(
        dr_km_at_thrust_end=float(np.linalg.norm(y_tf[:3] - ym[:3])) / 1e3,
        dv_ms_at_thrust_end=float(np.linalg.norm(y_tf[3:6] - ym[3:6])),
        dm_kg_at_thrust_end=float(y_tf[6] - ym[6]),
    )
    sun = soi_entry(flight, r_soi, 0.0, y0, horizon) if enc is not None else None
    if sun is not None:
        sun_model = model_flyby(mc, sun[0], sun[1][:3], sun[1][3:6])
        repro["dt_soi_entry_s"] = sun[0] - enc[0]
        repro["exit_angle_deg"] = angle_deg(np.asarray(sun_model["u"]), np.asarray(model["u"]))
    log(f"Sun-only reproduction: {repro}")
    # 2. flown as it is (no aim)
    fb = fly_past(flight, 0.0, y0, end_AU * AU, horizon)
    as_is = dict(
        flyby_jd=mc.launch_jd + fb.t_peri / DAY,
        **{k: v for k, v in flyby_geometry(flight, fb.t_peri, fb.y_peri).items() if k in KEEP},
        exit=exit_of(fb.y_end[:3], fb.y_end[3:6]),
    )
    log(f"flown as it is: closest approach {as_is['r_p_RJ']:.1f} R_J")
    t_tcm = max((enc[0] if enc is not None else fb.t_peri) - lead_days * DAY, 0.0)
    y_tcm = flight.run(0.0, y0, t_tcm)[1]
    # 3. aimed: the impulse at t_tcm, the flown flyby at the genome's r_p and B-plane angle
    t_cut = t_f
    for _ in range(3):
        flight.t_cut = t_cut
        dv, iters, res = aim(flight, t_tcm, y_tcm, mc.rp_RJ * R_JUPITER, mc.bplane_rad, horizon)
        y_aim = y_tcm.copy()
        y_aim[3:6] += dv
        ref = soi_entry(flight, r_soi, t_tcm, y_aim, horizon)
        if ref is None:
            raise RuntimeError("the aimed Sun-only flight never enters Jupiter's SOI")
        if ref[0] >= t_cut - 1.0:
            break
        t_cut = ref[0]  # the model's thrust phase ends at the SOI entry
    patched = model_flyby(mc, ref[0], ref[1][:3], ref[1][3:6])
    point = model_flyby(mc, ref[0], ref[1][:3], ref[1][3:6], fn=point_patch)
    fb = fly_past(flight, t_tcm, y_aim, end_AU * AU, horizon)
    geo = flyby_geometry(flight, fb.t_peri, fb.y_peri)
    flown = dict(
        flyby_jd=mc.launch_jd + fb.t_peri / DAY,
        r_sun_AU=float(np.linalg.norm(fb.y_peri[:3])) / AU,
        **{k: v for k, v in geo.items() if k in KEEP},
        exit=exit_of(fb.y_end[:3], fb.y_end[3:6]),
    )
    if far_AU:
        far = _event(lambda t, y: flight.distance(t, y) - far_AU * AU, 1.0)
        y = flight.run(fb.t_end, fb.y_end, horizon, (far,))[1]
        flown["exit_far"] = exit_of(y[:3], y[3:6])
        flown["far_change_deg"] = angle_deg(
            np.asarray(flown["exit_far"]["u"]), np.asarray(flown["exit"]["u"])
        )
    u_f = np.asarray(flown["exit"]["u"])
    diff = dict(
        direction_deg=angle_deg(np.asarray(patched["u"]), u_f),
        lon_deg=(patched["lon_deg"] - flown["exit"]["lon_deg"] + 180.0) % 360.0 - 180.0,
        lat_deg=patched["lat_deg"] - flown["exit"]["lat_deg"],
        v_inf_kms=patched["v_inf_kms"] - flown["exit"]["v_inf_kms"],
        v_inf_rel=patched["v_inf_kms"] / flown["exit"]["v_inf_kms"] - 1.0,
        turn_deg=patched["turn_deg"] - flown["turn_deg"],
        v_inf_jupiter_kms=patched["v_inf_jupiter_kms"] - flown["v_inf_kms"],
        point_direction_deg=angle_deg(np.asarray(point["u"]), u_f),
        point_v_inf_kms=point["v_inf_kms"] - flown["exit"]["v_inf_kms"],
        genome_model_vs_flown_deg=angle_deg(np.asarray(model["u"]), u_f) if model else math.nan,
    )
    return dict(
        genome=str(genome_path),
        embedded_planar=mc.embedded,
        ephemeris=jup.source,
        launch_jd=mc.launch_jd,
        genes=dict(
            r_p_RJ=mc.rp_RJ,
            bplane_deg=math.degrees(mc.bplane_rad),
            dec_deg=math.degrees(mc.dec_rad),
        ),
        model_rtol=model_rtol,
        end_AU=end_AU,
        far_AU=far_AU,
        thrust_phase=dict(t_end_yr=t_f / YEAR_S, soi_event=tp.soi_event, n_samples=len(tp.t_s)),
        model=model,
        metrics=model_metrics(mc, model_rtol) if metrics else None,
        reproduction=repro,
        as_is=as_is,
        aim=dict(
            tcm_jd=mc.launch_jd + t_tcm / DAY,
            dv_ms=dv.tolist(),
            dv_norm_ms=float(np.linalg.norm(dv)),
            iterations=iters,
            b_residual_m=res,
            thrust_cut_jd=mc.launch_jd + t_cut / DAY,
        ),
        patched=patched,
        point=point,
        flown=flown,
        difference=diff,
        seconds=time.perf_counter() - clock,
    )


def _iso(jd: float) -> str:
    from sombrero_jax.model.ephemeris import jd_tdb_to_iso

    return jd_tdb_to_iso(jd)[:16] if math.isfinite(jd) else "-"


def table(res: dict) -> str:
    """The printed summary of run_check's result."""
    m, p, pt, f = res["model"], res["patched"], res["point"], res["flown"]
    a, d, r = res["aim"], res["difference"], res["reproduction"]
    row = "{:<44} {:>10} {:>10} {:>11}  {}"
    lines = [
        f"genome {res['genome']} (planar, embedded in 3D: {res['embedded_planar']}); "
        f"Jupiter: {res['ephemeris']}",
        f"genes: r_p {res['genes']['r_p_RJ']:.4f} R_J, B-plane {res['genes']['bplane_deg']:.3f}"
        f" deg, declination {res['genes']['dec_deg']:.3f} deg; launch {_iso(res['launch_jd'])}",
        f"Sun-only reproduction of the model's thrust phase at its end: "
        f"{r['dr_km_at_thrust_end']:.3g} km, {r['dv_ms_at_thrust_end']:.3g} m/s, "
        f"{r['dm_kg_at_thrust_end']:.3g} kg; exit {r.get('exit_angle_deg', math.nan):.2e} deg "
        "from the model's",
        f"flown as it is: closest approach {res['as_is']['r_p_RJ']:.1f} R_J on "
        f"{_iso(res['as_is']['flyby_jd'])} (gene {res['genes']['r_p_RJ']:.3f} R_J)",
        f"aim: dv {a['dv_norm_ms']:.2f} m/s on {_iso(a['tcm_jd'])} ({a['iterations']} Newton "
        f"iterations, |B residual| {a['b_residual_m']:.2g} m)",
        "",
        row.format("", "lon deg", "lat deg", "v_inf km/s", "flyby (SOI entry / periapsis)"),
    ]
    for label, e, jd in (
        ("model, genome as evaluated (patched conic)", m, m and m["flyby_jd"]),
        ("model, patched conic on the aimed flight", p, p["flyby_jd"]),
        ("(not the model: the same turn at Jupiter itself)", pt, pt["flyby_jd"]),
        (f"flown (Sun + Jupiter), aimed, at {res['end_AU']:g} AU", f["exit"], f["flyby_jd"]),
    ):
        if e is None:
            lines.append(f"{label}: no SOI entry")
            continue
        lon, lat, v = (
            f"{e[k]:.{n}f}" for k, n in (("lon_deg", 4), ("lat_deg", 4), ("v_inf_kms", 5))
        )
        lines.append(row.format(label, lon, lat, v, _iso(jd)))
    if res.get("metrics"):
        lines.append(f"evaluate_population: {res['metrics']}")
    if "exit_far" in f:
        lines.append(
            f"flown asymptote change from {res['end_AU']:g} to {res['far_AU']:g} AU from "
            f"Jupiter: {f['far_change_deg']:.2e} deg"
        )
    lines += [
        "",
        f"patched conic - flown: direction {d['direction_deg']:.4f} deg (lon {d['lon_deg']:+.4f},"
        f" lat {d['lat_deg']:+.4f}), v_inf {d['v_inf_kms'] * 1e3:+.1f} m/s "
        f"({d['v_inf_rel']:+.2e} relative)",
        f"flyby: r_p flown {f['r_p_RJ']:.5f} R_J vs gene {res['genes']['r_p_RJ']:.5f}; B-plane "
        f"flown {f['bplane_deg']:.4f} deg; turn patched {p['turn_deg']:.4f} vs flown "
        f"{f['turn_deg']:.4f} deg; v_inf at Jupiter patched {p['v_inf_jupiter_kms']:.4f} vs "
        f"flown {f['v_inf_kms']:.4f} km/s",
        f"the turn at Jupiter itself - flown: direction {d['point_direction_deg']:.4f} deg, "
        f"v_inf {d['point_v_inf_kms'] * 1e3:+.1f} m/s",
        f"genome's model exit vs the aimed flown exit: {d['genome_model_vs_flown_deg']:.3f} deg "
        "(includes the aim's effect)",
        f"({res['seconds']:.0f} s)",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--genome", default=str(DEFAULT_GENOME))
    ap.add_argument("--case", default="jga")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--model-rtol", type=float, default=1e-12)
    ap.add_argument("--samples", type=int, default=16384)
    ap.add_argument("--lead-days", type=float, default=400.0)
    ap.add_argument("--end-AU", type=float, default=2.0)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    kw = dict(model_rtol=a.model_rtol, n_save=a.samples, lead_days=a.lead_days, end_AU=a.end_AU)
    res = run_check(a.genome, a.case, tuple(a.set), **kw)
    print(table(res))
    if a.out:
        Path(a.out).write_text(json.dumps(res, indent=1, default=float))
    return res


if __name__ == "__main__":
    main(sys.argv[1:])
