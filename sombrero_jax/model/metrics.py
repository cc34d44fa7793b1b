"""Per-genome metrics of a finished thrust phase: perihelion filter, masses, flyby, coast, fitness.

Input is the save grid of the thrust phase (see :class:`Outcome` and ``compute_metrics``); both
solver paths (diffrax and the lane pool) produce it, so one piece of code computes every metric.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, NamedTuple

import jax
import jax.numpy as jnp

from . import metrics3d
from .coast import hyperbolic_time_to_radius, specific_energy
from .constants import AU, AU_PER_YR, G0, GM_SUN, R_JUPITER, TU, V_EARTH, V_JUPITER, YEAR
from .dynamics import (
    Craft,
    LaneNet,
    launch_genes,
    net_of_controller,
    rhs,
    thrust,
    thrust_lanes,
    to_si,
)
from .dynamics3d import I_DV, I_EP, I_M, I_RDT, N_STATE_3D, rhs3d, thrust3d, thrust3d_lanes
from .fitness import REL_TOL_5P2, staged_fitness
from .flyby import Flyby, aim_miss, jupiter_flyby, patched_conic, patched_conic_3d, turn_angle
from .params import ModelParams
from .sky import (
    angle_to_nose,
    angular_distance,
    body_state,
    body_state_3d,
    coast_encounter,
    exit_longitude,
    jd_at,
    min_parabolic,
    mission_genes,
)
from .space import space_genes
from .thermal import array_T_K, celsius, r_limit_AU

if TYPE_CHECKING:
    from .controller import Controller


class Outcome(NamedTuple):
    """How an individual's thrust phase ended (what the metrics need besides the save grid)."""

    event_out: jnp.ndarray  # the outward 5.2 AU event fired
    event_in: jnp.ndarray  # the sun-dive event fired
    ok: jnp.ndarray  # solver finished (successfully or by an event)
    n_steps: jnp.ndarray
    n_accepted: jnp.ndarray
    n_rejected: jnp.ndarray
    # sky=real JGA: the outward r_jupiter_AU (5.2 AU) crossing ended the thrust phase before an
    # encounter (event_out is then the SOI entry; the coast after it is searched in closed form);
    # None under sky=ideal
    event_r_out: jnp.ndarray | None = None


def _hermite_extremum(t0, t1, y0, y1, d0, d1, n_iter: int = 48):
    """Extremum of the cubic Hermite interpolant on [t0, t1] (bracketed: d0 * d1 <= 0).

    Returns (s in [0,1], t*, value of the interpolant at t*).
    """
    h = t1 - t0
    c0, c1 = y0, h * d0
    c2 = 3.0 * (y1 - y0) - 2.0 * h * d0 - h * d1
    c3 = 2.0 * (y0 - y1) + h * d0 + h * d1
    dp = lambda s: c1 + 2.0 * c2 * s + 3.0 * c3 * s * s  # noqa: E731
    sign0 = jnp.sign(dp(0.0))

    def bisect(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        same = jnp.sign(dp(mid)) == sign0
        return jnp.where(same, mid, lo), jnp.where(same, hi, mid)

    lo, hi = jax.lax.fori_loop(0, n_iter, bisect, (0.0, 1.0))
    s = 0.5 * (lo + hi)
    return s, t0 + s * h, c0 + c1 * s + c2 * s * s + c3 * s**3


def _hermite_state(t0, t1, y0, y1, d0, d1, s):
    """Cubic Hermite interpolation of a whole state vector at fraction s of [t0, t1]."""
    h = t1 - t0
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1


def _grid_thrust(ts, ys, craft: Craft, ctrl, fast: bool, power_form: str = "general"):
    """Thrust (N) at every save-grid state (n, 9) (or (n, 11): the 3D state) at its time ts (n,);
    power_form: the fast kernels' (model/dynamics.py POWER_FORMS)."""
    three_d = ys.shape[-1] == N_STATE_3D
    if not fast:
        th = thrust3d if three_d else thrust
        return jax.vmap(lambda t, y: th(y, craft, ctrl, t))(ts, ys).thrust_N
    net = net_of_controller(ctrl)
    net = LaneNet(tuple(w[..., None] for w in net.weights), tuple(b[..., None] for b in net.biases))
    return (thrust3d_lanes if three_d else thrust_lanes)(ys.T, craft, net, ts, power_form).thrust_N


class Metrics(NamedTuple):
    """Everything reported for one genome (or, batched, arrays with a leading genome axis).

    Quantities that do not exist for an individual (t_200AU of a bound orbit, the flyby of
    the direct case, r_min without an aphelion) are NaN or inf.
    """

    # MODEL.md section 1: masses and power
    payload_kg: jnp.ndarray  # final mass - structure - EPS
    propellant_kg: jnp.ndarray  # m0 - final mass
    eps_mass_kg: jnp.ndarray  # arrays + PPU, mu_EPS m0
    structure_mass_kg: jnp.ndarray  # mu_s m0
    launch_mass_kg: jnp.ndarray  # m0 = m0_max exp(-gamma C3)
    final_mass_kg: jnp.ndarray  # at the end of the thrust phase
    P0_kW: jnp.ndarray  # array power at 1 AU
    P_at_rmin_kW: jnp.ndarray  # available power at the perihelion (after the cap)
    max_thrust_N: jnp.ndarray  # peak thrust on the save grid and at the perihelion
    # section 6: the r(t) filter of the SOM candidate
    r_min_AU: jnp.ndarray  # perihelion after the first aphelion
    r_aphelion_AU: jnp.ndarray  # first aphelion
    r_max_after_rmin_AU: jnp.ndarray  # largest radius after the perihelion
    r_final_AU: jnp.ndarray  # radius at the end of the thrust phase
    r_mean_AU: jnp.ndarray  # time-averaged radius of the thrust phase
    n_local_max: jnp.ndarray  # local maxima of r(t) on the save grid
    t_perihelion_yr: jnp.ndarray  # time of the perihelion
    t_end_thrust_yr: jnp.ndarray  # end of the thrust phase (event or t_thrust)
    # section 2: delta-v
    dv_ep_ms: jnp.ndarray  # integral of the thrust acceleration
    dv_tsiolkovsky_ms: jnp.ndarray  # g0 Isp ln(m0 / m_f)
    # sections 4 and 5: flyby and coast
    dv_jga_ms: jnp.ndarray  # speed gained at the flyby (NaN without one)
    speed_end_thrust_ms: jnp.ndarray  # heliocentric speed at the end of the thrust phase
    speed_after_flyby_ms: jnp.ndarray  # heliocentric speed after the flyby (NaN without one)
    v_esc_final_ms: jnp.ndarray  # local escape speed at the end of the thrust phase
    t_200AU_yr: jnp.ndarray  # launch to r_target (inf: bound orbit)
    v_inf_AU_per_yr: jnp.ndarray  # hyperbolic excess speed (NaN: bound orbit)
    # energy bookkeeping (J/kg)
    energy_gain_ep_J_per_kg: jnp.ndarray  # work of the thrust per unit mass
    energy_gain_jga_J_per_kg: jnp.ndarray  # specific energy gained at the flyby
    energy_gain_analytic_J_per_kg: jnp.ndarray  # specific orbital energy after - at launch
    oberth_leverage: jnp.ndarray  # EP energy gain / that of a spiral with the same delta-v
    # outcome flags
    reached_5p2AU: jnp.ndarray  # the outward r_jupiter event fired
    sun_dive: jnp.ndarray  # the r_sundive event fired
    hyperbolic: jnp.ndarray  # escapes the Sun after the thrust phase (and flyby)
    solver_ok: jnp.ndarray  # the solver finished (at t_thrust or an event)
    n_steps: jnp.ndarray  # solver steps
    n_accepted: jnp.ndarray
    n_rejected: jnp.ndarray
    # the launch genes used (after the config's fixed values)
    c3_km2_s2: jnp.ndarray
    launch_angle_rad: jnp.ndarray
    mu_pp: jnp.ndarray  # payload + propellant fraction of m0
    # the arrays' temperature limit (model/thermal.py; the temperature is held at T_max where they
    # tilt)
    r_closest_AU: (
        jnp.ndarray
    )  # closest approach to the Sun in the thrust phase (grid and perihelion)
    r_T_max_AU: jnp.ndarray  # r(T_max), where the arrays reach T_max (NaN: no limit)
    T_array_rmin_C: jnp.ndarray  # degC, array temperature at the perihelion r_min
    T_array_max_C: jnp.ndarray  # degC, highest array temperature of the thrust phase (at r_closest)
    below_thermal_limit: jnp.ndarray  # limit=hard and r_closest < r(T_max): infeasible (fitness 0)
    # section 6: fitness
    fitness: jnp.ndarray  # staged J (0 = failed)
    fitness_stages: jnp.ndarray  # (5,) the stage terms j1..j5
    som_candidate: jnp.ndarray  # passed the SOM filter (a)-(e)
    # the real sky (model/sky.py; NaN where it does not apply: dates and positions under
    # sky=ideal, the flyby quantities without a flyby)
    launch_jd: jnp.ndarray  # JD TDB of the launch (sky=real)
    flyby_jd: jnp.ndarray  # JD TDB of the flyby (sky=real, SOI entered)
    t_flyby_yr: jnp.ndarray  # launch to the flyby (the 5.2 AU event under sky=ideal)
    earth_position_at_launch_AU: jnp.ndarray  # (2,) ecliptic J2000 (sky=real)
    jupiter_position_at_flyby_AU: jnp.ndarray  # (2,) ecliptic J2000 (sky=ideal: the model frame)
    r_flyby_AU: jnp.ndarray  # heliocentric distance of the flyby
    jupiter_encounter: jnp.ndarray  # sky=real JGA: entered Jupiter's SOI (in the thrust phase
    # or the coast after it); sky=ideal JGA: the 5.2 AU event
    closest_approach_jupiter_AU: jnp.ndarray  # sky=real JGA: smallest distance to Jupiter before
    # the encounter (thrust phase and coast up to mission.t_encounter_max_yr)
    r_p_RJ: jnp.ndarray  # flyby periapsis (Jupiter radii)
    v_inf_jupiter_ms: jnp.ndarray  # |v_inf| relative to Jupiter (in = out)
    turn_angle_deg: jnp.ndarray  # signed: + counter-clockwise
    exit_longitude_deg: jnp.ndarray  # of the outgoing asymptote (sky=ideal: from the model's x
    # axis, Earth's launch position), in [0, 360)
    angle_to_nose_deg: jnp.ndarray  # exit asymptote to the heliosphere's nose (255.8, +5.2 deg)
    in_exit_cone: jnp.ndarray  # mission.exit_longitude_deg set: the exit lies inside the cone
    # mission.dynamics=3d (model/space.py; NaN under planar, where every orbit lies in the
    # ecliptic)
    exit_latitude_deg: jnp.ndarray  # ecliptic latitude of the outgoing asymptote
    exit_offset_deg: jnp.ndarray  # 3D angle from the exit asymptote to the cone's axis
    # (mission.exit_longitude_deg, mission.exit_latitude_deg; NaN without a cone)
    inclination_deg: jnp.ndarray  # of the heliocentric orbit after the thrust phase and flyby
    z_max_AU: jnp.ndarray  # largest |z| of the thrust phase (save grid)
    launch_dec_deg: jnp.ndarray  # launch excess out of Earth's orbit plane (the declination gene)
    launch_dla_deg: jnp.ndarray  # declination of the launch asymptote, Earth's equator (sky=real)
    launch_rla_deg: jnp.ndarray  # its right ascension (sky=real)
    in_dla_limit: jnp.ndarray  # |DLA| <= initial.dla_max_deg (true without a limit)
    bplane_angle_deg: jnp.ndarray  # the flyby's B-plane angle (sky=real JGA)
    jupiter_z_at_flyby_AU: jnp.ndarray  # Jupiter's height above the ecliptic at the flyby
    aim_miss_RJ: jnp.ndarray  # B-plane distance from the SOI entry's straight-line aim to the
    # genes' aim point (model/flyby.py aim_miss; R_J): the targeting the patched conic assumes

    def __getitem__(self, key: str | int | slice) -> jnp.ndarray | tuple:
        """A field by position (as any tuple) or by name, ``m["payload_kg"]``: the string keys of
        the dict that ``evaluate_population`` returned before (deprecated: use ``m.payload_kg``)."""
        if isinstance(key, str):
            warnings.warn(
                f'Metrics["{key}"] is deprecated: use the attribute .{key}',
                DeprecationWarning,
                stacklevel=2,
            )
            return getattr(self, key)
        return tuple.__getitem__(self, key)


class _Perihelion(NamedTuple):
    """The r(t) filter on the save grid (MODEL.md section 6), refined by Hermite cubics."""

    r_min: jnp.ndarray
    r_aphelion: jnp.ndarray
    r_max_after: jnp.ndarray
    n_max: jnp.ndarray
    has_bracket: jnp.ndarray
    t_p: jnp.ndarray  # TU
    y_p: jnp.ndarray  # (9,) interpolated state at the perihelion


def _perihelion(ts, ys, craft: Craft, ctrl, valid, r, rdot) -> _Perihelion:
    nan = jnp.nan
    idx = jnp.arange(ts.shape[0])
    pair = valid[:-1] & valid[1:]
    # a pair (i, i+1) brackets a maximum when rdot changes sign from + to -
    up = pair & (rdot[:-1] > 0.0) & (rdot[1:] <= 0.0)
    n_max = jnp.sum(up)
    has_max = n_max >= 1
    i_max = jnp.argmax(up)
    after_max = valid & (idx > i_max) & has_max
    r_after = jnp.where(after_max, r, jnp.inf)
    i_min = jnp.argmin(r_after)
    r_min_grid = r_after[i_min]
    down = pair & (rdot[:-1] < 0.0) & (rdot[1:] >= 0.0) & (idx[:-1] > i_max) & has_max
    has_bracket = jnp.any(down)
    k = jnp.argmax(down)

    args = (craft, ctrl)
    f = rhs3d if ys.shape[-1] == N_STATE_3D else rhs
    d_k, d_k1 = f(ts[k], ys[k], args), f(ts[k + 1], ys[k + 1], args)
    s_p, t_p, r_herm = _hermite_extremum(ts[k], ts[k + 1], r[k], r[k + 1], rdot[k], rdot[k + 1])
    r_min = jnp.where(has_bracket, jnp.minimum(r_herm, r_min_grid), r_min_grid)
    r_min = jnp.where(jnp.isfinite(r_min) & has_max, r_min, nan)
    # refine the aphelion value the same way
    ka = i_max
    _, _, r_ap = _hermite_extremum(ts[ka], ts[ka + 1], r[ka], r[ka + 1], rdot[ka], rdot[ka + 1])
    r_aphelion = jnp.where(has_max, jnp.maximum(r_ap, jnp.maximum(r[ka], r[ka + 1])), nan)
    after_min = valid & (idx >= i_min) & has_max
    r_max_after = jnp.where(jnp.any(after_min), jnp.max(jnp.where(after_min, r, -jnp.inf)), nan)
    y_p = _hermite_state(ts[k], ts[k + 1], ys[k], ys[k + 1], d_k, d_k1, s_p)
    return _Perihelion(r_min, r_aphelion, r_max_after, n_max, has_bracket, t_p, y_p)


def compute_metrics(
    params: ModelParams,
    genome: jnp.ndarray,
    craft: Craft,
    ctrl: Controller,
    ts: jnp.ndarray,
    ys: jnp.ndarray,
    out: Outcome,
    *,
    fast: bool = False,
    power_form: str = "general",
) -> Metrics:
    """All reported quantities of one individual (SI / AU / yr), plus the fitness.

    fast: the save grid's thrust through the lane kernels, with P(r) in power_form
    (model/dynamics.py POWER_FORMS; the published path's library calls otherwise).

    ts, ys: the save grid up to the end of the thrust phase, then the final state,
    then inf padding (diffrax's SaveAt(ts=..., t1=True) layout). ys of 11 components: the 3D
    state (model/dynamics3d.py, mission.dynamics=3d; the 3D parts in model/metrics3d.py).
    """
    nan = jnp.nan
    three_d = ys.shape[-1] == N_STATE_3D
    i_m, i_dv, i_ep, i_rdt = (I_M, I_DV, I_EP, I_RDT) if three_d else (4, 5, 7, 8)
    valid = jnp.isfinite(ts)
    # after an event diffrax writes the final state right after the last used grid
    # slot and fills the rest with inf
    last = jnp.sum(valid) - 1
    yf = ys[last]
    tf = ts[last]
    if three_d:
        r = jnp.where(valid, metrics3d.radius_3d(ys), nan)
        rdot = jnp.where(valid, jnp.sum(ys[:, 0:3] * ys[:, 3:6], axis=-1) / r, nan)
        th_p_fn, to_si_fn = thrust3d, metrics3d.to_si_3d
    else:
        r = jnp.where(valid, jnp.sqrt(ys[:, 0] ** 2 + ys[:, 1] ** 2), nan)
        rdot = jnp.where(valid, (ys[:, 0] * ys[:, 2] + ys[:, 1] * ys[:, 3]) / r, nan)
        th_p_fn, to_si_fn = thrust, to_si
    peri = _perihelion(ts, ys, craft, ctrl, valid, r, rdot)

    # section 2: thrust diagnostics on the grid and at the interpolated perihelion
    th_grid = _grid_thrust(
        jnp.where(valid, ts, ts[0]),
        jnp.where(valid[:, None], ys, ys[0]),
        craft,
        ctrl,
        fast,
        power_form,
    )
    th_p = th_p_fn(peri.y_p, craft, ctrl, peri.t_p)
    thrust_grid = jnp.where(valid, th_grid, 0.0)
    max_thrust = jnp.maximum(jnp.max(thrust_grid), jnp.where(peri.has_bracket, th_p.thrust_N, 0.0))
    p_rmin = craft.P0 * jnp.minimum(peri.r_min ** (-craft.kappa), craft.cap_rel)

    # section 1: masses
    m0 = craft.m0
    m_f = yf[i_m] * m0
    structure = params.mu_s * m0
    eps_mass = craft.mu_eps * m0

    # sections 4 and 5: thrust-phase end state, flyby, coast
    pos, vel = to_si_fn(yf)
    speed_pre = jnp.sqrt(jnp.sum(vel**2))
    r_f_AU = metrics3d.radius_3d(yf) if three_d else jnp.sqrt(yf[0] ** 2 + yf[1] ** 2)
    space_fields = dict(
        exit_latitude_deg=nan,
        exit_offset_deg=nan,
        inclination_deg=nan,
        z_max_AU=nan,
        launch_dec_deg=nan,
        launch_dla_deg=nan,
        launch_rla_deg=nan,
        in_dla_limit=jnp.asarray(True),
        bplane_angle_deg=nan,
        jupiter_z_at_flyby_AU=nan,
        aim_miss_RJ=nan,
    )
    if three_d:
        if params.sky is None:
            fb3 = metrics3d.ideal_flyby_3d(params, tf, yf, out.event_out)
        else:
            fb3 = _real_sky_flyby(params, genome, ts, ys, valid, out, tf, yf)
        reached, do_flyby = fb3.reached, fb3.do_flyby
        t_coast0, pos_post, vel_post, speed_enc = (
            fb3.t_coast0,
            fb3.pos_post,
            fb3.vel_post,
            fb3.speed_enc,
        )
        sky_extra = fb3.extra  # with the 3D flyby's entries of space_fields
        r_flyby_AU = jnp.sqrt(jnp.sum(pos_post**2)) / AU
        ex3 = metrics3d.exit_and_launch_3d(params, genome, ys, valid, pos_post, vel_post)
        space_fields.update(ex3.fields)
        exit_lon, in_cone = ex3.exit_lon_rad, jnp.asarray(ex3.in_cone)
    elif params.sky is None:
        reached = out.event_out & (r_f_AU >= params.r_jupiter_AU * (1.0 - REL_TOL_5P2))
        do_flyby = reached & (params.flyby > 0.5)
        vel_fb = jupiter_flyby(pos, vel, params.flyby_rp_RJ * R_JUPITER)
        t_coast0, pos_post, vel_post = tf, pos, jnp.where(do_flyby, vel_fb, vel)
        speed_enc, r_flyby_AU = speed_pre, r_f_AU
        ideal = _ideal_flyby_report(params, yf, do_flyby)
        exit_lon = ideal.pop("exit_lon")
        sky_extra = dict(
            **metrics3d.ideal_sky_fields(params, yf, do_flyby),
            **ideal,
        )
        in_cone = jnp.asarray(True)
    else:
        real = _real_sky_flyby(params, genome, ts, ys, valid, out, tf, yf)
        reached, do_flyby = real.reached, real.do_flyby
        t_coast0, pos_post, vel_post = real.t_coast0, real.pos_post, real.vel_post
        speed_enc, sky_extra = real.speed_enc, real.extra
        r_flyby_AU = jnp.sqrt(jnp.sum(pos_post**2)) / AU
        exit_lon = exit_longitude(pos_post, vel_post, GM_SUN)
        off = angular_distance(exit_lon, params.sky.exit_lon_rad)
        in_cone = jnp.isnan(params.sky.exit_lon_rad) | (off <= params.sky.exit_cone_rad)
        space_fields["exit_offset_deg"] = jnp.where(
            jnp.isnan(params.sky.exit_lon_rad), nan, jnp.degrees(off)
        )
    speed_post = jnp.sqrt(jnp.sum(vel_post**2))
    energy_post = specific_energy(pos_post, vel_post)
    hyperbolic = energy_post > 0.0
    tof = hyperbolic_time_to_radius(pos_post, vel_post, params.r_target_AU * AU)
    v_inf = jnp.where(hyperbolic, jnp.sqrt(2.0 * jnp.maximum(energy_post, 0.0)), nan)

    # energy and delta-v bookkeeping
    pos0, vel0 = to_si_fn(ys[0])
    e_ep = yf[i_ep] * V_EARTH**2
    dv_ep = yf[i_dv] * V_EARTH
    v_spiral = jnp.maximum(dv_ep - V_EARTH, 0.0)
    e_spiral = 0.5 * v_spiral**2 + GM_SUN / (2.0 * AU)
    c3, angle, mu_pp = launch_genes(params, genome)

    # the arrays' temperature: hottest at the closest approach
    # (the save grid or the refined perihelion)
    r_grid_min = jnp.min(jnp.where(valid, r, jnp.inf))
    r_closest = jnp.where(jnp.isfinite(peri.r_min), jnp.minimum(r_grid_min, peri.r_min), r_grid_min)
    r_T = r_limit_AU(params)
    below = (params.limit_hard > 0.5) & (r_closest < r_T)

    m = Metrics(
        payload_kg=m_f - structure - eps_mass,
        propellant_kg=m0 - m_f,
        eps_mass_kg=eps_mass,
        structure_mass_kg=structure,
        launch_mass_kg=m0,
        final_mass_kg=m_f,
        P0_kW=craft.P0 / 1e3,
        P_at_rmin_kW=p_rmin / 1e3,
        max_thrust_N=max_thrust,
        r_min_AU=peri.r_min,
        r_aphelion_AU=peri.r_aphelion,
        r_max_after_rmin_AU=peri.r_max_after,
        r_final_AU=r_f_AU,
        r_mean_AU=yf[i_rdt] / tf,
        n_local_max=peri.n_max,
        t_perihelion_yr=jnp.where(peri.has_bracket, peri.t_p * TU / YEAR, nan),
        t_end_thrust_yr=tf * TU / YEAR,
        dv_ep_ms=dv_ep,
        dv_tsiolkovsky_ms=G0 * params.isp * jnp.log(m0 / m_f),
        dv_jga_ms=jnp.where(do_flyby, speed_post - speed_enc, nan),
        speed_end_thrust_ms=speed_pre,
        speed_after_flyby_ms=jnp.where(do_flyby, speed_post, nan),
        v_esc_final_ms=jnp.sqrt(2.0 * GM_SUN / (r_f_AU * AU)),
        t_200AU_yr=(t_coast0 * TU + tof) / YEAR,
        v_inf_AU_per_yr=v_inf / AU_PER_YR,
        energy_gain_ep_J_per_kg=e_ep,
        energy_gain_jga_J_per_kg=jnp.where(do_flyby, 0.5 * (speed_post**2 - speed_enc**2), nan),
        energy_gain_analytic_J_per_kg=energy_post - specific_energy(pos0, vel0),
        oberth_leverage=e_ep / e_spiral,
        reached_5p2AU=reached,
        sun_dive=out.event_in,
        hyperbolic=hyperbolic,
        solver_ok=out.ok,
        n_steps=out.n_steps,
        n_accepted=out.n_accepted,
        n_rejected=out.n_rejected,
        c3_km2_s2=c3,
        launch_angle_rad=angle,
        mu_pp=mu_pp,
        r_closest_AU=r_closest,
        r_T_max_AU=r_T,
        T_array_rmin_C=celsius(array_T_K(peri.r_min, params)),
        T_array_max_C=celsius(array_T_K(r_closest, params)),
        below_thermal_limit=below,
        fitness=nan,
        fitness_stages=jnp.full(5, nan),
        som_candidate=False,
        t_flyby_yr=jnp.where(do_flyby, t_coast0 * TU / YEAR, nan),
        r_flyby_AU=jnp.where(do_flyby, r_flyby_AU, nan),
        jupiter_encounter=reached,
        exit_longitude_deg=jnp.degrees(exit_lon),
        angle_to_nose_deg=(
            ex3.angle_to_nose_deg if three_d else jnp.degrees(angle_to_nose(exit_lon))
        ),
        in_exit_cone=in_cone,
        **{**space_fields, **sky_extra},
    )
    J, stages, cand = staged_fitness(m, params, craft)
    return m._replace(fitness=J, fitness_stages=stages, som_candidate=cand)


CLOSEST_STRIDE = 2  # sky=real: save-grid points per distance to Jupiter (~6 days apart by default)


class Turn(NamedTuple):
    """The sky=real patched-conic flyby at an encounter (real_sky_turn)."""

    flyby: Flyby  # SI vectors, (2,) planar or (3,) in 3D
    jupiter_pos: jnp.ndarray  # AU, Jupiter's heliocentric position there
    sign: jnp.ndarray  # + where v_inf turns counter-clockwise about +z (the report's sign)
    bplane_rad: jnp.ndarray | None  # the B-plane angle (3D; None planar)


def real_sky_turn(params: ModelParams, genome, jd, vel) -> Turn:
    """The patched-conic flyby of sky=real at JD jd of a craft arriving with the heliocentric
    velocity vel (scaled): about Jupiter's DE421 velocity with r_p from the mission genes, turned
    by the side gene (vel (2,)) or, in 3D (vel (3,)), about Jupiter's 3D velocity by the B-plane
    angle gene (model/space.py space_genes)."""
    mg = mission_genes(params.sky, genome)
    rp = mg.rp_RJ * R_JUPITER
    if vel.shape[-1] == 3:
        pj, vj = body_state_3d(params.sky, "jupiter", jd)
        bplane = space_genes(params, genome).bplane_rad
        fb = patched_conic_3d(vel * V_EARTH, vj * V_EARTH, rp, bplane)
        return Turn(fb, pj, jnp.where(jnp.cos(bplane) >= 0.0, 1.0, -1.0), bplane)
    pj, vj = body_state(params.sky, "jupiter", jd)
    return Turn(patched_conic(vel * V_EARTH, vj * V_EARTH, rp, mg.side), pj, mg.side, None)


def _real_sky_flyby(
    params: ModelParams, genome, ts, ys, valid, out: Outcome, tf, yf
) -> metrics3d.FlybyOutcome:
    """sky=real: the encounter (the thrust phase's SOI event, else the closed-form coast after it
    up to the horizon), the patched-conic flyby about Jupiter's real velocity, the report fields.

    The direct case (mission.flyby=false) keeps the 5.2 AU event of the published model; only the
    launch state and the dates differ. An 11-component state (mission.dynamics=3d) meets
    Jupiter's 3D position, and the flyby turns v_inf in 3D by the B-plane angle gene
    (model/flyby.py patched_conic_3d; model/space.py space_genes).
    """
    nan = jnp.nan
    sky = params.sky
    three_d = ys.shape[-1] == N_STATE_3D
    pos_i, vel_i = (slice(0, 3), slice(3, 6)) if three_d else (slice(0, 2), slice(2, 4))
    state_of = body_state_3d if three_d else body_state
    mg = mission_genes(sky, genome)
    jd0 = mg.launch_jd
    flyby_on = params.flyby > 0.5
    r_f_AU = metrics3d.radius_3d(yf) if three_d else jnp.sqrt(yf[0] ** 2 + yf[1] ** 2)
    reached_5p2 = out.event_out & (r_f_AU >= params.r_jupiter_AU * (1.0 - REL_TOL_5P2))
    enc_thrust = out.event_out & flyby_on
    # the coast: from the end of a thrust phase that ran to t_thrust or to 5.2 AU without an
    # encounter (as MODEL.md's thrust phase, which ends at the outward 5.2 AU crossing)
    coast_from = flyby_on & out.ok & ~out.event_out & ~out.event_in
    enc = coast_encounter(sky, jd0, tf, yf[pos_i], yf[vel_i])
    enc_coast = coast_from & enc.found
    encounter = enc_thrust | enc_coast
    reached = jnp.where(flyby_on, encounter, reached_5p2)
    t_e = jnp.where(enc_coast, enc.t, tf)
    pos_e = jnp.where(enc_coast, enc.pos, yf[pos_i])
    vel_e = jnp.where(enc_coast, enc.vel, yf[vel_i])
    jd_e = jd_at(jd0, t_e)
    turn = real_sky_turn(params, genome, jd_e, vel_e)
    fb, pj, rp = turn.flyby, turn.jupiter_pos, mg.rp_RJ * R_JUPITER
    # closest approach to Jupiter before the encounter: every CLOSEST_STRIDE-th point of the
    # thrust phase's save grid (Jupiter at the grid times), its end, and the coast's grid; the SOI
    # radius where it was entered
    sub_ts, sub_ys, sub_ok = (a[::CLOSEST_STRIDE] for a in (ts, ys, valid))
    pj_grid, _ = state_of(sky, "jupiter", jd_at(jd0, jnp.where(sub_ok, sub_ts, 0.0)))
    d_grid = jnp.sqrt(jnp.sum((sub_ys[:, pos_i] - pj_grid) ** 2, axis=-1))
    pj_end, _ = state_of(sky, "jupiter", jd_at(jd0, tf))
    d_closest = jnp.minimum(
        jnp.minimum(
            min_parabolic(jnp.where(sub_ok, d_grid, jnp.inf)),
            jnp.sqrt(jnp.sum((yf[pos_i] - pj_end) ** 2)),
        ),
        jnp.where(coast_from, enc.d_min_AU, jnp.inf),
    )
    d_closest = jnp.where(encounter, jnp.minimum(d_closest, sky.r_soi_AU), d_closest)
    pos_m, vel_ms = yf[pos_i] * AU, yf[vel_i] * V_EARTH
    do_flyby = encounter & flyby_on
    earth, _ = state_of(sky, "emb", jd0)
    v_inf_J = jnp.sqrt(jnp.sum(fb.v_inf_in**2))
    extra = dict(
        launch_jd=jd0,
        flyby_jd=jnp.where(do_flyby, jd_e, nan),
        earth_position_at_launch_AU=earth[0:2],
        jupiter_position_at_flyby_AU=jnp.where(do_flyby, pj[0:2], nan),
        closest_approach_jupiter_AU=jnp.where(flyby_on, d_closest, nan),
        r_p_RJ=jnp.where(do_flyby, mg.rp_RJ, nan),
        v_inf_jupiter_ms=jnp.where(do_flyby, v_inf_J, nan),
        turn_angle_deg=jnp.where(do_flyby, turn.sign * jnp.degrees(fb.delta), nan),
    )
    if three_d:
        extra.update(
            bplane_angle_deg=jnp.where(do_flyby, jnp.degrees(turn.bplane_rad), nan),
            jupiter_z_at_flyby_AU=jnp.where(do_flyby, pj[2], nan),
            aim_miss_RJ=jnp.where(
                do_flyby,
                aim_miss((pos_e - pj) * AU, fb.v_inf_in, rp, turn.bplane_rad) / R_JUPITER,
                nan,
            ),
        )
    return metrics3d.FlybyOutcome(
        reached=reached,
        do_flyby=do_flyby,
        t_coast0=jnp.where(do_flyby, t_e, tf),
        pos_post=jnp.where(do_flyby, pos_e * AU, pos_m),
        vel_post=jnp.where(do_flyby, fb.vel_out, vel_ms),
        speed_enc=jnp.where(
            do_flyby, jnp.sqrt(jnp.sum((vel_e * V_EARTH) ** 2)), jnp.sqrt(jnp.sum(vel_ms**2))
        ),
        extra=extra,
    )


def _ideal_flyby_report(params: ModelParams, yf, do_flyby) -> dict:
    """sky=ideal: the exit longitude (from the model's x axis), v_inf and the turn angle of the
    flyby, from a copy of the flyby behind an optimisation barrier: computed from the metrics'
    own values they changed XLA's fusion of the published flyby, and so its last bits."""
    yb = jax.lax.optimization_barrier(yf)
    pos, vel = to_si(yb)
    rp = params.flyby_rp_RJ * R_JUPITER
    vel_post = jnp.where(do_flyby, jupiter_flyby(pos, vel, rp), vel)
    v_rel = vel - V_JUPITER * jnp.stack([-pos[1], pos[0]]) / jnp.sqrt(jnp.sum(pos**2))
    v2 = jnp.sum(v_rel**2)
    return dict(
        exit_lon=exit_longitude(pos, vel_post, GM_SUN),
        v_inf_jupiter_ms=jnp.where(do_flyby, jnp.sqrt(v2), jnp.nan),
        turn_angle_deg=jnp.where(do_flyby, jnp.degrees(turn_angle(v2, rp)), jnp.nan),
    )
