"""Published reference values of the hot-started genomes (MODEL.md section 9).

``PAPER`` is the published table (coarse integration, rtol = atol = 1e-5 on the raw
SI state); ``CONVERGED`` is the same genomes integrated to convergence, which this
project must reproduce. Keys follow summary.json. ``PUBLISHED_DESIGN`` is the
design point at which the published genomes were optimised (the default config).
"""

from __future__ import annotations

from typing import NamedTuple


class DesignPoint(NamedTuple):
    """A mission / spacecraft design point (field names follow summary.json)."""

    alpha_EPS_W_per_kg: float  # W/kg, specific power of arrays + PPU at 1 AU
    mu_s: float  # structure mass fraction of m0
    r_SOM_AU: float  # AU, solar Oberth manoeuvre perihelion
    t_target_yr: float  # yr, time allowed to reach r_target_AU


# where the published genomes were optimised (MODEL.md sections 8, 9)
PUBLISHED_DESIGN = DesignPoint(alpha_EPS_W_per_kg=200.0, mu_s=0.30, r_SOM_AU=0.30, t_target_yr=25.0)

PAPER = {
    "direct": {
        "payload_kg": 1551.0,
        "t_200AU_yr": 24.34,
        "r_min_AU": 0.303,
        "P0_kW": 424.1,
        "eps_mass_kg": 2120.0,
        "propellant_kg": 6961.0,
        "structure_mass_kg": 4557.0,
        "launch_mass_kg": 15189.0,
        "dv_ep_ms": 36191.0,
        "max_thrust_N": 64.8,
        "P_at_rmin_kW": 2542.8,
        "v_inf_AU_per_yr": 9.03,
        "fitness": 5.5499,
    },
    "jga": {
        "payload_kg": 3083.0,
        "t_200AU_yr": 24.97,
        "r_min_AU": 0.308,
        "P0_kW": 334.2,
        "eps_mass_kg": 1671.0,
        "propellant_kg": 5878.0,
        "structure_mass_kg": 4557.0,
        "launch_mass_kg": 15189.0,
        "dv_ep_ms": 28798.0,
        "max_thrust_N": 49.8,
        "P_at_rmin_kW": 1954.9,
        "dv_jga_ms": 10627.0,
        "v_inf_AU_per_yr": 9.30,
        "fitness": 7.1092,
    },
}

CONVERGED = {
    "direct": {
        "payload_kg": 1551.3,
        "t_200AU_yr": 24.339,
        "r_min_AU": 0.3036,
        "P0_kW": 424.08,
        "eps_mass_kg": 2120.4,
        "propellant_kg": 6960.7,
        "structure_mass_kg": 4556.7,
        "launch_mass_kg": 15189.0,
        "dv_ep_ms": 36080.0,
        "max_thrust_N": 64.6,
        "P_at_rmin_kW": 2535.5,
        "v_inf_AU_per_yr": 9.034,
        "fitness": 5.5506,
        "energy_gain_ep_J_per_kg": 1.3606e9,
        "energy_gain_analytic_J_per_kg": 1.3605e9,
        "oberth_leverage": 2.94,
    },
    "jga": {
        "payload_kg": 3110.1,
        "t_200AU_yr": 24.979,
        "r_min_AU": 0.3078,
        "P0_kW": 334.16,
        "eps_mass_kg": 1670.8,
        "propellant_kg": 5851.4,
        "structure_mass_kg": 4556.7,
        "launch_mass_kg": 15189.0,
        "dv_ep_ms": 28637.0,
        "max_thrust_N": 49.9,
        "P_at_rmin_kW": 1957.3,
        "speed_after_flyby_ms": 48195.0,
        "dv_jga_ms": 10626.0,
        "v_inf_AU_per_yr": 9.391,
        "fitness": 7.1071,
        "energy_gain_ep_J_per_kg": 9.7875e8,
        "energy_gain_jga_J_per_kg": 4.5567e8,
        "energy_gain_analytic_J_per_kg": 1.4343e9,
    },
}
