"""Units at the edge: the report's units (lbf, lb, slug, ft, psf, fps, deg) to SI and back.

The core is unitless SI; this module is the one place quantities with units are
parsed (case files) or produced (reports), with pint.

A quantity in a case file is read by a small grammar of its own, never by pint's
expression evaluator (which computes ``9**9**9`` on integers and reads ``√2 ft`` as
2 ft): exactly ``number [unit]``, where the number is a finite decimal and the unit a
product of unit names with small integer powers (see :func:`read`). pint only names
the units and converts them. Angles are dimensionless to pint; here they count as a
dimension of their own (the power of radian in the unit), so ``12 deg`` is no
coefficient and ``0.5`` no angle.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import lru_cache

import pint


@lru_cache(maxsize=1)
def registry() -> pint.UnitRegistry:
    """The shared unit registry, with the report's abbreviations defined."""
    ureg = pint.UnitRegistry()
    ureg.define("psf = pound_force / foot ** 2")
    ureg.define("fps = foot / second")
    return ureg


class UnitError(ValueError):
    """A quantity cannot be read, or is not of the unit asked for; names the key."""


#: The longest quantity text read, and the most unit names in one unit: a case file's
#: quantities are short, and the bounds keep every read fast.
MAX_TEXT = 200
MAX_TERMS = 8
#: The largest power of a unit name (``ft^3``; ``ft^99`` is a typing error).
MAX_POWER = 4

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)(?![A-Za-z_])", re.IGNORECASE)
_NAME = re.compile(r"[A-Za-z_°µμΩ][A-Za-z_°µμΩ0-9]*")
_POWER = re.compile(r"\s*(?:\^|\*\*)\s*([+-]?\d+)")
_SUPERSCRIPT = re.compile(r"⁻?[⁰¹²³⁴⁵⁶⁷⁸⁹]+")
_SUPERSCRIPT_DIGITS = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")
_OPERATOR = re.compile(r"\s*([*/·.])\s*")

#: A word for the quantity each SI unit of a parameter measures, and an example.
_KINDS = {
    "m": ("a length", "ft"), "kg": ("a mass", "lb"), "s": ("a time", "s"),
    "m/s": ("a speed", "ft/s"), "m/s2": ("an acceleration", "ft/s^2"),
    "m2": ("an area", "ft^2"), "kg/m3": ("a density", "slug/ft^3"),
    "Pa": ("a pressure", "psf"), "N": ("a force", "lbf"), "N/m": ("a stiffness", "lbf/ft"),
    "N.s/m": ("a damping coefficient", "lbf*s/ft"), "1/m": ("an inverse length", "1/ft"),
    "rad": ("an angle", "deg"), "rad/s": ("an angular rate", "deg/s"),
    "1/s": ("a rate", "1/s"), "1/rad": ("a coefficient per angle", "1/deg"),
    "kg.m2": ("a moment of inertia", "slug*ft^2"), "N.m": ("a moment", "lbf*ft"),
}


@dataclass(frozen=True)
class Reading:
    """A quantity read from a case file.

    Attributes
    ----------
    value : float
        The quantity in the unit asked for (SI for parameters).
    number : float
        The number as written.
    unit : str
        The unit as written (``""`` for a plain number).
    target : str
        The unit asked for.
    """

    value: float
    number: float
    unit: str
    target: str

    def shown(self, value: float) -> str:
        """``value`` (in the unit asked for) in the unit written, e.g. ``0 ft2``."""
        if not self.unit:
            return f"{value:g}"
        ureg = registry()
        written = ureg.Quantity(value, _target_unit(self.target)).to(_target_unit(self.unit))
        return f"{float(written.magnitude):g} {self.unit}"


def parse(text, unit: str, key: str) -> float:
    """``text`` (e.g. ``"328.087 lb"``, or a plain number when ``unit`` is
    dimensionless) as a float in ``unit``: the value of :func:`read`.

    Raises
    ------
    UnitError
        Naming ``key``: see :func:`read`.
    """
    return read(text, unit, key).value


def read(text, unit: str, key: str) -> Reading:
    """Read the quantity ``text`` of a key whose values are in ``unit`` (FMI style:
    ``m2``, ``kg/m3``, ``N.s/m``, ``1``).

    ``text`` is a number (TOML integer or float: only for a dimensionless ``unit``
    that is no angle) or a string ``"number [unit]"``: a finite decimal number, then
    optionally unit names joined by ``*``, ``.``, ``·`` or ``/``, each with an integer
    power of at most 4 (``ft^2``, ``ft**2``, ``ft2``, ``ft²``); ``1/ft`` for an inverse.
    A unit must have the dimension of ``unit`` (the power of the angle counted as a
    dimension); a dimensionless ``unit`` without angle (``"1"``) takes no unit at all.

    Returns
    -------
    Reading

    Raises
    ------
    UnitError
        Naming ``key``: the text is no ``number [unit]``, the number is not finite or
        overflows, a unit is unknown, a unit is missing (a dimensional or angle
        quantity) or given where none is accepted, or it has the wrong dimension.
    """
    target = _target_unit(unit)
    angle = _angle_power(target)
    needs_unit = not target.dimensionless or angle > 0   # angles must say deg or rad
    accepts_unit = not target.dimensionless or angle != 0  # 1/rad may be given per deg
    if isinstance(text, bool) or not isinstance(text, (int, float, str)):
        raise UnitError(f"{key}: expected {_wanted(unit)}, got {shown(text, kind_only=True)}")
    if isinstance(text, (int, float)):
        number = _finite(text, key, text)
        if needs_unit:
            raise UnitError(f"{key} = {_brief(text)}: needs a unit ({_wanted(unit)}, "
                            f"e.g. \"{_brief(text)} {_example(unit)}\")")
        return Reading(number, number, "", unit)
    if len(text) > MAX_TEXT:
        raise UnitError(f"{key}: a quantity of {len(text)} characters (at most {MAX_TEXT})")
    stripped = text.strip()
    if _NON_FINITE.match(stripped):
        raise UnitError(f"{key} = {_brief(text)}: not a finite number")
    match = _NUMBER.match(stripped)
    if not match:
        raise UnitError(f"{key} = {_brief(text)}: not a quantity (expected a number, then "
                        f"the unit: e.g. \"1 {_example(unit)}\")" if needs_unit else
                        f"{key} = {_brief(text)}: not a number")
    number = _finite(match.group(0), key, text)
    written = stripped[match.end():].strip()
    if not written:
        if needs_unit:
            raise UnitError(f"{key} = {_brief(text)}: needs a unit ({_wanted(unit)}, "
                            f"e.g. \"{_brief(text)} {_example(unit)}\")")
        return Reading(number, number, "", unit)
    if not accepts_unit:
        raise UnitError(f"{key} = {_brief(text)}: a plain number is expected, without a unit"
                        + (" (an angle is no coefficient)" if _is_angle(written) else ""))
    given, names = _unit(written, f"{key} = {_brief(text)}")
    if given.dimensionality != target.dimensionality \
            or _angle_power(given) != _angle_power(target):
        raise UnitError(f"{key} = {_brief(text)}: {written} is not a unit of {_wanted(unit)}"
                        f" (e.g. \"{number:g} {_example(unit)}\")")
    try:
        value = float(registry().Quantity(number, given).to(target).magnitude)
    except (OverflowError, ArithmeticError):
        value = math.inf
    if not math.isfinite(value):
        raise UnitError(f"{key} = {_brief(text)}: too large in {unit}")
    return Reading(value, number, written, unit)


def _finite(number, key: str, text) -> float:
    try:
        x = float(number)
    except OverflowError:
        x = math.inf
    if not math.isfinite(x):
        raise UnitError(f"{key} = {_brief(text)}: not a finite number"
                        + (" (too large)" if not math.isnan(x) else ""))
    return x


def _unit(written: str, where: str) -> tuple[pint.Unit, list[str]]:
    """The pint unit of a unit expression, read term by term (no evaluation)."""
    ureg = registry()
    result = ureg.Unit("dimensionless")
    names, pos, sign, terms = [], 0, 1, 0
    if not written.strip():
        raise UnitError(f"{where}: no unit")
    if written.startswith("1") and written[1:].lstrip().startswith("/"):
        pos = written.index("/")
    if written[pos] == "/":        # "1/ft" or "/ft": an inverse
        sign, pos = -1, pos + 1
    while True:
        while pos < len(written) and written[pos].isspace():
            pos += 1
        match = _NAME.match(written, pos)
        if not match:
            rest = written[pos:]
            raise UnitError(f"{where}: {rest!r} is no unit (a quantity is one number and "
                            f"its unit: names joined by * and /, with powers ^2: e.g. "
                            f"slug/ft^3)" if rest else f"{where}: a unit is missing after "
                            f"{written!r}")
        term, power = _term(match.group(0), where)
        names.append(match.group(0))
        pos = match.end()
        explicit = _POWER.match(written, pos) or _SUPERSCRIPT.match(written, pos)
        if explicit:
            digits = (explicit.group(1) if explicit.re is _POWER
                      else explicit.group(0).translate(_SUPERSCRIPT_DIGITS))
            power *= int(digits) if len(digits) <= 3 else MAX_POWER + 1
            pos = explicit.end()
        if not (power and abs(power) <= MAX_POWER):
            raise UnitError(f"{where}: the power of {match.group(0)} must be a whole number "
                            f"from -{MAX_POWER} to {MAX_POWER} other than 0")
        terms += 1
        if terms > MAX_TERMS:
            raise UnitError(f"{where}: a unit of at most {MAX_TERMS} names")
        try:
            result = result * term ** (sign * power)
        except Exception as exc:  # offset units (degC) refuse products
            raise UnitError(f"{where}: {match.group(0)} cannot be combined ({exc})") from None
        if pos == len(written):
            return result, names
        operator = _OPERATOR.match(written, pos)
        if not operator:
            raise UnitError(f"{where}: unexpected {written[pos:]!r} in the unit (units are "
                            f"names joined by * and /, with powers ^2: e.g. slug/ft^3)")
        sign = -1 if operator.group(1) == "/" else 1
        pos = operator.end()


def _term(name: str, where: str) -> tuple[pint.Unit, int]:
    """A unit name, or one with an FMI-style power (``m2``, ``ft3``)."""
    unit = _named(name)
    if unit is not None:
        return unit, 1
    digits = re.search(r"\d+$", name)
    if digits and digits.start() > 0:
        unit = _named(name[:digits.start()])
        if unit is not None:
            return unit, int(digits.group(0)) if len(digits.group(0)) <= 3 else MAX_POWER + 1
    raise UnitError(f"{where}: unknown unit {name!r}")


def _named(name: str):
    """The pint unit of one name, or None (pint's parse of a bare name evaluates nothing)."""
    try:
        unit = registry().Unit(name)
    except Exception:  # pint raises several kinds for names it does not know
        return None
    return unit


def _angle_power(unit: pint.Unit) -> int:
    """The power of the angle in ``unit`` (deg/s: 1, 1/rad: -1, ft: 0)."""
    _, root = registry().get_root_units(unit)
    return int(dict(root._units).get("radian", 0))


def _is_angle(written: str) -> bool:
    try:
        return _angle_power(_unit(written, "")[0]) != 0
    except UnitError:
        return False


@lru_cache(maxsize=256)
def _target_unit(unit: str) -> pint.Unit:
    """The pint unit of a parameter's (FMI-style) or a stated unit, by the grammar of
    :func:`read`; other (internal) spellings by pint's own parse."""
    if unit in ("", "1"):
        return registry().Unit("dimensionless")
    try:
        return _unit(unit, unit)[0]
    except UnitError:
        return registry().Unit(_pint_unit(unit))


def check_unit(written: str, where: str) -> str:
    """``written`` if it is a unit of the grammar of :func:`read` (or ``1``).

    Raises
    ------
    UnitError
        Naming ``where``: an unknown unit name, or no unit expression.
    """
    if written != "1":
        _unit(written, where)
    return written


def _wanted(unit: str) -> str:
    """``a length in m`` for ``m``; ``a plain number`` for ``1``."""
    if unit in ("", "1"):
        return "a plain number"
    kind = _KINDS.get(unit, ("a quantity", unit))[0]
    return f"{kind} in {unit}"


def _brief(value) -> str:
    """A value as written, shortened for a message (a TOML integer may have 4000 digits)."""
    text = value if isinstance(value, str) else repr(value)
    return text if len(text) <= 40 else text[:20] + "…" + text[-8:]


def shown(value, kind_only: bool = False) -> str:
    """A TOML value in a message: tables, lists and Booleans by what they are; other
    values as written, shortened (a TOML integer may have 4000 digits), or with
    ``kind_only`` by their type's name."""
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, bool):
        return "true" if value else "false"
    return type(value).__name__ if kind_only else _brief(value)


def convert(value: float, unit: str, to: str) -> float:
    """Convert ``value`` from ``unit`` to ``to`` (both pint-readable or FMI-style)."""
    ureg = registry()
    return float(ureg.Quantity(value, _target_unit(unit)).to(_target_unit(to)).magnitude)


def _pint_unit(unit: str) -> str:
    """FMI-style unit names (``m2``, ``kg/m3``, ``N.s/m``, ``1``) in pint syntax."""
    if unit in ("", "1"):
        return "dimensionless"
    text = re.sub(r"([a-zA-Z])(\d)", r"\1**\2", unit)
    return text.replace(".", "*")


def _example(unit: str) -> str:
    return _KINDS.get(unit, (None, unit))[1]


def decimals_tolerance(text: str) -> float:
    """Half a unit of the last digit stated in ``text`` (``"1.198 psf"`` → 0.0005)."""
    number = text.strip().split()[0]
    mantissa = number.lower().split("e")[0]
    exponent = int(number.lower().split("e")[1]) if "e" in number.lower() else 0
    places = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10.0 ** (exponent - places)
