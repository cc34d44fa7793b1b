"""Multi-objective search of the chromosome with pymoo (NSGA-II, SMS-EMOA, NSGA-III), the
front kept in an archive of every non-dominated feasible evaluation, its hypervolume by moocore.

The caller owns the loop and the evaluation (pymoo's ask / tell)::

    frame = Frame.of(spec, seeds)                    # normalised coordinates and pymoo's bounds
    algorithm = make_algorithm("nsga2", frame, n_obj, x0, seed=0)
    while budget left:
        pop = algorithm.ask()
        genomes = frame.decode(pop.get("X"))         # repaired: what is evaluated
        F, G, values = objectives_and_constraints(metrics_of(genomes), params, names, t_range)
        pop.set("F", F, "G", G)
        algorithm.tell(infills=pop)
        archive = update_archive(archive, genomes, F, values, feasible(G), evaluations)

Coordinates (as search/cmaes.py): gene = centre + scale * x, (centre, scale) the middle and
half-width of the GA's initialisation box (a fixed launch gene: its value and continuation
half-band); pymoo's bounds |x| <= ``bound`` per gene (widened to 1.25 |x| of a seed beyond it);
every new x is repaired through :func:`.ga.constrain` and mapped back (:class:`ConstrainRepair`),
so that a population's x is always the genome evaluated. Operators: SBX crossover and the GA's
mutation in genome space (:class:`GeneMutation`) or pymoo's polynomial mutation.

Objectives (:data:`OBJECTIVES`) are minimised by pymoo: F = sign * value / scale (payload in
tonnes negated, t_200AU in years, the arrays' peak temperature in 100 degC, r_min in AU negated).

Constraints (pymoo's G <= 0, feasibility first: pymoo compares infeasible individuals by the sum
of their violations), one column per stage of the published staged fitness J, in its order,
each in (0, 1] where it fails and 0 where it passes, and 1 for every stage after the first one
that fails, so that a trajectory failing an earlier stage always violates more than one failing
a later one (:data:`CONSTRAINTS`):

- ``valid``: the solver finished, no sun dive, the SOM-candidate filter of model/fitness.py;
- ``thermal``: under a hard array limit, the closest approach outside r(T_max) (/ 0.1 AU);
- ``perihelion_band``: r_min inside the stage-1 window (r_min_lo_AU / hi; distance / 0.1 AU);
- ``reach_5p2AU``: the largest radius after the perihelion reaches r_jupiter_AU (1 - r / r_J);
  sky=real JGA: Jupiter's SOI entered (1 - r_SOI / closest approach);
- ``hyperbolic``: escapes the Sun after the thrust phase and flyby (1 - v^2 / v_esc^2, stage 3);
- ``exit_cone``: sky=real, mission.exit_longitude_deg set: the exit inside the cone (excess / pi);
- ``t_range``: t_200AU inside ``t_range`` = (lo, hi) yr (distance outside / hi);
- ``payload``: payload >= 0 (shortfall / 1 t).

The published J needs a t_target: evaluate with ModelParams.t_target_yr at the range's upper
end, so that its time stage never binds inside the range; the constraints above are read from
the Metrics, not from J (J >= 4 is the published test, which also asks payload >= 1000 (1 - j1)
kg, a corner of small payloads off r_SOM that this front keeps).
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import moocore
import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.moo.nsga3 import NSGA3
from pymoo.algorithms.moo.sms import SMSEMOA
from pymoo.core.mutation import Mutation
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair
from pymoo.core.termination import NoTermination
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.selection.tournament import TournamentSelection
from pymoo.util.ref_dirs import get_reference_directions

from ..model.constants import AU, GM_SUN
from ..model.fitness import REL_TOL_5P2, som_candidate
from ..model.metrics import Metrics
from ..model.params import ModelParams
from ..model.sky import angular_distance
from .ga import IC_RELEASE_HI, IC_RELEASE_LO, GenomeSpec, constrain, mutate, random_genomes


@dataclass(frozen=True)
class Objective:
    """One objective: the Metrics field, its direction and the scale of pymoo's F."""

    field: str
    maximise: bool
    scale: float  # F = (-1 if maximise else 1) * value / scale
    unit: str  # of F (and of the hypervolume's axes)


OBJECTIVES = {
    "payload_kg": Objective("payload_kg", True, 1000.0, "t"),
    "t_200AU_yr": Objective("t_200AU_yr", False, 1.0, "yr"),
    "T_array_max_C": Objective("T_array_max_C", False, 100.0, "100 degC"),
    "r_min_AU": Objective("r_min_AU", True, 1.0, "AU"),
}
ALGORITHMS = ("nsga2", "smsemoa", "nsga3")
MUTATIONS = ("ga", "pm")  # GeneMutation | pymoo's polynomial mutation
# algorithms that scale to three or more objectives (NSGA-II's crowding distance does not)
MANY_OBJECTIVE = ("smsemoa", "nsga3")
CONSTRAINTS = (
    "valid", "thermal", "perihelion_band", "reach_5p2AU", "hyperbolic", "exit_cone", "t_range",
    "payload",
)  # fmt: skip
# what the archive keeps of every front point besides its genome and F (Metrics fields)
VALUE_FIELDS = (
    "payload_kg", "t_200AU_yr", "T_array_max_C", "r_min_AU", "c3_km2_s2", "launch_angle_rad",
    "mu_pp", "fitness",
)  # fmt: skip
R_SCALE_AU = 0.1  # AU: a perihelion 0.1 AU outside its bound violates by 1
PAYLOAD_SCALE_KG = 1000.0
G_MIN = 1e-9  # the smallest violation of a failed stage (G > 0 strictly)
F_FILL = 1e6  # F of an objective that does not exist (an infeasible individual only)
# pymoo asks for batches of many sizes (its duplicate elimination tops a batch up): decode pads
# them to a power of two rows, so that the jitted repair compiles for a few shapes only
DECODE_MIN_ROWS = 16
SEED_BOUND_MARGIN = 1.25  # a seed outside |x| <= bound widens that gene's bound to 1.25 |x|


@dataclass(frozen=True)
class Frame:
    """Normalised coordinates of a chromosome: gene = centre + scale * x, |x_i| <= half_width_i."""

    spec: GenomeSpec
    centre: tuple[float, ...]
    scale: tuple[float, ...]
    half_width: tuple[float, ...]

    @classmethod
    def of(cls, spec: GenomeSpec, bound: float = 8.0, seeds: np.ndarray | None = None) -> Frame:
        """The frame of ``spec`` (search/cmaes.py's centre and scale), pymoo's bounds |x| <=
        ``bound``, widened per gene to 1.25 |x| of any of ``seeds`` (K, L) beyond it."""
        lo, hi = (np.asarray(b, dtype=np.float64) for b in spec.init_bounds)
        centre, scale = (lo + hi) / 2.0, (hi - lo) / 2.0
        for i, fixed in enumerate(spec.fixed):
            if fixed:
                centre[i] = spec.fixed_value[i]
                scale[i] = (IC_RELEASE_HI[i] - IC_RELEASE_LO[i]) / 2.0 or 1.0
        scale = np.where(scale > 0.0, scale, 1.0)
        hw = np.full(spec.length, float(bound))
        if seeds is not None and len(seeds):
            x = np.abs((np.asarray(seeds, dtype=np.float64) - centre) / scale).max(axis=0)
            hw = np.maximum(hw, SEED_BOUND_MARGIN * x)
        return cls(spec, tuple(centre.tolist()), tuple(scale.tolist()), tuple(hw.tolist()))

    @property
    def xl(self) -> np.ndarray:
        return -np.asarray(self.half_width)

    @property
    def xu(self) -> np.ndarray:
        return np.asarray(self.half_width)

    def decode(self, x: np.ndarray) -> np.ndarray:
        """Genomes (M, L) of normalised points x (M, L), repaired (ga.constrain): what is
        evaluated."""
        x = np.asarray(x, dtype=np.float64)
        rows = max(DECODE_MIN_ROWS, 1 << max(len(x) - 1, 0).bit_length())
        padded = np.zeros((rows, self.spec.length))  # few shapes: one compile each
        padded[: len(x)] = x
        return np.asarray(_decode(self.spec, self.centre, self.scale, jnp.asarray(padded)))[
            : len(x)
        ]

    def encode(self, genomes: np.ndarray) -> np.ndarray:
        """Normalised coordinates of genomes (M, L) (no clipping)."""
        return (np.asarray(genomes, dtype=np.float64) - np.asarray(self.centre)) / np.asarray(
            self.scale
        )

    def repair(self, x: np.ndarray) -> np.ndarray:
        """x mapped to the coordinates of its repaired genome, inside pymoo's bounds."""
        return np.clip(self.encode(self.decode(x)), self.xl, self.xu)


@partial(jax.jit, static_argnums=(0, 1, 2))
def _decode(spec: GenomeSpec, centre: tuple, scale: tuple, x):
    return constrain(spec, jnp.asarray(centre) + jnp.asarray(scale) * x)


class GenomeProblem(Problem):
    """The chromosome as a vectorised pymoo problem (elementwise=False). Its ``_evaluate`` is
    never called: the caller evaluates each asked population in one batch and tells pymoo."""

    def __init__(self, frame: Frame, n_obj: int):
        super().__init__(
            n_var=frame.spec.length,
            n_obj=n_obj,
            n_ieq_constr=len(CONSTRAINTS),
            xl=frame.xl,
            xu=frame.xu,
            elementwise=False,
        )

    def _evaluate(self, x, out, *args, **kwargs):
        raise NotImplementedError("the caller evaluates each population (ask / tell)")


class ConstrainRepair(Repair):
    """pymoo repair: every new x becomes the coordinates of its constrained genome."""

    def __init__(self, frame: Frame):
        super().__init__()
        self.frame = frame

    def _do(self, problem, X, **kwargs):
        return self.frame.repair(np.asarray(X, dtype=np.float64))


class GeneMutation(Mutation):
    """The GA's mutation (search/ga.py mutate: each gene with probability p_m, g *= 1 + N(0,
    sigma), the launch genes at sigma / 10, additive below their floor) in genome space, as a
    pymoo operator; its JAX key is drawn from pymoo's random state (seeded, checkpointed).

    sigma goes geometrically from sigma_m at the start of the run to sigma_final at its end
    (:meth:`set_progress`, called by the driver before each ask with the budget's spent share;
    sigma_final None: sigma_m throughout)."""

    def __init__(self, frame: Frame, p_m: float, sigma_m: float, sigma_final: float | None = None):
        super().__init__()
        self.frame, self.p_m, self.sigma_m = frame, float(p_m), float(sigma_m)
        self.sigma_final = None if sigma_final is None else float(sigma_final)
        self.sigma = self.sigma_m

    def set_progress(self, frac: float) -> None:
        """sigma for a run that has spent the share ``frac`` (clipped to [0, 1]) of its budget."""
        if self.sigma_final is not None and self.sigma_m > 0.0:
            f = min(max(float(frac), 0.0), 1.0)
            self.sigma = self.sigma_m * (self.sigma_final / self.sigma_m) ** f

    def _do(self, problem, X, *args, random_state=None, **kwargs):
        key = jax.random.PRNGKey(int(random_state.integers(2**31 - 1)))
        g = mutate(key, self.frame.spec, jnp.asarray(self.frame.decode(X)), self.p_m, self.sigma)
        return np.clip(self.frame.encode(np.asarray(g)), self.frame.xl, self.frame.xu)


def set_progress(algorithm, frac: float) -> None:
    """Tell the algorithm's mutation how much of the budget is spent (GeneMutation anneals its
    sigma; pymoo's polynomial mutation has no schedule)."""
    mutation = algorithm.mating.mutation
    if isinstance(mutation, GeneMutation):
        mutation.set_progress(frac)


@dataclass(frozen=True)
class _ByName:
    """A function called by its module and name: pymoo's default tournaments of SMS-EMOA and
    NSGA-III are decorated closures that do not pickle (a checkpoint pickles the algorithm)."""

    module: str
    name: str

    def __call__(self, *args, **kwargs):
        return getattr(importlib.import_module(self.module), self.name)(*args, **kwargs)


_SMS_TOURNAMENT = _ByName("pymoo.algorithms.moo.sms", "cv_and_dom_tournament")
_NSGA3_TOURNAMENT = _ByName("pymoo.algorithms.moo.nsga3", "comp_by_cv_then_random")


def reference_directions(n_obj: int, pop_size: int) -> np.ndarray:
    """NSGA-III's Das-Dennis directions: the most partitions whose count fits pop_size."""
    p = 1
    while math.comb(p + 1 + n_obj - 1, n_obj - 1) <= pop_size:
        p += 1
    return get_reference_directions("das-dennis", n_obj, n_partitions=p)


def make_algorithm(
    name: str,
    frame: Frame,
    n_obj: int,
    x0: np.ndarray,
    *,
    seed: int,
    crossover_eta: float = 15.0,
    mutation: str = "ga",
    p_m: float = 0.1,
    sigma_m: float = 0.2,
    mutation_eta: float = 20.0,
    sigma_m_final: float | None = None,
):
    """A pymoo algorithm set up for ask / tell: population len(x0) (the first ask returns x0,
    repaired), SBX crossover (distribution index crossover_eta), the GA's mutation
    (:class:`GeneMutation`, ``mutation="ga"``, its sigma annealed from sigma_m to sigma_m_final
    over the run) or pymoo's polynomial mutation (``"pm"``, index mutation_eta), the constraint
    repair, no termination (the caller stops), its random state seeded by ``seed``."""
    common = dict(
        pop_size=len(x0),
        sampling=np.asarray(x0, dtype=np.float64),
        crossover=SBX(eta=crossover_eta, prob=0.9),
        mutation=(
            GeneMutation(frame, p_m, sigma_m, sigma_m_final)
            if mutation == "ga"
            else PM(eta=mutation_eta)
        ),
        repair=ConstrainRepair(frame),
        eliminate_duplicates=True,
    )
    if name == "nsga2":
        algorithm = NSGA2(**common)
    elif name == "smsemoa":
        algorithm = SMSEMOA(**common, selection=TournamentSelection(func_comp=_SMS_TOURNAMENT))
    elif name == "nsga3":
        ref_dirs = reference_directions(n_obj, len(x0))
        selection = TournamentSelection(func_comp=_NSGA3_TOURNAMENT)
        algorithm = NSGA3(ref_dirs=ref_dirs, selection=selection, **common)
    else:
        raise ValueError(f"unknown algorithm {name!r}: one of {ALGORITHMS}")
    algorithm.setup(
        GenomeProblem(frame, n_obj), termination=NoTermination(), seed=int(seed), verbose=False
    )
    return algorithm


def initial_population(
    key: jax.Array,
    frame: Frame,
    n: int,
    seeds: np.ndarray | None = None,
    seed_fraction: float = 0.25,
    jitter_sigma: float = 0.05,
) -> np.ndarray:
    """Normalised x (n, L) of the first population: random genomes of the GA's initialisation
    (search/ga.py random_genomes) and, for each of ``seeds`` (K, L), one exact copy and jittered
    copies (every gene mutated with sigma = jitter_sigma, ga.mutate), seed_fraction * n copies
    in all, shared out in turn."""
    spec = frame.spec
    k_rand, k_jit = jax.random.split(key)
    genomes = np.array(random_genomes(k_rand, spec, n))
    if seeds is not None and len(seeds):
        seeds = np.asarray(constrain(spec, jnp.asarray(seeds, dtype=jnp.float64)))
        n_copy = min(n, max(len(seeds), round(seed_fraction * n)))
        which = np.arange(n_copy) % len(seeds)
        copies = seeds[which]
        jittered = np.asarray(mutate(k_jit, spec, jnp.asarray(copies), 1.0, jitter_sigma))
        first = np.arange(n_copy) < len(seeds)  # one exact copy of each seed
        genomes[:n_copy] = np.where(first[:, None], copies, jittered)
    return np.clip(frame.encode(genomes), frame.xl, frame.xu)


# --- objectives and constraints -------------------------------------------------------------


def objective_values(m: Metrics, names: tuple[str, ...]) -> np.ndarray:
    """(M, k) the objectives' values in their own units (kg, yr, degC, AU)."""
    return np.stack(
        [np.asarray(getattr(m, OBJECTIVES[n].field), dtype=np.float64) for n in names], 1
    )


def to_F(values: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """pymoo's minimised F of objective values (M, k) (non-finite -> F_FILL)."""
    sign = np.array([-1.0 if OBJECTIVES[n].maximise else 1.0 for n in names])
    scale = np.array([OBJECTIVES[n].scale for n in names])
    F = sign * np.asarray(values, dtype=np.float64) / scale
    return np.where(np.isfinite(F), F, F_FILL)


def from_F(F: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Objective values (kg, yr, degC, AU) of F."""
    sign = np.array([-1.0 if OBJECTIVES[n].maximise else 1.0 for n in names])
    scale = np.array([OBJECTIVES[n].scale for n in names])
    return sign * np.asarray(F, dtype=np.float64) * scale


def _fail(bad: np.ndarray, measure: np.ndarray) -> np.ndarray:
    """A stage's violation: measure clipped to [G_MIN, 1] where it fails (NaN -> 1), else 0."""
    v = np.where(np.isfinite(measure), np.clip(measure, G_MIN, 1.0), 1.0)
    return np.where(bad, v, 0.0)


def constraint_values(m: Metrics, params: ModelParams, t_range: tuple[float, float]) -> np.ndarray:
    """(M, len(CONSTRAINTS)) violations (pymoo's G: <= 0 passes) of a batch's Metrics (see the
    module docstring); ``params``: the evaluation's (its stage-1 window, r_jupiter_AU, sky)."""
    a = {k: np.asarray(v) for k, v in m._asdict().items()}
    f64 = lambda k: a[k].astype(np.float64)  # noqa: E731
    P0 = type("Craft", (), {"P0": a["P0_kW"]})  # model/fitness.py's filter reads craft.P0 only
    filt = np.asarray(som_candidate(m, params, P0))
    valid = a["solver_ok"].astype(bool) & ~a["sun_dive"].astype(bool) & filt
    g_valid = np.where(valid, 0.0, 1.0)
    g_thermal = _fail(
        a["below_thermal_limit"].astype(bool),
        (f64("r_T_max_AU") - f64("r_closest_AU")) / R_SCALE_AU,
    )
    r = f64("r_min_AU")
    lo, hi = float(params.r_min_lo_AU), float(params.r_min_hi_AU)
    out_of_band = np.maximum(np.maximum(lo - r, r - hi), 0.0)
    g_band = _fail(~(r > lo) | ~(r < hi), out_of_band / R_SCALE_AU)
    r_jup = float(params.r_jupiter_AU)
    r_max = f64("r_max_after_rmin_AU")
    g_reach = _fail(~(r_max >= r_jup * (1.0 - REL_TOL_5P2)), 1.0 - r_max / r_jup)
    flyby = float(params.flyby) > 0.5
    speed = f64("speed_after_flyby_ms") if flyby else f64("speed_end_thrust_ms")
    v_esc = f64("v_esc_final_ms")
    g_exit = np.zeros_like(g_valid)
    if params.sky is not None:
        sky = params.sky
        if flyby:  # stage 2 is "enter Jupiter's SOI"; stage 3 compares at the flyby
            closest = f64("closest_approach_jupiter_AU")
            g_reach = _fail(
                ~a["jupiter_encounter"].astype(bool), 1.0 - float(sky.r_soi_AU) / closest
            )
            v_esc = np.sqrt(2.0 * GM_SUN / (f64("r_flyby_AU") * AU))
        lon = float(sky.exit_lon_rad)
        if math.isfinite(lon):
            excess = np.asarray(angular_distance(np.radians(f64("exit_longitude_deg")), lon))
            excess = excess - float(sky.exit_cone_rad)
            outside = a["hyperbolic"].astype(bool) & ~a["in_exit_cone"].astype(bool)
            g_exit = _fail(outside, excess / math.pi)
    g_hyper = _fail(~a["hyperbolic"].astype(bool), 1.0 - speed**2 / v_esc**2)
    t = f64("t_200AU_yr")
    t_lo, t_hi = (float(x) for x in t_range)
    g_time = _fail(~((t >= t_lo) & (t <= t_hi)), np.maximum(t_lo - t, t - t_hi) / t_hi)
    pay = f64("payload_kg")
    g_pay = _fail(~(pay >= 0.0), -pay / PAYLOAD_SCALE_KG)
    G = np.stack([g_valid, g_thermal, g_band, g_reach, g_hyper, g_exit, g_time, g_pay], axis=1)
    # the ladder: every stage after the first one that fails counts as failed entirely
    failed_before = np.cumsum(G > 0.0, axis=1) - (G > 0.0) > 0
    return np.where(failed_before, 1.0, G)


def objectives_and_constraints(
    m: Metrics, params: ModelParams, names: tuple[str, ...], t_range: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F (M, k), G (M, len(CONSTRAINTS)), values (M, len(VALUE_FIELDS))) of a batch's Metrics;
    a row whose objectives are not all finite is infeasible (its t_range column)."""
    G = constraint_values(m, params, t_range)
    raw = objective_values(m, names)
    G[:, CONSTRAINTS.index("t_range")] = np.where(
        np.all(np.isfinite(raw), axis=1), G[:, CONSTRAINTS.index("t_range")], 1.0
    )
    values = np.stack([np.asarray(getattr(m, f), dtype=np.float64) for f in VALUE_FIELDS], 1)
    return to_F(raw, names), G, values


def feasible(G: np.ndarray) -> np.ndarray:
    """(M,) every constraint passes."""
    return np.all(np.asarray(G) <= 0.0, axis=1)


# --- the archive and its hypervolume ----------------------------------------------------------


class Archive(NamedTuple):
    """Every feasible evaluation that no other feasible evaluation dominates (weakly: of equal F
    the earliest is kept), in the order they were found."""

    genomes: np.ndarray  # (K, L) as evaluated
    F: np.ndarray  # (K, k) pymoo's minimised objectives
    values: np.ndarray  # (K, len(VALUE_FIELDS))
    found_at: np.ndarray  # (K,) int64: evaluations before the one that found it

    @classmethod
    def empty(cls, n_genes: int, n_obj: int) -> Archive:
        return cls(
            np.zeros((0, n_genes)),
            np.zeros((0, n_obj)),
            np.zeros((0, len(VALUE_FIELDS))),
            np.zeros(0, dtype=np.int64),
        )


def update_archive(
    archive: Archive,
    genomes: np.ndarray,
    F: np.ndarray,
    values: np.ndarray,
    ok: np.ndarray,
    evaluations: int,
) -> Archive:
    """``archive`` with a batch merged in: its feasible rows (``ok``) join, and only the
    non-dominated of the union stay (moocore.is_nondominated; duplicates of F: the first)."""
    ok = np.asarray(ok, dtype=bool)
    if not ok.any():
        return archive
    found = evaluations + np.flatnonzero(ok).astype(np.int64)
    merged = Archive(
        np.concatenate([archive.genomes, np.asarray(genomes, dtype=np.float64)[ok]]),
        np.concatenate([archive.F, np.asarray(F, dtype=np.float64)[ok]]),
        np.concatenate([archive.values, np.asarray(values, dtype=np.float64)[ok]]),
        np.concatenate([archive.found_at, found]),
    )
    keep = np.asarray(moocore.is_nondominated(merged.F, keep_weakly=False))
    return Archive(*(a[keep] for a in merged))


def hypervolume(F: np.ndarray, ref: np.ndarray) -> float:
    """Hypervolume (in the product of F's units) that the points F (K, k) dominate up to the
    reference point ``ref`` (k,) (points not strictly better than ref in every F contribute
    nothing); 0 for none."""
    F = np.asarray(F, dtype=np.float64).reshape(-1, len(ref))
    F = F[np.all(np.asarray(ref) > F, axis=1)]
    if not len(F):
        return 0.0
    return float(moocore.hypervolume(F, ref=np.asarray(ref, dtype=np.float64)))


def front_order(F: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
    """Row order of a front: by t_200AU where it is an objective (ties: the others in order),
    else by the objectives in order."""
    F = np.asarray(F).reshape(-1, len(names))
    keys = [F[:, i] for i in range(len(names))]
    if "t_200AU_yr" in names:
        keys.insert(0, keys.pop(names.index("t_200AU_yr")))
    return np.lexsort(keys[::-1])


def compare(t200: np.ndarray, payload: np.ndarray, table) -> list[dict]:
    """The front's payload at each flight time of ``table`` ((t yr, payload kg), ...: its best
    point with t_200AU <= t) against the table's payload."""
    out = []
    for t, ref in table:
        p = attainment(t200, payload, t)
        rel = p / ref - 1.0 if math.isfinite(p) else None
        out.append(dict(t_yr=t, front_kg=p, sweep_kg=ref, rel=rel))
    return out


def attainment(front_t: np.ndarray, front_pay: np.ndarray, t_yr: float) -> float:
    """The largest payload (kg) among front points with t_200AU <= t_yr (NaN: none)."""
    sel = np.asarray(front_t) <= t_yr
    return float(np.max(np.asarray(front_pay)[sel])) if sel.any() else math.nan
