"""Closed-form payload sensitivity to alpha_EPS and mu_s (MODEL.md section 8).

A reference trajectory fixes the thrust-acceleration history and hence the
propellant fraction mu_p = m_propellant / m0 and the power P0 = alpha_ref mu_EPS_ref m0.
Keeping P0 (and so the trajectory) while changing the specific power alpha_EPS
and the structure fraction mu_s only moves mass between EPS and payload:

    m_pl = m0 [(1 - mu_p) - mu_s - alpha_ref mu_EPS_ref / alpha_EPS].

The thrust cut-offs (MODEL.md section 2, e.g. the 0.1 m0 floor) play no part:
the rescaled craft flies the reference trajectory whatever its payload.

``python -m sombrero_jax.run +case=direct mode=sensitivity`` writes, for cfg.case:
sensitivity_map.png, sensitivity_grid.csv and sensitivity.json.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .config import ConfigError, published_genome_path, resolve_genome_path, validate_launch_genes
from .io import write_csv, write_json
from .reference import PAPER

# MODEL.md section 8: published alpha_EPS thresholds (W/kg) at mu_s = 0.30, by payload (kg)
PUBLISHED_THRESHOLDS = {
    "direct": {100.0: 118.78, 1000.0: 158.80},
    "jga": {100.0: 71.80, 1000.0: 89.02},
}
PAPER_ALPHA_EPS = 200.0  # W/kg, the published genomes' design point
PAPER_MU_S = 0.30


class Reference(NamedTuple):
    """Mass budget of a reference trajectory (what the closed form holds fixed)."""

    m0_kg: float  # launch mass
    propellant_kg: float
    eps_mass_kg: float
    alpha_EPS: float  # W/kg at which the trajectory was flown
    mu_s: float  # structure fraction at which it was flown
    label: str = ""

    @property
    def mu_p(self) -> float:
        return self.propellant_kg / self.m0_kg

    @property
    def P0_W(self) -> float:
        return self.alpha_EPS * self.eps_mass_kg

    @property
    def payload_kg(self) -> float:
        return float(closed_form_payload(self, self.alpha_EPS, self.mu_s))

    def as_dict(self) -> dict:
        return {
            "label": self.label, "m0_kg": self.m0_kg, "propellant_kg": self.propellant_kg,
            "eps_mass_kg": self.eps_mass_kg, "alpha_EPS_W_per_kg": self.alpha_EPS, "mu_s": self.mu_s,
            "mu_p": self.mu_p, "P0_kW": self.P0_W / 1e3, "payload_kg": self.payload_kg,
        }


def reference_from_summary(summary, *, alpha_EPS: float, mu_s: float, label: str = "") -> Reference:
    """Reference from a summary / evaluate_population row (launch_mass_kg, propellant_kg, eps_mass_kg)."""
    try:
        m0, mp, me = (float(summary[k]) for k in ("launch_mass_kg", "propellant_kg", "eps_mass_kg"))
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"reference summary lacks a finite {exc}: need launch_mass_kg, propellant_kg, "
                          "eps_mass_kg") from None
    if not (np.isfinite([m0, mp, me]).all() and m0 > 0):
        raise ConfigError(f"reference summary has non-finite masses (m0={m0}, propellant={mp}, m_EPS={me})")
    return Reference(m0, mp, me, float(alpha_EPS), float(mu_s), label)


def paper_reference(case: str) -> Reference:
    """The published table's masses of the case's published genome (coarse integration)."""
    if case not in PAPER:
        raise ConfigError(f"case={case!r} has no published table: allowed one of {tuple(PAPER)}")
    return reference_from_summary(PAPER[case], alpha_EPS=PAPER_ALPHA_EPS, mu_s=PAPER_MU_S,
                                  label="published table (paper, coarse integration)")


def closed_form_payload(ref: Reference, alpha_EPS, mu_s) -> np.ndarray:
    """Payload (kg) of the rescaled reference craft at specific power alpha_EPS (W/kg) and structure mu_s.

    Broadcasts over alpha_EPS and mu_s; negative where the rescaled craft is infeasible.
    """
    a = np.asarray(alpha_EPS, dtype=np.float64)
    s = np.asarray(mu_s, dtype=np.float64)
    return ref.m0_kg * ((1.0 - ref.mu_p) - s) - ref.P0_W / a


def alpha_threshold(ref: Reference, payload_kg: float, mu_s: float) -> float:
    """Specific power (W/kg) at which the rescaled reference delivers `payload_kg` at structure `mu_s`.

    inf when no alpha_EPS suffices (structure + propellant + payload exceed m0).
    """
    margin = ref.m0_kg * ((1.0 - ref.mu_p) - mu_s) - payload_kg  # kg left for the EPS
    return float(ref.P0_W / margin) if margin > 0.0 else float("inf")


def threshold_key(payload_kg: float) -> str:
    return f"alpha_threshold_{payload_kg:g}kg_W_per_kg"


def thresholds(ref: Reference, payloads_kg, mu_s: float) -> dict[str, float]:
    return {threshold_key(float(m)): alpha_threshold(ref, float(m), mu_s) for m in payloads_kg}


def payload_grid(ref: Reference, se) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(alpha (n_alpha,), mu_s (n_mu_s,), payload (n_mu_s, n_alpha)) on the sensitivity config's grid."""
    alpha = np.linspace(se.alpha_min, se.alpha_max, int(se.n_alpha))
    mu_s = np.linspace(se.mu_s_min, se.mu_s_max, int(se.n_mu_s))
    return alpha, mu_s, closed_form_payload(ref, alpha[None, :], mu_s[:, None])


def write_grid_csv(path: str | Path, alpha: np.ndarray, mu_s: np.ndarray, payload: np.ndarray) -> None:
    """Long format: one row per grid point (alpha_EPS_W_per_kg, mu_s, payload_kg)."""
    A, S = np.meshgrid(alpha, mu_s)
    write_csv(path, {"alpha_EPS_W_per_kg": A.ravel(), "mu_s": S.ravel(), "payload_kg": payload.ravel()})


def plot_map(ref: Reference, alpha, mu_s, payload, path: str | Path, *, title: str = "",
             step_kg: float = 1000.0, threshold_mu_s: float | None = None,
             threshold_values: dict[float, float] | None = None) -> None:
    """Heat map of payload with labelled isolines every step_kg, the m_pl = 0 boundary, the 100 kg
    isoline dashed, the reference point and (optionally) the thresholds at threshold_mu_s marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.6, 5.6), constrained_layout=True)
    top = float(np.ceil(max(float(np.nanmax(payload)), step_kg) / 500.0) * 500.0)
    ax.set_facecolor("0.88")
    # contourf leaves values below the lowest level (m_pl < 0) unfilled, with an exact boundary
    mesh = ax.contourf(alpha, mu_s, payload, levels=np.linspace(0.0, top, 41), cmap="viridis")
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("payload at 200 AU (kg)")
    if payload.min() < 0.0:
        ax.contourf(alpha, mu_s, payload, levels=[payload.min() - 1.0, 0.0], colors="none", hatches=["//"])

    levels = np.arange(step_kg, top, step_kg)
    if levels.size:
        cs = ax.contour(alpha, mu_s, payload, levels=levels, colors="white", linewidths=1.0)
        ax.clabel(cs, fmt=lambda v: f"{v:,.0f} kg", fontsize=8)
    ax.contour(alpha, mu_s, payload, levels=[0.0], colors="black", linewidths=2.0)
    ax.contour(alpha, mu_s, payload, levels=[100.0], colors="aqua", linewidths=1.4, linestyles="--")
    # the two lines run close together: label them by hand, on either side
    box = dict(boxstyle="round,pad=0.2", fc="white", ec="0.4", alpha=0.9)
    for level, frac, offset, text in ((0.0, 0.75, (-78, 12), "m_pl = 0"), (100.0, 0.2, (22, -4), "100 kg")):
        s_lab = mu_s[0] + frac * (mu_s[-1] - mu_s[0])
        a_lab = alpha_threshold(ref, level, s_lab)
        if alpha[0] <= a_lab <= alpha[-1]:
            ax.annotate(text, (a_lab, s_lab), xytext=offset, textcoords="offset points", fontsize=8,
                        bbox=box, arrowprops=dict(arrowstyle="-", color="0.2", lw=0.8))

    if threshold_mu_s is not None:
        ax.axhline(threshold_mu_s, color="0.3", lw=0.6, ls=":")
        for i, (m, a) in enumerate(sorted((threshold_values or {}).items())):
            if np.isfinite(a) and alpha[0] <= a <= alpha[-1]:
                ax.plot(a, threshold_mu_s, marker="o", ms=5, color="tab:red", zorder=6)
                # alternate below-left / above-right so that close thresholds stay readable
                xy, ha = ((-6, -28), "right") if i % 2 == 0 else ((6, 8), "left")
                ax.annotate(f"{a:.2f} W/kg\n({m:g} kg)", (a, threshold_mu_s), xytext=xy, ha=ha,
                            textcoords="offset points", fontsize=7, color="tab:red",
                            bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.8))
    ax.plot(ref.alpha_EPS, ref.mu_s, marker="*", ms=15, color="tab:orange", mec="black", zorder=7,
            label=f"reference: {ref.alpha_EPS:g} W/kg, mu_s = {ref.mu_s:.2f}, {ref.payload_kg:,.0f} kg")
    ax.plot([], [], color="black", lw=2.0, label="m_pl = 0 (feasibility boundary)")
    ax.plot([], [], color="aqua", lw=1.4, ls="--", label="100 kg")
    ax.plot([], [], color="white", lw=1.0, label=f"every {step_kg:,.0f} kg")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9, facecolor="0.7", edgecolor="0.3")
    ax.set_xlabel("specific power alpha_EPS (W/kg)")
    ax.set_ylabel("structure fraction mu_s")
    ax.set_title(title or ref.label, fontsize=9)
    fig.savefig(path, dpi=140)
    plt.close(fig)


def _is_published(cfg, genome_path: Path) -> bool:
    return cfg.case in PAPER and genome_path.resolve() == published_genome_path(cfg.case).resolve()


def trajectory_reference(cfg, genome_path: Path) -> tuple[Reference, dict]:
    """Evaluate the genome under cfg (solver tolerance of the config); return (reference, summary)."""
    from .genome import load_genome
    from .params import layout_of
    from .report import summarize

    genome, _ = load_genome(genome_path, layout_of(cfg))
    validate_launch_genes(cfg, genome, source=f"genome {genome_path.name}")
    summary = summarize(cfg, genome)
    ref = reference_from_summary(summary, alpha_EPS=cfg.spacecraft.alpha_EPS, mu_s=cfg.spacecraft.mu_s,
                                 label=f"{genome_path.name} evaluated at rtol = {cfg.solver.rtol:g}")
    return ref, summary


def _warn_if_other_point(cfg, genome_path: Path) -> None:
    """A best_genome.json optimised at other parameters flies another trajectory under this config."""
    from .sweep import _job_config, point_of

    job_cfg = _job_config(genome_path)
    if job_cfg is None:
        return
    try:
        theirs, ours = point_of(job_cfg), point_of(cfg)
    except (TypeError, ValueError):
        return
    diff = [f"{k}: {theirs[k]:g} there, {ours[k]:g} here" for k in ours if not np.isclose(theirs[k], ours[k])]
    if diff:
        print(f"warning: {genome_path} was optimised at other parameters ({'; '.join(diff)}); pass the same "
              "overrides to evaluate its trajectory as optimised", file=sys.stderr, flush=True)


def _rel(a: float, b: float) -> float | None:
    return (a - b) / b if np.isfinite(a) else None


def main(cfg, run_dir: Path) -> dict:
    """mode=sensitivity: closed-form map and thresholds of one reference trajectory for cfg.case."""
    se = cfg.sensitivity
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    genome_path = resolve_genome_path(cfg)
    published = _is_published(cfg, genome_path)
    if se.reference == "paper" and not published:
        raise ConfigError(f"sensitivity.reference='paper' uses the published table of the published genome; "
                          f"genome={cfg.genome!r} is another genome: use sensitivity.reference=trajectory")

    out: dict = {"case": cfg.case, "genome": str(genome_path), "reference_kind": se.reference,
                 "threshold_mu_s": float(se.threshold_mu_s)}
    variants: dict[str, Reference] = {}
    if se.reference == "trajectory" or published:
        _warn_if_other_point(cfg, genome_path)
        print(f"evaluating the reference trajectory {genome_path} (rtol = {cfg.solver.rtol:g})", flush=True)
        ref_t, summary = trajectory_reference(cfg, genome_path)
        variants["trajectory"] = ref_t
        out["reference_summary"] = {k: summary.get(k) for k in
                                    ("payload_kg", "t_200AU_yr", "r_min_AU", "fitness", "feasible")}
        out["reference_feasible"] = bool(summary.get("feasible"))
        if not out["reference_feasible"]:
            print(f"warning: the reference trajectory is not feasible (fitness {summary.get('fitness')} < 4: it "
                  f"misses {cfg.mission.r_target_AU:g} AU within {cfg.mission.t_target_yr:g} yr); the map "
                  "rescales it all the same", file=sys.stderr, flush=True)
    if published:
        variants["paper"] = paper_reference(cfg.case)
    ref = variants[se.reference]

    ths = thresholds(ref, se.thresholds_kg, se.threshold_mu_s)
    out.update(ths)
    out["reference"] = ref.as_dict()
    out["variants"] = {name: {"reference": r.as_dict(), **thresholds(r, se.thresholds_kg, se.threshold_mu_s)}
                       for name, r in variants.items()}
    pub = PUBLISHED_THRESHOLDS.get(cfg.case, {}) if np.isclose(se.threshold_mu_s, PAPER_MU_S) else {}
    if pub:
        out["published_thresholds"] = {threshold_key(m): a for m, a in pub.items()}
        for name, v in out["variants"].items():
            v["rel_error_vs_published"] = {threshold_key(m): _rel(v.get(threshold_key(m), np.nan), a)
                                           for m, a in pub.items() if threshold_key(m) in v}

    alpha, mu_s, payload = payload_grid(ref, se)
    write_grid_csv(run_dir / "sensitivity_grid.csv", alpha, mu_s, payload)
    case_name = {"direct": "Direct", "jga": "JGA"}.get(cfg.case, str(cfg.case))
    plot_map(ref, alpha, mu_s, payload, run_dir / "sensitivity_map.png",
             title=f"{case_name} case: closed-form payload (same trajectory, rescaled masses)\n"
                   f"reference: {ref.label}",
             step_kg=se.isoline_step_kg, threshold_mu_s=se.threshold_mu_s,
             threshold_values={float(m): ths[threshold_key(float(m))] for m in se.thresholds_kg})
    out["files"] = ["sensitivity_map.png", "sensitivity_grid.csv", "sensitivity.json"]
    write_json(run_dir / "sensitivity.json", out)
    print(format_thresholds(out), flush=True)
    print(f"wrote {', '.join(out['files'])} to {run_dir}", flush=True)
    return out


def format_thresholds(out: dict) -> str:
    """Plain-text table: threshold alpha_EPS of every reference variant (and the published values)."""
    keys = [k for k in out if k.startswith("alpha_threshold_")]
    lines = [f"alpha_EPS thresholds (W/kg) at mu_s = {out['threshold_mu_s']:.2f}, case {out['case']}"]
    head = f"  {'reference':<12}" + "".join(f"{k[16:-9]:>12}" for k in keys)
    lines.append(head)
    rows = [(n, v) for n, v in out["variants"].items()]
    if "published_thresholds" in out:
        rows.append(("published", out["published_thresholds"]))
    for name, v in rows:
        cells = "".join(f"{v[k]:>12.2f}" if v.get(k) is not None else f"{'-':>12}" for k in keys)
        lines.append(f"  {name:<12}{cells}")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print("run it as: python -m sombrero_jax.run +case=direct mode=sensitivity", file=sys.stderr)
    sys.exit(2)
