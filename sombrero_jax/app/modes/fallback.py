"""optimize mode's report fallback: the archive of the best distinct screening-feasible genomes,
and the report of the best of them when the strategy's best is not feasible at solver.rtol.

The strategy ranks at evolution.screen_rtol, against mission.t_target_yr -
evolution.screen_t_margin_yr and (spacecraft.array.limit=hard) a perihelion floor of r(T_max) +
evolution.screen_r_margin_AU; the report re-simulates at solver.rtol against t_target_yr and
r(T_max). A genome whose screening error exceeds a margin (a late arrival at solver.rtol, or a
perihelion inside r(T_max)) would be reported infeasible. So beside the strategy's own state the
driver (app/modes/optimize.py) keeps the ARCHIVE_SIZE best distinct screening-feasible genomes
(:func:`archived`): should the best not be feasible at solver.rtol, the report is of the best of
them that is (:func:`reported_fallback`), and of none (flagged infeasible, no payload) when no
one is. A checkpoint stores the archive as optional arrays (:func:`archive_arrays`,
:func:`archive_from_arrays`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp
import numpy as np

from ...model.fitness import FEASIBLE_J
from ...model.metrics import Metrics
from ..adapters import array_of, make_params
from ..report import infeasible_reason

if TYPE_CHECKING:
    from .optimize_state import RunContext, RunState

# the best distinct screening-feasible genomes kept as the report's fallback candidates (a
# checkpoint stores them as these optional arrays)
ARCHIVE_SIZE = 32
_ARCHIVE_FIELDS = ("archive_genomes", "archive_rank", "archive_extra")


class Archive(NamedTuple):
    """The best distinct screening-feasible genomes, best first."""

    genomes: np.ndarray  # (K, L)
    rank: np.ndarray  # (K,) ranking values at the screening tolerance
    extra: np.ndarray  # (K, N_EXTRA) payload (kg) and published J at the screening tolerance


def archive_arrays(archive: Archive | None) -> dict[str, np.ndarray]:
    """The checkpoint's optional archive arrays (none without an archive)."""
    return {} if archive is None else dict(zip(_ARCHIVE_FIELDS, archive))


def archive_from_arrays(a: dict[str, np.ndarray]) -> Archive | None:
    """The archive a checkpoint's arrays hold; None where they hold none."""
    if all(f in a for f in _ARCHIVE_FIELDS):  # optional: not in the checkpoints of other modes
        return Archive(*(np.array(a[f], dtype=np.float64) for f in _ARCHIVE_FIELDS))
    return None


def archived(
    ctx: RunContext,
    archive: Archive | None,
    genomes,
    fit: np.ndarray,
    extra: np.ndarray,
) -> Archive | None:
    """``archive`` with the just-evaluated genomes merged in: the ctx.archive_size best distinct
    genomes of ranking value >= FEASIBLE_J (feasible at the screening tolerance), best first
    (None when the archive is off)."""
    if ctx.archive_size <= 0 or not len(fit):
        return archive
    g = np.asarray(genomes, dtype=np.float64)
    f = np.asarray(fit, dtype=np.float64)
    keep = np.isfinite(f) & (f >= FEASIBLE_J)
    if not keep.any():  # nothing feasible in this batch (e.g. an infeasible warm start)
        return archive
    if archive is not None:
        g = np.concatenate([archive.genomes, g[keep]])
        e = np.concatenate([archive.extra, np.asarray(extra, dtype=np.float64)[keep]])
        f = np.concatenate([archive.rank, f[keep]])
    else:
        g, e, f = g[keep], np.asarray(extra, dtype=np.float64)[keep], f[keep]
    chosen, seen = [], set()
    for i in np.argsort(-f, kind="stable"):
        key = g[i].tobytes()
        if key not in seen:
            seen.add(key)
            chosen.append(int(i))
        if len(chosen) == ctx.archive_size:
            break
    idx = np.asarray(chosen, dtype=np.int64)
    return Archive(g[idx], f[idx], e[idx])


def _at_solver_rtol(ctx: RunContext, genomes) -> tuple[Metrics, np.ndarray, np.ndarray]:
    """Genomes (K, L) evaluated with the report's parameters (solver.rtol, t_target_yr,
    r(T_max)) through the run's own compiled evaluator: their metrics, J (0 where not finite)
    and whether each is feasible there."""
    m = ctx.evaluate(ctx.static, make_params(ctx.cfg), jnp.asarray(genomes))
    m = Metrics(*(np.asarray(x) for x in m))
    J = np.where(np.isfinite(m.fitness), m.fitness, 0.0)
    return m, J, (J >= FEASIBLE_J) & ~m.below_thermal_limit


def reported_fallback(ctx: RunContext, rs: RunState) -> tuple[int, Metrics] | None:
    """The archive's genomes evaluated at solver.rtol against t_target_yr and r(T_max) (the
    report's parameters) and the index of the best (highest J) that is feasible there; None when
    none is (or there is no archive)."""
    arc = rs.archive
    if arc is None or not len(arc.rank):
        return None
    m, J, feasible = _at_solver_rtol(ctx, arc.genomes)
    if not feasible.any():
        return None
    return int(np.argmax(np.where(feasible, J, -np.inf))), m


def feasible_at_solver_rtol(ctx: RunContext, genome: np.ndarray) -> tuple[bool, str | None]:
    """Whether one genome is feasible at solver.rtol (as :func:`reported_fallback` judges the
    archive) and, when not, why: the check of a run without a report (evolution.report=false),
    whose best genome is then the one the report would be of."""
    m, _, feasible = _at_solver_rtol(ctx, np.asarray(genome)[None])
    if feasible[0]:
        return True, None
    one = Metrics(*(x[0] for x in m))
    return False, infeasible_reason(one, array_of(ctx.cfg).T_max_C)
