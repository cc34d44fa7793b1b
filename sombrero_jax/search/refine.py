"""Gradient refinement of genomes: optax on a smooth, penalised payload, exact
re-evaluation.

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

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ..model.controller import Controller, output_law
from ..model.dynamics import rhs
from ..model.dynamics3d import I_M, rhs3d
from ..model.fitness import FEASIBLE_J
from ..model.genome import LAUNCH_GENE_BOUNDS, N_INITIAL, Layout
from ..model.metrics import Metrics
from ..model.params import ModelParams
from ..solve.batch import check_genomes, evaluate_batch
from ..solve.diffrax_path import evaluate_one
from ..solve.diffrax_path3d import evaluate_one_3d
from ..solve.static import Static

OPTIMIZERS = ("adam", "lbfgs")
OBJECTIVES = ("payload", "fitness")
MU_PP_MARGIN = 1e-3  # the refinement keeps mu_pp this far inside (0, 1 - mu_s)
SEED_OFFSET = 7919  # the perturbed starts draw from default_rng(seed + SEED_OFFSET)
HISTORY_KEYS = (
    "payload_kg",
    "t_200AU_yr",
    "r_min_AU",
    "fitness",
)  # exact-model metrics kept per iterate

# constraint violations are normalised by these before squaring
T_SCALE_YR = 1.0
R_SCALE_AU = 0.01
ESC_SCALE = 0.01  # of (speed / local escape speed)^2


@dataclass(frozen=True)
class Smoothing:
    """How the refinement's right-hand side departs from the exact one (static: a jit key)."""

    throttle_width: float = (
        0.0  # soft min(demand, 1) of this width (model.controller.output_law); 0 = exact
    )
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

    def band(self, params: ModelParams) -> tuple:
        """(lo, hi) of r_min (AU) while refining: this spec's band, else the mission's."""
        lo = params.r_min_lo_AU if self.r_lo_AU is None else self.r_lo_AU
        hi = params.r_min_hi_AU if self.r_hi_AU is None else self.r_hi_AU
        return lo, hi


def soft_min_one(a: jax.Array, width: float) -> jax.Array:
    """min(a, 1), smoothed over `width` (exact when width = 0); error at a = 1 is width * ln 2."""
    if width <= 0.0:
        return jnp.minimum(a, 1.0)
    return a - width * jax.nn.softplus((a - 1.0) / width)


class SmoothController(eqx.Module):
    """The genome's controller with a soft throttle saturation, scaled by a cut-off gate in [0,
    1]."""

    base: Controller
    gate: jax.Array
    width: float = eqx.field(static=True)

    @property
    def layout(self) -> Layout:
        """The base controller's layout (its input set: model/dynamics.py thrust)."""
        return self.base.layout

    def raw(self, inputs: jax.Array) -> jax.Array:
        """The network's raw outputs (as the base controller)."""
        return self.base.raw(inputs)

    def throttle_law(self, demand: jax.Array) -> jax.Array:
        """The smoothed throttle of a demand (read by model/dynamics3d.py's kernel)."""
        return self.gate * soft_min_one(demand, self.width)

    def __call__(self, inputs: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(steering angle theta (rad), throttle in [0, 1]) at the controller inputs."""
        o = self.base.raw(inputs)
        e, demand = output_law(o[0], o[1])
        return -jnp.pi * e, self.gate * soft_min_one(demand, self.width)


def smooth_vector_field(sm: Smoothing, dynamics: str = "planar") -> Callable:
    """A right-hand side (t, y, args) -> dy/dt: the exact :func:`rhs` with the smoothing `sm`
    (dynamics "3d": model/dynamics3d.py rhs3d on the 11-component state).

    The cut-offs are moved into the controller's throttle as logistic gates and the
    exact switches disabled, so the physics itself is the exact model's.
    """
    three_d = dynamics == "3d"
    i_m = I_M if three_d else 4

    def vf(t, y, args):
        craft, ctrl = args
        repl = {}
        gate = jnp.ones((), dtype=y.dtype)
        if three_d:
            r = jnp.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2)
        else:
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
            gate = gate * jax.nn.sigmoid((y[i_m] - craft.m_floor) / w)
            gate = gate * jax.nn.sigmoid((p_rel - craft.p_min_rel) / (w * craft.p_min_rel))
            repl["m_floor"] = -jnp.inf
            repl["p_min_rel"] = -jnp.inf
        if sm.throttle_width > 0.0 or w > 0.0:
            ctrl = SmoothController(ctrl, gate, float(sm.throttle_width))
        return (rhs3d if three_d else rhs)(t, y, (craft._replace(**repl), ctrl))

    return vf


def penalised_objective(m: Metrics, params: ModelParams, spec: Spec) -> tuple[jax.Array, dict]:
    """(score to maximise, in t; dict of the parts: payload_t, penalty, j1) from one genome's
    metrics."""
    payload_t = m.payload_kg / 1000.0
    relu = jax.nn.relu

    def safe(x, v):
        return jnp.where(jnp.isfinite(x), x, v)

    t200 = m.t_200AU_yr
    on_grid = jnp.isfinite(t200)
    v_t = (
        jnp.where(on_grid, relu(safe(t200, 0.0) - (params.t_target_yr - spec.t_margin_yr)), 0.0)
        / T_SCALE_YR
    )

    r_min = safe(m.r_min_AU, 0.0)
    mr = spec.r_min_margin_AU
    lo, hi = spec.band(params)
    v_lo = relu(lo + mr - r_min) / R_SCALE_AU
    v_hi = relu(r_min - (hi - mr)) / R_SCALE_AU
    v_reach = relu(params.r_jupiter_AU - safe(m.r_max_after_rmin_AU, 0.0)) / R_SCALE_AU

    speed = jnp.where(params.flyby > 0.5, safe(m.speed_after_flyby_ms, 0.0), m.speed_end_thrust_ms)
    ratio = (speed / m.v_esc_final_ms) ** 2
    v_esc = relu(1.0 + 1e-3 - ratio) / ESC_SCALE

    d2 = (r_min - params.r_SOM) ** 2
    j1 = jnp.where(r_min < params.r_SOM, jnp.exp(-1000.0 * d2), jnp.exp(-50.0 * d2))
    bonus = j1 if spec.objective == "fitness" else 0.0
    penalty = spec.penalty_weight * (v_t**2 + v_lo**2 + v_hi**2 + v_reach**2 + v_esc**2)
    score = payload_t + bonus - penalty
    return score, {"payload_t": payload_t, "penalty": penalty, "j1": j1}


def exact_score(m: Metrics, params: ModelParams, spec: Spec) -> tuple[jax.Array, jax.Array]:
    """(score, feasible) of the exact model's metrics: payload (kg) or J; -inf when infeasible.

    Feasible: every fitness gate passed, t_200AU <= target (stage 4 scores exactly 1)
    and r_min inside the refinement's band.
    """
    stages = m.fitness_stages
    lo, hi = spec.band(params)
    feasible = (stages[3] == 1.0) & jnp.isfinite(m.fitness) & (m.r_min_AU > lo) & (m.r_min_AU < hi)
    value = m.payload_kg if spec.objective == "payload" else m.fitness
    return jnp.where(feasible, value, -jnp.inf), feasible


@dataclass(frozen=True)
class RefineProblem:
    """The static setting of a refinement (hashable): what is solved, how, and which genes move.

    Tolerances are not part of it: :func:`refine_genomes` takes the traced parameters at the
    refinement's tolerance and at the converged one of the final exact re-evaluation.
    """

    static: Static  # evaluation layout (controller, save grid, max steps)
    smoothing: Smoothing
    spec: Spec
    free: tuple[int, ...]  # indices of the genes the refinement moves
    lo: tuple[float, ...]  # their box bounds (-inf / inf: unbounded), in the genes' units
    hi: tuple[float, ...]
    optimizer: str = "lbfgs"  # one of OPTIMIZERS
    learning_rate: float = 1e-4  # Adam: peak step per gene (cosine-decayed); L-BFGS: unused
    steps: int = 100  # optimiser iterations
    n_starts: int = 4  # starts per genome: itself plus perturbed copies (vmapped)
    checkpoints: int = 1024  # diffrax RecursiveCheckpointAdjoint checkpoints
    perturb_sigma: float = 1e-3  # relative size of the perturbations of the extra starts
    seed: int = 0
    progress_every: int = 10  # a progress line (stderr) every this many iterations; 0 = quiet

    def __post_init__(self) -> None:
        L = self.static.layout.length
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer={self.optimizer!r}: expected one of {OPTIMIZERS}")
        if self.spec.objective not in OBJECTIVES:
            raise ValueError(
                f"spec.objective={self.spec.objective!r}: expected one of {OBJECTIVES}"
            )
        for name in ("steps", "n_starts", "checkpoints"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name}={getattr(self, name)!r}: expected an integer >= 1")
        if not len(self.free) == len(self.lo) == len(self.hi):
            raise ValueError(
                f"free, lo, hi have lengths {len(self.free)}, {len(self.lo)}, {len(self.hi)}"
            )
        if len(set(self.free)) != len(self.free) or any(not 0 <= i < L for i in self.free):
            raise ValueError(f"free={self.free!r}: expected distinct gene indices in [0, {L})")
        if any(not lo <= hi for lo, hi in zip(self.lo, self.hi)):
            raise ValueError("gene bounds: expected lo <= hi for every free gene")


def free_gene_indices(layout: Layout, launch_free: tuple[bool, bool, bool]) -> tuple[int, ...]:
    """Indices of the genes a refinement moves: the launch genes 0-2 (C3, angle, mu_pp) where
    `launch_free` says so, then every network gene of `layout`."""
    idx = [i for i, free in enumerate(launch_free) if free]
    return tuple(idx + list(range(N_INITIAL, layout.network_end)))  # not the mission genes


def gene_bounds(free: tuple[int, ...], mu_s: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(lo, hi) box of the genes `free`: LAUNCH_GENE_BOUNDS for C3 (km^2/s^2) and the angle (rad),
    mu_pp in [MU_PP_MARGIN, 1 - mu_s - MU_PP_MARGIN] (mu_s: structure fraction); network genes
    unbounded."""
    (c3_lo, c3_hi), (a_lo, a_hi), (m_lo, m_hi) = LAUNCH_GENE_BOUNDS
    box = {
        0: (c3_lo, c3_hi),
        1: (a_lo, a_hi),
        2: (m_lo + MU_PP_MARGIN, m_hi - float(mu_s) - MU_PP_MARGIN),
    }
    lo = tuple(float(box[i][0]) if i in box else -np.inf for i in free)
    hi = tuple(float(box[i][1]) if i in box else np.inf for i in free)
    return lo, hi


def _optimizer(name: str, lr: float, steps: int) -> optax.GradientTransformation:
    if name == "lbfgs":
        return optax.chain(optax.zero_nans(), optax.lbfgs())
    schedule = optax.cosine_decay_schedule(lr, max(steps, 1), alpha=0.05)
    return optax.chain(optax.zero_nans(), optax.adam(schedule))


@lru_cache(maxsize=16)
def _programs(
    static: Static,
    sm: Smoothing,
    spec: Spec,
    opt_name: str,
    lr: float,
    steps: int,
    checkpoints: int,
):
    """(init, step, exact) jitted functions over a batch of starts; cached per static setting."""
    opt = _optimizer(opt_name, lr, steps)
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)
    vf = smooth_vector_field(sm, static.layout.dynamics)
    evaluate = evaluate_one_3d if static.layout.dynamics == "3d" else evaluate_one

    def genome_of(z, base, idx):
        return base.at[idx].set(z)

    def loss(z, base, idx, params):
        m = evaluate(static, params, genome_of(z, base, idx), vector_field=vf, adjoint=adjoint)
        score, parts = penalised_objective(m, params, spec)
        return -score, (parts, m.t_200AU_yr, m.r_min_AU)

    def exact(z, base, idx, params):
        m = evaluate(static, params, genome_of(z, base, idx))
        score, feasible = exact_score(m, params, spec)
        return score, feasible, {k: getattr(m, k) for k in HISTORY_KEYS}

    def one_step(z, opt_state, base, idx, lo, hi, params):
        (val, aux), grad = jax.value_and_grad(loss, has_aux=True)(z, base, idx, params)
        extra = {}
        if opt_name == "lbfgs":
            extra = {
                "value": val,
                "grad": grad,
                "value_fn": lambda zz: loss(zz, base, idx, params)[0],
            }
        updates, opt_state = opt.update(grad, opt_state, z, **extra)
        z_new = jnp.clip(optax.apply_updates(z, updates), lo, hi)
        score, feasible, em = exact(z, base, idx, params)
        rec = dict(
            objective=-val,
            payload_t_surrogate=aux[0]["payload_t"],
            penalty=aux[0]["penalty"],
            t_200AU_surrogate_yr=aux[1],
            r_min_surrogate_AU=aux[2],
            exact_score=score,
            feasible=feasible,
            grad_norm=jnp.sqrt(jnp.sum(grad**2)),
            **em,
        )
        # a NaN objective (a failed solve) leaves the start where it was
        z_new = jnp.where(jnp.isfinite(val), z_new, z)
        return z_new, opt_state, rec

    in_b = (0, 0, 0, None, None, None, None)
    step = jax.jit(jax.vmap(one_step, in_axes=in_b))
    init = jax.jit(jax.vmap(opt.init))
    exact_b = jax.jit(jax.vmap(exact, in_axes=(0, 0, None, None)))
    return init, step, exact_b


def _starts(genomes: np.ndarray, problem: RefineProblem) -> np.ndarray:
    """(K * n_starts, n_free): each genome's free genes, then relatively perturbed copies."""
    rng = np.random.default_rng(int(problem.seed) + SEED_OFFSET)
    lo, hi = np.asarray(problem.lo), np.asarray(problem.hi)
    z = genomes[:, np.asarray(problem.free, dtype=np.int32)]
    out = []
    for k in range(z.shape[0]):
        out.append(z[k])
        for _ in range(problem.n_starts - 1):
            out.append(
                np.clip(
                    z[k] * (1.0 + problem.perturb_sigma * rng.standard_normal(z.shape[1])), lo, hi
                )
            )
    return np.stack(out)


def refine_genomes(
    problem: RefineProblem,
    genomes: np.ndarray | jax.Array,
    params_refine: ModelParams,
    params_final: ModelParams,
    *,
    progress: bool | None = None,
) -> tuple[np.ndarray, dict]:
    """Refine genomes (K, L) by gradient ascent; return (refined (K, L), history dict).

    Each genome runs ``problem.n_starts`` vmapped starts (itself + perturbed copies) for
    ``problem.steps`` optimiser iterations, solved with `params_refine` (the refinement's
    tolerances). The result for each genome is the best exact-model feasible iterate of its
    starts after re-evaluation with `params_final` (the converged tolerance), or the genome
    itself when no iterate beats it. The history holds one row per (iteration, start) and
    ``final`` (before/after metrics: payload kg, t_200AU yr, r_min AU, J). The launch genes of
    `genomes` are the caller's to check (app.schema.validate_launch_genes). `progress`: print a
    line to stderr every ``problem.progress_every`` iterations (None: when that is > 0).
    """
    pr = problem
    spec = pr.spec
    g = check_genomes(pr.static.layout, genomes)
    band = tuple(float(b) for b in spec.band(params_final))
    if not band[0] < band[1]:
        raise ValueError(f"the r_min band {band} AU of the refinement is empty")
    steps, n_starts = int(pr.steps), int(pr.n_starts)
    show = (pr.progress_every > 0) if progress is None else bool(progress)
    every = max(int(pr.progress_every), 1)
    K = g.shape[0]
    idx = np.asarray(pr.free, dtype=np.int32)
    lo, hi = np.asarray(pr.lo, dtype=np.float64), np.asarray(pr.hi, dtype=np.float64)
    z = jnp.asarray(_starts(g, pr))
    base = jnp.asarray(np.repeat(g, n_starts, axis=0))
    params = params_refine
    init, step, exact = _programs(
        pr.static,
        pr.smoothing,
        spec,
        str(pr.optimizer),
        float(pr.learning_rate),
        steps,
        int(pr.checkpoints),
    )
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
            print(
                f"refine {it:4d}/{steps}  best feasible {spec.objective}: "
                + " ".join(f"{v:.3f}" for v in b)
                + f"  objective(start 0) {obj[0]:.5f}"
                + f"  t_200AU(start 0) {rec['t_200AU_yr'][0]:.4f} yr"
                + f"  [{time.time() - t0:.0f} s]",
                file=sys.stderr,
                flush=True,
            )
        if it < steps:
            z = z_new

    # re-evaluate the originals and every start's best iterate with the exact model at the converged
    # tolerance
    cand = np.asarray(base).copy()
    cand[:, idx] = best_z
    pool = np.concatenate([g, cand])
    res = jax.tree.map(np.asarray, evaluate_batch(pr.static, params_final, jnp.asarray(pool)))
    feas = (
        (res.fitness_stages[:, 3] == 1.0)
        & np.isfinite(res.fitness)
        & (res.r_min_AU > band[0])
        & (res.r_min_AU < band[1])
    )
    val = res.payload_kg if spec.objective == "payload" else res.fitness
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
        "before": {key: getattr(res, key)[:K] for key in HISTORY_KEYS},
        "after": {key: getattr(res, key)[chosen] for key in HISTORY_KEYS},
        "improved": chosen >= K,
        "rtol_refine": float(params_refine.rtol),
        "rtol_final": float(params_final.rtol),
        "free_genes": int(idx.size),
        "r_min_band_AU": band,
        "seconds": time.time() - t0,
    }
    return refined, hist


def _history_columns(rows, K: int, n_starts: int) -> dict:
    cols: dict[str, list] = {
        k: []
        for k in (
            "step",
            "start",
            "genome",
            "objective",
            "penalty",
            "payload_kg",
            "t_200AU_yr",
            "r_min_AU",
            "fitness",
            "feasible",
            "best_kg_or_J",
            "grad_norm",
        )
    }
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


def refine_top_k(
    problem: RefineProblem,
    population: np.ndarray | jax.Array,
    fitness: np.ndarray | jax.Array,
    params_refine: ModelParams,
    params_final: ModelParams,
    *,
    k: int,
) -> tuple[np.ndarray | None, float, dict]:
    """Refine the top-`k` distinct feasible genomes (J >= FEASIBLE_J) of a population (N, L) with
    fitness (N,).

    Returns (the best genome (L,) of the refined and unrefined ones, its exact-model payload (kg),
    the history of :func:`refine_genomes`); (None, nan, {}) when k = 0 or no genome is feasible.
    """
    pop = np.asarray(population, dtype=np.float64)
    fit = np.asarray(fitness, dtype=np.float64)
    order = [int(i) for i in np.argsort(-fit) if fit[i] >= FEASIBLE_J]
    # distinct genomes only (the GA keeps copies of its best)
    chosen: list[int] = []
    for i in order:
        if len(chosen) == int(k):
            break
        if not any(np.array_equal(pop[i], pop[j]) for j in chosen):
            chosen.append(i)
    if not chosen:
        return None, float("nan"), {}
    refined, hist = refine_genomes(problem, pop[chosen], params_refine, params_final)
    fin = hist["final"]
    score = (
        fin["after"]["payload_kg"]
        if problem.spec.objective == "payload"
        else fin["after"]["fitness"]
    )
    best = int(np.argmax(score))
    return refined[best], float(fin["after"]["payload_kg"][best]), hist


__all__ = [
    "OBJECTIVES",
    "OPTIMIZERS",
    "RefineProblem",
    "SmoothController",
    "Smoothing",
    "Spec",
    "exact_score",
    "free_gene_indices",
    "gene_bounds",
    "penalised_objective",
    "refine_genomes",
    "refine_top_k",
    "smooth_vector_field",
    "soft_min_one",
]
