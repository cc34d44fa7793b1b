"""Dense output of one genome's thrust phase (for the reported trajectory, not the hot path)."""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp

from ..model.dynamics import thrust
from ..model.dynamics3d import thrust3d
from ..model.params import ModelParams
from .diffrax_path import solve_thrust_phase
from .diffrax_path3d import solve_thrust_phase_3d
from .static import Static

if TYPE_CHECKING:
    from ..model.dynamics import Thrust
    from ..model.dynamics3d import Thrust3D


@partial(jax.jit, static_argnums=0)
def dense_states(
    static: Static, params: ModelParams, genome: jax.Array
) -> tuple[jax.Array, jax.Array, Thrust | Thrust3D]:
    """(ts, ys, thrust) on the save grid of one genome's thrust phase: ys (n, 9), Thrust under
    the planar dynamics; ys (n, 11) (model/dynamics3d.py), Thrust3D under static.layout.dynamics
    "3d"."""
    three_d = static.layout.dynamics == "3d"
    solve, at = (solve_thrust_phase_3d, thrust3d) if three_d else (solve_thrust_phase, thrust)
    craft, ctrl, ts, ys, _sol = solve(static, params, genome)
    valid = jnp.isfinite(ts)
    ys_safe = jnp.where(valid[:, None], ys, ys[0])
    ts_safe = jnp.where(valid, ts, ts[0])
    th = jax.vmap(lambda t, y: at(y, craft, ctrl, t))(ts_safe, ys_safe)
    return ts, ys, th
