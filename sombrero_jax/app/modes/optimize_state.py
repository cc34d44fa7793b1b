"""optimize mode's run: what a run fixes once (:class:`RunContext`), what each generation changes
(:class:`RunState`) and checkpoint.npz, the file that stores the state (save_checkpoint /
load_checkpoint; the driver is app/modes/optimize.py, mode=window drives it too).
"""

from __future__ import annotations

import io
import math
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax
import numpy as np
from omegaconf import DictConfig, OmegaConf

from ...model.metrics import Metrics
from ...model.params import ModelParams
from ...search import ga as ev
from ...search.strategy import STRATEGIES
from ...solve.static import Static
from ..files import atomic_write
from ..schema import ConfigError, dotted_items, validate
from .fallback import Archive, archive_arrays, archive_from_arrays

CHECKPOINT = "checkpoint.npz"
HISTORY_COLUMNS = (
    "generation",
    "best_J",
    "best_rank",
    "mean_rank",
    "best_payload_kg",
    "feasible_fraction",
    "evals_per_s",
    "p_m",
    "sigma_m",
    "release",
    "elapsed_s",
    "evaluations",
)
# per individual, besides the ranking value the GA keeps: payload (kg) and the published J
N_EXTRA = 2
_CHECKPOINT_VERSION = 3
# besides the strategy's own arrays (Strategy.to_arrays)
_CHECKPOINT_FIELDS = (
    "strategy",
    "generation",
    "best",
    "history",
    "elapsed_s",
    "continuation",
    "hold",
    "evaluations",
    "release",
    "polished_at",
    "version",
)
# what np.load / NpzFile raise on a file that is not (or no longer) a readable .npz
_NPZ_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile)
_ZIP_MAGIC, _NPY_MAGIC = b"PK\x03\x04", b"\x93NUMPY"  # an .npz is a zip archive of .npy files

Evaluator = Callable[[Static, ModelParams, jax.Array], Metrics]


# --- the run's context and state ---------------------------------------------


class RunContext(NamedTuple):
    """What a run fixes once, in setup: the effective config (the saved one when resuming) and
    the typed values derived from it, the run dir and the evaluator."""

    cfg: DictConfig
    run_dir: Path
    spec: ev.GenomeSpec
    static: Static
    params: (
        ModelParams  # screening tolerances, ranked at t_rank; ic_fixed cleared under continuation
    )
    schedule: ev.Schedule
    n: int  # population size
    G: int  # generations
    # the t_target (yr) the GA ranks against: mission.t_target_yr - evolution.screen_t_margin_yr
    t_rank: float
    ranking: str  # evolution.ranking
    time_bonus_kg_per_yr: float
    checkpoint_every: int
    progress: bool
    evaluate: Evaluator
    t0: float  # time.perf_counter() when this process started the run
    strategy: Any  # search/strategy.py: ga.GA | islands.Islands | cmaes.CMAES | portfolio.Portfolio
    budget: int  # evaluations the run may spend
    hold_spec: ev.GenomeSpec | None  # the chromosome while free C3 / angle are held at 0
    hold_until: int  # schedule generation from which they are free
    memetic: Any = None  # (refine problem, params refine, params final) when the polish is on
    # AU, under a hard array limit: the perihelion floor ranked against, r(T_max) +
    # evolution.screen_r_margin_AU (NaN without one)
    r_floor_AU: float = math.nan
    archive_size: int = 0  # ARCHIVE_SIZE in mode=optimize, else 0


class RunState(NamedTuple):
    """Everything a generation changes (immutable; a checkpoint stores all of it but gen_time)."""

    search: Any  # the strategy's state (all of them have best_genome, best_fitness, generation)
    best: np.ndarray  # (N_EXTRA,) payload (kg) and published J of the best individual
    history: tuple[tuple[float, ...], ...]  # one row of HISTORY_COLUMNS per generation
    elapsed0: float  # seconds spent by earlier processes of this run (resume)
    continuation: bool  # released launch genes, narrowed back by the schedule
    hold: bool = False  # free C3 / angle held at 0 first (evolution.launch_hold_fraction)
    evals: int = 0  # genomes evaluated so far (continuation re-evaluations included)
    release: float = 0.0  # continuation band w of the current population
    polished_at: int = 0  # evaluation count at the last memetic polish
    gen_time: float = math.nan  # smoothed seconds per generation of this process (for the ETA)
    archive: Archive | None = None  # ctx.archive_size > 0: the report's fallback candidates


# --- checkpoints -------------------------------------------------------------


def save_checkpoint(path: Path, ctx: RunContext, rs: RunState, elapsed_s: float) -> None:
    """The whole strategy state (incl. its base PRNG key), the best individual's (payload, J),
    the history and the evaluation count, replaced atomically."""
    arrays = dict(ctx.strategy.to_arrays(rs.search))
    arrays.update(
        strategy=np.str_(ctx.cfg.evolution.strategy),
        generation=np.asarray(rs.search.generation),
        best=np.asarray(rs.best, dtype=np.float64).reshape(N_EXTRA),
        history=np.asarray(rs.history, dtype=np.float64).reshape(-1, len(HISTORY_COLUMNS)),
        elapsed_s=np.float64(elapsed_s),
        continuation=np.bool_(rs.continuation),
        hold=np.bool_(rs.hold),
        evaluations=np.int64(rs.evals),
        release=np.float64(rs.release),
        polished_at=np.int64(rs.polished_at),
        version=np.int64(_CHECKPOINT_VERSION),
    )
    arrays.update(archive_arrays(rs.archive))
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(path, buf.getvalue())


def load_checkpoint(path: Path, strategy: Any) -> RunState:
    """The run state save_checkpoint wrote (gen_time unset); ConfigError (naming ``resume=``)
    for any other file or one of another strategy."""
    where = f"resume={str(path.parent)!r}: {path.name}"
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(_NPY_MAGIC))
    except OSError as exc:
        raise ConfigError(f"{where} cannot be read ({exc})") from exc
    if not head.startswith(_ZIP_MAGIC):
        what = "a single .npy array" if head == _NPY_MAGIC else "no .npz archive"
        raise ConfigError(f"{where} is not an optimize checkpoint ({what})")
    try:
        z = np.load(path)
    except _NPZ_ERRORS as exc:
        raise ConfigError(
            f"{where} is not an optimize checkpoint (a damaged .npz archive: {exc})"
        ) from exc
    with z:
        if "version" not in z.files:
            raise ConfigError(
                f"{where} is not an optimize checkpoint (no version field; it holds "
                f"{', '.join(sorted(z.files)) or 'nothing'})"
            )
        try:
            version = int(z["version"])
        except (*_NPZ_ERRORS, TypeError) as exc:
            raise ConfigError(f"{where} has an unreadable version field ({exc})") from exc
        if version != _CHECKPOINT_VERSION:
            raise ConfigError(
                f"{where} is checkpoint format version {version}; this sombrero_jax reads version "
                f"{_CHECKPOINT_VERSION} (resume it with the sombrero_jax that wrote it, or start a "
                "new run)"
            )
        missing = [f for f in _CHECKPOINT_FIELDS if f not in z.files]
        if missing:
            raise ConfigError(
                f"{where} (version {version}) lacks {', '.join(missing)}: a damaged or foreign "
                "checkpoint"
            )
        try:
            a = {f: np.asarray(z[f]) for f in z.files}
        except _NPZ_ERRORS as exc:
            raise ConfigError(f"{where} is damaged ({exc})") from exc
    if str(a["strategy"]) not in STRATEGIES:
        raise ConfigError(f"{where} names an unknown strategy {str(a['strategy'])!r}")
    if (
        a["best"].shape != (N_EXTRA,)
        or a["history"].ndim != 2
        or a["history"].shape[1] != len(HISTORY_COLUMNS)
    ):
        raise ConfigError(
            f"{where}: best {a['best'].shape} / history {a['history'].shape} are not "
            f"({N_EXTRA},) / (G, {len(HISTORY_COLUMNS)})"
        )
    try:
        search = strategy.from_arrays(a)
    except (KeyError, ValueError) as exc:
        raise ConfigError(
            f"{where} does not hold a {a['strategy']} state of this run's settings ({exc})"
        ) from exc
    return RunState(
        search=search,
        best=np.array(a["best"]),
        history=tuple(tuple(r) for r in a["history"]),
        elapsed0=float(a["elapsed_s"]),
        continuation=bool(a["continuation"]),
        hold=bool(a["hold"]),
        evals=int(a["evaluations"]),
        release=float(a["release"]),
        polished_at=int(a["polished_at"]),
        archive=archive_from_arrays(a),
    )


def resume_setup(
    cfg: DictConfig, kind: str, checkpoint: str, config_file: str
) -> tuple[Path, DictConfig]:
    """The run dir ``cfg.resume`` of a ``kind`` run (it holds ``checkpoint`` and
    ``config_file``) and its saved config, which is authoritative: the run stays the same run;
    the settings given now that differ from it are named and ignored."""
    run_dir = Path(str(cfg.resume)).expanduser()
    if not (run_dir / checkpoint).is_file() or not (run_dir / config_file).is_file():
        raise ConfigError(
            f"resume={str(cfg.resume)!r}: not {kind} run dir (needs {checkpoint} and {config_file})"
        )
    saved = OmegaConf.load(run_dir / config_file)
    now = dotted_items(OmegaConf.to_container(cfg, resolve=True))
    old = dotted_items(OmegaConf.to_container(saved, resolve=True))
    ignored = sorted(k for k in now if k != "resume" and k in old and now[k] != old[k])
    if ignored:
        print(
            "resume: continuing with the run's saved config; ignoring "
            + ", ".join(f"{k}={now[k]!r} (run: {old[k]!r})" for k in ignored),
            flush=True,
        )
    validate(saved)
    return run_dir, saved


def count_text(n: float) -> str:
    """An evaluation count for the progress line: 512, 64k, 1.28M."""
    return f"{n / 1e6:.2f}M" if n >= 1e6 else f"{n / 1e3:.0f}k" if n >= 1e4 else f"{int(n)}"


def duration_text(s: float) -> str:
    """Seconds as 4m07s or 1h02m ('-' when unknown)."""
    if not math.isfinite(s):
        return "-"
    s = round(s)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def history_columns(history, columns: tuple[str, ...]) -> dict[str, np.ndarray]:
    """A driver's history rows (flat or (n, len(columns))) as one array per column."""
    h = np.asarray(history, dtype=np.float64).reshape(-1, len(columns))
    return {c: h[:, i] for i, c in enumerate(columns)}
