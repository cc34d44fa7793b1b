"""Trajectory files for mission-design tools, written by mode=simulate.

* ``thrust_history.csv`` (both skies): the thrust phase's thrust (N), throttle, mass (kg) and
  available power (W) against time, with the calendar (TDB) under ``mission.sky=real``;
* ``trajectory.oem`` (sky=real): the heliocentric states as a CCSDS OEM 2.0 file (the ``oem``
  package), CENTER_NAME SUN, REF_FRAME ECLIPJ2000, TIME_SYSTEM TDB, Hermite interpolation;
* ``trajectory.bsp`` (sky=real): the same states as a SPICE SPK (type 13, Hermite; spiceypy) of
  body NAIF_ID relative to the Sun (10) in the frame ECLIPJ2000.

Both span the launch to the crossing of mission.r_target_AU: the thrust phase (the published
solver's dense output) and the two-body coast after it (Kepler propagation, model/sky.py). A
flyby is an instantaneous velocity change: two segments meet at its epoch (SPICE serves the
later, post-flyby one there). The planar model has z = v_z = 0; under mission.dynamics=3d the
files carry the 3D states (model/dynamics3d.py), the flyby is the 3D patched conic about
Jupiter's 3D velocity with the genome's B-plane angle (model/flyby.py patched_conic_3d) and the
coast is the 3D Kepler motion. Epochs are TDB seconds past J2000 (ET): no leapseconds kernel is
needed. Node spacing and residuals: docs/export.md.
"""

from __future__ import annotations

import math
import os
from datetime import datetime, timedelta, timezone
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import spiceypy
from oem import OrbitEphemerisMessage
from oem.components import EphemerisSegment, HeaderSection, MetaDataSection

from ..model import sky as sky_model
from ..model.coast import hyperbolic_time_to_radius
from ..model.constants import AU, MU_SCALED, TU, V_EARTH, YEAR
from ..model.dynamics3d import N_STATE_3D
from ..model.ephemeris import DAY_S, JD_J2000, jd_tdb_to_iso
from ..model.metrics import real_sky_turn
from .adapters import make_params, sky_of
from .evaluate import ThrustPhase, radius_speed, state_parts, thrust_phase_at
from .files import write_table

if TYPE_CHECKING:
    from pathlib import Path

    from omegaconf import DictConfig

try:
    VERSION = version("sombrero_jax")
except PackageNotFoundError:  # a source tree that is not installed
    VERSION = "unknown"
NAIF_ID = -990001  # the spacecraft's NAIF id (negative: a spacecraft; not a registered one)
OBJECT_NAME = "SOMBRERO_JAX"
SUN_ID = 10  # NAIF id of the Sun
FRAME = "ECLIPJ2000"  # SPICE's mean ecliptic and equinox of J2000 (IAU 1976 obliquity)
HERMITE_DEGREE = 3  # cubic Hermite between neighbouring nodes (SPK type 13 window of 2)
# node spacing: NODE_ANGLE_RAD r / v, at most COAST_MAX_DAYS on the two-body coast and
# THRUST_MAX_DAYS in the thrust phase, whose dense output (Dopri5's interpolant) changes its
# acceleration a little at every solver step (a cubic Hermite's error there falls as h^2)
NODE_ANGLE_RAD = 0.01
COAST_MAX_DAYS = 5.0
THRUST_MAX_DAYS = 1.0
N_PROBE = 2048  # uniform points of the profile the nodes are placed on
MIN_NODE_GAP_S = 1.0  # nodes closer than this are merged (SPICE needs increasing epochs)
HISTORY_CSV, OEM_FILE, SPK_FILE = "thrust_history.csv", "trajectory.oem", "trajectory.bsp"
ET_EPOCH = datetime(2000, 1, 1, 12, 0, 0)  # ET 0: J2000, TDB
IDEAL_LINE = (
    "mission.sky=ideal has no calendar (Earth at (1, 0) AU on no date): no trajectory.oem / "
    "trajectory.bsp written; mission.sky=real (a launch date) writes them"
)


class Arc(NamedTuple):
    """A piece of two-body or thrust-phase motion: the states come from one source."""

    t0: float  # TU after the launch
    t1: float
    coast: tuple | None  # (t, pos (2,), vel (2,)) scaled (3d: (3,)), Kepler from there; None:
    # the thrust phase


class Plan(NamedTuple):
    """One genome's trajectory from the launch to the export's end, as the model computes it."""

    cfg: DictConfig
    genome: np.ndarray
    launch_jd: float  # JD TDB
    t_end_thrust: float  # TU
    segments: tuple  # of tuples of Arc: one segment, or two split at the flyby
    t_flyby: float | None  # TU
    reaches_target: bool  # the coast crosses mission.r_target_AU (else it ends at t_target_yr)
    dynamics: str = "planar"  # mission.dynamics: "3d" states carry z and v_z

    @property
    def et0(self) -> float:
        """ET (TDB seconds past J2000) of the launch."""
        return (self.launch_jd - JD_J2000) * DAY_S


def thrust_end(cfg: DictConfig, genome: np.ndarray) -> ThrustPhase:
    """The thrust phase's end (ValueError where the solver stopped at solver.max_steps)."""
    if not (end := thrust_phase_at(cfg, genome, np.zeros(1))).ok:
        raise ValueError("the solver did not finish the thrust phase (solver.max_steps)")
    return end


def plan_trajectory(cfg: DictConfig, genome: np.ndarray, end: ThrustPhase | None = None) -> Plan:
    """The thrust phase's end, the flyby (model/metrics.py's encounter and patched conic about
    Jupiter's DE421 velocity) and the coast to mission.r_target_AU of a sky=real genome."""
    genome = np.asarray(genome, dtype=np.float64)
    params = make_params(cfg)
    sky, mi = params.sky, cfg.mission
    end = thrust_end(cfg, genome) if end is None else end
    tf, yf = end.t_end, end.y_end
    jd0 = float(end.craft.launch_jd)
    three_d = yf.shape[0] == N_STATE_3D
    pos_f, vel_f, _ = state_parts(yf)
    fired = tf < float(params.t_thrust) / TU
    if three_d:
        r_f = float(np.sqrt(np.sum(pos_f**2)))
        gap = float(sky_model.soi_gap_3d(sky, jd0, tf, jnp.asarray(pos_f)))
    else:
        r_f = math.hypot(yf[0], yf[1])
        gap = float(sky_model.soi_gap(sky, jd0, tf, yf[0], yf[1]))
    flyby_on = bool(mi.flyby)
    # the event that ended the phase, as solve/diffrax_path.py's terms (all rise through 0)
    terms = [gap if flyby_on else r_f - mi.r_jupiter_AU, mi.r_sundive_AU - r_f]
    terms.append(r_f - mi.r_jupiter_AU if flyby_on else -1.0)
    which = int(np.argmax(terms)) if fired else -1
    t_fb, pos_fb, vel_fb = None, pos_f, vel_f
    if flyby_on and which == 0:
        t_fb = tf
    elif flyby_on and which not in (0, 1):
        enc = _encounter(sky, jd0, tf, jnp.asarray(pos_f), jnp.asarray(vel_f))
        if bool(enc.found):
            t_fb, pos_fb, vel_fb = float(enc.t), np.asarray(enc.pos), np.asarray(enc.vel)
    pos_c, vel_c, t_c = pos_f, vel_f, tf
    if t_fb is not None:
        jd = sky_model.jd_at(jd0, t_fb)
        turn = real_sky_turn(params, jnp.asarray(genome), jd, jnp.asarray(vel_fb))
        vel_c = np.asarray(turn.flyby.vel_out) / V_EARTH
        pos_c, t_c = np.asarray(pos_fb), t_fb
    tof = float(hyperbolic_time_to_radius(pos_c * AU, vel_c * V_EARTH, mi.r_target_AU * AU))
    reaches = math.isfinite(tof)
    t_final = t_c + tof / TU if reaches else max(mi.t_target_yr * YEAR / TU, t_c)
    first = [Arc(0.0, tf, None)]
    t_split = t_fb if t_fb is not None else t_final
    if t_split > tf:
        first.append(Arc(tf, t_split, (tf, pos_f, vel_f)))
    segments = (tuple(first),)
    if t_fb is not None:
        segments += ((Arc(t_fb, t_final, (t_fb, pos_c, vel_c)),),)
    dynamics = "3d" if three_d else "planar"
    return Plan(cfg, genome, jd0, tf, segments, t_fb, reaches, dynamics)


def states_at(plan: Plan, segment: int, t_TU: np.ndarray) -> np.ndarray:
    """The model's scaled (x, y, vx, vy) at ODE times t_TU of one segment: (n, 4); under
    mission.dynamics=3d (x, y, z, vx, vy, vz): (n, 6)."""
    seg = plan.segments[segment]
    t, lo, hi, tol = np.asarray(t_TU, dtype=np.float64), seg[0].t0, seg[-1].t1, 1e-3 / TU
    # times within a millisecond outside the segment (an ET's rounding) are its ends
    t = np.where((t < lo) & (t >= lo - tol), lo, np.where((t > hi) & (t <= hi + tol), hi, t))
    out = np.full((t.size, 6 if plan.dynamics == "3d" else 4), np.nan)
    for arc in seg:
        m = (t >= arc.t0) & ((t <= arc.t1) if arc is seg[-1] else (t < arc.t1))
        if not m.any():
            continue
        if arc.coast is None:
            ph = thrust_phase_at(plan.cfg, plan.genome, t[m])
            out[m] = np.hstack([ph.pos, ph.vel])
        else:
            tc, p, v = arc.coast
            out[m] = kepler(p, v, t[m] - tc)
    return out


_kepler = jax.jit(sky_model.kepler_propagate)
_encounter = jax.jit(sky_model.coast_encounter)


def kepler(pos: np.ndarray, vel: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """model/sky.py's two-body propagation of (pos, vel) (scaled, (2,) or (3,)) by dt (TU):
    (n, 4) or (n, 6), compiled once for chunks of N_PROBE times."""
    n = dt.size
    pad = np.concatenate([dt, np.zeros(-n % N_PROBE)]).reshape(-1, N_PROBE)
    parts = [np.hstack([np.asarray(a) for a in _kepler(pos, vel, c)]) for c in pad]
    return np.concatenate(parts)[:n]


def spaced(t: np.ndarray, r_AU: np.ndarray, v: np.ndarray, max_days: float) -> np.ndarray:
    """Node times on [t[0], t[-1]] from a sampled radius r(t) (AU) and speed v(t) (v_E):
    NODE_ANGLE_RAD r / v apart (v at least the circular speed at r), at most max_days; both ends
    included."""
    v_eff = np.maximum(v, np.sqrt(MU_SCALED / r_AU))
    h = np.minimum(NODE_ANGLE_RAD * r_AU / v_eff, max_days * DAY_S / TU)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (1 / h[1:] + 1 / h[:-1]) * np.diff(t))])
    n = max(math.ceil(s[-1]), 1)
    return np.interp(np.linspace(0.0, s[-1], n + 1), s, t)


def _switches(plan: Plan, t: np.ndarray) -> list[float]:
    """Times where the thruster switches on or off (a cut-off of model/dynamics.py: a jump of the
    acceleration) between the sampled times t of the thrust phase, each to about a second."""
    out = []
    for _ in range(3):  # the sampled times, then twice a 256-point grid inside each bracket
        ph = thrust_phase_at(plan.cfg, plan.genome, t)
        r, _ = radius_speed(np.hstack([ph.pos, ph.vel]))
        on = ph.thrust.throttle > 0.0
        ks = np.nonzero(on[1:] != on[:-1])[0]
        if not ks.size:
            return []
        margin = np.stack(
            [
                ph.craft.r_cut - r,
                ph.mass - ph.craft.m_floor,
                ph.thrust.power_W / ph.craft.P0 - ph.craft.p_min_rel,
            ]
        )
        found = []
        for k in ks:
            flip = np.nonzero(np.sign(margin[:, k]) != np.sign(margin[:, k + 1]))[0]
            if flip.size:
                a, b = margin[flip[0], k], margin[flip[0], k + 1]
                found.append((t[k], t[k + 1], t[k] + (t[k + 1] - t[k]) * a / (a - b)))
        if not found:
            return []
        out = [f[2] for f in found]
        t = np.concatenate([np.linspace(lo, hi, 256) for lo, hi, _ in found])
    return out


def node_times(plan: Plan) -> list[np.ndarray]:
    """The nodes (TU) of each segment: spaced() on each arc, plus the thruster's switches."""
    out = []
    for i, seg in enumerate(plan.segments):
        parts = []
        for arc in seg:
            t = np.linspace(arc.t0, arc.t1, N_PROBE)
            x = states_at(plan, i, t)
            cap = COAST_MAX_DAYS if arc.coast else THRUST_MAX_DAYS
            nodes = spaced(t, *radius_speed(x), cap)
            if arc.coast is None:
                nodes = np.concatenate([nodes, _switches(plan, t)])
            parts.append(nodes)
        out.append(_merged(np.unique(np.concatenate(parts)), seg[-1].t1))
    return out


def _merged(t: np.ndarray, t_last: float) -> np.ndarray:
    """Sorted times without any two closer than MIN_NODE_GAP_S; the first one and t_last kept."""
    gap = MIN_NODE_GAP_S / TU
    kept = [t[0]]
    for x in t[1:]:
        if x - kept[-1] >= gap:
            kept.append(x)
    if t_last - kept[-1] < gap and len(kept) > 1:
        kept.pop()
    if kept[-1] != t_last:
        kept.append(t_last)
    return np.asarray(kept)


def km_states(scaled: np.ndarray) -> np.ndarray:
    """(n, 4) scaled planar states -> (n, 6) km, km/s with z = vz = 0; (n, 6) scaled 3D states
    -> (n, 6) km, km/s."""
    d = scaled.shape[1] // 2
    pos, vel = scaled[:, :d] * (AU / 1e3), scaled[:, d:] * (V_EARTH / 1e3)
    if d == 3:
        return np.hstack([pos, vel])
    z = np.zeros((scaled.shape[0], 1))
    return np.hstack([pos, z, vel, z])


def sampled(plan: Plan) -> list[tuple[np.ndarray, np.ndarray]]:
    """(ET s, states km & km/s (n, 6)) of each segment at its nodes."""
    return [
        (plan.et0 + t * TU, km_states(states_at(plan, i, t)))
        for i, t in enumerate(node_times(plan))
    ]


def write_oem(path: Path, segments: list[tuple[np.ndarray, np.ndarray]]) -> None:
    """The segments as a CCSDS OEM 2.0 (KVN) file, written by the ``oem`` package."""
    now = datetime.now(timezone.utc).replace(tzinfo=None).isoformat(timespec="microseconds")
    origin = f"sombrero_jax {VERSION}"
    header = HeaderSection({"CCSDS_OEM_VERS": "2.0", "CREATION_DATE": now, "ORIGINATOR": origin})
    segs = []
    for et, x in segments:
        # TDB calendar epochs (to the microsecond): datetimes, which the package writes as given
        epochs = [ET_EPOCH + timedelta(seconds=float(e)) for e in et]
        meta = MetaDataSection(
            {
                "OBJECT_NAME": OBJECT_NAME,
                "OBJECT_ID": str(NAIF_ID),
                "CENTER_NAME": "SUN",
                "REF_FRAME": FRAME,
                "TIME_SYSTEM": "TDB",
                "START_TIME": epochs[0].isoformat(timespec="microseconds"),
                "STOP_TIME": epochs[-1].isoformat(timespec="microseconds"),
                "INTERPOLATION": "HERMITE",
                "INTERPOLATION_DEGREE": str(HERMITE_DEGREE),
            }
        )
        segs.append(EphemerisSegment(meta, (epochs, *x.T)))
    tmp = path.with_name(path.name + ".tmp")
    OrbitEphemerisMessage(header, segs).save_as(tmp, file_format="kvn")
    os.replace(tmp, path)


def write_spk(path: Path, segments: list[tuple[np.ndarray, np.ndarray]], comments: list[str]):
    """The segments as SPK type 13 segments of NAIF_ID relative to the Sun in FRAME."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.unlink(missing_ok=True)
    handle = spiceypy.spkopn(str(tmp), f"{OBJECT_NAME} trajectory", 4096)
    try:
        spiceypy.dafac(handle, comments)
        names = ("LAUNCH TO FLYBY", "FLYBY TO TARGET") if len(segments) == 2 else ("LAUNCH",)
        for (et, x), name in zip(segments, names):
            spiceypy.spkw13(
                handle, NAIF_ID, SUN_ID, FRAME, et[0], et[-1], f"{OBJECT_NAME} {name}",
                HERMITE_DEGREE, et.size, np.ascontiguousarray(x), np.ascontiguousarray(et),
            )  # fmt: skip
    finally:
        spiceypy.spkcls(handle)
    os.replace(tmp, path)


def spk_positions(path: Path, et: np.ndarray) -> np.ndarray:
    """Positions (n, 3) km of NAIF_ID relative to the Sun in FRAME read back from an SPK."""
    spiceypy.furnsh(str(path))
    try:
        return np.array([spiceypy.spkgps(NAIF_ID, float(e), FRAME, SUN_ID)[0] for e in et])
    finally:
        spiceypy.unload(str(path))


def residual_km(plan: Plan, spk: Path, segments) -> float:
    """Largest position difference (km) between the SPK read back with SPICE and the model, at
    the nodes and midway between them (each segment's nodes, so the flyby epoch on both sides;
    SPICE serves the shared epoch from the later segment, which the check skips there)."""
    worst = 0.0
    for i, (et, _) in enumerate(segments):
        mid = 0.5 * (et[1:] + et[:-1])
        at = np.concatenate([et[:-1] if i + 1 < len(segments) else et, mid])
        model = km_states(states_at(plan, i, (at - plan.et0) / TU))[:, :3]
        worst = max(worst, float(np.max(np.linalg.norm(spk_positions(spk, at) - model, axis=1))))
    return worst


def write_history(cfg: DictConfig, genome: np.ndarray, run_dir: Path, end: ThrustPhase) -> Path:
    """thrust_history.csv: solver.dense_points times from the launch to the thrust phase's end."""
    t = np.linspace(0.0, end.t_end, int(cfg.solver.dense_points))
    ph = thrust_phase_at(cfg, genome, t)
    t_s = t * TU
    cols = {
        "t_s": t_s,
        "t_yr": t_s / YEAR,
        "r_AU": radius_speed(np.hstack([ph.pos, ph.vel]))[0],
        "mass_kg": ph.mass * float(ph.craft.m0),
        "thrust_N": ph.thrust.thrust_N,
        "throttle": ph.thrust.throttle,
        "power_W": ph.thrust.power_W,
    }
    if ph.craft.launch_jd is not None:
        jd = float(ph.craft.launch_jd) + t_s / DAY_S
        dated = {"date_tdb": [jd_tdb_to_iso(d) for d in jd], "jd_tdb": jd}
        cols = dated | {"et_tdb_s": (float(ph.craft.launch_jd) - JD_J2000) * DAY_S + t_s} | cols
    path = run_dir / HISTORY_CSV
    write_table(path, tuple(cols), list(zip(*cols.values())), fmt="%.15g")
    return path


def iso(et: float) -> str:
    """ISO 8601 TDB date-time (to the second) of an ET."""
    return jd_tdb_to_iso(JD_J2000 + et / DAY_S)


def export(cfg: DictConfig, genome: np.ndarray, run_dir: Path) -> dict:
    """Write thrust_history.csv and, under mission.sky=real, trajectory.oem and trajectory.bsp
    into run_dir (printing one line under sky=ideal); returns what was written."""
    end = thrust_end(cfg, genome)
    plan = plan_trajectory(cfg, genome, end) if sky_of(cfg) == "real" else None
    out = {"history": write_history(cfg, genome, run_dir, end)}
    if plan is None:
        print(IDEAL_LINE, flush=True)
        return out
    segments = sampled(plan)
    stop = f"r = {cfg.mission.r_target_AU:g} AU" if plan.reaches_target else "t_target_yr"
    split = "1 segment"
    if plan.t_flyby is not None:
        split = f"2 segments split at the flyby {iso(plan.et0 + plan.t_flyby * TU)} TDB"
    about = (
        f"body {NAIF_ID} about the Sun ({SUN_ID}), {FRAME}, TDB; "
        f"{sum(et.size for et, _ in segments)} nodes {iso(segments[0][0][0])} .. "
        f"{iso(segments[-1][0][-1])} ({stop}), {split}"
    )
    oem_path, spk_path = run_dir / OEM_FILE, run_dir / SPK_FILE
    model = "3D model" if plan.dynamics == "3d" else "planar model (z = 0)"
    write_oem(oem_path, segments)
    write_spk(
        spk_path,
        segments,
        [f"{OBJECT_NAME}: sombrero_jax {VERSION} mode=simulate, {model}", about],
    )
    res = residual_km(plan, spk_path, segments)
    out.update(oem=oem_path, spk=spk_path, plan=plan, segments=segments, residual_km=res)
    out["line"] = f"{OEM_FILE}, {SPK_FILE}: {about}; read back with SPICE within {res:.3f} km"
    return out
