"""Closed-form payload sensitivity to alpha_EPS and mu_s (MODEL.md section 8).

A reference trajectory fixes the thrust-acceleration history and hence the
propellant fraction mu_p = m_propellant / m0 and the power P0 = alpha_ref mu_EPS_ref m0.
Keeping P0 (and so the trajectory) while changing the specific power alpha_EPS
and the structure fraction mu_s only moves mass between EPS and payload:

    m_pl = m0 [(1 - mu_p) - mu_s - alpha_ref mu_EPS_ref / alpha_EPS].

The thrust cut-offs (MODEL.md section 2, e.g. the 0.1 m0 floor) play no part:
the rescaled craft flies the reference trajectory whatever its payload.

Pure numbers only: ``mode=sensitivity`` (:mod:`sombrero_jax.app.modes.sensitivity`)
evaluates the reference trajectory and writes the map, grid and thresholds.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..model.reference import PAPER, PUBLISHED_DESIGN

# MODEL.md section 8: published alpha_EPS thresholds (W/kg) at mu_s = PUBLISHED_DESIGN.mu_s,
# by payload (kg)
PUBLISHED_THRESHOLDS = {
    "direct": {100.0: 118.78, 1000.0: 158.80},
    "jga": {100.0: 71.80, 1000.0: 89.02},
}
THRESHOLD_PREFIX, THRESHOLD_SUFFIX = "alpha_threshold_", "kg_W_per_kg"


class SensitivityError(ValueError):
    """A reference whose masses cannot carry the closed form (missing or non-finite)."""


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
        """Propellant fraction m_propellant / m0 (-)."""
        return self.propellant_kg / self.m0_kg

    @property
    def P0_W(self) -> float:
        """Power at 1 AU, alpha_EPS m_EPS (W)."""
        return self.alpha_EPS * self.eps_mass_kg

    @property
    def payload_kg(self) -> float:
        """Payload (kg) at the reference's own alpha_EPS and mu_s."""
        return float(closed_form_payload(self, self.alpha_EPS, self.mu_s))

    def as_dict(self) -> dict:
        """JSON-ready masses (kg), alpha_EPS (W/kg), mu_s, mu_p, P0 (kW) and payload (kg)."""
        return {
            "label": self.label,
            "m0_kg": self.m0_kg,
            "propellant_kg": self.propellant_kg,
            "eps_mass_kg": self.eps_mass_kg,
            "alpha_EPS_W_per_kg": self.alpha_EPS,
            "mu_s": self.mu_s,
            "mu_p": self.mu_p,
            "P0_kW": self.P0_W / 1e3,
            "payload_kg": self.payload_kg,
        }


def reference_from_summary(
    summary: Mapping, *, alpha_EPS: float, mu_s: float, label: str = ""
) -> Reference:
    """Reference from a summary / evaluate_population row (launch_mass_kg, propellant_kg,
    eps_mass_kg in kg) flown at alpha_EPS (W/kg) and structure fraction mu_s. Raises
    SensitivityError on missing or non-finite masses."""
    try:
        m0, mp, me = (float(summary[k]) for k in ("launch_mass_kg", "propellant_kg", "eps_mass_kg"))
    except (KeyError, TypeError, ValueError) as exc:
        raise SensitivityError(
            f"reference summary lacks a finite {exc}: need launch_mass_kg, propellant_kg, "
            "eps_mass_kg"
        ) from None
    if not (np.isfinite([m0, mp, me]).all() and m0 > 0):
        raise SensitivityError(
            f"reference summary has non-finite masses (m0={m0}, propellant={mp}, m_EPS={me})"
        )
    return Reference(m0, mp, me, float(alpha_EPS), float(mu_s), label)


def paper_reference(case: str) -> Reference:
    """The published table's masses (kg) of the case's published genome (coarse integration), flown
    at PUBLISHED_DESIGN's alpha_EPS and mu_s."""
    if case not in PAPER:
        raise SensitivityError(
            f"case={case!r} has no published table: allowed one of {tuple(PAPER)}"
        )
    return reference_from_summary(
        PAPER[case],
        alpha_EPS=PUBLISHED_DESIGN.alpha_EPS_W_per_kg,
        mu_s=PUBLISHED_DESIGN.mu_s,
        label="published table (paper, coarse integration)",
    )


def closed_form_payload(ref: Reference, alpha_EPS: ArrayLike, mu_s: ArrayLike) -> np.ndarray:
    """Payload (kg) of the rescaled reference craft at specific power alpha_EPS (W/kg) and structure
    mu_s.

    Broadcasts over alpha_EPS and mu_s; negative where the rescaled craft is infeasible.
    """
    a = np.asarray(alpha_EPS, dtype=np.float64)
    s = np.asarray(mu_s, dtype=np.float64)
    return ref.m0_kg * ((1.0 - ref.mu_p) - s) - ref.P0_W / a


def alpha_threshold(ref: Reference, payload_kg: float, mu_s: float) -> float:
    """Specific power (W/kg) at which the rescaled reference delivers `payload_kg` (kg) at structure
    `mu_s`.

    inf when no alpha_EPS suffices (structure + propellant + payload exceed m0).
    """
    margin = ref.m0_kg * ((1.0 - ref.mu_p) - mu_s) - payload_kg  # kg left for the EPS
    return float(ref.P0_W / margin) if margin > 0.0 else float("inf")


def threshold_key(payload_kg: float) -> str:
    """sensitivity.json key of the alpha_EPS threshold (W/kg) for a payload (kg)."""
    return f"{THRESHOLD_PREFIX}{payload_kg:g}{THRESHOLD_SUFFIX}"


def thresholds(ref: Reference, payloads_kg: Iterable[float], mu_s: float) -> dict[str, float]:
    """threshold_key(m) -> alpha_EPS threshold (W/kg) at structure mu_s, for each payload m (kg)."""
    return {threshold_key(float(m)): alpha_threshold(ref, float(m), mu_s) for m in payloads_kg}


def payload_grid(
    ref: Reference, alpha_EPS: tuple[float, float, int], mu_s: tuple[float, float, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed form on an even grid: alpha_EPS = (min, max, n) in W/kg, mu_s = (min, max, n).

    Returns (alpha (n_alpha,) W/kg, mu_s (n_mu_s,), payload (n_mu_s, n_alpha) kg).
    """
    alpha = np.linspace(float(alpha_EPS[0]), float(alpha_EPS[1]), int(alpha_EPS[2]))
    mus = np.linspace(float(mu_s[0]), float(mu_s[1]), int(mu_s[2]))
    return alpha, mus, closed_form_payload(ref, alpha[None, :], mus[:, None])


def format_thresholds(out: Mapping) -> str:
    """Plain-text table of a sensitivity.json: threshold alpha_EPS (W/kg) of every reference variant
    (and the published values)."""
    keys = [k for k in out if k.startswith(THRESHOLD_PREFIX)]
    lines = [
        f"alpha_EPS thresholds (W/kg) at mu_s = {out['threshold_mu_s']:.2f}, case {out['case']}"
    ]
    head = f"  {'reference':<12}" + "".join(
        f"{k[len(THRESHOLD_PREFIX) : -len(THRESHOLD_SUFFIX)] + 'kg':>12}" for k in keys
    )
    lines.append(head)
    rows = list(out["variants"].items())
    if "published_thresholds" in out:
        rows.append(("published", out["published_thresholds"]))
    for name, v in rows:
        cells = "".join(f"{v[k]:>12.2f}" if v.get(k) is not None else f"{'-':>12}" for k in keys)
        lines.append(f"  {name:<12}{cells}")
    return "\n".join(lines)
