"""The published solver path: ``diffrax.diffeqsolve`` with Dopri5, the PID controller and the two
terminal events on the MODEL.md right-hand side, one genome at a time (vmapped for a population).

:func:`evaluate_one` (single genome, differentiable) always takes this path.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import diffrax
import jax
import jax.numpy as jnp
import optimistix as optx

from ..model import sky as sky_model
from ..model.constants import TU
from ..model.controller import Controller
from ..model.dynamics import make_craft, rhs
from ..model.metrics import Metrics, Outcome, compute_metrics
from ..model.params import ModelParams
from .static import DT0, Static

if TYPE_CHECKING:
    from collections.abc import Callable
    from typing import Any

    from ..model.dynamics import Craft


def outcome_of(sol: diffrax.Solution) -> Outcome:
    return Outcome(
        sol.event_mask[0],
        sol.event_mask[1],
        diffrax.is_okay(sol.result),
        sol.stats["num_steps"],
        sol.stats["num_accepted_steps"],
        sol.stats["num_rejected_steps"],
        event_stop=sol.event_mask[2] if len(sol.event_mask) > 2 else None,
    )


def _events(params: ModelParams):
    r_out, r_in = params.r_jupiter_AU, params.r_sundive_AU
    root_finder = optx.Newton(rtol=1e-12, atol=1e-12)

    def outward(t, y, args, **kw):
        return jnp.sqrt(y[0] ** 2 + y[1] ** 2) - r_out

    def sundive(t, y, args, **kw):
        return jnp.sqrt(y[0] ** 2 + y[1] ** 2) - r_in

    if params.sky is None:
        return diffrax.Event((outward, sundive), root_finder=root_finder, direction=(True, False))
    sky, flyby = params.sky, params.flyby > 0.5

    # sky=real with the flyby: entering Jupiter's SOI replaces the 5.2 AU event, and an outward
    # crossing of r_stop ends a trajectory that missed it (the direct case keeps 5.2 AU)
    def encounter(t, y, args, **kw):
        gap = sky_model.soi_gap(sky, args[0].launch_jd, t, y[0], y[1])
        return jnp.where(flyby, gap, outward(t, y, args))

    def missed(t, y, args, **kw):
        return jnp.where(flyby, jnp.sqrt(y[0] ** 2 + y[1] ** 2) - sky.r_stop_AU, -1.0)

    # atol 1e-9 TU (5 ms): the time's rounding in the JD (~1e-11 TU) keeps Newton on the SOI gap
    # from meeting 1e-12. (optimistix's Bisection would be safer on a grazing entry, where Newton
    # from the step's end can fail, but it does not take diffrax's tuple of event functions.)
    return diffrax.Event(
        (encounter, sundive, missed),
        root_finder=optx.Newton(rtol=1e-12, atol=1e-9),
        direction=(True, False, True),
    )


def solve_thrust_phase(
    static: Static,
    params: ModelParams,
    genome: jax.Array,
    *,
    save_ts: jax.Array | None = None,
    vector_field: Callable[..., jax.Array] = rhs,
    adjoint: diffrax.AbstractAdjoint | None = None,
) -> tuple[Craft, Controller, jax.Array, jax.Array, diffrax.Solution]:
    """Integrate one individual's thrust phase.

    Returns (craft, controller, ts, ys, sol): ``ts``/``ys`` are the save grid
    (n_save uniform points from t = 0) up to termination, then the final (event or
    t_thrust) state, then inf padding.
    """
    ctrl = Controller.from_genome(static.layout, genome)
    craft, y0 = make_craft(params, genome)
    t1 = params.t_thrust / TU
    if save_ts is None:
        save_ts = jnp.linspace(0.0, t1, static.n_save + 1)[:-1]
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field),
        diffrax.Dopri5(),
        t0=0.0,
        t1=t1,
        dt0=DT0,
        y0=y0,
        args=(craft, ctrl),
        saveat=diffrax.SaveAt(ts=save_ts, t1=True),
        stepsize_controller=diffrax.PIDController(rtol=params.rtol, atol=params.atol),
        event=_events(params),
        max_steps=static.max_steps,
        throw=False,
        **({} if adjoint is None else {"adjoint": adjoint}),
    )
    return craft, ctrl, sol.ts, sol.ys, sol


def evaluate_one(
    static: Static, params: ModelParams, genome: jax.Array, **solve_kw: Any
) -> Metrics:
    """Metrics of one genome (L,) (solve_kw: see solve_thrust_phase)."""
    craft, ctrl, ts, ys, sol = solve_thrust_phase(static, params, genome, **solve_kw)
    return compute_metrics(params, genome, craft, ctrl, ts, ys, outcome_of(sol))
