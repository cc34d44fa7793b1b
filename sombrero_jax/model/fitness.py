"""Staged fitness J with the SOM-candidate filter (MODEL.md section 6)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import jax.numpy as jnp

from .constants import AU, GM_SUN
from .sky import angular_distance

if TYPE_CHECKING:
    from .dynamics import Craft
    from .metrics import Metrics
    from .params import ModelParams

# Tests at 5.2 AU use a relative tolerance: the event state sits on 5.2 AU only
# to root-finding precision.
REL_TOL_5P2 = 1e-9
# the published feasibility test (MODEL.md section 6: "a fully feasible trajectory scores
# J = 4 + m_payload / 1000"); strictly J = 3 + j1 + 1 + payload / 1 t with j1 <= 1, so an on-time
# trajectory with r_min off r_SOM and a small payload can fall just below it
FEASIBLE_J = 4.0
# exit-cone stage (sky=real, mission.exit_longitude_deg): an exit this far outside the cone
# halves j4
EXIT_EXCESS_SCALE_RAD = math.radians(10.0)
# launch-declination stage (mission.dynamics=3d, initial.dla_max_deg): a DLA this far beyond the
# limit halves j4
DLA_SCALE_RAD = math.radians(10.0)


def som_candidate(m: Metrics, params: ModelParams, craft: Craft) -> jnp.ndarray:
    """The filter (a)-(e): a single aphelion >= 2 AU before one solar pass, ending beyond 1 AU."""
    return (
        (m.r_mean_AU > 1.2)
        & (m.n_local_max == 1)
        & (m.r_aphelion_AU >= 2.0)
        & (m.r_final_AU > 1.0)
        & (craft.P0 > 0.0)
    )


def _fail_exit_stage(j4, j5, fail, excess, scale):
    """(j4, j5) where ``fail``: j5 = 0 and j4 shrunk by 1 / (1 + max(excess, 0) / scale) (and
    0.999), so that J < 4 <= every feasible trajectory."""
    shrink = 1.0 / (1.0 + jnp.maximum(excess, 0.0) / scale)
    return jnp.where(fail, jnp.minimum(j4, 1.0) * shrink * 0.999, j4), jnp.where(fail, 0.0, j5)


def staged_fitness(
    m: Metrics, params: ModelParams, craft: Craft
) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """Return (J, stages (5,), som_candidate) for one individual's metrics.

    Failed individuals (solver failure, sun dive, a perihelion inside the hard array temperature
    limit r(T_max), NaN anywhere) score exactly 0.
    """
    cand = som_candidate(m, params, craft)
    r_min, r_som = m.r_min_AU, params.r_SOM
    d2 = (r_min - r_som) ** 2
    j1 = jnp.where(r_min < r_som, jnp.exp(-1000.0 * d2), jnp.exp(-50.0 * d2))
    pass1 = (r_min > params.r_min_lo_AU) & (r_min < params.r_min_hi_AU)

    r_max = m.r_max_after_rmin_AU
    j2 = jnp.minimum(r_max / params.r_jupiter_AU, 1.0)
    pass2 = r_max >= params.r_jupiter_AU * (1.0 - REL_TOL_5P2)

    speed = jnp.where(params.flyby > 0.5, m.speed_after_flyby_ms, m.speed_end_thrust_ms)
    v_esc = m.v_esc_final_ms
    if params.sky is not None:
        # sky=real JGA: stage 2 is "approach Jupiter", r_SOI / closest approach, passed when the
        # SOI was entered; stage 3 compares with the escape speed where the flyby happened
        sky, jga = params.sky, params.flyby > 0.5
        j2 = jnp.where(jga, jnp.minimum(sky.r_soi_AU / m.closest_approach_jupiter_AU, 1.0), j2)
        pass2 = jnp.where(jga, m.jupiter_encounter, pass2)
        v_esc = jnp.where(jga, jnp.sqrt(2.0 * GM_SUN / (m.r_flyby_AU * AU)), v_esc)
    j3 = jnp.minimum(speed**2 / v_esc**2, 1.0)
    pass3 = m.hyperbolic

    t200, t_target = m.t_200AU_yr, params.t_target_yr
    on_time = t200 <= t_target
    j4 = jnp.where(on_time, 1.0, 1.0 - jnp.tanh(0.5 * (t200 / t_target - 1.0)))
    j5 = jnp.where(on_time, m.payload_kg / 1000.0, 0.0)
    if params.sky is not None:
        # the exit cone (mission.exit_longitude_deg, off = NaN): outside it j5 = 0 and j4 shrinks
        # by 1 / (1 + excess / EXIT_EXCESS_SCALE), so J < 4 <= every feasible trajectory inside
        # (mission.dynamics=3d: the 3D angle to the cone's axis, exit_offset_deg)
        if params.space is None:
            off = angular_distance(jnp.radians(m.exit_longitude_deg), params.sky.exit_lon_rad)
        else:
            off = jnp.radians(m.exit_offset_deg)
        excess = off - params.sky.exit_cone_rad
        outside = ~jnp.isnan(params.sky.exit_lon_rad) & m.hyperbolic & ~m.in_exit_cone
        j4, j5 = _fail_exit_stage(j4, j5, outside, excess, EXIT_EXCESS_SCALE_RAD)
        if params.space is not None:
            # initial.dla_max_deg: a launch asymptote beyond it scores as an exit outside the
            # cone, shrunk by its excess (NaN excess: no limit or no asymptote, in_dla_limit)
            dla_excess = jnp.radians(jnp.abs(m.launch_dla_deg)) - params.space.dla_max_rad
            bad = ~m.in_dla_limit
            excess = jnp.where(bad, dla_excess, 0.0)
            j4, j5 = _fail_exit_stage(j4, j5, bad, excess, DLA_SCALE_RAD)

    g1 = cand
    g2 = g1 & pass1
    g3 = g2 & pass2
    g4 = g3 & pass3
    stages = jnp.stack(
        [
            jnp.where(g1, j1, 0.0),
            jnp.where(g2, j2, 0.0),
            jnp.where(g3, j3, 0.0),
            jnp.where(g4, j4, 0.0),
            jnp.where(g4, j5, 0.0),
        ]
    )
    ok = m.solver_ok & ~m.sun_dive & ~m.below_thermal_limit & jnp.all(jnp.isfinite(stages))
    stages = jnp.where(ok, stages, 0.0)
    J = jnp.sum(stages)
    return J, stages, cand & ok
