"""The report's units, declared once: their sizes in SI and the SI unit each displays.

The core is SI throughout; the NESC report states its cases in feet, pounds, psf and
degrees. This table is the one place those units are defined: case files
(:mod:`.units`), the FMU's display units (``fmu_src/packaging``), trim tables, CSV
files in report units and the figures all read it. The sizes are exact by definition
(1 ft = 0.3048 m, 1 lbf = 4.4482216152605 N, 1 lb = 1 lbf / g0, 1 slug = 1 lbf·s²/ft).
"""

from __future__ import annotations

import math

#: Standard gravity [m/s2] (flat, non-rotating Earth).
G0 = 9.80665
#: International foot [m].
FT = 0.3048
#: Pound-force [N].
LBF = 4.4482216152605
#: Pound-mass [kg].
LBM = LBF / G0
#: Slug [kg] (1 lbf·s²/ft).
SLUG = LBF / FT
#: Slug per cubic foot [kg/m3].
SLUG_PER_FT3 = SLUG / FT**3
#: Degree [rad].
DEG = math.pi / 180.0

#: SI unit → (quantity, SI base exponents, ((display unit, its size in the SI unit), …)):
#: the first display unit is the report's; the FMU declares them all.
UNITS = {
    "m": ("Length", {"m": 1}, (("ft", FT),)),
    "m2": ("Area", {"m": 2}, (("ft2", FT**2),)),
    "m3": ("Volume", {"m": 3}, (("ft3", FT**3),)),
    "m/s": ("Velocity", {"m": 1, "s": -1}, (("ft/s", FT),)),
    "m/s2": ("Acceleration", {"m": 1, "s": -2}, (("ft/s2", FT),)),
    "kg": ("Mass", {"kg": 1}, (("lb", LBM), ("slug", SLUG))),
    "N": ("Force", {"kg": 1, "m": 1, "s": -2}, (("lbf", LBF),)),
    "N.m.s/rad": ("RotationalDamping", {"kg": 1, "m": 2, "s": -1, "rad": -1},
                  (("lbf.ft.s/deg", LBF * FT / DEG),)),
    "N/m": ("Stiffness", {"kg": 1, "s": -2}, (("lbf/ft", LBF / FT),)),
    "N.s/m": ("Damping", {"kg": 1, "s": -1}, (("lbf.s/ft", LBF / FT),)),
    "Pa": ("Pressure", {"kg": 1, "m": -1, "s": -2}, (("psf", LBF / FT**2),)),
    "kg/m3": ("Density", {"kg": 1, "m": -3}, (("slug/ft3", SLUG_PER_FT3),)),
    "1/m": ("InverseLength", {"m": -1}, (("1/ft", 1.0 / FT),)),
    "rad": ("Angle", {"rad": 1}, (("deg", DEG),)),
    "rad/s": ("AngularVelocity", {"rad": 1, "s": -1}, (("deg/s", DEG),)),
    "1/rad": ("PerAngle", {"rad": -1}, (("1/deg", 1.0 / DEG),)),
    "kg.m2": ("MomentOfInertia", {"kg": 1, "m": 2}, (("slug.ft2", SLUG * FT**2),)),
    "N.m": ("Torque", {"kg": 1, "m": 2, "s": -2}, (("lbf.ft", LBF * FT),)),
    "s": ("Time", {"s": 1}, ()),
    "1": ("Coefficient", {}, ()),
}


def report_unit(si_unit: str) -> tuple[str, float]:
    """The report's unit of an SI unit and its size in it (``"m"`` → ``("ft", 0.3048)``);
    the SI unit itself (size 1) where the report uses SI (seconds, coefficients)."""
    displays = UNITS[si_unit][2] if si_unit in UNITS else ()
    return displays[0] if displays else (si_unit, 1.0)


def to_report(value, si_unit: str):
    """``value`` [si_unit] in the report's unit: (value, unit name)."""
    name, size = report_unit(si_unit)
    return value / size, name
