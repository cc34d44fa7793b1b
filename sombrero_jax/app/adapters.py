"""Config -> typed values: the only place where a hydra config becomes library arguments.

Every library function below ``app/`` takes the typed objects built here (the static
layout, :class:`ModelParams`, a :class:`GenomeSpec`, ...), never the config itself.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from typing import TYPE_CHECKING, NamedTuple

import jax.numpy as jnp
import numpy as np

from ..model.constants import YEAR
from ..model.ephemeris import iso_to_jd_tdb
from ..model.genome import INPUT_SETS, N_MISSION, Layout, MissionBox, layout_3d_of
from ..model.params import ModelParams, SkyParams, SpaceParams, r_min_band
from ..model.reference import PUBLISHED_DESIGN
from ..model.thermal import ALPHA_NET_DEFAULT, EPS_DEFAULT, kelvin, r_of_T
from ..search.ga import GA, GenomeSpec, Hyper, Schedule
from ..search.islands import Islands
from ..search.refine import (
    RefineProblem,
    Smoothing,
    Spec,
    free_gene_indices,
    gene_bounds,
)
from ..search.window import DateIslands
from ..solve.devices import AUTO, backend
from ..solve.static import Static
from .ephemeris_data import load_ephemeris

if TYPE_CHECKING:
    from omegaconf import DictConfig


def sky_of(cfg: DictConfig) -> str:
    """``mission.sky`` ("ideal" where absent: the saved config of an older run)."""
    return str(getattr(cfg.mission, "sky", "ideal"))


def inputs_of(cfg: DictConfig) -> str:
    """``controller.inputs`` ("published" where absent: the saved config of an older run)."""
    return str(getattr(cfg.controller, "inputs", "published"))


def dynamics_of(cfg: DictConfig) -> str:
    """``mission.dynamics`` ("planar" where absent: the saved config of an older run)."""
    return str(getattr(cfg.mission, "dynamics", "planar"))


def layout_of(cfg: DictConfig) -> Layout:
    """The genome layout of a config (``controller.*``; the mission genes under sky=real; under
    mission.dynamics=3d the Layout3D of that planar layout, model/genome.py layout_3d_of)."""
    planar = Layout(
        hidden_width=int(cfg.controller.hidden_width),
        n_hidden_layers=int(cfg.controller.n_hidden_layers),
        n_inputs=INPUT_SETS[inputs_of(cfg)],
        n_mission=N_MISSION if sky_of(cfg) == "real" else 0,
    )
    return layout_3d_of(planar) if dynamics_of(cfg) == "3d" else planar


class LaunchWindow(NamedTuple):
    """The launch dates of a sky=real config (JD TDB)."""

    start_jd: float
    days: float  # 0: a fixed launch date (initial.launch_date)
    fixed: bool


def launch_window_of(cfg: DictConfig) -> LaunchWindow:
    """initial.launch_date (fixed) or mission.launch_window of a validated sky=real config
    (schema.real_sky_dates checks them)."""
    date = cfg.initial.launch_date
    if date is not None:
        return LaunchWindow(iso_to_jd_tdb(str(date)), 0.0, True)
    a, b = (iso_to_jd_tdb(str(d)) for d in cfg.mission.launch_window)
    return LaunchWindow(a, b - a, False)


def sky_params_of(cfg: DictConfig) -> SkyParams:
    """The traced numbers of sky=real (``mission.*``, ``initial.launch_date``, the ephemeris)."""
    mi = cfg.mission
    win = launch_window_of(cfg)

    def f(x):
        return jnp.asarray(x, dtype=jnp.float64)

    lon = mi.exit_longitude_deg
    rp, side = cfg.initial.flyby_rp_RJ, cfg.initial.flyby_side
    if dynamics_of(cfg) == "3d":  # the third mission gene is the B-plane angle (rad)
        b = cfg.initial.flyby_bplane_deg
        side = None if b is None else math.radians(float(b))
    return SkyParams(
        eph=load_ephemeris(),
        jd_window_start=f(win.start_jd),
        window_days=f(win.days),
        mission_fixed=f([float(win.fixed), float(rp is not None), float(side is not None)]),
        mission_value=f([0.0, 0.0 if rp is None else float(rp), 0.0 if side is None else side]),
        rp_min_RJ=f(mi.flyby_rp_min_RJ),
        rp_max_RJ=f(mi.flyby_rp_max_RJ),
        r_soi_AU=f(mi.r_soi_AU),
        t_horizon_s=f(float(mi.t_encounter_max_yr) * YEAR),
        exit_lon_rad=f(math.nan if lon is None else math.radians(float(lon))),
        exit_cone_rad=f(math.radians(float(mi.exit_cone_deg))),
    )


def space_params_of(cfg: DictConfig) -> SpaceParams:
    """The traced numbers of mission.dynamics=3d (rad): the launch declination
    (initial.launch_dec_deg or a gene within +-mission.launch_dec_max_deg), the B-plane angle
    (initial.flyby_bplane_deg or a gene in [flyby_bplane_min_deg, max]), the DLA limit
    (initial.dla_max_deg; NaN = none) and the exit cone's axis latitude."""
    mi, ini = cfg.mission, cfg.initial

    def f(x):
        return jnp.asarray(x, dtype=jnp.float64)

    def rad(deg) -> float:
        return math.radians(float(deg))

    dec, bplane, dla = ini.launch_dec_deg, ini.flyby_bplane_deg, ini.dla_max_deg
    return SpaceParams(
        dec_fixed=f(float(dec is not None)),
        dec_value=f(0.0 if dec is None else rad(dec)),
        dec_max_rad=f(rad(mi.launch_dec_max_deg)),
        bplane_fixed=f(float(bplane is not None)),
        bplane_value=f(0.0 if bplane is None else rad(bplane)),
        bplane_lo_rad=f(rad(mi.flyby_bplane_min_deg)),
        bplane_hi_rad=f(rad(mi.flyby_bplane_max_deg)),
        dla_max_rad=f(math.nan if dla is None else rad(dla)),
        exit_lat_rad=f(rad(mi.exit_latitude_deg)),
    )


# the mutation floors (search/ga.py) of the 3D genes: 1 deg of declination, 0.3 rad of B-plane
# angle; the declination gene starts within +-5 deg of the ecliptic (or +-its bound if smaller)
DEC_FLOOR_RAD = math.radians(1.0)
DEC_INIT_RAD = math.radians(5.0)
BPLANE_FLOOR_RAD = 0.3


def space_boxes_of(cfg: DictConfig) -> tuple[MissionBox, MissionBox]:
    """(launch declination, B-plane angle) search boxes of mission.dynamics=3d (rad): the
    declination in +-mission.launch_dec_max_deg, the B-plane angle in [flyby_bplane_min_deg,
    max]; a value the config fixes (initial.launch_dec_deg / flyby_bplane_deg) is a box of its
    value alone."""
    mi, ini = cfg.mission, cfg.initial
    top = math.radians(float(mi.launch_dec_max_deg))
    start = min(DEC_INIT_RAD, top)
    dec = MissionBox(-top, top, -start, start, DEC_FLOOR_RAD)
    if ini.launch_dec_deg is not None:
        dec = MissionBox(*(math.radians(float(ini.launch_dec_deg)),) * 4, DEC_FLOOR_RAD)
    lo, hi = (math.radians(float(v)) for v in (mi.flyby_bplane_min_deg, mi.flyby_bplane_max_deg))
    bplane = MissionBox(lo, hi, lo, hi, BPLANE_FLOOR_RAD)
    if ini.flyby_bplane_deg is not None:
        bplane = MissionBox(*(math.radians(float(ini.flyby_bplane_deg)),) * 4, BPLANE_FLOOR_RAD)
    return dec, bplane


def mission_boxes_of(cfg: DictConfig) -> tuple[MissionBox, ...]:
    """The search boxes of the genes after the network, in genome order (search/ga.py reads them
    as the genome's last genes).

    Planar: the mission genes (sky=real; () under sky=ideal): launch day in the window, r_p in
    [flyby_rp_min_RJ, flyby_rp_max_RJ] (initialised within 5 R_J of the minimum), the side gene
    in [-1, 1]; a gene the config fixes (initial.flyby_rp_RJ / flyby_side) has a box of its value
    alone. mission.dynamics=3d: the launch declination first (space_boxes_of), then under
    sky=real launch day, r_p and the B-plane angle in place of the side."""
    space = dynamics_of(cfg) == "3d"
    dec, bplane = space_boxes_of(cfg) if space else (None, None)
    if sky_of(cfg) != "real":
        return (dec,) if space else ()
    mi, ini = cfg.mission, cfg.initial
    win = launch_window_of(cfg)
    days = 0.0 if win.fixed else win.days
    rp_lo, rp_hi = float(mi.flyby_rp_min_RJ), float(mi.flyby_rp_max_RJ)
    rp = MissionBox(rp_lo, rp_hi, rp_lo, min(rp_hi, rp_lo + 5.0), 1.0)
    if ini.flyby_rp_RJ is not None:
        rp = MissionBox(*(float(ini.flyby_rp_RJ),) * 4, 1.0)
    side = MissionBox(-1.0, 1.0, -1.0, 1.0, 0.5)
    if ini.flyby_side is not None:
        side = MissionBox(*(float(ini.flyby_side),) * 4, 0.5)
    day = MissionBox(0.0, days, 0.0, days, max(days / 20.0, 1.0))
    return (dec, day, rp, bplane) if space else (day, rp, side)


def mission_pad_of(cfg: DictConfig, *, fixed: bool = True) -> tuple[float, float, float] | None:
    """The mission genes appended to a sky=ideal genome under sky=real (files.load_genome's
    ``pad_mission``), None under sky=ideal: launch day 0 of the window, r_p at
    mission.flyby_rp_min_RJ and the published counter-clockwise turn, i.e. side +1 (planar) or
    B-plane angle 0 (3d, rad); ``fixed``: initial.flyby_rp_RJ / flyby_side / flyby_bplane_deg
    where set."""
    if sky_of(cfg) != "real":
        return None
    ini = cfg.initial
    rp = float(cfg.mission.flyby_rp_min_RJ)
    if fixed and ini.flyby_rp_RJ is not None:
        rp = float(ini.flyby_rp_RJ)
    if dynamics_of(cfg) == "3d":
        b = ini.flyby_bplane_deg if fixed else None
        return (0.0, rp, 0.0 if b is None else math.radians(float(b)))
    side = ini.flyby_side if fixed else None
    return (0.0, rp, 1.0 if side is None else float(side))


class WindowDates(NamedTuple):
    """The launch dates of mode=window: mission.launch_window's start + k * window.step_days."""

    start_jd: float  # JD TDB of the window's start (the launch-day genes count from it)
    days: tuple[float, ...]  # days after the start, one per date (the last <= the window's end)

    @property
    def jds(self) -> np.ndarray:
        """(D,) JD TDB of the dates."""
        return self.start_jd + np.asarray(self.days, dtype=np.float64)


def window_dates_of(cfg: DictConfig) -> WindowDates:
    """The dates of a validated mode=window config."""
    win = launch_window_of(cfg)
    step = float(cfg.window.step_days)
    n = math.floor(win.days / step * (1.0 + 1e-12)) + 1
    return WindowDates(win.start_jd, tuple(k * step for k in range(n)))


def window_strategy_of(cfg: DictConfig, spec: GenomeSpec) -> DateIslands:
    """One island of window.population genomes per date, the launch-day gene pinned, neighbour
    migration every window.migrate_every generations (window.warm_from_neighbours)."""
    wi, ini = cfg.window, cfg.init
    days = window_dates_of(cfg).days
    return DateIslands(
        spec,
        n_islands=len(days),
        island_size=int(wi.population),
        migrate_every=int(wi.migrate_every) if bool(wi.warm_from_neighbours) else 0,
        migrants=1,
        copy_fraction=float(ini.copy_fraction),
        jitter_sigma=float(ini.jitter_sigma),
        days=days,
        day_gene=spec.layout.mission_start,
    )


class ArrayLimit(NamedTuple):
    """The arrays' temperature limit of a config (``spacecraft.array``)."""

    T_max_C: float | None  # degC, None = no limit
    alpha_net: float
    eps_front: float
    eps_rear: float
    limit: str  # "hard" | "tilt"

    @property
    def on(self) -> bool:
        return self.T_max_C is not None

    @property
    def hard(self) -> bool:
        return self.on and self.limit == "hard"

    @property
    def tilt(self) -> bool:
        return self.on and self.limit == "tilt"

    @property
    def T_max_K(self) -> float:
        """K; NaN without a limit."""
        return kelvin(float(self.T_max_C)) if self.on else math.nan

    @property
    def r_T_AU(self) -> float:
        """r(T_max) (AU), where the arrays reach T_max; NaN without a limit."""
        return (
            float(r_of_T(self.T_max_K, self.alpha_net, self.eps_front, self.eps_rear))
            if self.on
            else math.nan
        )


# a config without the spacecraft.array group (the saved config of an older run): no limit
NO_ARRAY_LIMIT = ArrayLimit(None, ALPHA_NET_DEFAULT, EPS_DEFAULT, EPS_DEFAULT, "hard")


def array_of(cfg: DictConfig) -> ArrayLimit:
    """The arrays' temperature limit of a config (``spacecraft.array.*``; absent = no limit)."""
    ar = getattr(cfg.spacecraft, "array", None)
    if ar is None:
        return NO_ARRAY_LIMIT
    return ArrayLimit(
        None if ar.T_max_C is None else float(ar.T_max_C),
        float(ar.alpha_net),
        float(ar.eps_front),
        float(ar.eps_rear),
        str(ar.limit),
    )


def r_SOM_follows_limit(cfg: DictConfig) -> bool:
    """True when the target perihelion is r(T_max): limit=hard, ``mission.r_SOM_from_T`` (the
    default) and ``mission.r_SOM`` left at its default (a value set explicitly is the target;
    to target exactly the default under a hard limit, set ``mission.r_SOM_from_T=false``)."""
    mi = cfg.mission
    explicit = float(mi.r_SOM) != PUBLISHED_DESIGN.r_SOM_AU  # the schema's default
    return array_of(cfg).hard and bool(getattr(mi, "r_SOM_from_T", True)) and not explicit


def r_SOM_of(cfg: DictConfig) -> float:
    """The effective target perihelion r_SOM (AU): r(T_max) under a hard array limit with
    ``mission.r_SOM_from_T``, else ``mission.r_SOM``."""
    return array_of(cfg).r_T_AU if r_SOM_follows_limit(cfg) else float(cfg.mission.r_SOM)


def screen_r_margin_of(cfg: DictConfig) -> float:
    """evolution.screen_r_margin_AU (AU; 0 where absent: the saved config of an older run)."""
    evo = getattr(cfg, "evolution", None)
    return float(getattr(evo, "screen_r_margin_AU", 0.0)) if evo is not None else 0.0


def screen_floor_AU(cfg: DictConfig) -> float:
    """The perihelion floor (AU) the optimiser ranks against under a hard array limit: r(T_max) +
    evolution.screen_r_margin_AU; NaN without a hard limit. The reported evaluation (solver.rtol)
    keeps r(T_max) itself."""
    ar = array_of(cfg)
    return ar.r_T_AU + screen_r_margin_of(cfg) if ar.hard else math.nan


def band_of(cfg: DictConfig, *, thermal: bool = True, screen: bool = False) -> tuple[float, float]:
    """The stage-1 r_min window (AU) of a config (``mission.r_min_*``) around the effective r_SOM;
    under a hard array limit its lower edge is at least r(T_max) (``thermal=False``: without
    that), and with ``screen`` (what the optimiser ranks against) at least r(T_max) +
    evolution.screen_r_margin_AU (:func:`screen_floor_AU`)."""
    mi = cfg.mission
    lo, hi = r_min_band(
        r_SOM_of(cfg), tol_AU=mi.r_min_tol_AU, lo_AU=mi.r_min_lo_AU, hi_AU=mi.r_min_hi_AU
    )
    ar = array_of(cfg)
    if thermal and ar.hard:
        lo = max(lo, ar.r_T_AU)
        if screen:
            lo = max(lo, screen_floor_AU(cfg))
    return lo, hi


def make_params(
    cfg: DictConfig,
    *,
    rtol: float | None = None,
    atol: float | None = None,
    screen: bool = False,
) -> ModelParams:
    """The traced parameters of a validated config (optionally at other solver tolerances);
    ``screen``: the stage-1 window's lower edge the optimiser ranks against (band_of's ``screen``:
    r(T_max) + evolution.screen_r_margin_AU under a hard array limit, else unchanged)."""
    sc, la, mi, cu, ini, so = (
        cfg.spacecraft,
        cfg.launcher,
        cfg.mission,
        cfg.cutoffs,
        cfg.initial,
        cfg.solver,
    )
    ic = [ini.c3, ini.launch_angle, ini.mu_pp]
    band = band_of(cfg, screen=screen)
    ar = array_of(cfg)

    def f(x):
        return jnp.asarray(x, dtype=jnp.float64)

    return ModelParams(
        m0_max=f(la.m0_max),
        gamma=f(la.gamma),
        alpha_EPS=f(sc.alpha_EPS),
        mu_s=f(sc.mu_s),
        kappa=f(sc.kappa),
        isp=f(sc.isp),
        eta=f(sc.eta),
        p_cap=f(np.inf if sc.p_cap is None else sc.p_cap),
        T_max_K=f(ar.T_max_K),
        alpha_net=f(ar.alpha_net),
        eps_front=f(ar.eps_front),
        eps_rear=f(ar.eps_rear),
        limit_hard=f(1.0 if ar.hard else 0.0),
        limit_tilt=f(1.0 if ar.tilt else 0.0),
        r_SOM=f(r_SOM_of(cfg)),
        t_thrust=f(mi.t_thrust),
        t_target_yr=f(mi.t_target_yr),
        r_target_AU=f(mi.r_target_AU),
        flyby=f(1.0 if mi.flyby else 0.0),
        r_jupiter_AU=f(mi.r_jupiter_AU),
        r_sundive_AU=f(mi.r_sundive_AU),
        flyby_rp_RJ=f(mi.flyby_rp_RJ),
        r_min_lo_AU=f(band[0]),
        r_min_hi_AU=f(band[1]),
        cut_r_AU=f(cu.r_max_AU),
        cut_m_kg=f(cu.m_min_kg),
        cut_m_frac=f(cu.m_min_frac),
        cut_p_frac=f(cu.p_min_frac),
        ic_fixed=f([0.0 if v is None else 1.0 for v in ic]),
        ic_value=f([0.0 if v is None else v for v in ic]),
        rtol=f(so.rtol if rtol is None else rtol),
        atol=f(so.atol if atol is None else atol),
        sky=sky_params_of(cfg) if sky_of(cfg) == "real" else None,
        space=space_params_of(cfg) if dynamics_of(cfg) == "3d" else None,
    )


def static_of(cfg: DictConfig, *, n_save: int | None = None, rows: int | None = None) -> Static:
    """The static evaluation layout of a config (``controller.*``, ``solver.*``).

    rows: the genomes a caller evaluates per call (an optimiser's generation). Under
    ``solver.bucket=auto`` the bucket is then the platform's or ``rows`` rounded up to a multiple
    of the devices, whichever is smaller: a portfolio's generation of 256 genomes runs in a
    bucket of 256 instead of 1024, with bitwise the same metrics (the pools are as wide, since a
    CPU pool is 64 lanes for any share up to 2048) and ~17 % less evaluation time per
    generation (docs/performance.md, "Time to solution").
    """
    so = cfg.solver
    static = Static(
        layout_of(cfg),
        int(n_save or so.n_save),
        int(so.max_steps),
        fast=bool(so.fast),
        lanes=so.lanes,
        devices=int(so.devices),
        bucket=so.bucket,
        sky=sky_of(cfg),
        # r^-1.5 alone where the config's exponent is the default (docs/performance.md)
        power_form="kappa=1.5" if float(cfg.spacecraft.kappa) == 1.5 else "general",
    )
    if rows is None or so.bucket != AUTO:
        return static
    k = backend(int(so.devices))[1]
    return dataclasses.replace(static, bucket=min(static.bucket, -(-int(rows) // k) * k))


def spec_of(cfg: DictConfig) -> GenomeSpec:
    """The chromosome of a validated config: layout, fixed initial conditions, mu_pp bound."""
    ini = cfg.initial
    vals = (ini.c3, ini.launch_angle, ini.mu_pp)
    return GenomeSpec(
        layout=layout_of(cfg),
        fixed=tuple(v is not None for v in vals),
        fixed_value=tuple(0.0 if v is None else float(v) for v in vals),
        mu_pp_max=1.0 - float(cfg.spacecraft.mu_s),
        mission=mission_boxes_of(cfg),
    )


def schedule_of(evo: DictConfig, *, continuation: bool = True) -> Schedule:
    """The exploration -> exploitation schedule of an EvolutionConfig, with its continuation
    (evolution.continuation_fraction) unless ``continuation`` is false."""
    f = lambda x: jnp.asarray(x, dtype=jnp.float64)  # noqa: E731
    i = lambda x: jnp.asarray(x, dtype=jnp.int32)  # noqa: E731
    r = jnp.asarray(bool(evo.reinit_failed))
    return Schedule(
        explore=Hyper(f(evo.p_m), f(evo.sigma_m), r, f(0.0)),
        exploit=Hyper(f(evo.exploit_p_m), f(evo.exploit_sigma_m), r, f(0.0)),
        switch=i(round(evo.explore_fraction * evo.generations)),
        release_until=i(round(evo.continuation_fraction * evo.generations) if continuation else 0),
        release_steps=i(max(int(evo.continuation_steps), 1)),
    )


def budget_of(evo: DictConfig) -> int:
    """Evaluations a run may spend: evolution.budget_evals, or the GA's population_size +
    generations * population_size / 2."""
    n, G = int(evo.population_size), int(evo.generations)
    return int(evo.budget_evals) or n + G * (n // 2)


def hold_spec_of(cfg: DictConfig, spec: GenomeSpec) -> GenomeSpec | None:
    """The chromosome during the launch hold (evolution.launch_hold_fraction > 0): free C3 and
    launch angle fixed at 0, the published launch; None when there is nothing to hold."""
    hold = (not spec.fixed[0], not spec.fixed[1])
    if float(cfg.evolution.launch_hold_fraction) <= 0.0 or not any(hold):
        return None
    return dataclasses.replace(
        spec,
        fixed=(True, True, spec.fixed[2]),
        fixed_value=(
            0.0 if hold[0] else spec.fixed_value[0],
            0.0 if hold[1] else spec.fixed_value[1],
            spec.fixed_value[2],
        ),
    )


def strategy_of(cfg: DictConfig, spec: GenomeSpec):
    """The optimiser of a validated config (evolution.strategy and its section)."""
    evo, ini = cfg.evolution, cfg.init
    warm = dict(copy_fraction=float(ini.copy_fraction), jitter_sigma=float(ini.jitter_sigma))
    n = int(evo.population_size)
    if evo.strategy == "ga":
        return GA(spec, n, **warm)
    if evo.strategy == "islands":
        isl = evo.islands
        k = int(isl.n_islands)
        return Islands(
            spec,
            n_islands=k,
            island_size=n // k,
            migrate_every=int(isl.migrate_every),
            migrants=int(isl.migrants),
            **warm,
        )
    # evosax (the optional `cmaes` extra, ~3 s to import) is imported only when it is chosen
    cmaes = importlib.import_module("sombrero_jax.search.cmaes")
    c = evo.cmaes
    cma = cmaes.CMAES(
        spec,
        popsize=int(c.popsize),
        sigma0=float(c.sigma0),
        restarts=str(c.restarts),
        separable=bool(c.separable),
        max_popsize=int(c.max_popsize),
        stall_generations=int(c.stall_generations),
        stall_tol=float(c.stall_tol),
        penalty_weight=float(c.penalty_weight),
        min_generations=int(c.min_generations),
        init_mean=str(c.init_mean),
    )
    if evo.strategy == "cmaes":
        return cma
    portfolio = importlib.import_module("sombrero_jax.search.portfolio")
    return portfolio.Portfolio(
        cma,
        instances=int(evo.portfolio.instances),
        halve_at=tuple(float(f) for f in evo.portfolio.halve_at),
        regrow=bool(evo.portfolio.regrow),
        lazy_decomposition=bool(evo.portfolio.lazy_decomposition),
        budget=budget_of(evo),
    )


def refine_problem_of(
    cfg: DictConfig,
    *,
    rtol: float | None = None,
    atol: float | None = None,
    steps: int | None = None,
    n_starts: int | None = None,
    screen: bool = False,
) -> tuple[RefineProblem, ModelParams, ModelParams]:
    """(refinement problem, params at the refinement's tolerance, params at solver.rtol /
    solver.atol) of a validated config (``refine.*``); `rtol` / `atol` / `steps` / `n_starts`
    override the config.

    The r_min band (AU) is the mission's narrowed by refine.r_min_lo_AU / r_min_hi_AU (validate
    rejects an empty one); ``screen`` (the memetic polish inside the optimiser): the band the
    optimiser ranks against, its lower edge at least r(T_max) + evolution.screen_r_margin_AU
    under a hard array limit (band_of's ``screen``). The refinement's tolerance: `rtol`, else
    refine.rtol, else solver.rtol.
    """
    rf, ini = cfg.refine, cfg.initial
    layout = layout_of(cfg)
    m_lo, m_hi = band_of(cfg, screen=screen)
    lo = max(m_lo, float(rf.r_min_lo_AU if rf.r_min_lo_AU is not None else -np.inf))
    hi = min(m_hi, float(rf.r_min_hi_AU if rf.r_min_hi_AU is not None else np.inf))
    spec = Spec(
        str(rf.objective),
        float(rf.penalty_weight),
        float(rf.t_margin_yr),
        float(rf.r_min_margin_AU),
        lo,
        hi,
    )
    sm = Smoothing(
        throttle_width=float(rf.throttle_width),
        cutoff_width=float(rf.cutoff_width),
        drop_r_cut=bool(cfg.cutoffs.r_max_AU >= cfg.mission.r_jupiter_AU),
    )
    launch = bool(rf.free_launch)
    free = free_gene_indices(
        layout,
        (
            launch and ini.c3 is None,
            launch and ini.launch_angle is None,
            bool(rf.free_mu_pp) and ini.mu_pp is None,
        ),
    )
    g_lo, g_hi = gene_bounds(free, float(cfg.spacecraft.mu_s))
    problem = RefineProblem(
        static=static_of(cfg),
        smoothing=sm,
        spec=spec,
        free=free,
        lo=g_lo,
        hi=g_hi,
        optimizer=str(rf.optimizer),
        learning_rate=float(rf.learning_rate),
        steps=int(rf.steps if steps is None else steps),
        n_starts=int(rf.n_starts if n_starts is None else n_starts),
        checkpoints=int(rf.checkpoints),
        perturb_sigma=float(rf.perturb_sigma),
        seed=int(cfg.seed),
        progress_every=int(rf.progress_every),
    )
    so = cfg.solver
    rt = rtol if rtol is not None else (rf.rtol if rf.rtol is not None else so.rtol)
    at = atol if atol is not None else (rf.atol if rf.atol is not None else so.atol)
    refine_params = make_params(cfg, rtol=float(rt), atol=float(at), screen=screen)
    return problem, refine_params, make_params(cfg)
