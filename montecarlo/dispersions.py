"""Dispersion files: which case-file keys a Monte Carlo study draws, and from what.

A dispersion file is TOML, one table per dispersed key, in the units of case files
(``docs/case-files.md``; values read by :func:`parafmu.model.cases.read_parameter`)::

    ["capsule.mass"]
    dist = "normal"
    mean = "20862.9 lb"
    std = "300 lb"

    ["chute.CA"]              # every canopy (one draw for all; independent = true: one each)
    dist = "uniform"
    low = 0.80
    high = 0.90

    ["chute.2.reef1_disreef"] # canopy 2 only
    dist = "truncnormal"
    mean = "4 s"
    std = "0.3 s"
    low = "3 s"
    high = "5 s"

The keys are case-file keys written ``group.key`` (``capsule.mass``, ``init.h``,
``windfield.shear_n``), ``chute.key`` (all canopies) or ``chute.<i>.key`` (canopy i);
unquoted nested tables (``[capsule.mass]``) mean the same. One key more:
``windfield.profile_scale``, a plain factor multiplying the wind columns (n, e, d) of
the case's ``windfield.profile``. Turbulence intensity is the place for the Dryden
turbulence of issue 12, once its parameters are declared (they become dispersible
here by declaration, as every other parameter).

Distributions and their arguments (quantities in the key's unit):

======================  =======================================================
``normal``              ``mean``, ``std`` (> 0)
``uniform``             ``low``, ``high`` (low < high)
``truncnormal``         ``mean``, ``std``, ``low``, ``high``: the normal restricted
                        to [low, high], drawn by inverting its CDF
``lognormal``           ``median`` (> 0) or ``mean`` (> 0), and ``sigma`` (> 0,
                        plain): ln X is normal with mean ln(median) and std sigma;
                        a mean is converted, median = mean·exp(−sigma²/2)
``triangular``          ``low``, ``mode``, ``high`` (low < high, low <= mode <= high)
``bernoulli``           ``p`` (plain, 0 <= p <= 1): true with probability p; flags
                        only
``choice``              ``values`` (a list), optional ``weights`` (numbers >= 0):
                        enumerations and flags
======================  =======================================================

Flags take ``bernoulli`` or ``choice``, enumerations ``choice`` only, real keys any
other. Two ``normal`` keys are correlated by an array of tables::

    [[correlation]]
    pair = ["chute.CA", "capsule.mass"]
    rho = 0.6                 # -1 < rho < 1

each key in one pair at most (and not ``independent = true``).

Every run draws from its own stream, ``numpy.random.default_rng([seed, run])``, the
dispersions in file order: a run's inputs depend on the seed and its number only. The
second key of a correlated pair (in file order) draws its own standard normal Z2 at its
place and takes mean + std·(rho·Z1 + sqrt(1 − rho²)·Z2), Z1 the first key's.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.special import ndtr, ndtri

from ..model.cases import CaseError, _read_toml, read_parameter
from ..model.parameters import GROUPS, MAX_CHUTES, TABLES, ChuteParameters
from ..model.units import UnitError, read
from ..model.units import shown as _shown

#: Each distribution's arguments (all required except ``weights``; lognormal's
#: ``median`` or ``mean``, one of them).
DISTRIBUTIONS = {
    "normal": ("mean", "std"),
    "uniform": ("low", "high"),
    "truncnormal": ("mean", "std", "low", "high"),
    "lognormal": ("median", "mean", "sigma"),
    "triangular": ("low", "mode", "high"),
    "bernoulli": ("p",),
    "choice": ("values", "weights"),
}
_OPTIONAL = {"weights", "independent"}
#: The arguments of which one is required.
_ONE_OF = {"lognormal": ("median", "mean")}
#: The distributions each kind of parameter takes.
KINDS = {"real": ("normal", "uniform", "truncnormal", "lognormal", "triangular"),
         "bool": ("bernoulli", "choice"),
         "enum": ("choice",)}
#: The top-level array of tables of correlated pairs.
CORRELATION = "correlation"
#: The key that scales the case's wind profile.
PROFILE_SCALE = "windfield.profile_scale"
_PROFILE_SCALE_META = dict(kind="real", unit="1", low=-math.inf, high=math.inf,
                           low_open=False, high_open=False, valid_low=-100.0,
                           valid_high=100.0, why="a factor on the profile's winds")


def _written(value) -> str:
    """A TOML value as written: strings quoted, lists of short values in brackets (for
    the arguments whose type matters: a probability "0.5" is no number)."""
    if isinstance(value, str):
        return f'"{_shown(value)}"'
    if isinstance(value, list) and len(value) <= 4 and all(
            isinstance(v, (str, int, float)) for v in value):
        return f"[{', '.join(_written(v) for v in value)}]"
    return _shown(value)


class DispersionError(CaseError):
    """A dispersion file is malformed; the message names the file and the key."""


@dataclass(frozen=True)
class Dispersion:
    """One dispersed key.

    Attributes
    ----------
    key : str
        As the file writes it (``capsule.mass``, ``chute.CA``, ``chute.2.CA``).
    dist : str
        One of :data:`DISTRIBUTIONS`.
    args : dict
        The arguments, SI (``values`` a tuple; enumerations as their codes).
    unit : str
        The SI unit of the key (``1`` for plain numbers and enumerations).
    chutes : tuple of int
        The canopies it applies to (1-based; empty for a key of no canopy; all canopies
        of the case for ``chute.KEY``, filled in by :meth:`for_chutes`).
    independent : bool
        ``chute.KEY`` only: one draw per canopy instead of one for all.
    correlated : tuple
        For a key of a correlated pair: (the other key, rho, whether this key comes
        first in file order); empty otherwise.
    """

    key: str
    dist: str
    args: dict
    unit: str
    chutes: tuple = ()
    independent: bool = False
    correlated: tuple = ()

    @property
    def field(self) -> str:
        """The parameter's field name (``mass``, ``CA``, ``profile_scale``)."""
        return self.key.rsplit(".", 1)[1]

    @property
    def all_chutes(self) -> bool:
        """Written ``chute.KEY``: applies to every canopy."""
        return self.key.count(".") == 1 and self.key.startswith("chute.")

    def columns(self, n_chutes: int) -> list[str]:
        """The names of its sampled values in the results (one per canopy when
        independent)."""
        if self.all_chutes and self.independent:
            return [f"chute.{i}.{self.field}" for i in range(1, n_chutes + 1)]
        return [self.key]

    def targets(self, n_chutes: int) -> list[list[str]]:
        """For each of :meth:`columns`, the FMU names it sets."""
        if self.key == PROFILE_SCALE:
            return [[PROFILE_SCALE]]
        if self.all_chutes:
            names = [f"chute[{i}].{self.field}" for i in range(1, n_chutes + 1)]
            return [[n] for n in names] if self.independent else [names]
        if self.key.startswith("chute."):
            _, i, field = self.key.split(".")
            return [[f"chute[{i}].{field}"]]
        return [[self.key]]

    def draw(self, rng: np.random.Generator):
        """One value from ``rng`` (SI)."""
        a = self.args
        if self.dist == "normal":
            return float(rng.normal(a["mean"], a["std"]))
        if self.dist == "uniform":
            return float(rng.uniform(a["low"], a["high"]))
        if self.dist == "truncnormal":
            lo = ndtr((a["low"] - a["mean"]) / a["std"])
            hi = ndtr((a["high"] - a["mean"]) / a["std"])
            x = a["mean"] + a["std"] * float(ndtri(lo + (hi - lo) * rng.random()))
            return min(max(x, a["low"]), a["high"])   # rounding of ndtri at the ends
        if self.dist == "lognormal":
            return float(a["median"] * math.exp(a["sigma"] * rng.standard_normal()))
        if self.dist == "triangular":
            return float(rng.triangular(a["low"], a["mode"], a["high"]))
        if self.dist == "bernoulli":
            return bool(rng.random() < a["p"])
        values, weights = a["values"], a["weights"]
        return values[int(rng.choice(len(values), p=weights))]


def _flatten(path: Path, data: dict, prefix: str = "") -> dict:
    """Nested tables (``[capsule.mass]``) to dotted keys; a table with ``dist`` is a
    dispersion."""
    out = {}
    for key, value in data.items():
        name = f"{prefix}.{key}" if prefix else key
        if not isinstance(value, dict):
            raise DispersionError(f"{path}: {name} = {_shown(value)}: expected a table "
                                  f"[\"{name}\"] with dist and its arguments")
        if "dist" in value:
            out[name] = value
        elif not value or not all(isinstance(v, dict) for v in value.values()):
            raise DispersionError(f"{path}: [\"{name}\"]: no dist (one of "
                                  f"{', '.join(DISTRIBUTIONS)})")
        else:
            out.update(_flatten(path, value, name))
    return out


def _declaration(path: Path, key: str) -> tuple[dict, tuple]:
    """The declaration of a dispersion key's parameter and the canopy it names."""
    if key == PROFILE_SCALE:
        return _PROFILE_SCALE_META, ()
    parts = key.split(".")
    known = [f"{p}.{n}" for p, cls in GROUPS.items() for n, _, _ in cls.declared()]
    known += [f"chute.{n}" for n, _, _ in ChuteParameters.declared()] + [PROFILE_SCALE]

    def unknown(what: str):
        near = difflib.get_close_matches(key, known, n=3, cutoff=0.6)
        hint = f" (did you mean {' or '.join(near)}?)" if near else ""
        return DispersionError(f"{path}: [\"{key}\"]: {what}{hint}; a dispersion key is a "
                               "case-file key: group.key, chute.key or chute.<i>.key "
                               "(docs/case-files.md)")

    if parts[0] == "chute" and len(parts) in (2, 3):
        cls, field, chutes = ChuteParameters, parts[-1], ()
        if len(parts) == 3:
            if not parts[1].isdigit() or not 1 <= int(parts[1]) <= MAX_CHUTES:
                raise unknown(f"{parts[1]} is no canopy number (1..{MAX_CHUTES})")
            chutes = (int(parts[1]),)
    elif len(parts) == 2 and parts[0] in GROUPS:
        cls, field, chutes = GROUPS[parts[0]], parts[1], ()
    else:
        raise unknown("unknown key")
    if key in TABLES:
        raise DispersionError(f"{path}: [\"{key}\"]: a table is not dispersed row by row"
                              + (f"; disperse {PROFILE_SCALE} (a factor on the profile's "
                                 "winds)" if key == "windfield.profile" else ""))
    declared = {name: meta for name, meta, _ in cls.declared()}
    if field not in declared:
        raise unknown("unknown key")
    return declared[field], chutes


def _quantity(path: Path, key: str, arg: str, raw, meta: dict, *, in_range: bool):
    """An argument in the key's unit: range-checked as a value of the key
    (``in_range``), or only read (a spread)."""
    where = f"[\"{key}\"] {arg}"
    if in_range:
        return read_parameter(path, where, raw, meta)
    try:
        return read(raw, meta["unit"], where).value
    except UnitError as exc:
        raise DispersionError(f"{path}: {exc}") from None


def _parse(path: Path, key: str, table: dict) -> Dispersion:
    meta, chutes = _declaration(path, key)
    dist = table["dist"]
    if dist not in DISTRIBUTIONS:
        raise DispersionError(f"{path}: [\"{key}\"] dist = {_shown(dist)}: unknown "
                              f"distribution (accepted: {', '.join(DISTRIBUTIONS)})")
    accepted = set(DISTRIBUTIONS[dist]) | {"dist"} | (
        {"independent"} if key.count(".") == 1 and key.startswith("chute.") else set())
    for arg in table:
        if arg not in accepted:
            raise DispersionError(f"{path}: [\"{key}\"] {arg}: unknown argument of {dist} "
                                  f"(accepted: {', '.join(sorted(accepted - {'dist'}))})")
    one_of = _ONE_OF.get(dist, ())
    listed = ", ".join(" or ".join(one_of) if one_of and a == one_of[0] else a
                       for a in DISTRIBUTIONS[dist] if a not in one_of[1:])
    for arg in DISTRIBUTIONS[dist]:
        if arg not in table and arg not in _OPTIONAL and arg not in one_of:
            raise DispersionError(f"{path}: [\"{key}\"]: {dist} needs {arg} "
                                  f"(its arguments: {listed})")
    given = [a for a in one_of if a in table]
    if one_of and not given:
        raise DispersionError(f"{path}: [\"{key}\"]: {dist} needs {' or '.join(one_of)} "
                              f"(its arguments: {listed})")
    if len(given) > 1:
        both = ", ".join(f"{a} = {_shown(table[a])}" for a in given)
        raise DispersionError(f"{path}: [\"{key}\"]: {dist} takes {' or '.join(one_of)}, "
                              f"not both ({both})")
    independent = table.get("independent", False)
    if not isinstance(independent, bool):
        raise DispersionError(f"{path}: [\"{key}\"] independent = {_shown(independent)}: "
                              "must be true or false")
    if dist not in KINDS[meta["kind"]]:
        if meta["kind"] == "real":
            unit = f" in {meta['unit']}" if meta["unit"] not in ("", "1") else ""
            raise DispersionError(f"{path}: [\"{key}\"] dist = \"{dist}\": {key} is a real "
                                  f"quantity{unit}, not a flag (true/false): one of "
                                  f"{', '.join(KINDS['real'])}")
        raise DispersionError(f"{path}: [\"{key}\"] dist = \"{dist}\": {key} is "
                              f"{'an enumeration' if meta['kind'] == 'enum' else 'a flag'}: "
                              + ("dist = \"choice\" with its values" if meta["kind"] == "enum"
                                 else "dist = \"bernoulli\" with p (the probability of "
                                      "true), or dist = \"choice\" with its values"))

    def fail(arg, text):
        raise DispersionError(f"{path}: [\"{key}\"] {arg} = {_shown(table[arg])}: {text}")

    def spread(arg):
        value = _quantity(path, key, arg, table[arg], meta, in_range=False)
        if not value > 0.0:
            fail(arg, "must be > 0")
        return value

    args = {}
    if dist in ("normal", "truncnormal"):
        args["mean"] = _quantity(path, key, "mean", table["mean"], meta, in_range=True)
        args["std"] = spread("std")
    if dist in ("uniform", "truncnormal"):
        args["low"] = _quantity(path, key, "low", table["low"], meta, in_range=True)
        args["high"] = _quantity(path, key, "high", table["high"], meta, in_range=True)
        if not args["low"] < args["high"]:
            fail("high", f"must be above low = {_shown(table['low'])}")
    if dist == "truncnormal" and not args["low"] <= args["mean"] <= args["high"]:
        fail("mean", "must lie within low .. high")
    if dist == "lognormal":
        sigma = table["sigma"]
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) \
                or not (math.isfinite(sigma) and sigma > 0):
            fail("sigma", "must be a plain number > 0 (the standard deviation of ln X)")
        args["sigma"] = float(sigma)
        center = given[0]
        value = _quantity(path, key, center, table[center], meta, in_range=True)
        if not value > 0.0:
            fail(center, "must be > 0 (a lognormal quantity is positive)")
        # the median exp(mu) from the mean exp(mu + sigma^2/2)
        args["median"] = value if center == "median" else value * math.exp(-0.5 * sigma**2)
    if dist == "triangular":
        for arg in ("low", "mode", "high"):
            args[arg] = _quantity(path, key, arg, table[arg], meta, in_range=True)
        if not args["low"] < args["high"]:
            fail("high", f"must be above low = {_shown(table['low'])}")
        if not args["low"] <= args["mode"] <= args["high"]:
            fail("mode", f"must lie within low .. high ({_shown(table['low'])} .. "
                         f"{_shown(table['high'])})")
    if dist == "bernoulli":
        prob = table["p"]
        if isinstance(prob, bool) or not isinstance(prob, (int, float)) \
                or not 0.0 <= prob <= 1.0:
            raise DispersionError(f"{path}: [\"{key}\"] p = {_written(prob)}: must be a plain "
                                  "number within 0 .. 1 (the probability of true)")
        args["p"] = float(prob)
    if dist == "choice":
        values = table["values"]
        if not isinstance(values, list) or not values:
            fail("values", "must be a non-empty list of values of the key")
        args["values"] = tuple(read_parameter(path, f"[\"{key}\"] values[{k + 1}]", v, meta)
                               for k, v in enumerate(values))
        weights = table.get("weights", [1.0] * len(values))
        if not isinstance(weights, list) or len(weights) != len(values) or not all(
                not isinstance(w, bool) and isinstance(w, (int, float)) and math.isfinite(w)
                and w >= 0 for w in weights) or not sum(weights) > 0:
            raise DispersionError(f"{path}: [\"{key}\"] weights: must be {len(values)} "
                                  "numbers >= 0 (one per value), not all 0")
        total = float(sum(weights))
        args["weights"] = tuple(float(w) / total for w in weights)
    unit = meta["unit"] if meta["kind"] == "real" else "1"
    return Dispersion(key, dist, args, unit or "1", chutes, independent)


def load_dispersions(path) -> tuple:
    """Read and check a dispersion file.

    Parameters
    ----------
    path : str or Path
        The dispersion file (TOML; its format is in the module text).

    Returns
    -------
    tuple of Dispersion
        In file order (the order of the draws).

    Raises
    ------
    DispersionError
        An unreadable file, an unknown key, distribution or argument, or a bad argument
        value (with the accepted range in the unit written); the message names the file
        and the key.
    """
    path = Path(path)
    try:
        data = _read_toml(path)
    except CaseError as exc:
        raise DispersionError(str(exc)) from None
    pairs = data.pop(CORRELATION, [])
    tables = _flatten(path, data)
    if not tables:
        raise DispersionError(f"{path}: no dispersions (a table per dispersed key, "
                              "e.g. [\"capsule.mass\"] with dist = \"normal\")")
    try:
        dispersions = tuple(_parse(path, key, table) for key, table in tables.items())
    except DispersionError:
        raise
    except CaseError as exc:
        raise DispersionError(str(exc)) from None
    _check_overlap(path, dispersions)
    return _correlate(path, dispersions, pairs)


def _correlate(path: Path, dispersions: tuple, pairs) -> tuple:
    """The dispersions with the correlated pairs of the ``[[correlation]]`` tables."""
    if isinstance(pairs, dict):
        raise DispersionError(f"{path}: [{CORRELATION}]: write each correlated pair as an "
                              f"array table [[{CORRELATION}]] with pair = [\"key1\", "
                              "\"key2\"] and rho")
    if not isinstance(pairs, list) or not all(isinstance(t, dict) for t in pairs):
        raise DispersionError(f"{path}: {CORRELATION} = {_written(pairs)}: expected "
                              f"[[{CORRELATION}]] tables with pair = [\"key1\", \"key2\"] "
                              "and rho")
    by_key = {d.key: d for d in dispersions}
    partners = {}
    for number, table in enumerate(pairs, 1):
        where = f"{path}: [[{CORRELATION}]] {number}"
        for arg in table:
            if arg not in ("pair", "rho"):
                raise DispersionError(f"{where}: {arg}: unknown argument (accepted: pair, rho)")
        for arg in ("pair", "rho"):
            if arg not in table:
                raise DispersionError(f"{where}: needs {arg} (pair = [\"key1\", \"key2\"], "
                                      "rho, -1 < rho < 1)")
        pair, rho = table["pair"], table["rho"]
        if not (isinstance(pair, list) and len(pair) == 2
                and all(isinstance(k, str) for k in pair) and pair[0] != pair[1]):
            raise DispersionError(f"{where}: pair = {_written(pair)}: must be two different "
                                  "dispersed keys, [\"key1\", \"key2\"]")
        where = f"{where} (pair = {_written(pair)})"
        if isinstance(rho, bool) or not isinstance(rho, (int, float)) \
                or not -1.0 < rho < 1.0:
            raise DispersionError(f"{where}: rho = {_written(rho)}: must be a plain number "
                                  "with -1 < rho < 1 (|rho| = 1 is one key, not two)")
        for key in pair:
            d = by_key.get(key)
            if d is None:
                raise DispersionError(f"{where}: {key} is not dispersed in this file (a "
                                      "correlated key needs its own table with dist = "
                                      "\"normal\")")
            if d.dist != "normal":
                raise DispersionError(f"{where}: {key} has dist = \"{d.dist}\": only "
                                      "normal keys are correlated")
            if d.independent:
                raise DispersionError(f"{where}: {key} has independent = true: correlate "
                                      "a single draw (chute.<i>.key per canopy)")
            if key in partners:
                raise DispersionError(f"{where}: {key} is already correlated with "
                                      f"{partners[key][0]} (each key in one pair at most)")
        order = [d.key for d in dispersions]
        first, second = sorted(pair, key=order.index)
        partners[first] = (second, float(rho), True)
        partners[second] = (first, float(rho), False)
    return tuple(replace(d, correlated=partners[d.key]) if d.key in partners else d
                 for d in dispersions)


def _check_overlap(path: Path, dispersions) -> None:
    """A parameter is dispersed by one key only (``chute.CA`` and ``chute.2.CA`` both
    would draw canopy 2's twice)."""
    seen = {}
    for d in dispersions:
        for i in (d.chutes or (range(1, MAX_CHUTES + 1) if d.all_chutes else (None,))):
            name = (i, d.field, d.key.split(".")[0])
            if name in seen:
                raise DispersionError(f"{path}: [\"{d.key}\"]: disperses what "
                                      f"[\"{seen[name]}\"] already does")
            seen[name] = d.key


def check_fits(dispersions, n_chutes: int, where: str = "") -> None:
    """Raise :class:`DispersionError` when a key names a canopy the case has not."""
    for d in dispersions:
        for i in d.chutes:
            if i > n_chutes:
                raise DispersionError(f"{where}[\"{d.key}\"]: no canopy {i} (the case has "
                                      f"{n_chutes})")


def sample(dispersions, seed: int, run: int, n_chutes: int) -> dict:
    """Run ``run``'s inputs: column name → SI value (drawn from its own stream).

    Parameters
    ----------
    dispersions : tuple of Dispersion
    seed : int
        The study's seed (>= 0).
    run : int
        The run's number (>= 0).
    n_chutes : int
        The case's number of canopies.

    Returns
    -------
    dict
        One entry per :meth:`Dispersion.columns`, in file order.
    """
    rng = np.random.default_rng([seed, run])
    values, normals = {}, {}
    for d in dispersions:
        if d.correlated:
            other, rho, leads = d.correlated
            z = float(rng.standard_normal())   # at its place in file order
            if not leads:
                z = rho * normals[other] + math.sqrt(1.0 - rho * rho) * z
            if leads:
                normals[d.key] = z
            values[d.key] = d.args["mean"] + d.args["std"] * z
            continue
        for column in d.columns(n_chutes):
            values[column] = d.draw(rng)
    return values


def fmu_values(dispersions, drawn: dict, n_chutes: int) -> dict:
    """The drawn values by the FMU names they set (``windfield.profile_scale`` left as
    it is: see :func:`apply`)."""
    out = {}
    for d in dispersions:
        for column, names in zip(d.columns(n_chutes), d.targets(n_chutes)):
            for name in names:
                out[name] = drawn[column]
    return out


def apply(params, dispersions, drawn: dict):
    """``params`` with a run's drawn values (raises the parameters' ParameterError for a
    value out of range)."""
    values = fmu_values(dispersions, drawn, params.n_chutes)
    scale = values.pop(PROFILE_SCALE, None)
    if scale is not None:
        values["windfield.profile"] = tuple((h, scale * n, scale * e, scale * d)
                                            for h, n, e, d in params.windfield.profile)
    return params.with_values(values)
