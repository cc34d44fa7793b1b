"""The thrust phase of the 3D dynamics (model/dynamics3d.py, mission.dynamics=3d) with diffrax:
Dopri5, the PID controller and the terminal events of solve/diffrax_path.py on the 3D radius
(sky=real: the SOI entry at Jupiter's 3D position).

The step-size controller's error norm is the RMS over the planar state's 9 components (sum of
the 11 squared scaled errors / 9): a trajectory in the ecliptic plane has zero z and v_z errors,
so with this norm it takes the planar solver's steps and reproduces its numbers (the RMS over 11
would be sqrt(9 / 11) smaller and take other steps); out of the plane the norm is that much
stricter than an RMS.

evaluate_one_3d adds the metrics (model/metrics.py, whose 11-state branches are in
model/metrics3d.py), as diffrax_path.evaluate_one does for the planar state.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from ..model import sky as sky_model
from ..model.controller import Controller
from ..model.dynamics import N_STATE
from ..model.dynamics3d import N_STATE_3D, POS, make_craft3d, rhs3d
from ..model.metrics import Metrics, Outcome, compute_metrics
from ..model.params import ModelParams
from .diffrax_path import LaneBisection, integrate_thrust_phase, outcome_of
from .static import Static

if TYPE_CHECKING:
    from collections.abc import Callable

    from ..model.dynamics import Craft

_NORM_SCALE = math.sqrt(N_STATE_3D / N_STATE)


def planar_rms_norm(x: jax.Array) -> jax.Array:
    """sqrt(sum(x^2) / 9) of the 11 scaled errors (diffrax's rms_norm, rescaled: its zero-safe
    gradient is kept)."""
    return optx.rms_norm(x) * _NORM_SCALE


def _radius(y: jax.Array) -> jax.Array:
    return jnp.sqrt(jnp.sum(y[..., POS] ** 2, axis=-1))


def event_terms_3d(params: ModelParams, t, y, craft: Craft) -> jax.Array:
    """The terminal events as functions rising through 0 at the 3D state y (..., 11): sky=ideal
    (2,) r - r_jupiter_AU, r_sundive_AU - r; sky=real (3,) as diffrax_path's _real_terms (the SOI
    gap for the JGA, else r - r_jupiter_AU; r_sundive_AU - r; the JGA's r - r_jupiter_AU)."""
    r = _radius(y)
    out_, in_ = r - params.r_jupiter_AU, params.r_sundive_AU - r
    if params.sky is None:
        return jnp.stack([out_, in_])
    flyby = params.flyby > 0.5
    gap = sky_model.soi_gap_3d(params.sky, craft.launch_jd, t, y[..., POS])
    return jnp.stack([jnp.where(flyby, gap, out_), in_, jnp.where(flyby, out_, -1.0)])


def _events3d(params: ModelParams) -> diffrax.Event:
    if params.sky is None:
        return diffrax.Event(
            (
                lambda t, y, args, **kw: event_terms_3d(params, t, y, args[0])[0],
                lambda t, y, args, **kw: -event_terms_3d(params, t, y, args[0])[1],
            ),
            root_finder=optx.Newton(rtol=1e-12, atol=1e-12),
            direction=(True, False),
        )
    return diffrax.Event(
        lambda t, y, args, **kw: jnp.max(event_terms_3d(params, t, y, args[0])),
        root_finder=LaneBisection(rtol=1e-12, atol=1e-12),
        direction=True,
    )


def solve_thrust_phase_3d(
    static: Static,
    params: ModelParams,
    genome: jax.Array,
    *,
    launch_dec_rad: float | jax.Array | None = None,
    save_ts: jax.Array | None = None,
    vector_field: Callable[..., jax.Array] = rhs3d,
    adjoint: diffrax.AbstractAdjoint | None = None,
) -> tuple[Craft, Controller, jax.Array, jax.Array, diffrax.Solution]:
    """Integrate one individual's 3D thrust phase (static.layout a Layout3D); returns (craft,
    controller, ts, ys (n_save + 1, 11), sol) in diffrax_path.solve_thrust_phase's layout (the
    save grid up to termination, the final state, inf padding). launch_dec_rad: the launch
    excess' angle out of Earth's orbit plane (model/dynamics3d.py make_craft3d; None: the
    genome's declination gene where params.space is set, else 0)."""
    if static.layout.dynamics != "3d":
        raise ValueError(f"solve_thrust_phase_3d needs a Layout3D, got {static.layout!r}")
    ctrl = Controller.from_genome(static.layout, genome)
    craft, y0 = make_craft3d(params, genome, launch_dec_rad)
    sol = integrate_thrust_phase(
        static,
        params,
        vector_field,
        y0,
        (craft, ctrl),
        _events3d(params),
        save_ts,
        adjoint,
        norm=planar_rms_norm,
    )
    return craft, ctrl, sol.ts, sol.ys, sol


def outcome_3d(params: ModelParams, craft: Craft, sol: diffrax.Solution, ts, ys) -> Outcome:
    """How a 3D thrust phase ended (model/metrics.py Outcome): under sky=real which event fired
    is the term at 0 at the final state."""
    if params.sky is None:
        return outcome_of(sol)
    last = jnp.sum(jnp.isfinite(ts)) - 1
    which = jnp.argmax(event_terms_3d(params, ts[last], ys[last], craft))
    fired = sol.event_mask
    # outcome_of reads (outward, sun dive) from the event mask: hand it the split one event
    split = eqx.tree_at(lambda s: s.event_mask, sol, (fired & (which == 0), fired & (which == 1)))
    return outcome_of(split)._replace(event_r_out=fired & (which == 2))


def solve_outcome_3d(static: Static, params: ModelParams, genome: jax.Array, **kw: Any):
    """(craft, controller, ts, ys, Outcome) of one genome's 3D thrust phase (kw:
    solve_thrust_phase_3d's)."""
    craft, ctrl, ts, ys, sol = solve_thrust_phase_3d(static, params, genome, **kw)
    return craft, ctrl, ts, ys, outcome_3d(params, craft, sol, ts, ys)


def evaluate_one_3d(
    static: Static, params: ModelParams, genome: jax.Array, **solve_kw: Any
) -> Metrics:
    """Metrics of one 3D genome (L,) (diffrax_path.evaluate_one's 3D twin; solve_kw: see
    solve_thrust_phase_3d)."""
    craft, ctrl, ts, ys, out = solve_outcome_3d(static, params, genome, **solve_kw)
    return compute_metrics(params, genome, craft, ctrl, ts, ys, out)
