"""Typed structured configs (registered with hydra's ConfigStore) and their validation.

Every field here can be overridden on the command line with the same dotted
path, e.g. ``spacecraft.alpha_EPS=150`` or ``mission.r_SOM=0.4``.
Validation runs on the composed config before anything is traced or compiled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

CASES = ("direct", "jga")
MODES = ("simulate", "optimize", "sensitivity", "refine")
CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


class ConfigError(ValueError):
    """An invalid configuration value: names the field, the value and the allowed range."""


@dataclass
class SpacecraftConfig:
    alpha_EPS: float = 200.0  # W/kg, specific power of arrays + PPU at 1 AU
    mu_s: float = 0.30  # structure mass fraction of m0
    kappa: float = 1.5  # effective exponent of P(r) = P0 (1 AU / r)^kappa
    isp: float = 6000.0  # s
    eta: float = 0.75  # thruster efficiency
    p_cap: Optional[float] = None  # W, cap on processed power; null = no cap


@dataclass
class LauncherConfig:
    m0_max: float = 15189.0  # kg, launch mass at C3 = 0
    gamma: float = 0.02165  # s^2/km^2, m0 = m0_max exp(-gamma C3)


@dataclass
class MissionConfig:
    r_SOM: float = 0.30  # AU, targeted perihelion of the solar Oberth manoeuvre
    t_thrust: float = 141_912_000.0  # s, length of the thrust phase (4.5 yr)
    t_target_yr: float = 25.0  # yr, time allowed to reach r_target_AU
    r_target_AU: float = 200.0  # AU
    flyby: bool = False  # model the Jupiter gravity assist at 5.2 AU
    r_jupiter_AU: float = 5.2  # AU, terminal event radius and flyby radius
    r_sundive_AU: float = 0.15  # AU, terminal event: failed (sun dive)
    flyby_rp_RJ: float = 1.34  # flyby periapsis in Jupiter radii
    # fitness stage 1 passes when r_min_lo < r_min < r_min_hi (AU); null = the published
    # 0.25 / 0.70, widened to r_SOM - 0.05 / r_SOM + 0.2 when r_SOM lies near or outside them
    r_min_lo_AU: Optional[float] = None
    r_min_hi_AU: Optional[float] = None
    # if set, the window is r_SOM -/+ r_min_tol_AU (holds the perihelion in r_SOM sweeps)
    r_min_tol_AU: Optional[float] = None


@dataclass
class CutoffConfig:
    """Thrust is off when any of these holds (MODEL.md section 2)."""

    r_max_AU: float = 5.2  # no thrust beyond this radius
    m_min_kg: float = 250.0  # remaining payload + propellant floor, kg
    m_min_frac: float = 0.1  # ... and floor as a fraction of m0
    p_min_frac: float = 0.01  # no thrust when P(r) < p_min_frac * P(r_SOM)


@dataclass
class InitialConfig:
    """Launch conditions; null = taken from the genome (and evolved by the optimiser)."""

    c3: Optional[float] = None  # km^2/s^2
    launch_angle: Optional[float] = None  # rad
    mu_pp: Optional[float] = None  # payload + propellant fraction of m0


@dataclass
class ControllerConfig:
    hidden_width: int = 20
    n_hidden_layers: int = 0


@dataclass
class SolverConfig:
    """Dopri5 + PID on the scaled state (AU, v_E, TU, m0)."""

    rtol: float = 1e-9
    atol: float = 1e-9
    max_steps: int = 20000
    n_save: int = 512  # save points of the thrust phase for the r(t) filter
    dense_points: int = 4000  # save points of the reported trajectory
    fast: bool = True  # lane-pool Dopri5 + vectorised RHS (same method); false = MODEL.md's vmap(diffeqsolve)
    lanes: int = 128  # fast path: most trajectories integrated at once per CPU device (64 for small shares)
    devices: int = 0  # fast path: CPU devices a population is split over (0 = all; see README Performance)


@dataclass
class EvolutionConfig:
    """The GA of MODEL.md section 7 (a vectorised population)."""

    # default budget: `python -m sombrero_jax.run +case=direct` reaches J >= 4 (feasible) well inside
    # 15 minutes on 2 CPU cores (N/2 new genomes per generation)
    population_size: int = 512
    generations: int = 5000
    p_m: float = 0.1  # exploration: per-gene mutation probability
    sigma_m: float = 0.1  # exploration: relative mutation size
    exploit_p_m: float = 0.05
    exploit_sigma_m: float = 0.05
    explore_fraction: float = 0.5  # share of generations spent exploring
    reinit_failed: bool = True  # replace fitness-0 individuals with fresh random ones
    ranking: str = "shaped"  # what tournaments compare: published (J) | shaped (fitness.ranking_fitness)
    time_bonus_kg_per_yr: float = 2.0  # shaped ranking: payload-equivalent bonus per year of t_200AU margin
    # continuation for fixed launch genes (initial.c3 / launch_angle / mu_pp set), cold starts only: released
    # for the first continuation_fraction of the generations, narrowed back in continuation_steps steps
    # (0 = off, as published)
    continuation_fraction: float = 0.5
    continuation_steps: int = 20
    screen_rtol: float = 1e-7  # solver tolerance while ranking
    screen_atol: float = 1e-7
    # rank against t_target_yr - this margin, so that the best genome stays on time when re-simulated at
    # solver.rtol (the GA otherwise pushes t_200AU onto the boundary at the screening tolerance)
    screen_t_margin_yr: float = 0.01
    progress: bool = True  # one line per generation on stdout
    report: bool = True  # at the end: re-simulate the best genome at solver.rtol and write the report files


@dataclass
class InitConfig:
    """Where the first population comes from: cold start (genome=null) or a warm start."""

    genome: Optional[str] = None
    copy_fraction: float = 0.5  # share of the population that are jittered copies
    jitter_sigma: float = 0.05


@dataclass
class RefineConfig:
    """Gradient refinement of genomes (sombrero_jax/refine.py): optax on a smoothed, penalised payload."""

    steps: int = 100  # optimiser iterations
    learning_rate: float = 1e-4  # Adam: peak step per gene (cosine-decayed); L-BFGS: ignored (line search)
    n_starts: int = 4  # starts per genome: the genome itself plus perturbed copies (vmapped)
    top_k: int = 0  # optimize mode: refine the top-k genomes at the end (0 = off)
    optimizer: str = "lbfgs"  # lbfgs | adam
    objective: str = "payload"  # payload (kg) | fitness (payload + j1 of the r_min stage)
    perturb_sigma: float = 1e-3  # relative size of the perturbations of the extra starts
    penalty_weight: float = 100.0  # t per squared normalised constraint violation
    t_margin_yr: float = 5e-3  # aim at t_200AU <= t_target_yr - margin
    r_min_margin_AU: float = 1e-3  # aim at r_min inside the band shrunk by this margin
    r_min_lo_AU: Optional[float] = None  # band for r_min while refining; null = mission.r_min_lo_AU
    r_min_hi_AU: Optional[float] = None  # null = mission.r_min_hi_AU
    throttle_width: float = 1e-3  # width of the soft min(u_raw / 0.8, 1); 0 = exact kink
    cutoff_width: float = 1e-4  # relative width of the logistic thrust cut-offs; 0 = exact switches
    free_launch: bool = False  # also move the C3 / launch-angle genes (where cfg.initial leaves them free)
    free_mu_pp: bool = True  # move the mu_pp gene (where cfg.initial leaves it free)
    rtol: Optional[float] = None  # solver tolerance while refining; null = solver.rtol
    atol: Optional[float] = None
    checkpoints: int = 1024  # diffrax RecursiveCheckpointAdjoint checkpoints (>= steps of a solve: no recomputation)
    progress_every: int = 10  # print a progress line every this many iterations (0 = quiet)


@dataclass
class SensitivityConfig:
    """Closed-form payload map over alpha_EPS x mu_s of one reference trajectory (MODEL.md section 8)."""

    alpha_min: float = 50.0  # W/kg
    alpha_max: float = 300.0  # W/kg
    n_alpha: int = 101
    mu_s_min: float = 0.15
    mu_s_max: float = 0.45
    n_mu_s: int = 61
    # "trajectory": evaluate the genome (cfg.solver tolerance); "paper": the published
    # table's masses of the case's published genome (coarse integration of the paper)
    reference: str = "trajectory"
    threshold_mu_s: float = 0.30  # mu_s at which the alpha_EPS thresholds are reported
    thresholds_kg: list[float] = field(default_factory=lambda: [100.0, 1000.0])  # payloads of the thresholds
    isoline_step_kg: float = 1000.0  # labelled isolines every this many kg


@dataclass
class SweepConfig:
    """Re-optimised sweeps (hydra multirun): where each job's first population comes from."""

    # null: off (init.genome / cold start as usual); "published": the case's published
    # genome; "sweep": the nearest finished job of this multirun (or the published genome);
    # a directory: the nearest best_genome.json under it (or the published genome); a file: that genome
    warm_start: Optional[str] = None
    # distance between sweep points = sqrt(sum((difference / scale)^2))
    scale_alpha_EPS: float = 50.0  # W/kg
    scale_mu_s: float = 0.05
    scale_r_SOM: float = 0.05  # AU
    scale_t_target_yr: float = 5.0  # yr


@dataclass
class Config:
    case: Optional[str] = None
    mode: str = "simulate"
    genome: Optional[str] = None
    seed: int = 0
    spacecraft: SpacecraftConfig = field(default_factory=SpacecraftConfig)
    launcher: LauncherConfig = field(default_factory=LauncherConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)
    cutoffs: CutoffConfig = field(default_factory=CutoffConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    resume: Optional[str] = None  # optimize: path of a run dir to continue
    checkpoint_every: int = 10  # optimize: generations between checkpoints
    evolution: EvolutionConfig = field(default_factory=EvolutionConfig)
    init: InitConfig = field(default_factory=InitConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    sensitivity: SensitivityConfig = field(default_factory=SensitivityConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)


def register_configs() -> None:
    """Register the structured schema so that conf/config.yaml is type-checked."""
    cs = ConfigStore.instance()
    cs.store(name="sombrero_schema", node=Config)


def _fail(path: str, value: Any, allowed: str) -> None:
    raise ConfigError(f"{path}={value!r} is invalid: allowed {allowed}")


def _check_open(path: str, value: float, lo: float, hi: float, lo_incl=False, hi_incl=False):
    ok_lo = value >= lo if lo_incl else value > lo
    ok_hi = value <= hi if hi_incl else value < hi
    if value is None or not isinstance(value, (int, float)) or math.isnan(value) or not (ok_lo and ok_hi):
        lb = "[" if lo_incl else "("
        rb = "]" if hi_incl else ")"
        _fail(path, value, f"{lb}{lo}, {hi}{rb}")


def validate(cfg: DictConfig | Any) -> None:
    """Check every numeric field against its physical range; raise ConfigError naming it."""
    sc, la, mi, cu, ini, co, so = (
        cfg.spacecraft, cfg.launcher, cfg.mission, cfg.cutoffs, cfg.initial, cfg.controller, cfg.solver,
    )
    if cfg.case is not None and cfg.case not in CASES:
        _fail("case", cfg.case, f"one of {CASES}")
    if cfg.mode not in MODES:
        _fail("mode", cfg.mode, f"one of {MODES}")
    inf = math.inf
    _check_open("spacecraft.alpha_EPS", sc.alpha_EPS, 0.0, inf)
    _check_open("spacecraft.mu_s", sc.mu_s, 0.0, 1.0, lo_incl=True)
    _check_open("spacecraft.kappa", sc.kappa, 0.0, 10.0, lo_incl=True)
    _check_open("spacecraft.isp", sc.isp, 0.0, inf)
    _check_open("spacecraft.eta", sc.eta, 0.0, 1.0, hi_incl=True)
    if sc.p_cap is not None:
        _check_open("spacecraft.p_cap", sc.p_cap, 0.0, inf)
    _check_open("launcher.m0_max", la.m0_max, 0.0, inf)
    _check_open("launcher.gamma", la.gamma, 0.0, inf, lo_incl=True)
    _check_open("mission.r_sundive_AU", mi.r_sundive_AU, 0.0, 1.0)
    _check_open("mission.r_jupiter_AU", mi.r_jupiter_AU, 1.0, inf)
    _check_open("mission.r_SOM", mi.r_SOM, mi.r_sundive_AU, mi.r_jupiter_AU)
    _check_open("mission.t_thrust", mi.t_thrust, 0.0, inf)
    _check_open("mission.t_target_yr", mi.t_target_yr, 0.0, inf)
    _check_open("mission.r_target_AU", mi.r_target_AU, mi.r_jupiter_AU, inf)
    _check_open("mission.flyby_rp_RJ", mi.flyby_rp_RJ, 1.0, inf, lo_incl=True)
    if mi.r_min_tol_AU is not None:
        _check_open("mission.r_min_tol_AU", mi.r_min_tol_AU, 0.0, mi.r_SOM - mi.r_sundive_AU)
    lo, hi = r_min_band(cfg)
    _check_open("mission.r_min_lo_AU", lo, 0.0, mi.r_SOM)
    _check_open("mission.r_min_hi_AU", hi, mi.r_SOM, mi.r_jupiter_AU)
    _check_open("cutoffs.r_max_AU", cu.r_max_AU, 0.0, inf)
    _check_open("cutoffs.m_min_kg", cu.m_min_kg, 0.0, inf, lo_incl=True)
    _check_open("cutoffs.m_min_frac", cu.m_min_frac, 0.0, 1.0, lo_incl=True)
    _check_open("cutoffs.p_min_frac", cu.p_min_frac, 0.0, 1.0, lo_incl=True)
    if ini.c3 is not None:
        _check_open("initial.c3", ini.c3, 0.0, 400.0, lo_incl=True)
    if ini.launch_angle is not None:
        _check_open("initial.launch_angle", ini.launch_angle, -math.pi, math.pi, lo_incl=True, hi_incl=True)
    if ini.mu_pp is not None:
        _check_open("initial.mu_pp", ini.mu_pp, 0.0, 1.0 - sc.mu_s)
    if co.hidden_width < 1:
        _fail("controller.hidden_width", co.hidden_width, "an integer >= 1")
    if co.n_hidden_layers < 0:
        _fail("controller.n_hidden_layers", co.n_hidden_layers, "an integer >= 0")
    _check_open("solver.rtol", so.rtol, 0.0, 1e-2)
    _check_open("solver.atol", so.atol, 0.0, 1e-2)
    if so.max_steps < 16:
        _fail("solver.max_steps", so.max_steps, "an integer >= 16")
    if so.n_save < 16:
        _fail("solver.n_save", so.n_save, "an integer >= 16")
    if so.dense_points < 16:
        _fail("solver.dense_points", so.dense_points, "an integer >= 16")
    if getattr(so, "lanes", 128) < 1:
        _fail("solver.lanes", so.lanes, "an integer >= 1")
    if getattr(so, "devices", 0) < 0:
        _fail("solver.devices", so.devices, "an integer >= 0 (0 = all CPU devices)")
    if "sensitivity" in cfg:
        _validate_sensitivity(cfg.sensitivity)
    if "sweep" in cfg:
        _validate_sweep(cfg.sweep)
    _validate_evolution(cfg)
    if "refine" in cfg:
        _validate_refine(cfg.refine)


SENSITIVITY_REFERENCES = ("trajectory", "paper")


def _validate_sensitivity(se) -> None:
    _check_open("sensitivity.alpha_min", se.alpha_min, 0.0, math.inf)
    _check_open("sensitivity.alpha_max", se.alpha_max, se.alpha_min, math.inf)
    _check_open("sensitivity.mu_s_min", se.mu_s_min, 0.0, 1.0, lo_incl=True)
    _check_open("sensitivity.mu_s_max", se.mu_s_max, se.mu_s_min, 1.0)
    for name in ("n_alpha", "n_mu_s"):
        n = getattr(se, name)
        if not isinstance(n, int) or not 2 <= n <= 4001:
            _fail(f"sensitivity.{name}", n, "an integer in [2, 4001]")
    if se.reference not in SENSITIVITY_REFERENCES:
        _fail("sensitivity.reference", se.reference, f"one of {SENSITIVITY_REFERENCES}")
    _check_open("sensitivity.threshold_mu_s", se.threshold_mu_s, 0.0, 1.0, lo_incl=True)
    if len(se.thresholds_kg) == 0:
        _fail("sensitivity.thresholds_kg", list(se.thresholds_kg), "a non-empty list of payloads >= 0 kg")
    for i, m in enumerate(se.thresholds_kg):
        _check_open(f"sensitivity.thresholds_kg[{i}]", m, 0.0, math.inf, lo_incl=True)
    _check_open("sensitivity.isoline_step_kg", se.isoline_step_kg, 0.0, math.inf)


def _validate_sweep(sw) -> None:
    if sw.warm_start is not None and not str(sw.warm_start).strip():
        _fail("sweep.warm_start", sw.warm_start, "null, 'published', 'sweep' or a path")
    for name in ("scale_alpha_EPS", "scale_mu_s", "scale_r_SOM", "scale_t_target_yr"):
        _check_open(f"sweep.{name}", getattr(sw, name), 0.0, math.inf)


def _check_int(path: str, value: Any, lo: int, allowed: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        _fail(path, value, allowed)


def _validate_evolution(cfg) -> None:
    """evolution.*, init.*, checkpoint_every (optimize mode)."""
    ev, ini = cfg.evolution, cfg.init
    n = ev.population_size
    if isinstance(n, bool) or not isinstance(n, int) or n < 4 or n % 2:
        _fail("evolution.population_size", n, "an even integer >= 4 (binary tournaments pair the population)")
    _check_int("evolution.generations", ev.generations, 0, "an integer >= 0")
    for name in ("p_m", "exploit_p_m"):
        _check_open(f"evolution.{name}", getattr(ev, name), 0.0, 1.0, lo_incl=True, hi_incl=True)
    for name in ("sigma_m", "exploit_sigma_m"):
        _check_open(f"evolution.{name}", getattr(ev, name), 0.0, 10.0, lo_incl=True, hi_incl=True)
    _check_open("evolution.explore_fraction", ev.explore_fraction, 0.0, 1.0, lo_incl=True, hi_incl=True)
    _check_open("evolution.screen_rtol", ev.screen_rtol, 0.0, 1e-2)
    _check_open("evolution.screen_atol", ev.screen_atol, 0.0, 1e-2)
    _check_open("evolution.screen_t_margin_yr", ev.screen_t_margin_yr, 0.0, 1.0, lo_incl=True, hi_incl=True)
    if ev.ranking not in RANKINGS:
        _fail("evolution.ranking", ev.ranking, f"one of {', '.join(RANKINGS)}")
    _check_open("evolution.continuation_fraction", ev.continuation_fraction, 0.0, 1.0, lo_incl=True, hi_incl=False)
    _check_int("evolution.continuation_steps", ev.continuation_steps, 1, "an integer >= 1")
    _check_open("evolution.time_bonus_kg_per_yr", ev.time_bonus_kg_per_yr, 0.0, 100.0, lo_incl=True, hi_incl=True)
    _check_open("init.copy_fraction", ini.copy_fraction, 0.0, 1.0, lo_incl=True, hi_incl=True)
    _check_open("init.jitter_sigma", ini.jitter_sigma, 0.0, 10.0, lo_incl=True, hi_incl=True)
    if ini.genome is not None and not str(ini.genome).strip():
        _fail("init.genome", ini.genome, "null (cold start) or the path of a genome file")
    _check_int("checkpoint_every", cfg.checkpoint_every, 1, "an integer >= 1 (generations between checkpoints)")


RANKINGS = ("published", "shaped")  # evolution.ranking (sombrero_jax/fitness.py ranking_fitness)
REFINE_OPTIMIZERS = ("adam", "lbfgs")
REFINE_OBJECTIVES = ("payload", "fitness")


def _validate_refine(rf) -> None:
    _check_int("refine.steps", rf.steps, 1, "an integer >= 1")
    _check_int("refine.n_starts", rf.n_starts, 1, "an integer >= 1")
    _check_int("refine.top_k", rf.top_k, 0, "an integer >= 0")
    _check_int("refine.checkpoints", rf.checkpoints, 1, "an integer >= 1")
    _check_int("refine.progress_every", rf.progress_every, 0, "an integer >= 0")
    if rf.optimizer not in REFINE_OPTIMIZERS:
        _fail("refine.optimizer", rf.optimizer, f"one of {REFINE_OPTIMIZERS}")
    if rf.objective not in REFINE_OBJECTIVES:
        _fail("refine.objective", rf.objective, f"one of {REFINE_OBJECTIVES}")
    _check_open("refine.learning_rate", rf.learning_rate, 0.0, 1.0)
    _check_open("refine.perturb_sigma", rf.perturb_sigma, 0.0, 1.0, lo_incl=True)
    _check_open("refine.penalty_weight", rf.penalty_weight, 0.0, math.inf)
    _check_open("refine.t_margin_yr", rf.t_margin_yr, 0.0, 1.0, lo_incl=True)
    _check_open("refine.r_min_margin_AU", rf.r_min_margin_AU, 0.0, 0.05, lo_incl=True)
    _check_open("refine.throttle_width", rf.throttle_width, 0.0, 0.2, lo_incl=True)
    _check_open("refine.cutoff_width", rf.cutoff_width, 0.0, 0.1, lo_incl=True)
    for name in ("rtol", "atol"):
        if getattr(rf, name) is not None:
            _check_open(f"refine.{name}", getattr(rf, name), 0.0, 1e-2)
    for name in ("r_min_lo_AU", "r_min_hi_AU"):
        if getattr(rf, name) is not None:
            _check_open(f"refine.{name}", getattr(rf, name), 0.0, math.inf)
    if rf.r_min_lo_AU is not None and rf.r_min_hi_AU is not None and rf.r_min_lo_AU >= rf.r_min_hi_AU:
        _fail("refine.r_min_lo_AU", rf.r_min_lo_AU, f"< refine.r_min_hi_AU={rf.r_min_hi_AU}")


def r_min_band(cfg) -> tuple[float, float]:
    """The stage-1 window (AU) of r_min: the configured one, or the published 0.25 / 0.70 widened
    around r_SOM so that a perihelion sweep (e.g. r_SOM = 0.25 or 0.7) keeps a window around it."""
    mi = cfg.mission
    tol = mi.r_min_tol_AU
    if tol is not None:
        lo_default, hi_default = mi.r_SOM - tol, mi.r_SOM + tol
    else:
        lo_default, hi_default = min(0.25, mi.r_SOM - 0.05), max(0.70, mi.r_SOM + 0.20)
    lo = lo_default if mi.r_min_lo_AU is None else mi.r_min_lo_AU
    hi = hi_default if mi.r_min_hi_AU is None else mi.r_min_hi_AU
    return float(lo), float(hi)


def to_container(cfg: DictConfig) -> dict:
    return OmegaConf.to_container(cfg, resolve=True)


def load_config(case: str | None = "direct", overrides: list[str] | None = None) -> DictConfig:
    """Compose the same hydra config the CLI uses, e.g. ``load_config("jga", ["spacecraft.alpha_EPS=150"])``.

    Raises ConfigError for an unknown case or an invalid value.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if case is not None and case not in CASES:
        _fail("case", case, f"one of {CASES}")
    register_configs()
    ov = list(overrides or [])
    if case is not None:
        ov = [f"+case={case}"] + ov
    gh = GlobalHydra.instance()
    if gh.is_initialized():
        cfg = compose(config_name="config", overrides=ov)
    else:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            cfg = compose(config_name="config", overrides=ov)
    validate(cfg)
    return cfg


def published_genome_path(case: str) -> Path:
    return CONF_DIR / "genomes" / f"genome_{case}.json"


def resolve_genome_path(cfg, value: str | None = None) -> Path:
    """The genome file to hot-start: `genome=` (absolute, cwd- or conf-relative) or the published one."""
    v = cfg.genome if value is None else value
    if v is None:
        if cfg.case is None:
            _fail("case", None, f"one of {CASES} (use +case=direct or +case=jga)")
        return published_genome_path(cfg.case)
    p = Path(str(v)).expanduser()
    for cand in (p, CONF_DIR / p, CONF_DIR / "genomes" / p):
        if cand.is_file():
            return cand.resolve()
    raise ConfigError(f"genome={str(v)!r}: no such file (looked in the working directory and {CONF_DIR})")


def validate_launch_genes(cfg, genome, *, source: str = "genome") -> None:
    """Check a genome file's C3 / launch angle / mu_pp genes where the config does not fix them."""
    ini, mu_s = cfg.initial, cfg.spacecraft.mu_s
    c3, angle, mu_pp = (float(x) for x in genome[:3])
    if ini.c3 is None:
        _check_open(f"{source} gene 0 (C3, km^2/s^2)", c3, 0.0, 400.0, lo_incl=True)
    if ini.launch_angle is None:
        _check_open(f"{source} gene 1 (launch angle, rad)", angle, -math.pi, math.pi, lo_incl=True, hi_incl=True)
    if ini.mu_pp is None:
        _check_open(f"{source} gene 2 (mu_pp; spacecraft.mu_s={mu_s})", mu_pp, 0.0, 1.0 - mu_s)
