"""Typed structured configs (registered with hydra's ConfigStore), their validation and loading.

Every field here can be overridden on the command line with the same dotted
path, e.g. ``spacecraft.alpha_EPS=150`` or ``mission.r_SOM=0.4``.
Validation runs on the composed config before anything is traced or compiled.

This module declares the sections that every mode reads (spacecraft, launcher, mission, cutoffs,
initial, controller, solver) and the root :class:`Config`; the sections that only some modes read
(evolution, init, refine, sensitivity, sweep, window, pareto) are declared in
app/schema_modes.py and checked only under the modes that read them (:data:`USED_BY`).
Each field declares its allowed values once, next to the field, with :func:`bounded` (an
interval), :func:`integer`, :func:`choice` (an enumeration) or :func:`unbounded` (explicitly any
value) of app/_checks.py; an interval bound may refer to other fields (a dotted path, ``"a - b"``
or a :class:`Derived` value such as the effective r_SOM). The few checks that are not a range of
one field are small rules registered with :func:`rule` right after their dataclass.
:func:`validate` checks a composed config, :func:`load_config` composes and checks one.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

from ..model.constants import NOSE_LAT_DEG
from ..model.constants import YEAR as YEAR_S
from ..model.ephemeris import iso_to_jd_tdb, jd_tdb_to_iso
from ..model.genome import DYNAMICS, INPUT_SETS, LAUNCH_GENE_BOUNDS
from ..model.reference import PUBLISHED_DESIGN
from ..model.thermal import ABS_ZERO_C, ALPHA_NET_DEFAULT, EPS_DEFAULT, LIMITS, T_of_r, celsius
from ..solve.devices import AUTO, CPU, GPU
from ..solve.static import SKIES
from ._checks import (  # noqa: F401  (CHECK, Choice, Integer, Range, Unbounded: re-exported)
    CHECK,
    Choice,
    ConfigError,
    Declared,
    Derived,
    Integer,
    Range,
    Unbounded,
    bounded,
    check_config,
    check_declared,
    choice,
    integer,
    ordered,
    rule,
    unbounded,
    walk,
)
from ._checks import MISSING as _MISSING
from ._checks import fail as _fail
from ._checks import lookup as _lookup
from .adapters import array_of, band_of, r_SOM_follows_limit, r_SOM_of
from .ephemeris_data import ephemeris_span
from .paths import CONF_DIR
from .schema_modes import (  # noqa: F401  (the section classes and constants: re-exported)
    SENSITIVITY_REFERENCES,
    WINDOW_GENOMES,
    CMAESConfig,
    EvolutionConfig,
    InitConfig,
    IslandsConfig,
    MemeticConfig,
    ParetoConfig,
    PortfolioConfig,
    RefineConfig,
    SensitivityConfig,
    SweepConfig,
    WindowConfig,
)

if TYPE_CHECKING:
    import jax
    import numpy as np

inf = math.inf


# --- the schema -----------------------------------------------------------------------------------


_ARRAY_OPTICS = (
    "spacecraft.array.alpha_net",
    "spacecraft.array.eps_front",
    "spacecraft.array.eps_rear",
)


def _T_C_at(cfg, r_AU: float) -> float:
    """degC of the arrays at r_AU (AU), by their optics (model/thermal.py)."""
    ar = array_of(cfg)
    return celsius(T_of_r(float(r_AU), ar.alpha_net, ar.eps_front, ar.eps_rear))


def _hard(cfg) -> bool:
    return str(_lookup(cfg, "spacecraft.array.limit")) == "hard"


def _from_T(cfg) -> bool:
    """r_SOM follows r(T_max): the one rule, adapters.r_SOM_follows_limit (only asked while
    spacecraft.array.T_max_C is being checked, so set)."""
    return r_SOM_follows_limit(cfg)


def _T_max_lo_C(cfg) -> float:
    """Lowest T_max (degC, exclusive): above 0 K; under limit=hard r(T_max) inside r_jupiter_AU
    (it is the target perihelion) or, with mission.r_SOM_from_T=false, inside mission.r_SOM."""
    if not _hard(cfg):
        return ABS_ZERO_C
    return _T_C_at(cfg, cfg.mission.r_jupiter_AU if _from_T(cfg) else cfg.mission.r_SOM)


def _T_max_hi_C(cfg) -> float:
    """Highest T_max (degC, exclusive): under limit=hard with r_SOM = r(T_max),
    r(T_max) outside the sun dive."""
    return _T_C_at(cfg, cfg.mission.r_sundive_AU) if _hard(cfg) and _from_T(cfg) else inf


def _T_max_note(cfg) -> str:
    if not _hard(cfg):
        return f"(degC, above absolute zero {ABS_ZERO_C} degC)"
    if _from_T(cfg):
        return (
            "(degC; limit=hard sets r_SOM = r(T_max), which must lie between "
            "mission.r_sundive_AU and mission.r_jupiter_AU)"
        )
    return (
        "(degC; limit=hard with mission.r_SOM set or mission.r_SOM_from_T=false: r(T_max) "
        f"inside mission.r_SOM={cfg.mission.r_SOM})"
    )


_T_MAX_REFS = (
    ("spacecraft.array.limit",)
    + _ARRAY_OPTICS
    + ("mission.r_SOM", "mission.r_jupiter_AU", "mission.r_sundive_AU")
)


@dataclass
class ArrayConfig:
    """The solar arrays' temperature limit (radiative equilibrium, sombrero_jax/model/thermal.py):
    alpha_net I0 / r^2 = (eps_front + eps_rear) sigma T^4 sets r(T_max), inside which the arrays
    would exceed T_max. The defaults are the paper's symmetric case alpha_net = eps_front =
    eps_rear: only the ratio alpha_net / (eps_front + eps_rear) enters, so any common value gives
    r(400 degC) = 0.242 AU; 0.9 is a typical infrared emissivity of a cover-glass front and a black
    rear coating, and keeps a one-sided variant (eps_rear=0) at the same alpha_net / eps_front = 1
    (0.342 AU)."""

    # degC, the arrays' temperature limit; null = no limit (the published model)
    T_max_C: Optional[float] = bounded(
        None, Derived(_T_max_lo_C, _T_MAX_REFS), Derived(_T_max_hi_C, _T_MAX_REFS), note=_T_max_note
    )
    alpha_net: float = bounded(
        ALPHA_NET_DEFAULT, 0.0, 1.0, hi_incl=True
    )  # absorbed share of I0, less the electricity
    eps_front: float = bounded(EPS_DEFAULT, 0.0, 1.0, hi_incl=True)  # emissivity of the sunlit side
    eps_rear: float = bounded(
        EPS_DEFAULT, 0.0, 1.0, lo_incl=True, hi_incl=True
    )  # rear side; 0 = does not emit
    # inside r(T_max): hard = infeasible (fitness 0; the target r_SOM becomes r(T_max)) | tilt = the
    # arrays are tilted off the Sun, held at T_max, and the power stays at P(r(T_max))
    limit: str = choice("hard", LIMITS)


@dataclass
class SpacecraftConfig:
    # W/kg, specific power of arrays + PPU at 1 AU (defaults: the published design point)
    alpha_EPS: float = bounded(PUBLISHED_DESIGN.alpha_EPS_W_per_kg, 0.0, inf)
    mu_s: float = bounded(PUBLISHED_DESIGN.mu_s, 0.0, 1.0, lo_incl=True)  # structure fraction of m0
    kappa: float = bounded(
        1.5, 0.0, 10.0, lo_incl=True
    )  # effective exponent of P(r) = P0 (1 AU / r)^kappa
    isp: float = bounded(6000.0, 0.0, inf)  # s
    eta: float = bounded(0.75, 0.0, 1.0, hi_incl=True)  # thruster efficiency
    p_cap: Optional[float] = bounded(None, 0.0, inf)  # W, cap on processed power; null = no cap
    array: ArrayConfig = field(default_factory=ArrayConfig)  # the arrays' temperature limit


@dataclass
class LauncherConfig:
    m0_max: float = bounded(15189.0, 0.0, inf)  # kg, launch mass at C3 = 0
    gamma: float = bounded(0.02165, 0.0, inf, lo_incl=True)  # s^2/km^2, m0 = m0_max exp(-gamma C3)


def _band_lo(cfg) -> float:
    return band_of(cfg, thermal=False)[0]


def _band_hi(cfg) -> float:
    return band_of(cfg, thermal=False)[1]


# the effective target perihelion (AU): mission.r_SOM, or r(T_max) under a hard array limit
_R_SOM_REFS = (
    "mission.r_SOM",
    "spacecraft.array.T_max_C",
    "spacecraft.array.limit",
) + _ARRAY_OPTICS
R_SOM = Derived(r_SOM_of, _R_SOM_REFS)


@dataclass
class MissionConfig:
    # AU, targeted perihelion of the solar Oberth manoeuvre
    # (under spacecraft.array.limit=hard: r(T_max))
    r_SOM: float = bounded(
        PUBLISHED_DESIGN.r_SOM_AU, "mission.r_sundive_AU", "mission.r_jupiter_AU"
    )
    # with spacecraft.array.T_max_C set and limit=hard, target r_SOM = r(T_max) unless mission.r_SOM
    # is set; false: target mission.r_SOM (also at its default), which must lie outside r(T_max)
    r_SOM_from_T: bool = True
    t_thrust: float = bounded(141_912_000.0, 0.0, inf)  # s, length of the thrust phase (4.5 yr)
    # yr, time allowed to reach r_target_AU
    t_target_yr: float = bounded(PUBLISHED_DESIGN.t_target_yr, 0.0, inf)
    r_target_AU: float = bounded(200.0, "mission.r_jupiter_AU", inf)  # AU
    flyby: bool = False  # model the Jupiter gravity assist at 5.2 AU
    r_jupiter_AU: float = bounded(5.2, 1.0, inf)  # AU, terminal event radius and flyby radius
    r_sundive_AU: float = bounded(0.15, 0.0, 1.0)  # AU, terminal event: failed (sun dive)
    flyby_rp_RJ: float = bounded(1.34, 1.0, inf, lo_incl=True)  # flyby periapsis in Jupiter radii
    # fitness stage 1 passes when r_min_lo < r_min < r_min_hi (AU); null = the published
    # 0.25 / 0.70, widened to r_SOM - 0.05 / r_SOM + 0.2 when r_SOM lies near or outside them
    # (checked as the effective window around the effective r_SOM, adapters.band_of, so also when
    # null; under a hard array limit the lower edge is raised to r(T_max) after this check)
    r_min_lo_AU: Optional[float] = bounded(
        None, 0.0, R_SOM, value=_band_lo, after=("mission.r_min_tol_AU",)
    )
    r_min_hi_AU: Optional[float] = bounded(
        None, R_SOM, "mission.r_jupiter_AU", value=_band_hi, after=("mission.r_min_tol_AU",)
    )
    # if set, the window is r_SOM -/+ r_min_tol_AU (holds the perihelion in r_SOM sweeps)
    r_min_tol_AU: Optional[float] = bounded(
        None,
        0.0,
        Derived(
            lambda cfg: r_SOM_of(cfg) - float(cfg.mission.r_sundive_AU),
            _R_SOM_REFS + ("mission.r_sundive_AU",),
        ),
    )

    # --- the real sky (model/sky.py) ---
    # ideal: the published model (Earth at (1, 0) AU, Jupiter wherever the craft crosses 5.2 AU);
    # real: launch from Earth's DE421 state at initial.launch_date (or a launch-day gene within
    # mission.launch_window), the flyby where the craft enters Jupiter's real SOI
    sky: str = choice("ideal", SKIES)
    # [start, end] ISO dates / date-times (TDB) of the launch window: with initial.launch_date
    # null the launch day is a gene within it (sky=real)
    launch_window: Optional[list[str]] = None
    # sky=real JGA: the flyby periapsis is a gene in [flyby_rp_min_RJ, flyby_rp_max_RJ] (R_J)
    flyby_rp_min_RJ: float = bounded(1.34, 1.1, inf, lo_incl=True)
    flyby_rp_max_RJ: float = bounded(50.0, "mission.flyby_rp_min_RJ", inf, hi_incl=True)
    r_soi_AU: float = bounded(0.32, 0.0, 2.0, hi_incl=True)  # AU, Jupiter's sphere of influence
    # yr, sky=real JGA: the coast after the thrust phase is searched for the encounter up to this
    # time after the launch (>= mission.t_thrust)
    t_encounter_max_yr: float = bounded(10.0, 0.0, 30.0, hi_incl=True)
    # deg, sky=real: target ecliptic longitude of the exit asymptote (null = no constraint); an
    # exit more than exit_cone_deg from it scores below every feasible trajectory inside
    exit_longitude_deg: Optional[float] = bounded(None, 0.0, 360.0, lo_incl=True)
    # deg; under mission.dynamics=3d the 3D angle from the asymptote to the cone's axis
    # (exit_longitude_deg, exit_latitude_deg), under planar the difference in longitude
    exit_cone_deg: float = bounded(30.0, 0.0, 180.0, hi_incl=True)

    # --- the 3D dynamics (model/dynamics3d.py, model/space.py; docs/design/dynamics-3d.md) ---
    # planar: the published model, every orbit in the ecliptic; 3d: the state has z and v_z, the
    # controller a third output (the out-of-plane thrust angle), the genome a launch-declination
    # gene (and under sky=real the flyby's B-plane angle in place of its side). The fields below
    # are 3d-only: under planar a value other than the default is refused
    dynamics: str = choice("planar", DYNAMICS)
    # deg, the launch declination gene's bound: the launch excess at most this far out of Earth's
    # orbit plane
    launch_dec_max_deg: float = bounded(30.0, 0.0, 90.0, hi_incl=True)
    # deg, sky=real JGA: the B-plane angle gene (0 = the planar side +1, 180 = side -1; +90 aims
    # south of the approach and turns v_inf north) lies in [flyby_bplane_min_deg, max]
    flyby_bplane_min_deg: float = bounded(-180.0, -180.0, 180.0, lo_incl=True)
    flyby_bplane_max_deg: float = bounded(
        180.0, "mission.flyby_bplane_min_deg", 180.0, hi_incl=True
    )
    # deg, ecliptic latitude of the exit cone's axis (with exit_longitude_deg; the default is the
    # heliosphere's nose)
    exit_latitude_deg: float = bounded(NOSE_LAT_DEG, -90.0, 90.0, lo_incl=True, hi_incl=True)


@dataclass
class CutoffConfig:
    """Thrust is off when any of these holds (MODEL.md section 2)."""

    r_max_AU: float = bounded(5.2, 0.0, inf)  # no thrust beyond this radius
    m_min_kg: float = bounded(
        250.0, 0.0, inf, lo_incl=True
    )  # remaining payload + propellant floor, kg
    m_min_frac: float = bounded(0.1, 0.0, 1.0, lo_incl=True)  # ... and floor as a fraction of m0
    p_min_frac: float = bounded(
        0.01, 0.0, 1.0, lo_incl=True
    )  # no thrust when P(r) < p_min_frac * P(r_SOM)


@dataclass
class InitialConfig:
    """Launch conditions; null = taken from the genome (and evolved by the optimiser).

    The same ranges bound genome genes 0-2 where these are null (validate_launch_genes).
    """

    c3: Optional[float] = bounded(
        None, *LAUNCH_GENE_BOUNDS[0], lo_incl=True, gene=(0, "C3, km^2/s^2")
    )
    launch_angle: Optional[float] = bounded(
        None, *LAUNCH_GENE_BOUNDS[1], lo_incl=True, hi_incl=True, gene=(1, "launch angle, rad")
    )
    # payload + propellant fraction of m0
    mu_pp: Optional[float] = bounded(None, 0.0, "1.0 - spacecraft.mu_s", gene=(2, "mu_pp"))
    # mission.sky=real: ISO date or date-time, TDB (a bare date is 00:00); null = a launch-day gene
    # within mission.launch_window
    launch_date: Optional[str] = None
    # mission.sky=real JGA: the flyby periapsis (R_J, in mission.flyby_rp_min_RJ .. flyby_rp_max_RJ)
    # and turn side (+1 turns v_inf counter-clockwise, -1 clockwise); null = evolved genes
    flyby_rp_RJ: Optional[float] = bounded(
        None, "mission.flyby_rp_min_RJ", "mission.flyby_rp_max_RJ", lo_incl=True, hi_incl=True
    )
    flyby_side: Optional[int] = integer(None, -1, max=1, note="(+1 or -1; 0 is refused)")
    # mission.dynamics=3d: the launch declination (deg, the launch excess out of Earth's orbit
    # plane, + towards its north normal); null = a gene within +-mission.launch_dec_max_deg
    launch_dec_deg: Optional[float] = bounded(
        None,
        "0.0 - mission.launch_dec_max_deg",
        "mission.launch_dec_max_deg",
        lo_incl=True,
        hi_incl=True,
        note="(deg, within +-mission.launch_dec_max_deg)",
    )
    # mission.dynamics=3d, sky=real: the launcher's limit on the declination of the launch
    # asymptote in Earth's equatorial frame (deg; |DLA| above it is infeasible); null = no limit
    dla_max_deg: Optional[float] = bounded(None, 0.0, 90.0, hi_incl=True)
    # mission.dynamics=3d, sky=real JGA: the flyby's B-plane angle (deg, within
    # mission.flyby_bplane_min_deg .. max; replaces flyby_side: +1 = 0, -1 = 180); null = a gene
    flyby_bplane_deg: Optional[float] = bounded(
        None,
        "mission.flyby_bplane_min_deg",
        "mission.flyby_bplane_max_deg",
        lo_incl=True,
        hi_incl=True,
        note="(deg, within mission.flyby_bplane_min_deg .. mission.flyby_bplane_max_deg)",
    )


@dataclass
class ControllerConfig:
    hidden_width: int = integer(20, 1)
    n_hidden_layers: int = integer(0, 0)
    # the network's inputs: "published" (r, polar angle, flight-path angle, |v|), "phasing" (those
    # and sin, cos of Jupiter's longitude minus the craft's polar angle; mission.sky=real only)
    inputs: str = choice("published", tuple(INPUT_SETS), joined=True)


class IntegerOrAuto(Integer):
    """An integer ``>= min`` or "auto" (solve/devices.py resolves it for the backend)."""

    def allowed(self) -> str:
        return f"an integer >= {self.min} or {AUTO!r} {self.note}".rstrip()

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        return None if value == AUTO else super().check(path, value, cfg)


def _auto(note: str) -> Any:
    """solver.lanes / solver.bucket: "auto" (the default) or an integer >= 1."""
    spec = IntegerOrAuto(1, note=note)
    return field(default=AUTO, metadata={**integer(1, 1).metadata, CHECK: spec})


@dataclass
class SolverConfig:
    """Dopri5 + PID on the scaled state (AU, v_E, TU, m0)."""

    rtol: float = bounded(1e-9, 0.0, 1e-2)
    atol: float = bounded(1e-9, 0.0, 1e-2)
    max_steps: int = integer(20000, 16)
    n_save: int = integer(512, 16)  # save points of the thrust phase for the r(t) filter
    dense_points: int = integer(4000, 16)  # save points of the reported trajectory
    # lane-pool Dopri5 + vectorised RHS (same method); false = MODEL.md's vmap(diffeqsolve)
    fast: bool = True
    # fast path: the widest lane pool per device (solve/batch.py pool_width; auto: devices.py)
    lanes: Union[int, str] = _auto(f"(auto: {CPU.lanes} per CPU device, {GPU.lanes} per GPU)")
    devices: int = integer(0, 0, note="(devices a population is split over; 0 = all: CPU or GPU)")
    # genomes per compiled call: any population is padded to buckets, one compile per process
    # (padding rows cost no integration; solver.fast=false: chunks of <= 32). auto: 1024 on a CPU,
    # lanes x devices on a GPU, or a portfolio's generation (256) where that is smaller
    bucket: Union[int, str] = _auto(f"(auto: {CPU.bucket} on a CPU, lanes x devices on a GPU)")


CASES = ("direct", "jga")  # conf/case/<case>.yaml
# what `mode=` runs: the single list of modes (the CLI's dispatch table is keyed by these names)
MODES = ("simulate", "optimize", "sensitivity", "refine", "window", "pareto")


@dataclass
class Config:
    case: Optional[str] = choice(None, CASES)
    mode: str = choice("optimize", MODES)  # = conf/config.yaml's default
    genome: Optional[str] = None
    seed: int = unbounded(0, "any integer PRNG seed")
    spacecraft: SpacecraftConfig = field(default_factory=SpacecraftConfig)
    launcher: LauncherConfig = field(default_factory=LauncherConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)
    cutoffs: CutoffConfig = field(default_factory=CutoffConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    resume: Optional[str] = None  # optimize, pareto: path of a run dir to continue
    checkpoint_every: int = integer(
        10, 1, note="(generations between checkpoints)"
    )  # optimize, pareto: generations
    evolution: EvolutionConfig = field(default_factory=EvolutionConfig)
    init: InitConfig = field(default_factory=InitConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    sensitivity: SensitivityConfig = field(default_factory=SensitivityConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    window: WindowConfig = field(default_factory=WindowConfig)
    pareto: ParetoConfig = field(default_factory=ParetoConfig)


def _mode(cfg) -> str:
    mode = _lookup(cfg, "mode")
    return Config.mode if mode is _MISSING else str(mode)  # absent: the schema's default


def _optimising(cfg) -> bool:
    """The modes that run the optimiser (app/modes/optimize.py; mode=window runs it on its
    effective config, app/modes/window.py)."""
    return _mode(cfg) in ("optimize", "window")


def _refining(cfg) -> bool:
    """Whether the refinement (refine.*, app/modes/refine.py) runs: mode=refine, or mode=optimize
    with its refinement stage (refine.top_k > 0) or its memetic polish
    (evolution.memetic.every_evals > 0)."""
    if _mode(cfg) == "refine":
        return True
    top_k, every = _lookup(cfg, "refine.top_k"), _lookup(cfg, "evolution.memetic.every_evals")
    stage = top_k is not _MISSING and int(top_k or 0) > 0
    polish = every is not _MISSING and int(every or 0) > 0
    return _mode(cfg) == "optimize" and (stage or polish)


def _screening(cfg) -> bool:
    """The modes that rank at the screening tolerances (evolution.screen_*): the optimiser's and
    mode=pareto."""
    return _optimising(cfg) or _mode(cfg) == "pareto"


# the sections (and top-level fields) that only some modes read (app/modes/*.py, dispatched by
# cli.MODE_DRIVERS) -> whether a config's mode reads them: their declarations and rules are
# checked only then, so that simulating or evaluating a genome never fails over the optimiser's
# settings. The default mode is optimize (conf/config.yaml), so load_config("direct") checks them.
USED_BY = {
    "evolution": _optimising,
    "init": _optimising,
    "sweep": lambda cfg: _mode(cfg) == "optimize",  # the warm start (window clears it)
    "refine": _refining,
    "refine.top_k": lambda cfg: _mode(cfg) == "optimize",  # whether its refinement stage runs
    "sensitivity": lambda cfg: _mode(cfg) == "sensitivity",
    "window": lambda cfg: _mode(cfg) == "window",
    # mode=pareto: its section, the checkpoints and the optimiser's screening tolerances
    "pareto": lambda cfg: _mode(cfg) == "pareto",
    # the front point a replay simulates (checked under mode=pareto too, which ignores it)
    "pareto.index": lambda cfg: _mode(cfg) in ("simulate", "pareto"),
    "checkpoint_every": lambda cfg: _optimising(cfg) or _mode(cfg) == "pareto",
    "evolution.screen_rtol": _screening,
    "evolution.screen_atol": _screening,
    "evolution.screen_r_margin_AU": _screening,
}


@rule(Config)
def _refine_band_not_empty(cfg, prefix: str) -> None:
    """The refinement's r_min band (AU), the mission's narrowed by refine.r_min_lo_AU / r_min_hi_AU,
    is not empty."""
    rf = _lookup(cfg, "refine")
    if rf is _MISSING or _lookup(cfg, "mission") is _MISSING:
        return
    if not _refining(cfg):  # the band only exists while refining
        return
    m_lo, m_hi = band_of(cfg)
    r_lo, r_hi = _lookup(rf, "r_min_lo_AU"), _lookup(rf, "r_min_hi_AU")
    lo = m_lo if r_lo is None or r_lo is _MISSING else max(m_lo, float(r_lo))
    hi = m_hi if r_hi is None or r_hi is _MISSING else min(m_hi, float(r_hi))
    if lo >= hi:
        raise ConfigError(
            f"{prefix}refine.r_min_lo_AU / r_min_hi_AU: the band ({lo}, {hi}) inside the mission's "
            f"({m_lo}, {m_hi}) is empty"
        )


@rule(Config)
def _window_is_runnable(cfg, prefix: str) -> None:
    """mode=window maps launch dates of the real sky: mission.sky=real, no fixed
    initial.launch_date, a mission.launch_window, no memetic polish (its genomes would leave their
    dates)."""
    if _lookup(cfg, "mode") != "window":
        return
    mi, ini = cfg.mission, cfg.initial
    if mi.sky != "real":
        _fail(f"{prefix}mission.sky", mi.sky, "real under mode=window (the map is of launch dates)")
    if ini.launch_date is not None:
        _fail(
            f"{prefix}initial.launch_date",
            ini.launch_date,
            "null under mode=window (the dates come from mission.launch_window and "
            "window.step_days)",
        )
    if mi.launch_window is None:
        _fail(
            f"{prefix}mission.launch_window",
            None,
            "[start, end] (ISO dates, TDB) under mode=window, e.g. [2030-01-01,2034-12-31]",
        )
    if int(cfg.evolution.memetic.every_evals) > 0:
        _fail(
            f"{prefix}evolution.memetic.every_evals",
            cfg.evolution.memetic.every_evals,
            "0 under mode=window (a polished genome would leave its launch date)",
        )


def _default_of(path: str) -> Any:
    """The schema's default of a dotted field path (e.g. "mission.launch_dec_max_deg")."""
    cls, *names = (Config, *path.split("."))
    for name in names[:-1]:
        cls = next(f for f in dataclasses.fields(cls) if f.name == name).default_factory
    return next(f for f in dataclasses.fields(cls) if f.name == names[-1]).default


# the settings that only mission.dynamics=3d reads (under planar each must keep its default)
SPACE_ONLY = (
    "mission.launch_dec_max_deg",
    "mission.flyby_bplane_min_deg",
    "mission.flyby_bplane_max_deg",
    "mission.exit_latitude_deg",
    "initial.launch_dec_deg",
    "initial.dla_max_deg",
    "initial.flyby_bplane_deg",
)


@rule(Config)
def _dynamics_is_consistent(cfg, prefix: str) -> None:
    """Under mission.dynamics=planar the 3d-only settings keep their defaults; under 3d the
    flyby's turn is the B-plane angle (initial.flyby_bplane_deg), not initial.flyby_side."""
    dyn = _lookup(cfg, "mission.dynamics")
    if dyn is _MISSING:
        return
    if dyn != "3d":
        for path in SPACE_ONLY:
            v, default = _lookup(cfg, path), _default_of(path)
            if (
                v is _MISSING
                or v == default
                or (v is not None and default is not None and float(v) == float(default))
            ):
                continue
            _fail(
                f"{prefix}mission.dynamics",
                dyn,
                f"'3d' where {path} is set ({path}={v!r} is a setting of the 3D dynamics: set "
                f"mission.dynamics=3d, or {path}={'null' if default is None else default} for "
                "the planar model)",
            )
        return
    side = _lookup(cfg, "initial.flyby_side")
    if side not in (None, _MISSING):
        _fail(
            f"{prefix}initial.flyby_side",
            side,
            "null under mission.dynamics=3d (the flyby's turn is its B-plane angle: set "
            "initial.flyby_bplane_deg, 0 for side +1 or 180 for side -1, or leave it null for a "
            "gene)",
        )


@rule(Config)
def _real_sky_is_consistent(cfg, prefix: str) -> None:
    """mission.sky=real needs a launch date or window inside the ephemeris (the whole horizon);
    the real-sky fields are refused under sky=ideal."""
    mi, ini = _lookup(cfg, "mission"), _lookup(cfg, "initial")
    if mi is _MISSING or ini is _MISSING or _lookup(mi, "sky") is _MISSING:
        return
    date, window = _lookup(ini, "launch_date"), _lookup(mi, "launch_window")
    date = None if date is _MISSING else date
    window = None if window is _MISSING else window
    if mi.sky != "real":
        for path, v in (
            ("initial.launch_date", date),
            ("mission.launch_window", window),
            ("mission.exit_longitude_deg", mi.exit_longitude_deg),
            ("initial.flyby_rp_RJ", _lookup(ini, "flyby_rp_RJ")),
            ("initial.flyby_side", _lookup(ini, "flyby_side")),
            ("initial.flyby_bplane_deg", _lookup(ini, "flyby_bplane_deg")),
            ("initial.dla_max_deg", _lookup(ini, "dla_max_deg")),
        ):
            if v not in (None, _MISSING):
                _fail(
                    f"{prefix}mission.sky",
                    mi.sky,
                    f"'real' where {path} is set ({path}={v!r}: set mission.sky=real, or "
                    f"{path}=null for the published sky=ideal)",
                )
        return
    jds = real_sky_dates(cfg, prefix)
    if _lookup(ini, "flyby_side") == 0:
        _fail(f"{prefix}initial.flyby_side", 0, "+1 (counter-clockwise), -1 (clockwise) or null")
    for name in ("flyby_rp_RJ", "flyby_side", "flyby_bplane_deg"):
        v = _lookup(ini, name)
        if not bool(mi.flyby) and v not in (None, _MISSING):
            _fail(
                f"{prefix}initial.{name}",
                v,
                "null without a flyby (mission.flyby=false: the direct case has no flyby genes)",
            )
    if bool(mi.flyby) and float(mi.t_encounter_max_yr) * YEAR_S < float(mi.t_thrust):
        _fail(
            f"{prefix}mission.t_encounter_max_yr",
            mi.t_encounter_max_yr,
            f">= mission.t_thrust = {float(mi.t_thrust) / YEAR_S:.4g} yr",
        )
    lo, hi = ephemeris_span()
    horizon = max(float(mi.t_thrust), float(mi.t_encounter_max_yr) * YEAR_S if mi.flyby else 0.0)
    last = jds[1] + horizon / 86400.0
    if jds[0] < lo or last > hi:
        path = "initial.launch_date" if date is not None else "mission.launch_window"
        _fail(
            f"{prefix}{path}",
            date if date is not None else list(window),
            f"launch dates from {jd_tdb_to_iso(lo)} to {jd_tdb_to_iso(hi - horizon / 86400.0)} "
            f"TDB (the DE421 excerpt covers {jd_tdb_to_iso(lo)} .. {jd_tdb_to_iso(hi)}, and the "
            f"trajectory's {horizon / YEAR_S:.3g} yr horizon must lie inside it)",
        )


@rule(Config)
def _phasing_needs_the_real_sky(cfg, prefix: str) -> None:
    """controller.inputs=phasing reads Jupiter's real longitude: mission.sky=real only."""
    inputs, sky = _lookup(cfg, "controller.inputs"), _lookup(cfg, "mission.sky")
    if inputs == "phasing" and sky is not _MISSING and sky != "real":
        _fail(
            f"{prefix}controller.inputs",
            inputs,
            f"'published' under mission.sky={sky} ('phasing' reads Jupiter's ephemeris longitude: "
            "set mission.sky=real with a launch date or window, or controller.inputs=published)",
        )


def real_sky_dates(cfg, prefix: str = "") -> tuple[float, float]:
    """(first, last) launch JD TDB of a sky=real config: the launch date twice, or the window."""
    date, window = cfg.initial.launch_date, cfg.mission.launch_window
    if date is not None:
        return (_parse_date(f"{prefix}initial.launch_date", date),) * 2
    if window is None:
        _fail(
            f"{prefix}initial.launch_date",
            None,
            "an ISO date (TDB) under mission.sky=real, or set mission.launch_window=[start, end]",
        )
    if len(window) != 2:
        _fail(f"{prefix}mission.launch_window", list(window), "[start, end] (two ISO dates, TDB)")
    a = _parse_date(f"{prefix}mission.launch_window[0]", window[0])
    b = _parse_date(f"{prefix}mission.launch_window[1]", window[1])
    if b < a:
        _fail(f"{prefix}mission.launch_window", list(window), "[start, end] with end >= start")
    return a, b


def _parse_date(path: str, value: Any) -> float:
    try:
        return iso_to_jd_tdb(str(value))
    except ValueError as exc:
        _fail(path, value, f"an ISO 8601 date or date-time in TDB, e.g. 2031-03-01 ({exc})")
        raise  # unreachable: _fail raises


def register_configs() -> None:
    """Register the structured schema so that conf/config.yaml is type-checked."""
    cs = ConfigStore.instance()
    cs.store(name="sombrero_schema", node=Config)


# --- validation: walks the declarations above ----------------------------------------------------


_DECLARED, _SECTIONS = walk(Config)
_CHECKS = ordered(_DECLARED)
FIELDS: dict[str, Declared] = {d.path: d for d in _DECLARED}  # dotted path -> declaration


def validate(cfg: DictConfig | Any) -> None:
    """Check every declared field of a composed config that its mode reads (:data:`USED_BY`)
    against its declaration, then the rules; raise ConfigError naming the field.

    Sections or fields absent from ``cfg`` (e.g. the saved config of an older run) are skipped.
    """
    check_config(cfg, _CHECKS, _SECTIONS, USED_BY)


def to_container(cfg: DictConfig) -> dict:
    return OmegaConf.to_container(cfg, resolve=True)


def dotted_items(d: dict, prefix: str = "") -> dict:
    """A nested dict flattened to dotted keys, ``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (in order;
    every value that is not a dict is kept, under ``prefix`` + its dotted path)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(dotted_items(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def load_config(case: str | None = "direct", overrides: list[str] | None = None) -> DictConfig:
    """Compose the same hydra config the CLI uses,
    e.g. ``load_config("jga", ["spacecraft.alpha_EPS=150"])``.

    Raises ConfigError for an unknown case or an invalid value of a setting that the config's mode
    reads (:data:`USED_BY`). The mode is conf/config.yaml's default, optimize, unless the
    overrides set ``mode=``: ``load_config("direct")`` checks the optimiser's settings,
    ``load_config("direct", ["mode=simulate", ...])`` does not.
    """
    check_declared(FIELDS["case"], case, None)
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


# the project's best-known genome of each case at the published design point, any launch genes
# (conf/genomes/README.md): the main command's best run, and the JGA case's default's best run
BEST_GENOMES = {"direct": "free_direct.json", "jga": "portfolio_jga.json"}


def best_genome_path(case: str) -> Path:
    return CONF_DIR / "genomes" / BEST_GENOMES[case]


def resolve_genome_path(cfg: DictConfig, value: str | None = None) -> Path:
    """The genome file to hot-start: `genome=`
    (absolute, cwd- or conf-relative) or the published one."""
    v = cfg.genome if value is None else value
    if v is None:
        if cfg.case is None:
            _fail("case", None, f"one of {CASES} (use +case=direct or +case=jga)")
        return published_genome_path(cfg.case)
    p = Path(str(v)).expanduser()
    for cand in (p, CONF_DIR / p, CONF_DIR / "genomes" / p):
        if cand.is_file():
            return cand.resolve()
    raise ConfigError(
        f"genome={str(v)!r}: no such file (looked in the working directory and {CONF_DIR})"
    )


_GENES = tuple(sorted((d for d in _DECLARED if d.gene is not None), key=lambda d: d.gene[0]))


def validate_launch_genes(
    cfg: DictConfig, genome: np.ndarray | jax.Array, *, source: str = "genome"
) -> None:
    """Check a genome file's C3 / launch angle / mu_pp genes where the config does not fix them.

    The ranges are those of initial.c3 / initial.launch_angle / initial.mu_pp (the fields with a
    ``gene``).
    """
    for d in _GENES:
        if _lookup(cfg, d.path) is not None:
            continue  # the config fixes this launch condition: the gene is not used
        index, label = d.gene
        refs = "; ".join(f"{p}={_lookup(cfg, p)}" for p in d.spec.refs())
        label = f"{label}; {refs}" if refs else label
        d.spec.check(f"{source} gene {index} ({label})", float(genome[index]), cfg)
