"""Typed structured configs (registered with hydra's ConfigStore) and their validation.

Every field here can be overridden on the command line with the same dotted
path, e.g. ``spacecraft.alpha_EPS=150`` or ``mission.r_SOM=0.4``.
Validation runs on the composed config before anything is traced or compiled.

Each field declares its allowed values once, next to the field, with one of the helpers
:func:`bounded` (an interval), :func:`integer`, :func:`choice` (an enumeration) or
:func:`unbounded` (explicitly any value); :func:`validate` walks the dataclasses and checks
the composed config against those declarations.  An interval bound is a number or a
reference to other fields: a dotted path (``"mission.r_sundive_AU"``), a difference of two
terms (``"1.0 - spacecraft.mu_s"``) or a :class:`Derived` value computed from the config (e.g. the
effective r_SOM); a field is checked after the fields it refers to.
The few checks that are not a range of one field are small rules registered with
:func:`rule` right after their dataclass.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import itertools
import math
import typing
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

from ..model.constants import YEAR as YEAR_S
from ..model.ephemeris import iso_to_jd_tdb, jd_tdb_to_iso
from ..model.genome import INPUT_SETS, LAUNCH_GENE_BOUNDS
from ..model.reference import PUBLISHED_DESIGN
from ..model.thermal import ABS_ZERO_C, ALPHA_NET_DEFAULT, EPS_DEFAULT, LIMITS, T_of_r, celsius
from ..search.ranking import RANKINGS
from ..search.refine import OBJECTIVES as REFINE_OBJECTIVES
from ..search.refine import OPTIMIZERS as REFINE_OPTIMIZERS
from ..search.strategy import CMA_INIT_MEANS, EVOSAX_STRATEGIES, RESTARTS, STRATEGIES
from ..solve.static import DEFAULT_BUCKET, DEFAULT_LANES, SKIES
from .adapters import array_of, band_of, r_SOM_follows_limit, r_SOM_of
from .ephemeris_data import ephemeris_span
from .paths import CONF_DIR

if TYPE_CHECKING:
    import jax
    import numpy as np

inf = math.inf


class ConfigError(ValueError):
    """An invalid configuration value: names the field, the value and the allowed range."""


def _fail(path: str, value: Any, allowed: str) -> None:
    raise ConfigError(f"{path}={value!r} is invalid: allowed {allowed}")


# --- declarations of the allowed values ---------------------------------------------------------

CHECK = "check"  # metadata key of a field's declaration (Range | Integer | Choice | Unbounded)
_MISSING = object()


@dataclass(frozen=True)
class Derived:
    """A bound computed from the config, ``fn(cfg) -> number``,
    checked after the fields ``refs``."""

    fn: Callable
    refs: tuple

    def __call__(self, cfg) -> float | None:
        try:
            v = self.fn(cfg)
        except (
            AttributeError,
            KeyError,
        ):  # a section absent from the config: nothing to compare with
            return None
        return None if v is None else float(v)


Bound = typing.Union[
    float, str, Derived
]  # a number, a dotted field path, "a - b" of those, or Derived


def _terms(bound: Bound) -> tuple:
    if isinstance(bound, Derived):
        return (bound,)
    if not isinstance(bound, str):
        return (float(bound),)
    out = []
    for t in bound.split(" - "):
        t = t.strip()
        try:
            out.append(float(t))
        except ValueError:
            out.append(t)
    return tuple(out)


def _resolve(bound: Bound, cfg) -> float | None:
    """The value of a bound in a config; None where a referenced field is null or absent."""
    vals = []
    for t in _terms(bound):
        v = t if isinstance(t, float) else (t(cfg) if isinstance(t, Derived) else _lookup(cfg, t))
        if v is None or v is _MISSING:
            return None
        vals.append(float(v))
    out = vals[0]
    for v in vals[1:]:
        out = out - v
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not math.isnan(value)


class _Spec:
    """What a field's metadata[CHECK] holds: ``check(path, value, cfg)`` raises ConfigError."""

    def refs(self) -> tuple[str, ...]:
        """The fields that this declaration's bounds refer to."""
        return ()


@dataclass(frozen=True)
class Range(_Spec):
    """An interval: ``(lo, hi)``, ``[lo, hi)``, ... (bounds may refer to other fields); ``note``
    (text, or ``cfg -> text``) follows the range in the message."""

    lo: Bound
    hi: Bound
    lo_incl: bool = False
    hi_incl: bool = False
    note: Any = ""

    def refs(self) -> tuple[str, ...]:
        out = []
        for b in (self.lo, self.hi):
            for t in _terms(b):
                out += [t] if isinstance(t, str) else list(t.refs) if isinstance(t, Derived) else []
        return tuple(dict.fromkeys(out))

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        lo, hi = _resolve(self.lo, cfg), _resolve(self.hi, cfg)
        if lo is None or hi is None:
            return  # a referenced field is null / absent: nothing to compare with
        ok = (
            _is_number(value)
            and (value >= lo if self.lo_incl else value > lo)
            and (value <= hi if self.hi_incl else value < hi)
        )
        if not ok:
            note = self.note(cfg) if callable(self.note) else self.note
            interval = f"{'[' if self.lo_incl else '('}{lo}, {hi}{']' if self.hi_incl else ')'}"
            _fail(path, value, f"{interval} {note}" if note else interval)


@dataclass(frozen=True)
class Integer(_Spec):
    """An integer ``>= min`` (and ``<= max`` where given; even where ``even``);
    ``note`` explains it."""

    min: int
    max: Optional[int] = None
    even: bool = False
    note: str = ""

    def allowed(self) -> str:
        if self.max is not None:
            text = f"an integer in [{self.min}, {self.max}]"
        else:
            text = f"an {'even ' if self.even else ''}integer >= {self.min}"
        return f"{text} {self.note}" if self.note else text

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        if (
            isinstance(value, bool)
            or not isinstance(value, int)
            or value < self.min
            or (self.max is not None and value > self.max)
            or (self.even and value % 2)
        ):
            _fail(path, value, self.allowed())


@dataclass(frozen=True)
class Choice(_Spec):
    """One of ``options`` (``joined``: the message lists them comma-separated instead of as a
    tuple)."""

    options: tuple
    joined: bool = False

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        if value not in self.options:
            _fail(path, value, f"one of {', '.join(self.options) if self.joined else self.options}")


@dataclass(frozen=True)
class Unbounded(_Spec):
    """Explicitly any value (``why`` says so), e.g. a PRNG seed."""

    why: str

    def check(self, path: str, value: Any, cfg: DictConfig) -> None:
        return None


def _declared(
    default,
    spec,
    *,
    each: bool = False,
    value: Callable | None = None,
    after: tuple = (),
    gene: tuple | None = None,
):
    md = {CHECK: spec, "each": each, "value": value, "after": tuple(after), "gene": gene}
    if isinstance(default, list):
        return field(default_factory=lambda: list(default), metadata=md)
    return field(default=default, metadata=md)


def bounded(
    default: Any,
    lo: Bound,
    hi: Bound,
    *,
    lo_incl: bool = False,
    hi_incl: bool = False,
    each: bool = False,
    value: Callable | None = None,
    after: tuple = (),
    gene: tuple | None = None,
    note: Any = "",
) -> Any:
    """A number in an interval (null passes where the field is Optional).

    each: the field is a list and every element must lie in the interval; value: ``cfg -> number``,
    the effective value to check instead of the field's own (checked after the fields named in
    ``after``); gene: ``(index, label)`` of the genome gene that this field fixes
    (validate_launch_genes); note: text (or ``cfg -> text``) after the allowed range in the error
    message.
    """
    return _declared(
        default,
        Range(lo, hi, lo_incl, hi_incl, note),
        each=each,
        value=value,
        after=after,
        gene=gene,
    )


def integer(
    default: int, min: int, *, max: int | None = None, even: bool = False, note: str = ""
) -> Any:
    return _declared(default, Integer(min, max, even, note))


def choice(default: Any, options: tuple, *, joined: bool = False) -> Any:
    return _declared(default, Choice(tuple(options), joined))


def unbounded(default: Any, why: str) -> Any:
    return _declared(default, Unbounded(why))


_RULES: dict[type, list[Callable]] = {}


def rule(cls: type) -> Callable[[Callable], Callable]:
    """Register ``fn(section, prefix)``: a check of ``cls`` that is not one field's range
    (runs after the ranges)."""

    def register(fn):
        _RULES.setdefault(cls, []).append(fn)
        return fn

    return register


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

    # --- the real sky (issue 12; model/sky.py) ---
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
    exit_cone_deg: float = bounded(30.0, 0.0, 180.0, hi_incl=True)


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


@dataclass
class ControllerConfig:
    hidden_width: int = integer(20, 1)
    n_hidden_layers: int = integer(0, 0)
    # the network's inputs: "published" (r, polar angle, flight-path angle, |v|), "phasing" (those
    # and sin, cos of Jupiter's longitude minus the craft's polar angle; mission.sky=real only)
    inputs: str = choice("published", tuple(INPUT_SETS), joined=True)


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
    # fast path: most trajectories integrated at once per CPU device (the default bucket's
    # share of a device uses 64; solve/batch.py pool_width)
    lanes: int = integer(DEFAULT_LANES, 1)
    # fast path: CPU devices a population is split over (0 = all; see README Performance)
    devices: int = integer(0, 0, note="(0 = all CPU devices)")
    # genomes per compiled evaluator call: a population of any size is padded to a multiple of
    # it and evaluated bucket by bucket, one compile per process (padding costs no integration
    # on the fast path; a call still pays ~10 ms for the bucket's buffers: 14 ms instead of
    # 1.4 ms for one genome, 64 instead of 55 ms for 128). 1024, measured against 512 and 2048
    # (docs/results.md 7), has the smallest worst case: 2048 is 4-9 % faster at N = 4096 (fewer
    # lane-pool tails) but 3-4 % slower at N = 256-512, 512 is 3-5 % faster at N <= 512 but 9 %
    # slower at N = 4096. The published path (solver.fast=false) evaluates chunks of at most 32
    bucket: int = integer(DEFAULT_BUCKET, 1)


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
    (search/cmaes.py; needs the optional dependency evosax, ``pip install sombrero_jax[cmaes]``)."""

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
    (search/portfolio.py)."""

    instances: int = integer(4, 2, max=64)
    # shares of the budget, increasing; each halves the surviving runs
    halve_at: list[float] = bounded([0.5, 0.75], 0.0, 1.0, each=True)
    # grow the survivors' lambda at each halving so that a generation keeps its size (the same
    # evaluations in fewer, equally wide batches: faster on the wall clock; false = lambda stays)
    regrow: bool = True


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


@rule(WindowConfig)
def _window_genomes_not_blank(wi, prefix: str) -> None:
    for name in ("start_genome", "ideal_genome"):
        v = getattr(wi, name)
        if v is not None and not str(v).strip():
            _fail(f"{prefix}{name}", v, f"one of {WINDOW_GENOMES} or the path of a genome file")


CASES = ("direct", "jga")  # conf/case/<case>.yaml
# what `mode=` runs: the single list of modes (the CLI's dispatch table is keyed by these names)
MODES = ("simulate", "optimize", "sensitivity", "refine", "window")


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
    resume: Optional[str] = None  # optimize: path of a run dir to continue
    checkpoint_every: int = integer(
        10, 1, note="(generations between checkpoints)"
    )  # optimize: generations
    evolution: EvolutionConfig = field(default_factory=EvolutionConfig)
    init: InitConfig = field(default_factory=InitConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    sensitivity: SensitivityConfig = field(default_factory=SensitivityConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    window: WindowConfig = field(default_factory=WindowConfig)


@rule(Config)
def _cmaes_is_installed(cfg, prefix: str) -> None:
    """optimize mode with the cmaes strategy needs the optional dependency evosax."""
    evo = cfg.evolution
    missing = importlib.util.find_spec("evosax") is None
    if cfg.mode == "optimize" and evo.strategy in EVOSAX_STRATEGIES and missing:
        _fail(
            f"{prefix}evolution.strategy",
            evo.strategy,
            f"one of {', '.join(s for s in STRATEGIES if s not in EVOSAX_STRATEGIES)} "
            f"({evo.strategy} needs the optional dependency evosax: "
            "pip install 'sombrero_jax[cmaes]'; or choose another with evolution/strategy=ga)",
        )


@rule(Config)
def _refine_band_not_empty(cfg, prefix: str) -> None:
    """The refinement's r_min band (AU), the mission's narrowed by refine.r_min_lo_AU / r_min_hi_AU,
    is not empty."""
    rf = _lookup(cfg, "refine")
    if rf is _MISSING or _lookup(cfg, "mission") is _MISSING:
        return
    refining = _lookup(cfg, "mode") == "refine" or int(_lookup(rf, "top_k") or 0) > 0
    if not refining:  # the band only exists while refining (mode=refine or refine.top_k > 0)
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
        ):
            if v is not None:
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
    for name in ("flyby_rp_RJ", "flyby_side"):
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


@dataclass(frozen=True)
class Declared:
    """One declared field of the schema: its dotted path and what its metadata says."""

    path: str
    spec: _Spec  # Range | Integer | Choice | Unbounded
    optional: bool  # null passes (the field is Optional)
    each: bool = False
    value: Optional[Callable] = None
    after: tuple = ()
    gene: Optional[tuple] = None

    @property
    def deps(self) -> tuple[str, ...]:
        return tuple(self.spec.refs()) + tuple(self.after)


def _walk(cls: type, prefix: str = ""):
    """(declared fields, (section class, prefix) pairs) of a schema dataclass,
    in declaration order."""
    hints = typing.get_type_hints(cls)
    fields_, sections = [], [(cls, prefix)]
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            sub_fields, sub_sections = _walk(hint, f"{prefix}{f.name}.")
            fields_ += sub_fields
            sections += sub_sections
        elif CHECK in f.metadata:
            md = f.metadata
            optional = type(None) in typing.get_args(hint)
            fields_.append(
                Declared(
                    f"{prefix}{f.name}",
                    md[CHECK],
                    optional,
                    md["each"],
                    md["value"],
                    md["after"],
                    md["gene"],
                )
            )
    return fields_, sections


def _ordered(declared: list[Declared]) -> tuple[Declared, ...]:
    """Declaration order, except that a field comes after every field its bounds refer to."""
    by_path = {d.path: d for d in declared}
    for d in declared:
        unknown = [p for p in d.deps if p not in by_path]
        if unknown:
            raise AssertionError(f"{d.path}: its declaration refers to unknown fields {unknown}")
    depth: dict[str, int] = {}

    def depth_of(path: str, seen: tuple = ()) -> int:
        if path in seen:
            raise AssertionError(f"circular field references: {' -> '.join(seen + (path,))}")
        if path not in depth:
            deps = by_path[path].deps
            depth[path] = 1 + max(depth_of(p, seen + (path,)) for p in deps) if deps else 0
        return depth[path]

    order = {d.path: i for i, d in enumerate(declared)}
    return tuple(sorted(declared, key=lambda d: (depth_of(d.path), order[d.path])))


_DECLARED, _SECTIONS = _walk(Config)
_CHECKS = _ordered(_DECLARED)
FIELDS: dict[str, Declared] = {d.path: d for d in _DECLARED}  # dotted path -> declaration


def _lookup(node, path: str):
    """``node.a.b`` for ``path="a.b"`` in a DictConfig / dict / dataclass; _MISSING where absent."""
    for name in path.split("."):
        if isinstance(node, (DictConfig, dict)):
            if name not in node:
                return _MISSING
            node = node[name]
        else:
            node = getattr(node, name, _MISSING)
            if node is _MISSING:
                return _MISSING
    return node


def _check_declared(d: Declared, value: Any, cfg) -> None:
    if value is None and d.optional:
        return
    if d.each:
        for i, v in enumerate(value):
            d.spec.check(f"{d.path}[{i}]", v, cfg)
    else:
        d.spec.check(d.path, value, cfg)


def validate(cfg: DictConfig | Any) -> None:
    """Check every declared field of a composed config against its declaration; raise ConfigError
    naming it.

    Sections or fields absent from ``cfg`` (e.g. the saved config of an older run) are skipped.
    """
    for d in _CHECKS:
        value = _lookup(cfg, d.path)
        if value is not _MISSING:
            _check_declared(d, value if d.value is None else d.value(cfg), cfg)
    for cls, prefix in _SECTIONS:
        node = _lookup(cfg, prefix[:-1]) if prefix else cfg
        if node is _MISSING:
            continue
        for fn in _RULES.get(cls, ()):
            fn(node, prefix)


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

    Raises ConfigError for an unknown case or an invalid value.
    """

    _check_declared(FIELDS["case"], case, None)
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
