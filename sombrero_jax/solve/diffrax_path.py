"""The published solver path: ``diffrax.diffeqsolve`` with Dopri5, the PID controller and the two
terminal events on the MODEL.md right-hand side, one genome at a time (vmapped for a population).

:func:`evaluate_one` (single genome, differentiable) always takes this path.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import diffrax
import equinox as eqx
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

    from ..model.dynamics import Craft


def outcome_of(sol: diffrax.Solution) -> Outcome:
    return Outcome(
        sol.event_mask[0],
        sol.event_mask[1],
        diffrax.is_okay(sol.result),
        sol.stats["num_steps"],
        sol.stats["num_accepted_steps"],
        sol.stats["num_rejected_steps"],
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

    return diffrax.Event(
        lambda t, y, args, **kw: jnp.max(_real_terms(params, t, y, args[0])),
        root_finder=LaneBisection(rtol=1e-12, atol=1e-12),
        direction=True,
    )


class _BisectState(eqx.Module):
    lower: jax.Array
    upper: jax.Array
    falling: jax.Array  # f(lower) > f(upper): the root is where f stops being positive
    value: jax.Array  # f at the last point tried


class LaneBisection(optx.AbstractRootFinder):
    """Bisection of a scalar f on [lower, upper] that orients itself per lane and never raises.

    Under vmap diffrax root-finds every lane once any lane's event fired; a lane without one gets
    f = t_end - t (falling, 0 at the upper end), which optimistix's Bisection refuses ("detect":
    the root is not contained) or walks away from (a fixed flip). Here each lane takes the
    orientation of its own bracket, so a fired lane finds its crossing and the others end at
    their step's end, as without events.
    """

    rtol: float
    atol: float
    norm: ClassVar[Callable[[Any], jax.Array]] = jnp.abs

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        del y, aux_struct, tags
        lower = jnp.asarray(options["lower"], f_struct.dtype)
        upper = jnp.asarray(options["upper"], f_struct.dtype)
        f_lower, _ = fn(lower, args)
        f_upper, _ = fn(upper, args)
        return _BisectState(lower, upper, f_lower > f_upper, jnp.asarray(jnp.inf, f_struct.dtype))

    def step(self, fn, y, args, options, state, tags):
        del options, tags
        value, aux = fn(y, args)
        below = state.falling ^ (value < 0)  # the root lies above y
        lower = jnp.where(below, y, state.lower)
        upper = jnp.where(below, state.upper, y)
        return lower + 0.5 * (upper - lower), _BisectState(lower, upper, state.falling, value), aux

    def terminate(self, fn, y, args, options, state, tags):
        del fn, args, options, tags
        narrow = jnp.abs(state.upper - state.lower) < self.atol + self.rtol * jnp.abs(y)
        return narrow & (jnp.abs(state.value) < self.atol), optx.RESULTS.successful

    def postprocess(self, fn, y, aux, args, options, state, tags, result):
        return y, aux, {}


def _real_terms(params: ModelParams, t, y, craft) -> jax.Array:
    """sky=real: the terminal events as functions that all rise through 0 (3,): the SOI gap (the
    JGA; else r - r_jupiter_AU), r_sundive_AU - r, and (the JGA) r - r_jupiter_AU.

    With the flyby, entering Jupiter's SOI ends the thrust phase (with the flyby), and so does
    the outward 5.2 AU crossing before it (MODEL.md's thrust phase; the coast after it is searched
    for the encounter in closed form, model/sky.py): the ODE never integrates across the thrust
    cut-off at cutoffs.r_max_AU. The direct case keeps the 5.2 AU event alone. The solver sees
    their maximum as one event, root-found by bisection inside the step: Newton (from the step's
    end) failed on a large thrust-off step into the SOI, and optimistix's Bisection takes one
    scalar event function, not diffrax's tuple.
    """
    sky, flyby = params.sky, params.flyby > 0.5
    r = jnp.sqrt(y[0] ** 2 + y[1] ** 2)
    out_ = r - params.r_jupiter_AU
    gap = sky_model.soi_gap(sky, craft.launch_jd, t, y[0], y[1])
    return jnp.stack(
        [jnp.where(flyby, gap, out_), params.r_sundive_AU - r, jnp.where(flyby, out_, -1.0)]
    )


def _real_outcome(params: ModelParams, craft, sol: diffrax.Solution, ts, ys) -> Outcome:
    """The Outcome of a sky=real solve: which of _real_terms fired (the one at 0 at the end)."""
    last = jnp.sum(jnp.isfinite(ts)) - 1
    which = jnp.argmax(_real_terms(params, ts[last], ys[last], craft))
    fired = sol.event_mask
    return Outcome(
        fired & (which == 0),
        fired & (which == 1),
        diffrax.is_okay(sol.result),
        sol.stats["num_steps"],
        sol.stats["num_accepted_steps"],
        sol.stats["num_rejected_steps"],
        event_r_out=fired & (which == 2),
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
    sol = integrate_thrust_phase(
        static, params, vector_field, y0, (craft, ctrl), _events(params), save_ts, adjoint
    )
    return craft, ctrl, sol.ts, sol.ys, sol


def integrate_thrust_phase(
    static: Static,
    params: ModelParams,
    vector_field: Callable[..., jax.Array],
    y0: jax.Array,
    args: tuple,
    event: diffrax.Event,
    save_ts: jax.Array | None = None,
    adjoint: diffrax.AbstractAdjoint | None = None,
    norm: Callable[[jax.Array], jax.Array] | None = None,
) -> diffrax.Solution:
    """Dopri5 from t = 0 to the end of the thrust phase (or ``event``) at params.rtol / atol,
    saved at ``save_ts`` (default: static.n_save uniform points) and t1; ``norm``: the step
    controller's error norm (default diffrax's RMS over the state)."""
    t1 = params.t_thrust / TU
    if save_ts is None:
        save_ts = jnp.linspace(0.0, t1, static.n_save + 1)[:-1]
    return diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field),
        diffrax.Dopri5(),
        t0=0.0,
        t1=t1,
        dt0=DT0,
        y0=y0,
        args=args,
        saveat=diffrax.SaveAt(ts=save_ts, t1=True),
        stepsize_controller=diffrax.PIDController(
            rtol=params.rtol, atol=params.atol, **({} if norm is None else {"norm": norm})
        ),
        event=event,
        max_steps=static.max_steps,
        throw=False,
        **({} if adjoint is None else {"adjoint": adjoint}),
    )


def evaluate_one(
    static: Static, params: ModelParams, genome: jax.Array, **solve_kw: Any
) -> Metrics:
    """Metrics of one genome (L,) (solve_kw: see solve_thrust_phase)."""
    craft, ctrl, ts, ys, sol = solve_thrust_phase(static, params, genome, **solve_kw)
    out = outcome_of(sol) if params.sky is None else _real_outcome(params, craft, sol, ts, ys)
    return compute_metrics(params, genome, craft, ctrl, ts, ys, out)
