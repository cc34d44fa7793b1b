"""Dense output of one genome's thrust phase (for the reported trajectory, not the hot path)."""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp

from ..model.dynamics import thrust
from ..model.params import ModelParams
from .diffrax_path import solve_thrust_phase
from .static import Static

if TYPE_CHECKING:
    from ..model.dynamics import Thrust


@partial(jax.jit, static_argnums=0)
def dense_states(
    static: Static, params: ModelParams, genome: jax.Array
) -> tuple[jax.Array, jax.Array, Thrust]:
    craft, ctrl, ts, ys, _sol = solve_thrust_phase(static, params, genome)
    valid = jnp.isfinite(ts)
    ys_safe = jnp.where(valid[:, None], ys, ys[0])
    ts_safe = jnp.where(valid, ts, ts[0])
    th = jax.vmap(lambda t, y: thrust(y, craft, ctrl, t))(ts_safe, ys_safe)
    return ts, ys, th
