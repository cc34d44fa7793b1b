"""Physical constants and the scaled unit system (the one place for numbers of nature).

SI values follow MODEL.md (reference values, not IAU ones). Inside the ODE the
state is scaled: length in AU, speed in v_E, time in TU = AU / v_E, mass in m0.
"""

from __future__ import annotations

import math

AU = 1.496e11  # m (the reference value)
GM_SUN = 1.327e20  # m^3 / s^2
V_EARTH = 29.78e3  # m / s, Earth's circular speed
G0 = 9.81  # m / s^2
YEAR = 365.25 * 86400.0  # s
AU_PER_YR = 4740.47  # m / s in 1 AU / yr (the paper's conversion)

GM_JUPITER = 1.26686534e17  # m^3 / s^2
R_JUPITER = 71492e3  # m
V_JUPITER = 13060.0  # m / s, Jupiter's circular speed
R_JUPITER_ORBIT_AU = 5.2
JUPITER_PERIOD_YR = 11.862  # sidereal period (yr): Jupiter's mean motion, 30.35 deg / yr
# Jupiter's ascending node on the ecliptic of J2000 (deg; Standish's J2000 mean elements: node
# 100.464 deg, inclination 1.303 deg): the 3D phasing input (model/dynamics3d.py)
JUPITER_NODE_DEG = 100.464

# the solar arrays' radiative equilibrium (model/thermal.py)
I0_SUN = 1361.0  # W / m^2, solar irradiance at 1 AU
SIGMA_SB = 5.670374419e-8  # W / (m^2 K^4), Stefan-Boltzmann constant
ZERO_C_K = 273.15  # K at 0 degC

TU = AU / V_EARTH  # s, the time unit of the scaled state
MU_SCALED = GM_SUN / (AU * V_EARTH**2)  # GM_sun in AU^3 / TU^2 (about 1.00025)

TWO_PI = 2.0 * math.pi
JUPITER_MEAN_MOTION = TWO_PI * TU / (JUPITER_PERIOD_YR * YEAR)  # rad / TU
JUPITER_NODE_RAD = math.radians(JUPITER_NODE_DEG)

# the heliosphere's nose (interstellar upwind direction), ecliptic J2000 (mission.sky=real)
NOSE_LON_DEG = 255.8
NOSE_LAT_DEG = 5.2
