"""What the GA ranks by: the published J, or J shaped where it is flat (evolution.ranking)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..model.metrics import Metrics

RANKINGS = ("published", "shaped")  # evolution.ranking


def ranking_fitness(
    res: Metrics, *, t_target_yr: float, kind: str = "shaped", time_bonus_kg_per_yr: float = 2.0
) -> np.ndarray:
    """The value the GA ranks by, from evaluate_batch outputs (arrays of N): ``published`` is J
    itself. The inputs are fetched to the host first: the same eager operations on arrays still
    sharded over the CPU devices cost ~6.5 ms per generation. (They stay jax operations: XLA
    divides by a constant as a multiplication by its reciprocal, so numpy's quotients differ in
    the last bit, and the ranking decides the samples.)

    ``shaped`` keeps J wherever a trajectory reaches 200 AU in time, except for a small bonus
    ``time_bonus_kg_per_yr`` (kg of payload per year of margin, J units / 1000) and replaces
    the saturating stage 4 of a late hyperbolic trajectory, 1 - tanh(0.5 (t/t_target - 1)),
    by t_target / t. Why: at t_200AU ~ 200 yr the published j4 is ~0.002 and flat, so the
    ranking is decided by the r_min term j1 and the GA stops gaining energy; and payload
    sits on a plateau at the 0.1 m0 thrust floor, where the time margin is the only signal
    that points to trajectories that reach 5.2 AU before the floor (and so keep payload).
    The bonus is ~100x smaller than the payload-for-time exchange rate near 25 yr
    (~200 kg/yr), so it leaves the optimum where it was.
    """

    def fetched(a):  # on the host, then one device
        return jnp.asarray(np.asarray(a))

    J = fetched(res.fitness)
    if kind == "published":
        return np.asarray(J)
    if kind != "shaped":
        raise ValueError(f"ranking kind {kind!r} is not one of 'published', 'shaped'")
    stages, t200, hyperbolic = (
        fetched(a) for a in (res.fitness_stages, res.t_200AU_yr, res.hyperbolic)
    )
    scored4 = (stages[:, 2] > 0.0) & hyperbolic & jnp.isfinite(t200) & (t200 > 0.0)
    t_safe = jnp.where(scored4, t200, 1.0)
    j4 = jnp.where(scored4, jnp.minimum(t_target_yr / t_safe, 1.0), 0.0)
    margin = jnp.clip(t_target_yr - t_safe, 0.0, t_target_yr)
    bonus = jnp.where(
        scored4 & (t_safe <= t_target_yr), time_bonus_kg_per_yr * margin / 1000.0, 0.0
    )
    shaped = J - stages[:, 3] + j4 + bonus
    return np.asarray(jnp.where(J > 0.0, shaped, 0.0))
