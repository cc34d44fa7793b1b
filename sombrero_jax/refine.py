"""Gradient refinement of genomes (issue 5): optax on a smooth, penalised payload, exact re-evaluation.

The objective of one genome is its payload (t) minus quadratic penalties on
the constraints of a feasible trajectory (t_200AU <= target, r_min in the
band, 5.2 AU reached, escape), computed by :func:`evaluate_one` on a smoothed
right-hand side and differentiated through ``diffeqsolve`` with diffrax's
``RecursiveCheckpointAdjoint`` (discretise-then-optimise; the PID step sizes
are constants to the gradient, the 5.2 AU event time is differentiated
implicitly through its root find). Every iterate is also evaluated with the
exact model; only exact-model feasible iterates are kept, and the answer is
re-evaluated with the exact model at the converged tolerance.

Non-smooth parts of the model and how they are treated while refining:
- ``min(u_raw / 0.8, 1)``: a soft minimum of width ``refine.throttle_width``.
- thrust cut-offs (mass floor, power floor, r > r_max): logistic switches of
  relative width ``refine.cutoff_width``. The r cut-off is dropped when it
  cannot act before the 5.2 AU event (r_max >= r_jupiter, the default): there
  it only switches thrust off inside the event's last step, which corrupts
  the gradient of the final mass (the step sees a jump it cannot resolve).
- the events: exact (diffrax differentiates the event time).
- r_min (argmin over the save grid, then the extremum of a Hermite cubic found
  by bisection): piecewise smooth; holding the bisected point fixed gives the
  envelope-theorem derivative, which is the right one at an extremum.
- stage gates of the fitness (booleans): replaced by the penalties.
- C3 = 0 sits on the kink of sqrt(C3): C3 and the launch angle stay fixed
  unless ``refine.free_launch``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .config import ConfigError, r_min_band, resolve_genome_path, validate, validate_launch_genes
from .controller import Controller
from .evaluate import Static, check_genomes, evaluate_one, evaluate_population, static_of
from .genome import N_INITIAL, load_genome, save_genome
from .params import ModelParams, layout_of, make_params
from .physics.dynamics import rhs

# constraint violations are normalised by these before squaring
T_SCALE_YR = 1.0
R_SCALE_AU = 0.01
ESC_SCALE = 0.01  # of (speed / local escape speed)^2


@dataclass(frozen=True)
class Smoothing:
    """How the refinement's right-hand side departs from the exact one (static: a jit key)."""

    throttle_width: float = 0.0  # soft min(u_raw / 0.8, 1) of this width; 0 = exact
    cutoff_width: float = 0.0  # relative width of the logistic cut-offs; 0 = exact switches
    drop_r_cut: bool = True  # r_max >= r_jupiter: the event ends the thrust phase first


@dataclass(frozen=True)
class Spec:
    """The penalised objective (static numbers: a jit key)."""

    objective: str = "payload"
    penalty_weight: float = 100.0
    t_margin_yr: float = 5e-3
    r_min_margin_AU: float = 1e-3
    r_lo_AU: float | None = None  # r_min band while refining; None = the mission's
    r_hi_AU: float | None = None

    def band(self, params: ModelParams):
        lo = params.r_min_lo_AU if self.r_lo_AU is None else self.r_lo_AU
        hi = params.r_min_hi_AU if self.r_hi_AU is None else self.r_hi_AU
        return lo, hi


def soft_min_one(a, width: float):
    """min(a, 1), smoothed over `width` (exact when width = 0); error at a = 1 is width * ln 2."""
    if width <= 0.0:
        return jnp.minimum(a, 1.0)
    return a - width * jax.nn.softplus((a - 1.0) / width)


class SmoothController(eqx.Module):
    """The genome's controller with a soft throttle saturation, scaled by a cut-off gate in [0, 1]."""

    base: Controller
    gate: jax.Array
    width: float = eqx.field(static=True)

    def raw(self, inputs):
        return self.base.raw(inputs)

    def __call__(self, inputs):
        o = self.base.raw(inputs)
        theta = -jnp.pi * jnp.exp(-o[0] ** 2)
        u_raw = 1.0 - jnp.exp(-5.0 * o[1] ** 2)
        return theta, self.gate * soft_min_one(u_raw / 0.8, self.width)


def smooth_vector_field(sm: Smoothing):
    """A right-hand side (t, y, args) -> dy/dt: the exact :func:`rhs` with the smoothing `sm`.

    The cut-offs are moved into the controller's throttle as logistic gates and the
    exact switches disabled, so the physics itself is the exact model's.
    """

    def vf(t, y, args):
        craft, ctrl = args
        repl = {}
        gate = jnp.ones((), dtype=y.dtype)
        r = jnp.sqrt(y[0] ** 2 + y[1] ** 2)
        if sm.drop_r_cut:
            repl["r_cut"] = jnp.inf
        w = sm.cutoff_width
        if w > 0.0:
            if not sm.drop_r_cut:
                gate = gate * jax.nn.sigmoid((craft.r_cut - r) / (w * craft.r_cut))
                repl["r_cut"] = jnp.inf
            p_rel = jnp.minimum(r ** (-craft.kappa), craft.cap_rel)
            # mass in units of m0: the switch is w * m0 wide
            gate = gate * jax.nn.sigmoid((y[4] - craft.m_floor) / w)
            gate = gate * jax.nn.sigmoid((p_rel - craft.p_min_rel) / (w * craft.p_min_rel))
            repl["m_floor"] = -jnp.inf
            repl["p_min_rel"] = -jnp.inf
        if sm.throttle_width > 0.0 or w > 0.0:
            ctrl = SmoothController(ctrl, gate, float(sm.throttle_width))
        return rhs(t, y, (craft._replace(**repl), ctrl))

    return vf


def penalised_objective(m: dict, params: ModelParams, spec: Spec):
    """(score to maximise, in t; dict of the parts) from one genome's metrics."""
    payload_t = m["payload_kg"] / 1000.0
    relu = jax.nn.relu
    safe = lambda x, v: jnp.where(jnp.isfinite(x), x, v)  # noqa: E731

    t200 = m["t_200AU_yr"]
    on_grid = jnp.isfinite(t200)
    v_t = jnp.where(on_grid, relu(safe(t200, 0.0) - (params.t_target_yr - spec.t_margin_yr)), 0.0) / T_SCALE_YR

    r_min = safe(m["r_min_AU"], 0.0)
    mr = spec.r_min_margin_AU
    lo, hi = spec.band(params)
    v_lo = relu(lo + mr - r_min) / R_SCALE_AU
    v_hi = relu(r_min - (hi - mr)) / R_SCALE_AU
    v_reach = relu(params.r_jupiter_AU - safe(m["r_max_after_rmin_AU"], 0.0)) / R_SCALE_AU

    speed = jnp.where(params.flyby > 0.5, safe(m["speed_after_flyby_ms"], 0.0), m["speed_end_thrust_ms"])
    ratio = (speed / m["v_esc_final_ms"]) ** 2
    v_esc = relu(1.0 + 1e-3 - ratio) / ESC_SCALE

    d2 = (r_min - params.r_SOM) ** 2
    j1 = jnp.where(r_min < params.r_SOM, jnp.exp(-1000.0 * d2), jnp.exp(-50.0 * d2))
    bonus = j1 if spec.objective == "fitness" else 0.0
    penalty = spec.penalty_weight * (v_t**2 + v_lo**2 + v_hi**2 + v_reach**2 + v_esc**2)
    score = payload_t + bonus - penalty
    return score, dict(payload_t=payload_t, penalty=penalty, j1=j1)


def exact_score(m: dict, params: ModelParams, spec: Spec):
    """(score, feasible) of the exact model's metrics: payload (kg) or J; -inf when infeasible.

    Feasible: every fitness gate passed, t_200AU <= target (stage 4 scores exactly 1)
    and r_min inside the refinement's band.
    """
    stages = m["fitness_stages"]
    lo, hi = spec.band(params)
    feasible = (stages[3] == 1.0) & jnp.isfinite(m["fitness"]) & (m["r_min_AU"] > lo) & (m["r_min_AU"] < hi)
    value = m["payload_kg"] if spec.objective == "payload" else m["fitness"]
    return jnp.where(feasible, value, -jnp.inf), feasible


def free_genes(cfg) -> np.ndarray:
    """Indices of the genes the refinement moves: the network, plus launch genes cfg.initial leaves free."""
    ini, rf = cfg.initial, cfg.refine
    idx = []
    if rf.free_launch:
        idx += [i for i, v in enumerate((ini.c3, ini.launch_angle)) if v is None]
    if rf.free_mu_pp and ini.mu_pp is None:
        idx.append(2)
    return np.asarray(idx + list(range(N_INITIAL, layout_of(cfg).length)), dtype=np.int32)


def _gene_bounds(cfg, idx: np.ndarray):
    """Box bounds of the free genes (network genes unbounded)."""
    lo = np.full(idx.shape, -np.inf)
    hi = np.full(idx.shape, np.inf)
    box = {0: (0.0, 400.0), 1: (-math.pi, math.pi), 2: (1e-3, 1.0 - cfg.spacecraft.mu_s - 1e-3)}
    for k, i in enumerate(idx):
        if int(i) in box:
            lo[k], hi[k] = box[int(i)]
    return lo, hi


def _optimizer(name: str, lr: float, steps: int) -> optax.GradientTransformation:
    if name == "lbfgs":
        return optax.chain(optax.zero_nans(), optax.lbfgs())
    schedule = optax.cosine_decay_schedule(lr, max(steps, 1), alpha=0.05)
    return optax.chain(optax.zero_nans(), optax.adam(schedule))


@lru_cache(maxsize=16)
def _programs(static: Static, sm: Smoothing, spec: Spec, opt_name: str, lr: float, steps: int, checkpoints: int):
    """(init, step, exact) jitted functions over a batch of starts; cached per static setting."""
    opt = _optimizer(opt_name, lr, steps)
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)
    vf = smooth_vector_field(sm)

    def genome_of(z, base, idx):
        return base.at[idx].set(z)

    def loss(z, base, idx, params):
        m = evaluate_one(static, params, genome_of(z, base, idx), vector_field=vf, adjoint=adjoint)
        score, parts = penalised_objective(m, params, spec)
        return -score, (parts, m["t_200AU_yr"], m["r_min_AU"])

    def exact(z, base, idx, params):
        m = evaluate_one(static, params, genome_of(z, base, idx))
        score, feasible = exact_score(m, params, spec)
        keys = ("payload_kg", "t_200AU_yr", "r_min_AU", "fitness")
        return score, feasible, {k: m[k] for k in keys}

    def one_step(z, opt_state, base, idx, lo, hi, params):
        (val, aux), grad = jax.value_and_grad(loss, has_aux=True)(z, base, idx, params)
        extra = {}
        if opt_name == "lbfgs":
            extra = dict(value=val, grad=grad, value_fn=lambda zz: loss(zz, base, idx, params)[0])
        updates, opt_state = opt.update(grad, opt_state, z, **extra)
        z_new = jnp.clip(optax.apply_updates(z, updates), lo, hi)
        score, feasible, em = exact(z, base, idx, params)
        rec = dict(objective=-val, payload_t_surrogate=aux[0]["payload_t"], penalty=aux[0]["penalty"],
                   t_200AU_surrogate_yr=aux[1], r_min_surrogate_AU=aux[2], exact_score=score,
                   feasible=feasible, grad_norm=jnp.sqrt(jnp.sum(grad**2)), **em)
        # a NaN objective (a failed solve) leaves the start where it was
        z_new = jnp.where(jnp.isfinite(val), z_new, z)
        return z_new, opt_state, rec

    in_b = (0, 0, 0, None, None, None, None)
    step = jax.jit(jax.vmap(one_step, in_axes=in_b))
    init = jax.jit(jax.vmap(opt.init))
    exact_b = jax.jit(jax.vmap(exact, in_axes=(0, 0, None, None)))
    return init, step, exact_b


def refine_settings(cfg, *, rtol=None, atol=None):
    """Static parts (evaluation static, smoothing, objective spec) and tolerances of a refinement under `cfg`."""
    rf = cfg.refine
    static = static_of(cfg)
    sm = Smoothing(
        throttle_width=float(rf.throttle_width), cutoff_width=float(rf.cutoff_width),
        drop_r_cut=bool(cfg.cutoffs.r_max_AU >= cfg.mission.r_jupiter_AU),
    )
    m_lo, m_hi = r_min_band(cfg)
    lo = max(m_lo, float(rf.r_min_lo_AU if rf.r_min_lo_AU is not None else -math.inf))
    hi = min(m_hi, float(rf.r_min_hi_AU if rf.r_min_hi_AU is not None else math.inf))
    if lo >= hi:
        raise ConfigError(f"refine.r_min_lo_AU / r_min_hi_AU: the band ({lo}, {hi}) inside the mission's "
                          f"({m_lo}, {m_hi}) is empty")
    spec = Spec(str(rf.objective), float(rf.penalty_weight), float(rf.t_margin_yr), float(rf.r_min_margin_AU),
                lo, hi)
    rt = rtol if rtol is not None else (rf.rtol if rf.rtol is not None else cfg.solver.rtol)
    at = atol if atol is not None else (rf.atol if rf.atol is not None else cfg.solver.atol)
    return static, sm, spec, float(rt), float(at)


def _starts(cfg, genomes: np.ndarray, idx: np.ndarray, lo, hi, n_starts: int) -> np.ndarray:
    """(K * n_starts, n_free): each genome's free genes, then relatively perturbed copies."""
    rng = np.random.default_rng(int(cfg.seed) + 7919)
    z = genomes[:, idx]
    out = []
    for k in range(z.shape[0]):
        out.append(z[k])
        for _ in range(n_starts - 1):
            out.append(np.clip(z[k] * (1.0 + cfg.refine.perturb_sigma * rng.standard_normal(z.shape[1])), lo, hi))
    return np.stack(out)


def refine_genomes(cfg, genomes, *, steps: int | None = None, n_starts: int | None = None,
                   rtol: float | None = None, atol: float | None = None, progress: bool | None = None):
    """Refine genomes (K, L) by gradient ascent under `cfg`; return (refined (K, L), history dict).

    Each genome runs `n_starts` vmapped starts (itself + perturbed copies) for `steps`
    optimiser iterations. The result for each genome is the best exact-model feasible
    iterate of its starts after re-evaluation at the converged tolerance
    (cfg.solver.rtol), or the genome itself when no iterate beats it. The history
    holds one row per (iteration, start) and ``final`` (before/after metrics).
    """
    validate(cfg)
    rf = cfg.refine
    steps = int(rf.steps if steps is None else steps)
    n_starts = int(rf.n_starts if n_starts is None else n_starts)
    if steps < 1:
        raise ConfigError(f"refine.steps={steps!r} is invalid: allowed an integer >= 1")
    if n_starts < 1:
        raise ConfigError(f"refine.n_starts={n_starts!r} is invalid: allowed an integer >= 1")
    show = (rf.progress_every > 0) if progress is None else progress
    every = max(int(rf.progress_every), 1)
    static, sm, spec, rt, at = refine_settings(cfg, rtol=rtol, atol=atol)
    g = check_genomes(static.layout, genomes)
    for k in range(g.shape[0]):
        validate_launch_genes(cfg, g[k], source=f"genome {k}")
    K = g.shape[0]
    idx = free_genes(cfg)
    lo, hi = _gene_bounds(cfg, idx)
    z = jnp.asarray(_starts(cfg, g, idx, lo, hi, n_starts))
    base = jnp.asarray(np.repeat(g, n_starts, axis=0))
    params = make_params(cfg, rtol=rt, atol=at)
    init, step, exact = _programs(static, sm, spec, str(rf.optimizer), float(rf.learning_rate), steps,
                                  int(rf.checkpoints))
    args = (base, jnp.asarray(idx), jnp.asarray(lo), jnp.asarray(hi), params)

    # strong-typed leaves, as the step returns them (else the step compiles twice)
    opt_state = jax.tree.map(lambda x: jnp.asarray(x, dtype=x.dtype), init(z))
    S = z.shape[0]
    best_z = np.asarray(z)
    best = np.full(S, -np.inf)
    rows = []
    t0 = time.time()
    for it in range(steps + 1):
        if it < steps:
            z_new, opt_state, rec = step(z, opt_state, *args)
            rec = {k: np.asarray(v) for k, v in rec.items()}
        else:  # the last iterate gets its exact evaluation too
            score, feasible, em = exact(z, base, *args[1:2], params)
            rec = {k: np.asarray(v) for k, v in em.items()}
            rec.update(exact_score=np.asarray(score), feasible=np.asarray(feasible))
        better = rec["exact_score"] > best
        best = np.where(better, rec["exact_score"], best)
        best_z = np.where(better[:, None], np.asarray(z), best_z)
        rows.append((it, rec, best.copy()))
        if show and (it % every == 0 or it == steps):
            b = best.reshape(K, n_starts).max(axis=1)
            obj = rec.get("objective", np.full(S, np.nan))
            print(f"refine {it:4d}/{steps}  best feasible {spec.objective}: "
                  + " ".join(f"{v:.3f}" for v in b)
                  + f"  objective(start 0) {obj[0]:.5f}  t_200AU(start 0) {rec['t_200AU_yr'][0]:.4f} yr"
                  + f"  [{time.time() - t0:.0f} s]", file=sys.stderr, flush=True)
        if it < steps:
            z = z_new

    # re-evaluate the originals and every start's best iterate with the exact model at the converged tolerance
    cand = np.asarray(base).copy()
    cand[:, idx] = best_z
    pool = np.concatenate([g, cand])
    res = evaluate_population(cfg, pool)
    feas = ((res["fitness_stages"][:, 3] == 1.0) & np.isfinite(res["fitness"])
            & (res["r_min_AU"] > spec.r_lo_AU) & (res["r_min_AU"] < spec.r_hi_AU))
    val = res["payload_kg"] if spec.objective == "payload" else res["fitness"]
    val = np.where(feas, val, -np.inf)
    refined = g.copy()
    chosen = np.zeros(K, dtype=np.int64)
    for k in range(K):
        block = K + k * n_starts + np.arange(n_starts)
        j = block[np.argmax(val[block])]
        if val[j] > val[k]:
            refined[k], chosen[k] = pool[j], j
        else:
            chosen[k] = k
    hist = _history_columns(rows, K, n_starts)
    hist["final"] = {
        "before": {key: res[key][:K] for key in ("payload_kg", "t_200AU_yr", "r_min_AU", "fitness")},
        "after": {key: res[key][chosen] for key in ("payload_kg", "t_200AU_yr", "r_min_AU", "fitness")},
        "improved": chosen >= K,
        "rtol_refine": rt, "rtol_final": float(cfg.solver.rtol), "free_genes": int(idx.size),
        "r_min_band_AU": (spec.r_lo_AU, spec.r_hi_AU),
        "seconds": time.time() - t0,
    }
    return refined, hist


def _history_columns(rows, K: int, n_starts: int) -> dict:
    cols: dict[str, list] = {k: [] for k in (
        "step", "start", "genome", "objective", "penalty", "payload_kg", "t_200AU_yr", "r_min_AU",
        "fitness", "feasible", "best_kg_or_J", "grad_norm")}
    S = K * n_starts
    nan = np.full(S, np.nan)
    for it, rec, best in rows:
        cols["step"].append(np.full(S, it))
        cols["start"].append(np.arange(S) % n_starts)
        cols["genome"].append(np.arange(S) // n_starts)
        cols["objective"].append(rec.get("objective", nan))
        cols["penalty"].append(rec.get("penalty", nan))
        cols["grad_norm"].append(rec.get("grad_norm", nan))
        for k in ("payload_kg", "t_200AU_yr", "r_min_AU", "fitness"):
            cols[k].append(rec[k])
        cols["feasible"].append(rec["feasible"].astype(np.float64))
        cols["best_kg_or_J"].append(best)
    return {k: np.concatenate(v).astype(np.float64) for k, v in cols.items()}


def plot_refine_history(hist: dict, path, *, target_yr: float, band: tuple[float, float], title: str = "") -> None:
    """Exact-model payload, t_200AU and r_min of every start against the iteration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    keys = np.unique(np.stack([hist["genome"], hist["start"]], axis=1), axis=0)
    for gk, sk in keys:
        sel = (hist["genome"] == gk) & (hist["start"] == sk)
        st, feas = hist["step"][sel], hist["feasible"][sel] > 0.5
        lab = f"genome {int(gk)} start {int(sk)}"
        line, = ax[0].plot(st, np.where(feas, hist["payload_kg"][sel], np.nan), lw=1.2, label=lab)
        ax[0].plot(st, np.where(feas, np.nan, hist["payload_kg"][sel]), ".", ms=2, color=line.get_color(), alpha=0.4)
        ax[1].plot(st, hist["t_200AU_yr"][sel], lw=1.0, color=line.get_color())
        ax[2].plot(st, hist["r_min_AU"][sel], lw=1.0, color=line.get_color())
    first = hist["step"] == 0
    for p0 in np.unique(hist["payload_kg"][first & (hist["start"] == 0)]):
        ax[0].axhline(p0, color="k", lw=0.6, ls=":")
    ax[0].set_ylabel("payload, exact model [kg] (dots: infeasible)")
    ax[1].axhline(target_yr, color="r", lw=0.8, ls="--", label="target")
    t_all = hist["t_200AU_yr"][np.isfinite(hist["t_200AU_yr"])]
    if t_all.size:  # zoom on the constraint; far-off early iterates leave the frame
        lo_t = max(float(t_all.min()), target_yr - 0.1)
        ax[1].set_ylim(lo_t - 0.005, min(float(t_all.max()), target_yr + 0.05) + 0.005)
    ax[1].set_ylabel("t_200AU [yr] (zoomed on the target)")
    for b in band:
        ax[2].axhline(b, color="r", lw=0.8, ls="--")
    ax[2].set_ylabel("r_min after aphelion [AU]")
    for a in ax:
        a.set_xlabel("iteration")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def refine_top_k(cfg, population, fitness, run_dir=None, *, k: int | None = None):
    """Refinement stage of mode=optimize: refine the top-k feasible genomes (J >= 4) of a population.

    Returns (best genome (L,) of the refined and unrefined ones, its exact-model payload (kg),
    the history); with `run_dir` also writes refine_history.csv / .png there.
    Returns (None, nan, {}) when k = 0 or no genome is feasible.
    """
    k = int(cfg.refine.top_k if k is None else k)
    pop = np.asarray(population, dtype=np.float64)
    fit = np.asarray(fitness, dtype=np.float64)
    order = [int(i) for i in np.argsort(-fit) if fit[i] >= 4.0]
    # distinct genomes only (the GA keeps copies of its best)
    chosen: list[int] = []
    for i in order:
        if len(chosen) == k:
            break
        if not any(np.array_equal(pop[i], pop[j]) for j in chosen):
            chosen.append(i)
    if not chosen:
        return None, math.nan, {}
    refined, hist = refine_genomes(cfg, pop[chosen])
    fin = hist.pop("final")
    score = fin["after"]["payload_kg"] if cfg.refine.objective == "payload" else fin["after"]["fitness"]
    best = int(np.argmax(score))
    if run_dir is not None:
        from .io import write_csv

        run_dir = Path(run_dir)
        write_csv(run_dir / "refine_history.csv", hist)
        plot_refine_history(hist, run_dir / "refine_history.png", target_yr=float(cfg.mission.t_target_yr),
                            band=fin["r_min_band_AU"], title=f"{cfg.case}: refinement of the top {len(chosen)}")
    hist["final"] = fin
    return refined[best], float(fin["after"]["payload_kg"][best]), hist


def main(cfg, run_dir: Path) -> dict:
    """mode=refine: refine the genome file `genome=` (default: the case's published genome)."""
    from .io import write_csv, write_json
    from .report import write_report

    validate(cfg)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    layout = layout_of(cfg)
    path = resolve_genome_path(cfg)
    genome, _ = load_genome(path, layout)
    validate_launch_genes(cfg, genome, source=f"genome={path.name}")
    rf = cfg.refine
    print(f"refining {path} ({cfg.case}): {rf.optimizer}, {rf.steps} steps x {rf.n_starts} starts, "
          f"objective {rf.objective}", flush=True)
    refined, hist = refine_genomes(cfg, genome[None, :])
    fin = hist.pop("final")
    b = {k: float(v[0]) for k, v in fin["before"].items()}
    a = {k: float(v[0]) for k, v in fin["after"].items()}
    res = evaluate_population(cfg, refined)
    ic = {"C3_km2_s2": float(res["c3_km2_s2"][0]), "launch_angle_rad": float(res["launch_angle_rad"][0]),
          "mu_pp": float(res["mu_pp"][0])}
    note = (f"Gradient-refined ({rf.optimizer}, {rf.steps} steps, {rf.n_starts} starts, objective "
            f"{rf.objective}) from {path.name}; exact model at rtol = atol = {cfg.solver.rtol:g}: "
            f"payload {b['payload_kg']:.2f} -> {a['payload_kg']:.2f} kg.")
    save_genome(run_dir / "refined_genome.json", refined[0], layout, case=cfg.case, note=note,
                fixed_initial_conditions=ic, extra={"refined_from": str(path), "before": b, "after": a})
    write_csv(run_dir / "refine_history.csv", hist)
    band = fin["r_min_band_AU"]
    plot_refine_history(hist, run_dir / "refine_history.png", target_yr=float(cfg.mission.t_target_yr),
                        band=band, title=f"{cfg.case}: refinement of {path.name} "
                        f"({b['payload_kg']:.1f} -> {a['payload_kg']:.1f} kg)")
    summary = write_report(cfg, refined[0], run_dir)
    out = dict(summary)
    out.update(payload_before_kg=b["payload_kg"], payload_after_kg=a["payload_kg"],
               gain_kg=a["payload_kg"] - b["payload_kg"], t_200AU_before_yr=b["t_200AU_yr"],
               r_min_before_AU=b["r_min_AU"], fitness_before=b["fitness"], improved=bool(fin["improved"][0]),
               refine_seconds=float(fin["seconds"]))
    write_json(run_dir / "refine_summary.json", out)
    print(f"{'':22s}{'before':>12s}{'after':>12s}")
    for k, f in (("payload_kg", "{:12.2f}"), ("t_200AU_yr", "{:12.4f}"), ("r_min_AU", "{:12.5f}"),
                 ("fitness", "{:12.5f}")):
        print(f"{k:22s}" + f.format(b[k]) + f.format(a[k]))
    print(f"wrote refined_genome.json, refine_history.csv/png, summary.json, trajectory.csv/png, "
          f"controller.png to {run_dir}", flush=True)
    return out


__all__ = ["Smoothing", "Spec", "smooth_vector_field", "penalised_objective", "refine_genomes", "refine_top_k", "main"]
