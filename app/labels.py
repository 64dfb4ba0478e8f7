"""The report's names for outputs: plain label, SI unit and report unit, in one table.

Every figure and table of the report names a quantity through :func:`describe`:
``describe("capsule.v_d")`` is ``("capsule descent rate", "m/s", "ft/s")``. A canopy's
outputs are declared once with ``{i}`` for its index (``chute[{i}].flyout`` →
"canopy 1 flyout angle"). The SI unit is the output's declared unit
(:mod:`parafmu.model.outputs`) or, for a quantity derived from the outputs, the unit
:data:`.figures.DERIVED_UNITS` gives it.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

from ..model.choices import MAX_ATTACH_POINTS
from ..model.outputs import CHUTE_OUTPUTS, GLOBAL_OUTPUTS
from ..model import report_units
from ..model.report_units import UNITS, report_unit
from .figures import DERIVED_UNITS

#: SI unit → the report's unit (from the one table, :mod:`parafmu.model.report_units`)
REPORT_UNITS = {unit: report_unit(unit)[0] for unit in UNITS} | {"1/s": "1/s"}

#: output name (``{i}``: canopy index) → plain label
LABELS = {
    "h": "capsule altitude",
    "q": "mean canopy dynamic pressure",
    "rho": "air density at the capsule",
    "capsule.r_n": "capsule North position",
    "capsule.r_e": "capsule East position",
    "capsule.r_d": "capsule Down position",
    "capsule.v_n": "capsule North velocity",
    "capsule.v_e": "capsule East velocity",
    "capsule.v_d": "capsule descent rate",
    "capsule.a_n": "capsule North acceleration",
    "capsule.a_e": "capsule East acceleration",
    "capsule.a_d": "capsule Down acceleration",
    "capsule.vrel_n": "capsule North air-relative velocity",
    "capsule.vrel_e": "capsule East air-relative velocity",
    "capsule.vrel_d": "capsule air-relative descent rate",
    "swing": "cluster swing angle from the vertical",
    "swing_e": "canopy 1 swing angle, East-Down plane",
    "swing_n": "canopy 1 swing angle, North-Down plane",
    "chute[{i}].r_n": "canopy {i} North position",
    "chute[{i}].r_e": "canopy {i} East position",
    "chute[{i}].r_d": "canopy {i} Down position",
    "chute[{i}].v_n": "canopy {i} North velocity",
    "chute[{i}].v_e": "canopy {i} East velocity",
    "chute[{i}].v_d": "canopy {i} descent rate",
    "chute[{i}].alpha": "canopy {i} angle of attack",
    "chute[{i}].flyout": "canopy {i} flyout angle",
    "chute[{i}].azimuth": "canopy {i} azimuth",
    "chute[{i}].azimuth_unwrapped": "canopy {i} azimuth (continuous)",
    "chute[{i}].tension": "riser {i} tension",
    "chute[{i}].q": "canopy {i} dynamic pressure",
    "chute[{i}].prox_distance": "canopy {i} distance to the nearest canopy",
    "chute[{i}].prox_angle": "canopy {i} proximity angle",
    "chute[{i}].drag_area": "canopy {i} drag area",
    "chute[{i}].stage": "canopy {i} reefing stage",
    "chute[{i}].peak_tension": "riser {i} peak tension so far",
    "capsule.phi": "capsule roll",
    "capsule.theta": "capsule pitch",
    "capsule.psi": "capsule yaw",
    "capsule.p": "capsule roll rate",
    "capsule.q": "capsule pitch rate",
    "capsule.r": "capsule yaw rate",
    "capsule.tilt": "capsule hang angle",
    "capsule.alpha_total": "capsule total angle of attack",
    "capsule.drag": "capsule drag",
} | {f"harness.leg[{k}].tension": f"harness leg {k} tension"
    for k in range(1, MAX_ATTACH_POINTS + 1)}

_SI_UNITS = {name: unit for name, unit, _ in GLOBAL_OUTPUTS + CHUTE_OUTPUTS} | DERIVED_UNITS
_CANOPY = re.compile(r"chute\[(\d+)\]")


class Quantity(NamedTuple):
    """How the report names a quantity and in which unit it shows it."""

    label: str
    si_unit: str
    unit: str

    @property
    def shown_unit(self) -> str:
        """The report unit as printed (``ft/s²``, not ``ft/s**2``)."""
        return display_unit(self.unit)


def describe(name: str) -> Quantity:
    """The plain label, SI unit and report unit of output (or derived quantity) ``name``.

    Raises
    ------
    KeyError
        ``name`` is not in the table (the message lists the accepted names).
    """
    match = _CANOPY.match(name)
    key = _CANOPY.sub("chute[{i}]", name, count=1) if match else name
    if key not in LABELS or key not in _SI_UNITS:
        raise KeyError(f"no report label for {name!r} (accepted: {', '.join(sorted(LABELS))}; "
                       "chute[i] for any canopy i)")
    label = LABELS[key].format(i=match.group(1)) if match else LABELS[key]
    si_unit = _SI_UNITS[key]
    return Quantity(label, si_unit, REPORT_UNITS.get(si_unit, si_unit))


def display_unit(unit: str) -> str:
    """A unit as the report prints it: powers as superscripts, ``1`` as ``–``."""
    if unit == "1":
        return "–"
    return re.sub(r"(?<=[a-z])([23])\b", lambda m: "²" if m.group(1) == "2" else "³", unit)


def to_report(values, unit: str):
    """Values in SI ``unit`` converted to the report's unit, and that unit."""
    return report_units.to_report(np.asarray(values), unit)
