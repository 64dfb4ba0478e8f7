"""Air density models (SI): constant, exponential, US Standard Atmosphere 1976.

* constant: ρ = ρ0.
* exponential (Appendix B): ρ = A·exp(−B·h), with A = 0.002377 slug/ft³ and
  B = 0.0000299 1/ft in the report.
* US Standard Atmosphere 1976 (NOAA-S/T 76-1562), the seven layers below 86 km:
  geopotential altitude H = r0·h/(r0 + h) with r0 = 6 356 766 m; in a layer of base
  H_b, T_b, P_b and lapse rate L_b, T = T_b + L_b·(H − H_b) and
  P = P_b·(T_b/T)^(g0·M0/(R*·L_b)) (or P_b·exp(−g0·M0·(H − H_b)/(R*·T_b)) when
  L_b = 0); ρ = P·M0/(R*·T). The layer base pressures are computed from these
  formulas at import, so the layers join continuously. The standard ends at 86 km
  geometric (84.852 km geopotential), where the parameters stop ``init.h``; above it
  an isothermal layer at the top temperature (186.95 K; the standard's own 86–91 km
  is isothermal too) continues it: temperature and pressure stay positive and
  continuous, and the density is never NaN (it decays with a 5.5 km scale height).
"""

import math

import numpy as np

from .choices import AtmosphereModel
from .jit import inline
from .parameters import G0


EARTH_RADIUS = 6356766.0          # r0 [m], US1976
GAS_CONSTANT = 8.31432            # R* [N m / (mol K)], US1976
MOLAR_MASS = 28.9644e-3           # M0 [kg/mol], US1976
_R_AIR = GAS_CONSTANT / MOLAR_MASS

#: Layer bases: geopotential altitude [m], lapse rate [K/m]; the last, isothermal one
#: starts at the standard's top (86 km geometric).
_BASES = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0])
_LAPSE = np.array([-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002, 0.0])
_TOP_LAYER = len(_BASES) - 1


def _layer_tables():
    temps, press = [288.15], [101325.0]
    for k in range(len(_BASES) - 1):
        dh = _BASES[k + 1] - _BASES[k]
        t_top = temps[k] + _LAPSE[k] * dh
        if _LAPSE[k] == 0.0:
            p_top = press[k] * math.exp(-G0 * dh / (_R_AIR * temps[k]))
        else:
            p_top = press[k] * (temps[k] / t_top) ** (G0 / (_R_AIR * _LAPSE[k]))
        temps.append(t_top)
        press.append(p_top)
    return np.array(temps), np.array(press)


_TEMPS, _PRESS = _layer_tables()


@inline
def us1976(h):
    """Density [kg/m3], temperature [K] and pressure [Pa] of US1976 at altitude h [m]."""
    geo = EARTH_RADIUS * h / (EARTH_RADIUS + h)
    k = 0
    while k < _TOP_LAYER and geo >= _BASES[k + 1]:
        k += 1
    lapse = _LAPSE[k]
    temp = _TEMPS[k] + lapse * (geo - _BASES[k])
    if lapse == 0.0:
        press = _PRESS[k] * math.exp(-G0 * (geo - _BASES[k]) / (_R_AIR * _TEMPS[k]))
    else:
        press = _PRESS[k] * (_TEMPS[k] / temp) ** (G0 / (_R_AIR * lapse))
    return press / (_R_AIR * temp), temp, press


@inline
def density(model, h, rho0, a, b):
    """Air density [kg/m3] at altitude h [m] for the model code (0, 1, 2)."""
    if model == AtmosphereModel.CONSTANT:
        return rho0
    if model == AtmosphereModel.EXPONENTIAL:
        return a * math.exp(-b * h)
    return us1976(h)[0]


@inline
def us1976_slope(h):
    """dρ/dh [kg/m4] of US1976 at altitude h [m]: hydrostatic within a layer,
    dP/dH = −g0·ρ and dT/dH = L_b, so dρ/dH = −ρ·(g0/(R·T) + L_b/T), times
    dH/dh = (r0/(r0 + h))²."""
    geo = EARTH_RADIUS * h / (EARTH_RADIUS + h)
    k = 0
    while k < _TOP_LAYER and geo >= _BASES[k + 1]:
        k += 1
    rho, temp, _ = us1976(h)
    ratio = EARTH_RADIUS / (EARTH_RADIUS + h)
    return -rho * (G0 / (_R_AIR * temp) + _LAPSE[k] / temp) * ratio * ratio


@inline
def density_slope(model, h, rho, b):
    """dρ/dh [kg/m4] at altitude h [m] where the density is ``rho``: 0 (constant),
    −B·ρ (exponential), the hydrostatic slope of US1976."""
    if model == AtmosphereModel.CONSTANT:
        return 0.0
    if model == AtmosphereModel.EXPONENTIAL:
        return -b * rho
    return us1976_slope(h)
