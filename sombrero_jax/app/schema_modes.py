"""The structured configs of the sections that only some modes read: the optimiser's
``evolution.*`` and ``init.*`` (mode=optimize, mode=window), ``refine.*`` (mode=refine, and
mode=optimize's refinement stage and memetic polish), ``sensitivity.*``, ``sweep.*`` (the warm
start of mode=optimize) and ``window.*``.

app/schema.py composes them into its Config and checks each only under the modes that read it
(schema.USED_BY); the declarations use app/_checks.py, as the sections of schema.py do.
"""

# hydra's structured configs: OmegaConf reads Optional[...] annotations

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Optional

from ..model.reference import PUBLISHED_DESIGN
from ..search.ranking import RANKINGS
from ..search.refine import OBJECTIVES as REFINE_OBJECTIVES
from ..search.refine import OPTIMIZERS as REFINE_OPTIMIZERS
from ..search.strategy import CMA_INIT_MEANS, RESTARTS, STRATEGIES
from ._checks import Derived, bounded, choice, integer, rule
from ._checks import fail as _fail
from .adapters import window_dates_of  # the dates as the map makes them

inf = math.inf


@dataclass
class IslandsConfig:
    """evolution.strategy=islands: the published GA on n_islands populations of
    population_size / n_islands each, ring migration (search/islands.py)."""

    n_islands: int = integer(4, 2)
    migrate_every: int = integer(50, 0, note="(generations; 0 = never)")
    migrants: int = integer(1, 1)


@dataclass
class CMAESConfig:
    """evolution.strategy=cmaes: evosax CMA-ES with restarts in normalised coordinates
    (search/cmaes.py)."""

    popsize: int = integer(128, 4)  # initial lambda
    sigma0: float = bounded(0.5, 0.0, 10.0)  # initial step, in units of the init box half-width
    restarts: str = choice("ipop", RESTARTS)
    separable: bool = False  # Sep-CMA-ES: a diagonal covariance
    max_popsize: int = integer(4096, 4)  # restarts stop growing lambda here
    stall_generations: int = integer(300, 1)  # restart when the best J of a restart ...
    stall_tol: float = bounded(1e-4, 0.0, 1.0, lo_incl=True)  # ... gained less than this
    penalty_weight: float = bounded(1e-2, 0.0, inf, lo_incl=True)  # J per squared repair distance
    min_generations: int = integer(50, 0)  # evosax restart criteria wait this long
    # the mean of the start and of every restart: the middle of the init box, or a point drawn
    # uniformly in it (a new one for every restart)
    init_mean: str = choice("centre", CMA_INIT_MEANS)


@dataclass
class PortfolioConfig:
    """evolution.strategy=portfolio: ``instances`` CMA-ES runs of evolution.cmaes.popsize each
    (its sigma0, separable and penalty_weight; no restarts), from random means, evaluated in one
    batch; at each share of the budget in ``halve_at`` the worse half is dropped
    (search/portfolio.py). The defaults are conf/evolution/strategy/portfolio.yaml's, the
    direct case's."""

    instances: int = integer(16, 2, max=64)
    # shares of the budget, increasing; each halves the surviving runs
    halve_at: list[float] = bounded([0.2, 0.4, 0.6, 0.8], 0.0, 1.0, each=True)
    # grow the survivors' lambda at each halving so that a generation keeps its size (the same
    # evaluations in fewer, equally wide batches: faster on the wall clock; false = lambda stays)
    regrow: bool = True
    # renew each run's covariance decomposition only every few generations, by purecma's lazy
    # gap (search/portfolio.py), instead of in every ask; false = every ask (evosax's CMA-ES)
    lazy_decomposition: bool = True


@rule(PortfolioConfig)
def _halvings_increase(po, prefix: str) -> None:
    h = [float(x) for x in po.halve_at]
    if any(b <= a for a, b in itertools.pairwise(h)):
        _fail(f"{prefix}halve_at", list(po.halve_at), "strictly increasing shares in (0, 1)")


@dataclass
class MemeticConfig:
    """A gradient polish of the elite inside the loop (any strategy): every ``every_evals``
    evaluations the best ``top_k`` distinct feasible genomes get ``steps`` L-BFGS steps of the
    refinement objective (``refine.*``); the best result replaces the population's worst (ga,
    islands) or the best so far (cmaes). Its cost enters the budget: ``step_cost_evals``
    evaluations per genome and step (a value-and-gradient step through diffeqsolve measured
    against one lane-pool evaluation), plus its exact re-evaluations."""

    every_evals: int = integer(0, 0, note="(0 = off)")
    top_k: int = integer(1, 1)
    steps: int = integer(10, 1)
    # one L-BFGS step of one genome (value and gradient through diffeqsolve, plus its exact
    # check) costs ~0.1 s on 2 cores (docs/results.md section 6: 150 steps x 4 starts in ~1 min)
    # against ~6,600 evaluations/s: ~660 evaluations at rtol 1e-9; the polish runs at the
    # screening tolerance, so less (an estimate, not a measurement)
    step_cost_evals: int = integer(500, 1)


@dataclass
class EvolutionConfig:
    """The GA of MODEL.md section 7 (a vectorised population)."""

    # default budget: `python -m sombrero_jax.run +case=direct` reaches J >= 4 (feasible) well
    # inside 15 minutes on 2 CPU cores (N/2 new genomes per generation)
    # ga | islands | cmaes | portfolio (search/strategy.py); the groups
    # conf/evolution/strategy/*.yaml set a strategy together with its measured budget
    # (`evolution/strategy=cmaes`)
    strategy: str = choice("ga", STRATEGIES)
    population_size: int = integer(
        512, 4, even=True, note="(binary tournaments pair the population)"
    )
    generations: int = integer(5000, 0)
    # evaluations the run may spend (every strategy stops there; ga / islands also after
    # `generations`); 0 = population_size + generations * population_size / 2, the GA's
    budget_evals: int = integer(0, 0, note="(0 = population_size * (1 + generations / 2))")
    # free C3 and launch angle are held at 0 (the published launch) for this share of the
    # budget, then evolved: the constrained problem's basin first (0 = off)
    launch_hold_fraction: float = bounded(0.0, 0.0, 1.0, lo_incl=True)
    islands: IslandsConfig = field(default_factory=IslandsConfig)
    cmaes: CMAESConfig = field(default_factory=CMAESConfig)
    portfolio: PortfolioConfig = field(default_factory=PortfolioConfig)
    memetic: MemeticConfig = field(default_factory=MemeticConfig)
    p_m: float = bounded(
        0.1, 0.0, 1.0, lo_incl=True, hi_incl=True
    )  # exploration: per-gene mutation probability
    sigma_m: float = bounded(
        0.1, 0.0, 10.0, lo_incl=True, hi_incl=True
    )  # exploration: relative mutation size
    exploit_p_m: float = bounded(0.05, 0.0, 1.0, lo_incl=True, hi_incl=True)
    exploit_sigma_m: float = bounded(0.05, 0.0, 10.0, lo_incl=True, hi_incl=True)
    # share of generations spent exploring
    explore_fraction: float = bounded(0.5, 0.0, 1.0, lo_incl=True, hi_incl=True)
    reinit_failed: bool = True  # replace fitness-0 individuals with fresh random ones
    # what tournaments compare: published (J) | shaped (search/ranking.py ranking_fitness)
    ranking: str = choice("shaped", RANKINGS, joined=True)
    # shaped ranking: payload-equivalent bonus per year of t_200AU margin
    time_bonus_kg_per_yr: float = bounded(2.0, 0.0, 100.0, lo_incl=True, hi_incl=True)
    # continuation for fixed launch genes (initial.c3 / launch_angle / mu_pp set), cold starts only:
    # released for the first continuation_fraction of the generations, narrowed back in
    # continuation_steps steps (0 = off, as published)
    continuation_fraction: float = bounded(0.5, 0.0, 1.0, lo_incl=True)
    continuation_steps: int = integer(20, 1)
    screen_rtol: float = bounded(1e-7, 0.0, 1e-2)  # solver tolerance while ranking
    screen_atol: float = bounded(1e-7, 0.0, 1e-2)
    # rank against t_target_yr - this margin, so that the best genome stays on time when
    # re-simulated at solver.rtol (the GA otherwise pushes t_200AU onto the boundary at the
    # screening tolerance)
    screen_t_margin_yr: float = bounded(0.01, 0.0, 1.0, lo_incl=True, hi_incl=True)
    # AU, under spacecraft.array.limit=hard: rank against a perihelion floor of r(T_max) + this
    # margin, so that the best genome stays outside its limit when re-simulated at solver.rtol
    # (r_closest at screen_rtol 1e-7 vs 1e-9, measured 2026-12-18: up to 1.2e-4 AU over the 4,096
    # best-ranked genomes of a hard-limit job, 3.5e-4 AU over jittered copies of 26 optima; 1e-3 AU
    # costs ~3 kg)
    screen_r_margin_AU: float = bounded(1e-3, 0.0, 0.05, lo_incl=True, hi_incl=True)
    progress: bool = True  # one line per generation on stdout
    report: bool = (
        True  # at the end: re-simulate the best genome at solver.rtol and write the report files
    )


@rule(EvolutionConfig)
def _strategy_is_runnable(evo, prefix: str) -> None:
    if evo.strategy == "islands":
        k = int(evo.islands.n_islands)
        if int(evo.population_size) % (2 * k):
            _fail(
                f"{prefix}population_size",
                evo.population_size,
                f"a multiple of 2 * {prefix}islands.n_islands = {2 * k} (even islands)",
            )


@dataclass
class InitConfig:
    """Where the first population comes from: cold start (genome=null) or a warm start."""

    genome: Optional[str] = None
    # share of the population that are jittered copies
    copy_fraction: float = bounded(0.5, 0.0, 1.0, lo_incl=True, hi_incl=True)
    jitter_sigma: float = bounded(0.05, 0.0, 10.0, lo_incl=True, hi_incl=True)


@rule(InitConfig)
def _init_genome_is_a_path(ini, prefix: str) -> None:
    if ini.genome is not None and not str(ini.genome).strip():
        _fail(f"{prefix}genome", ini.genome, "null (cold start) or the path of a genome file")


@dataclass
class RefineConfig:
    """Gradient refinement of genomes (sombrero_jax/search/refine.py): optax on a smoothed,
    penalised payload."""

    steps: int = integer(100, 1)  # optimiser iterations
    # Adam: peak step per gene (cosine-decayed); L-BFGS: ignored (line search)
    learning_rate: float = bounded(1e-4, 0.0, 1.0)
    n_starts: int = integer(
        4, 1
    )  # starts per genome: the genome itself plus perturbed copies (vmapped)
    top_k: int = integer(0, 0)  # optimize mode: refine the top-k genomes at the end (0 = off)
    optimizer: str = choice("lbfgs", REFINE_OPTIMIZERS)  # lbfgs | adam
    objective: str = choice(
        "payload", REFINE_OBJECTIVES
    )  # payload (kg) | fitness (payload + j1 of the r_min stage)
    # relative size of the perturbations of the extra starts
    perturb_sigma: float = bounded(1e-3, 0.0, 1.0, lo_incl=True)
    penalty_weight: float = bounded(
        100.0, 0.0, inf
    )  # t per squared normalised constraint violation
    t_margin_yr: float = bounded(
        5e-3, 0.0, 1.0, lo_incl=True
    )  # aim at t_200AU <= t_target_yr - margin
    # aim at r_min inside the band shrunk by this margin
    r_min_margin_AU: float = bounded(1e-3, 0.0, 0.05, lo_incl=True)
    # band for r_min while refining; null = mission.r_min_lo_AU (and lo < hi where both are set)
    r_min_lo_AU: Optional[float] = bounded(None, 0.0, inf)
    r_min_hi_AU: Optional[float] = bounded(None, 0.0, inf)  # null = mission.r_min_hi_AU
    # width of the soft min(u_raw / 0.8, 1); 0 = exact kink
    throttle_width: float = bounded(1e-3, 0.0, 0.2, lo_incl=True)
    # relative width of the logistic thrust cut-offs; 0 = exact switches
    cutoff_width: float = bounded(1e-4, 0.0, 0.1, lo_incl=True)
    free_launch: bool = (
        False  # also move the C3 / launch-angle genes (where cfg.initial leaves them free)
    )
    free_mu_pp: bool = True  # move the mu_pp gene (where cfg.initial leaves it free)
    rtol: Optional[float] = bounded(
        None, 0.0, 1e-2
    )  # solver tolerance while refining; null = solver.rtol
    atol: Optional[float] = bounded(None, 0.0, 1e-2)
    # diffrax RecursiveCheckpointAdjoint checkpoints (>= steps of a solve: no recomputation)
    checkpoints: int = integer(1024, 1)
    progress_every: int = integer(
        10, 0
    )  # print a progress line every this many iterations (0 = quiet)


@rule(RefineConfig)
def _refine_band_is_ordered(rf, prefix: str) -> None:
    if (
        rf.r_min_lo_AU is not None
        and rf.r_min_hi_AU is not None
        and rf.r_min_lo_AU >= rf.r_min_hi_AU
    ):
        _fail(f"{prefix}r_min_lo_AU", rf.r_min_lo_AU, f"< {prefix}r_min_hi_AU={rf.r_min_hi_AU}")


SENSITIVITY_REFERENCES = ("trajectory", "paper")


@dataclass
class SensitivityConfig:
    """Closed-form payload map over alpha_EPS x mu_s of one reference trajectory
    (MODEL.md section 8)."""

    alpha_min: float = bounded(50.0, 0.0, inf)  # W/kg
    alpha_max: float = bounded(300.0, "sensitivity.alpha_min", inf)  # W/kg
    n_alpha: int = integer(101, 2, max=4001)
    mu_s_min: float = bounded(0.15, 0.0, 1.0, lo_incl=True)
    mu_s_max: float = bounded(0.45, "sensitivity.mu_s_min", 1.0)
    n_mu_s: int = integer(61, 2, max=4001)
    # "trajectory": evaluate the genome (cfg.solver tolerance); "paper": the published
    # table's masses of the case's published genome (coarse integration of the paper)
    reference: str = choice("trajectory", SENSITIVITY_REFERENCES)
    # mu_s at which the alpha_EPS thresholds are reported
    threshold_mu_s: float = bounded(PUBLISHED_DESIGN.mu_s, 0.0, 1.0, lo_incl=True)
    # payloads of the thresholds, kg (each checked; the list must not be empty)
    thresholds_kg: list[float] = bounded([100.0, 1000.0], 0.0, inf, lo_incl=True, each=True)
    isoline_step_kg: float = bounded(1000.0, 0.0, inf)  # labelled isolines every this many kg


@rule(SensitivityConfig)
def _thresholds_not_empty(se, prefix: str) -> None:
    if len(se.thresholds_kg) == 0:
        _fail(
            f"{prefix}thresholds_kg", list(se.thresholds_kg), "a non-empty list of payloads >= 0 kg"
        )


@dataclass
class SweepConfig:
    """Re-optimised sweeps (hydra multirun): where each job's first population comes from."""

    # null: off (init.genome / cold start as usual); "published": the case's published
    # genome; "sweep": the nearest finished job of this multirun (or the published genome);
    # a directory: the nearest best_genome.json under it (or the published genome); a file:
    # that genome
    warm_start: Optional[str] = None
    # the genome that counts as an optimum at the published design point and seeds the jobs with
    # no finished job nearer: "published" (the case's published genome), "best" (the project's
    # best-known genome of the case, BEST_GENOMES) or a genome file
    origin: str = "published"
    # distance between sweep points = sqrt(sum((difference / scale)^2))
    scale_alpha_EPS: float = bounded(50.0, 0.0, inf)  # W/kg
    scale_mu_s: float = bounded(0.05, 0.0, inf)
    # AU; also of how far r(T_max) lies outside r_SOM (app/sweep.py limit_excess_AU)
    scale_r_SOM: float = bounded(0.05, 0.0, inf)
    scale_t_target_yr: float = bounded(5.0, 0.0, inf)  # yr


@rule(SweepConfig)
def _warm_start_not_blank(sw, prefix: str) -> None:
    if sw.warm_start is not None and not str(sw.warm_start).strip():
        _fail(f"{prefix}warm_start", sw.warm_start, "null, 'published', 'sweep' or a path")
    if not str(sw.origin).strip():
        _fail(f"{prefix}origin", sw.origin, "'published', 'best' or a genome file")


# window.start_genome / window.ideal_genome: "cold" = conf/genomes/cold_<case>.json (the project's
# best cold-start sky=ideal optimum), "published" = conf/genomes/genome_<case>.json
WINDOW_GENOMES = ("cold", "published")


def _window_n_dates(cfg) -> int | None:
    """The number of launch dates of a mode=window config (window.chunks' upper bound); None
    where the window is not set or not valid (its own check reports it)."""
    if cfg.initial.launch_date is not None or cfg.mission.launch_window is None:
        return None
    try:
        n = len(window_dates_of(cfg).days)
    except (TypeError, ValueError):
        return None
    return n if n >= 1 else None  # an end before the start


WINDOW_N_DATES = Derived(_window_n_dates, ("window.step_days",))


@dataclass
class WindowConfig:
    """mode=window: payload vs launch date over mission.launch_window, every date re-optimised
    (app/modes/window.py). The dates are the islands of one island GA (search/window.py): each
    island's launch-day gene is pinned to its date, all dates are evaluated in one batched call
    per generation, and neighbouring dates exchange their best genomes (the warm start from the
    neighbours)."""

    step_days: float = bounded(10.0, 0.0, inf)  # days between launch dates (from the start)
    population: int = integer(32, 4, even=True, note="(genomes per date)")
    generations: int = integer(300, 0)  # per date (all dates advance together)
    # every migrate_every generations each date gets the best genome of each neighbour (re-pinned
    # to its own date and evaluated there); false = the dates are independent
    warm_from_neighbours: bool = True
    migrate_every: int = integer(10, 1, note="(generations)")
    # the first population of every date: "cold" | "published" | a genome file (a sky=ideal
    # genome gets its mission genes appended: r_p at its minimum, side +1); null = random networks;
    # init.genome, where set, is used instead (it is what the effective config of a run holds)
    start_genome: Optional[str] = "cold"
    # the sky=ideal payload the map is compared with (the dashed line): this number (kg), or null
    # = window.ideal_genome evaluated under sky=ideal with the same settings at solver.rtol
    ideal_payload_kg: Optional[float] = bounded(None, 0.0, inf, lo_incl=True)
    ideal_genome: str = "cold"  # "cold" | "published" | a sky=ideal genome file
    # a map split over processes (a hydra multirun, docs/cluster.md): chunk i of `chunks` maps
    # the i-th contiguous share of the dates (dates [i D / chunks, (i + 1) D / chunks) of D);
    # `python -m sombrero_jax.collect MULTIRUN_DIR` merges the chunks into one map. 1 = one
    # process maps every date
    chunks: int = bounded(
        1, 1, WINDOW_N_DATES, lo_incl=True, hi_incl=True, note="(at most one chunk per date)"
    )
    chunk: int = integer(0, 0, note="(< window.chunks)")
    # dates of the neighbouring chunks each chunk also maps (and does not write), so that its
    # own dates get the same migrants as in one process: with chunk_halo >= generations //
    # migrate_every a chunk's rows are bitwise those of the one-process map
    chunk_halo: int = integer(0, 0, note="(dates on each side)")


@rule(WindowConfig)
def _window_genomes_not_blank(wi, prefix: str) -> None:
    for name in ("start_genome", "ideal_genome"):
        v = getattr(wi, name)
        if v is not None and not str(v).strip():
            _fail(f"{prefix}{name}", v, f"one of {WINDOW_GENOMES} or the path of a genome file")


@rule(WindowConfig)
def _window_chunk_in_range(wi, prefix: str) -> None:
    chunks, chunk = int(wi.chunks), int(wi.chunk)
    if chunks < 1:  # also where the number of dates is not known (the window is checked later)
        _fail(f"{prefix}chunks", wi.chunks, "an integer >= 1")
    if not 0 <= chunk < chunks:
        _fail(
            f"{prefix}chunk", wi.chunk, f"an integer in [0, {chunks - 1}] ({prefix}chunks={chunks})"
        )


# mode=pareto (app/modes/pareto.py, search/pareto.py): the objectives it can trade (the keys of
# search/pareto.py OBJECTIVES, kept here so that loading a config does not import pymoo; a test
# checks that the two agree) and its algorithms
PARETO_OBJECTIVES = ("payload_kg", "t_200AU_yr", "T_array_max_C", "r_min_AU")
PARETO_ALGORITHMS = ("nsga2", "smsemoa", "nsga3")
PARETO_MANY_OBJECTIVE = ("smsemoa", "nsga3")  # for three or more objectives
PARETO_MUTATIONS = ("ga", "pm")  # the GA's mutation in genome space | pymoo's polynomial one
# the named seeds of pareto.seed_genomes (else a genome file): the case's best-known genome
# (schema.best_genome_path), its published one, its best cold-start one
PARETO_SEEDS = ("best", "published", "cold")


@dataclass
class ParetoConfig:
    """mode=pareto: Pareto fronts of payload vs flight time (and optionally the arrays' peak
    temperature or the perihelion) with pymoo, one batched evaluation per generation
    (app/modes/pareto.py). Screening tolerances: evolution.screen_rtol / screen_atol (and, under
    a hard array limit, evolution.screen_r_margin_AU); the front is re-evaluated at solver.rtol at
    the end."""

    # at least two of PARETO_OBJECTIVES: payload_kg (max), t_200AU_yr (min), T_array_max_C (min),
    # r_min_AU (max)
    objectives: list[str] = field(default_factory=lambda: ["payload_kg", "t_200AU_yr"])
    # nsga2 | smsemoa | nsga3 (three or more objectives: smsemoa or nsga3)
    algorithm: str = choice("nsga2", PARETO_ALGORITHMS)
    population_size: int = integer(256, 8, max=8192)
    # evaluations the run may spend (seed copies included); a run stops before the generation
    # that would exceed it. 1,280,000: 5,000 generations of 256, 4-6 min on 2 cores; the front
    # then lies within 2 % of the single-objective optima at 20-35 yr (docs/pareto.md)
    budget_evals: int = integer(1_280_000, 8, max=1_280_000)
    # yr: the flight times the front covers; a t_200AU outside is infeasible (a constraint)
    t_range_yr: list[float] = bounded([15.0, 40.0], 0.0, inf, each=True)
    # jittered copies of these genomes start the first population: "best" (the case's best-known
    # genome), "published", "cold", or genome files; [] = a cold start
    seed_genomes: list[str] = field(default_factory=lambda: ["best"])
    # share of the first population that are seed copies (one exact copy of each seed)
    seed_fraction: float = bounded(0.25, 0.0, 1.0, lo_incl=True, hi_incl=True)
    seed_jitter: float = bounded(0.05, 0.0, 10.0, lo_incl=True, hi_incl=True)  # GA mutation sigma
    # pymoo's box: |x| <= bound in normalised coordinates (x = 1: the edge of the GA's
    # initialisation box; widened per gene to 1.25 |x| of any seed beyond it)
    bound: float = bounded(8.0, 1.0, 1000.0, hi_incl=True)
    crossover_eta: float = bounded(15.0, 0.0, 1000.0, hi_incl=True)  # SBX distribution index
    # ga: search/ga.py's mutation (each gene with probability p_m, g *= 1 + N(0, sigma_m)) | pm:
    # pymoo's polynomial mutation (distribution index mutation_eta, one gene in n on average)
    mutation: str = choice("ga", PARETO_MUTATIONS)
    p_m: float = bounded(0.1, 0.0, 1.0, lo_incl=True, hi_incl=True)
    # 0.2: of p_m x sigma_m in {0.05, 0.1, 0.2, 0.3} x {0.1, 0.2, 0.3}, the highest hypervolume
    # after 51,200 evaluations (direct, docs/pareto.md)
    sigma_m: float = bounded(0.2, 0.0, 10.0, lo_incl=True, hi_incl=True)
    # mutation=ga: sigma falls geometrically from sigma_m to this over the budget (a late
    # exploitation phase; 0.05: the higher median hypervolume of 0.02 / 0.05 / none over seeds
    # 1-4, docs/pareto.md); null = sigma_m throughout
    sigma_m_final: Optional[float] = bounded(0.05, 0.0, 10.0, hi_incl=True)
    mutation_eta: float = bounded(20.0, 0.0, 1000.0, hi_incl=True)
    # the hypervolume's reference point, one value per objective in its own unit (kg, yr, degC,
    # AU); null = payload 0 kg, t_200AU the range's upper end, T_array_max 600 degC, r_min 0 AU
    reference_point: Optional[list[float]] = None
    progress: bool = True  # one line per generation on stdout
    # mode=simulate genome=RUN_DIR/pareto_genomes.npz: the front point to simulate (its row in
    # pareto.csv)
    index: Optional[int] = integer(None, 0)


@rule(ParetoConfig)
def _pareto_is_runnable(pa, prefix: str) -> None:
    names = list(pa.objectives)
    for i, name in enumerate(names):
        if name not in PARETO_OBJECTIVES:
            _fail(f"{prefix}objectives[{i}]", name, f"one of {', '.join(PARETO_OBJECTIVES)}")
    if len(names) < 2 or len(set(names)) != len(names):
        _fail(
            f"{prefix}objectives",
            names,
            f"at least two distinct objectives of {', '.join(PARETO_OBJECTIVES)}",
        )
    if len(names) >= 3 and pa.algorithm not in PARETO_MANY_OBJECTIVE:
        _fail(
            f"{prefix}algorithm",
            pa.algorithm,
            f"one of {', '.join(PARETO_MANY_OBJECTIVE)} with {len(names)} objectives (NSGA-II's "
            "crowding distance does not spread a front of three or more; nsga3 uses reference "
            "directions)",
        )
    t = [float(x) for x in pa.t_range_yr]
    if len(t) != 2 or not t[0] < t[1]:
        _fail(f"{prefix}t_range_yr", list(pa.t_range_yr), "[lo, hi] yr with 0 < lo < hi")
    if int(pa.budget_evals) < int(pa.population_size):
        _fail(
            f"{prefix}population_size",
            pa.population_size,
            f"<= {prefix}budget_evals = {pa.budget_evals} (the first population is evaluated)",
        )
    ref = pa.reference_point
    if ref is not None and (
        len(ref) != len(names) or not all(math.isfinite(float(v)) for v in ref)
    ):
        _fail(
            f"{prefix}reference_point",
            list(ref),
            f"null or {len(names)} finite numbers, one per objective ({', '.join(names)})",
        )
    for i, s in enumerate(pa.seed_genomes):
        if not str(s).strip():
            _fail(f"{prefix}seed_genomes[{i}]", s, f"one of {PARETO_SEEDS} or a genome file")
