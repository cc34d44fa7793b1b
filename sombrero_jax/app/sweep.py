"""Re-optimised parameter sweeps (hydra multirun): the warm-start genome of each job.

Each job of e.g. ``python -m sombrero_jax.run -m +case=direct mode=optimize
spacecraft.alpha_EPS=200,150,100 sweep.warm_start=sweep`` re-optimises at its
own parameters. Its first population is seeded from the nearest available
optimum: a ``best_genome.json`` of a finished job whose sweep point
(alpha_EPS, mu_s, r_SOM, t_target_yr, r_limit) is closest, or the origin genome
(``sweep.origin``: the case's published genome, or its best-known one), which counts as an
optimum at the published design point. r_SOM is the effective target
(r(T_max) under a hard array limit) and r_limit = max(r(T_max), r_SOM) the radius inside
which the arrays' temperature limit acts (r_SOM without one).

Distance: sqrt(sum(((p_i - q_i) / scale_i)^2)) with the ``sweep.scale_*`` fields.

Jobs of one process (hydra's basic launcher; each joblib worker) share JAX's
compile cache: every swept number is a traced parameter, so only the first job
with a given population size / controller layout compiles.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ..model.reference import CONVERGED, PUBLISHED_DESIGN
from .adapters import array_of, layout_of, r_SOM_of
from .files import planar_layout
from .schema import (
    CASES,
    ConfigError,
    best_genome_path,
    published_genome_path,
    resolve_genome_path,
)

GENOME_FILE = "best_genome.json"


def limit_excess_AU(cfg: DictConfig) -> float:
    """max(r(T_max) - r_SOM, 0) (AU): how far outside the target perihelion the arrays' temperature
    limit starts to act. 0 without a limit (so the distance between points without one is the
    distance over the other coordinates alone) and where r(T_max) lies inside r_SOM."""
    r_T, r_som = array_of(cfg).r_T_AU, r_SOM_of(cfg)
    return 0.0 if math.isnan(r_T) else max(r_T - r_som, 0.0)


# sweep coordinate -> (its value in a config, sweep.* scale field); units W/kg, -, AU, yr, AU
COORDS = {
    "alpha_EPS": (lambda cfg: OmegaConf.select(cfg, "spacecraft.alpha_EPS"), "scale_alpha_EPS"),
    "mu_s": (lambda cfg: OmegaConf.select(cfg, "spacecraft.mu_s"), "scale_mu_s"),
    "r_SOM": (r_SOM_of, "scale_r_SOM"),
    "t_target_yr": (lambda cfg: OmegaConf.select(cfg, "mission.t_target_yr"), "scale_t_target_yr"),
    "limit_excess": (limit_excess_AU, "scale_r_SOM"),
}
# where the published genomes were optimised, as sweep coordinates (no array temperature limit)
PUBLISHED_POINT = {
    "alpha_EPS": PUBLISHED_DESIGN.alpha_EPS_W_per_kg,
    "mu_s": PUBLISHED_DESIGN.mu_s,
    "r_SOM": PUBLISHED_DESIGN.r_SOM_AU,
    "t_target_yr": PUBLISHED_DESIGN.t_target_yr,
    "limit_excess": 0.0,
}


@dataclass(frozen=True)
class Candidate:
    """A genome that may seed a job, with the sweep point it was optimised at."""

    path: Path
    case: str | None
    point: dict
    fitness: float = math.nan
    n_genes: int | None = None


def point_of(cfg: DictConfig) -> dict[str, float]:
    """The sweep coordinates of a config: alpha_EPS (W/kg), mu_s, r_SOM (AU, effective), t_target_yr
    (yr), r_limit (AU)."""
    try:
        return {name: float(value(cfg)) for name, (value, _) in COORDS.items()}
    except (AttributeError, KeyError) as exc:  # a config without those sections
        raise ValueError(f"no sweep point in this config ({exc})") from None


def distance(p: dict[str, float], q: dict[str, float], scales: dict[str, float]) -> float:
    """Scaled distance between two sweep points
    (dimensionless: each coordinate in units of its scale)."""
    return math.sqrt(sum(((p[k] - q[k]) / scales[k]) ** 2 for k in COORDS))


def scales_of(cfg: DictConfig) -> dict[str, float]:
    """The sweep.scale_* of each coordinate, in the coordinate's units (W/kg, -, AU, yr)."""
    return {name: float(getattr(cfg.sweep, field)) for name, (_, field) in COORDS.items()}


# where a run dir keeps its config: hydra's copy, or the one optimize mode writes for resume
CONFIG_FILES = (".hydra/config.yaml", "optimize_config.yaml")


def dir_config(job: Path) -> DictConfig | None:
    """The config saved in a job dir (the first of CONFIG_FILES there; None if there is none)."""
    for name in CONFIG_FILES:
        if (job / name).is_file():
            return OmegaConf.load(job / name)
    return None


def job_config(genome_path: Path) -> DictConfig | None:
    """The config saved with a job's best_genome.json (None if there is none)."""
    for d in (genome_path.parent, genome_path.parent.parent):
        cfg = dir_config(d)
        if cfg is not None:
            return cfg
    return None


def genome_length(data: dict) -> int | None:
    """Number of genes of a genome file's JSON contents (None if it holds no gene list)."""
    genes = data.get("genome")
    return len(genes) if isinstance(genes, list) else None


def _fitness(genome_path: Path, data: dict) -> float:
    """The job's converged fitness (summary.json), else the screening one stored with the genome."""
    f = None
    s = genome_path.parent / "summary.json"
    if s.is_file():
        try:
            f = json.loads(s.read_text()).get("fitness")
        except json.JSONDecodeError:
            f = None
    if not isinstance(f, (int, float)):
        f = data.get("fitness", data.get("fitness_screen"))
    return float(f) if isinstance(f, (int, float)) else math.nan


def find_candidates(root: str | Path, *, exclude: Path | None = None) -> list[Candidate]:
    """Every readable best_genome.json under root with the sweep point of its job's config.

    Files without a job config (CONFIG_FILES in their dir or its parent) are skipped:
    their sweep point is unknown. ``exclude``: a job dir to leave out (the running job).
    """
    root = Path(root)
    ex = exclude.resolve() if exclude is not None else None
    out = []
    for gp in sorted(root.rglob(GENOME_FILE)):
        if ex is not None and gp.parent.resolve() == ex:
            continue
        jc = job_config(gp)
        if jc is None:
            continue
        try:
            data = json.loads(gp.read_text())
            point = point_of(jc)
        except (json.JSONDecodeError, TypeError, ValueError):
            continue
        out.append(
            Candidate(
                gp, jc.get("case", data.get("case")), point, _fitness(gp, data), genome_length(data)
            )
        )
    return out


def origin_path(cfg: DictConfig) -> Path:
    """The genome file of sweep.origin for cfg.case."""
    o = str(cfg.sweep.origin)
    if o == "published":
        return published_genome_path(cfg.case)
    if o == "best":
        return best_genome_path(cfg.case)
    try:
        return resolve_genome_path(cfg, o)
    except ConfigError:
        raise ConfigError(
            f"sweep.origin={o!r}: no such genome file (allowed 'published', 'best' or a file)"
        ) from None


def nearest(cfg: DictConfig, candidates: list[Candidate]) -> Candidate:
    """The candidate of cfg.case closest to cfg's sweep point; the origin genome (sweep.origin,
    placed at the published design point) unless one is closer.

    Ties go to the fitter candidate, then to the origin.
    """
    here, sc = point_of(cfg), scales_of(cfg)
    layout = layout_of(cfg)
    n_genes = layout.length
    # under mission.dynamics=3d a planar genome also seeds the job (files.load_genome embeds it)
    fits = {n_genes, planar_layout(layout).length}
    path = origin_path(cfg)
    data = json.loads(path.read_text())
    is_published = path.resolve() == published_genome_path(cfg.case).resolve()
    origin = Candidate(
        path,
        cfg.case,
        dict(PUBLISHED_POINT),
        CONVERGED[cfg.case]["fitness"] if is_published else _fitness(path, data),
        genome_length(data),
    )
    pool = [c for c in candidates if c.case == cfg.case and c.n_genes in (None, *fits)]
    if origin.n_genes in fits:
        pool.append(origin)
    if not pool:
        raise ConfigError(
            f"sweep.warm_start={cfg.sweep.warm_start!r}: no genome of case {cfg.case!r} with "
            f"{n_genes} genes (controller layout) to start from"
        )

    def key(c: Candidate):
        f = c.fitness if math.isfinite(c.fitness) else -math.inf
        return (round(distance(here, c.point, sc), 9), -f, c is not origin)

    return min(pool, key=key)


def choose_warm_start(cfg: DictConfig, run_dir: str | Path | None = None) -> Path | None:
    """The genome file that seeds this job's first population, or None for a cold start.

    ``init.genome`` set: that file. Otherwise by ``sweep.warm_start``: null -> None;
    "published" -> the case's published genome; "sweep" -> the nearest finished job of
    this multirun (run_dir's parent) or the origin genome (sweep.origin); a directory -> the
    nearest best_genome.json under it or the origin genome; a file -> that file.
    """
    if cfg.init.genome is not None:
        return resolve_genome_path(cfg, cfg.init.genome)
    ws = cfg.sweep.warm_start
    if ws is None:
        return None
    if cfg.case not in CASES:
        raise ConfigError(
            f"case={cfg.case!r} is invalid: allowed one of {CASES} (sweep.warm_start needs it)"
        )
    ws = str(ws)
    if ws == "published":
        return published_genome_path(cfg.case)
    run = Path(run_dir) if run_dir is not None else None
    if ws == "sweep":
        if run is None:
            raise ConfigError(
                "sweep.warm_start='sweep' needs the job's run dir (inside a hydra multirun)"
            )
        root = run.parent
    else:
        root = Path(ws).expanduser()
        if root.is_file():
            return root.resolve()
        if not root.is_dir():
            raise ConfigError(
                f"sweep.warm_start={ws!r}: no such file or directory "
                "(allowed null, 'published', 'sweep' or a path)"
            )
    return nearest(cfg, find_candidates(root, exclude=run)).path


def describe_choice(cfg: DictConfig, path: Path | None) -> str:
    """One log line: where this job's first population comes from."""
    if path is None:
        return "cold start (random initial population)"
    return f"warm start from {path}"
