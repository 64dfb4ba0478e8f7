"""Units at the edge: the report's units (lbf, lb, slug, ft, psf, fps, deg) to SI and back.

The core is unitless SI; this module is the one place quantities with units are
parsed (case files) or produced (reports), with pint.
"""

from __future__ import annotations

import re
from functools import lru_cache

import pint


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The shared unit registry, with the report's abbreviations defined."""
    ureg = pint.UnitRegistry()
    ureg.define("psf = pound_force / foot ** 2")
    ureg.define("fps = foot / second")
    return ureg


def parse(text, unit: str, key: str) -> float:
    """``text`` (e.g. ``"328.087 lb"``, or a plain number when ``unit`` is
    dimensionless) as a float in ``unit``.

    Raises
    ------
    ValueError
        Naming ``key``, when the text is not a quantity of the unit's dimension, or a
        plain number is given for a dimensional quantity (an angle needs its unit too).
    """
    ureg = registry()
    target = ureg.Unit(_pint_unit(unit))
    if isinstance(text, bool):
        raise ValueError(f"{key}: expected a quantity in {unit}, got {text!r}")
    if isinstance(text, (int, float)):
        if unit != "rad" and target.dimensionless:  # an angle must say deg or rad
            return float(text)
        raise ValueError(f"{key}: {text!r} needs a unit (a quantity in {unit}, "
                         f"e.g. \"{text} {_example(unit)}\")")
    if not isinstance(text, str):
        raise ValueError(f"{key}: expected a quantity in {unit}, got {text!r}")
    try:
        quantity = ureg.Quantity(text)
    except Exception as exc:  # pint raises several kinds
        raise ValueError(f"{key}: cannot read {text!r} as a quantity ({exc})") from None
    try:
        return float(quantity.to(target).magnitude)
    except pint.DimensionalityError:
        raise ValueError(f"{key}: {text!r} is not a quantity in {unit}") from None


def convert(value: float, unit: str, to: str) -> float:
    """Convert ``value`` from ``unit`` to ``to`` (both pint-readable or FMI-style)."""
    ureg = registry()
    return float(ureg.Quantity(value, _pint_unit(unit)).to(_pint_unit(to)).magnitude)


def _pint_unit(unit: str) -> str:
    """FMI-style unit names (``m2``, ``kg/m3``, ``N.s/m``, ``1``) in pint syntax."""
    if unit in ("", "1"):
        return "dimensionless"
    text = re.sub(r"([a-zA-Z])(\d)", r"\1**\2", unit)
    return text.replace(".", "*")


def _example(unit: str) -> str:
    return {"rad": "deg", "m": "ft", "kg": "lb", "m/s": "ft/s", "Pa": "psf",
            "N": "lbf", "m2": "ft**2", "kg/m3": "slug/ft**3"}.get(unit, unit)


def decimals_tolerance(text: str) -> float:
    """Half a unit of the last digit stated in ``text`` (``"1.198 psf"`` → 0.0005)."""
    number = text.strip().split()[0]
    mantissa = number.lower().split("e")[0]
    exponent = int(number.lower().split("e")[1]) if "e" in number.lower() else 0
    places = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10.0 ** (exponent - places)
