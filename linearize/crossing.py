"""Where a pole first crosses into the right half-plane as one parameter moves.

A family of models p(c) (every canopy's C_Nα̇ set to c, every canopy's C_Nα scaled
by c …) is trimmed and linearised at each c, and its stability measured by the
growth g(c) = max Re λ over the physical poles (:mod:`.poles`: every pole of the
motion, real ones included, the symmetries' zeros removed by eigenvector; minus the
round-off allowance 1e-9·max(1, |λ|)). g is continuous in c — no mode needs following
to find where it changes sign — so the search is:

* scan from the design value ``start`` outward in steps (both ways, or one), every
  value trimmed; a trim that does not exist ends that direction's scan, and the
  search says which value failed and why if no crossing was found before it;
* the first sign change of g (from the design's side) is bracketed between two
  trims that exist and refined by Brent's method on max Re λ to ``xtol`` (leaving out
  a pole that is neutral, at one place, at both ends of the bracket: a turn nothing
  resists, λ = 0 throughout, which would otherwise lead on the stable side);
* the pole that crosses is named by :func:`.modes.modes` at the crossing (the modes
  whose eigenvalue is that pole's, every member of a degenerate set).

A mode that crosses and returns within one step is not seen: make the step smaller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .modes import DEGENERATE, linearize, modes
from .poles import UNSTABLE, growth, physical_poles
from .trim import trim


@dataclass(frozen=True)
class Crossing:
    """The first change of stability from the design value ``start``."""

    value: float          # the parameter there
    mode: str             # the crossing mode's name (" and "-joined for a degenerate set)
    eigenvalue: complex   # its eigenvalue there (Re λ = 0 to xtol)
    unstable_side: str    # "below" or "above": where the mode is unstable
    design_stable: bool   # whether every pole is stable at the design value

    def __float__(self):
        return self.value


class NoCrossing(ValueError):
    """No change of stability within the scanned range (the message says what was seen).

    Attributes
    ----------
    stable : bool
        Every trimmed value was stable (else every one was unstable).
    complete : bool
        The whole range was trimmed (no trim that does not exist stopped the scan).
    """

    def __init__(self, message: str, stable: bool, complete: bool):
        super().__init__(message)
        self.stable, self.complete = stable, complete


def poles_at(params, kind, tolerance):
    """(growth, its pole, the trim, every physical pole) of ``params`` at its trim of
    ``kind``."""
    point = trim(params, kind, tolerance=tolerance)
    values = physical_poles(linearize(point).A, point.state, point.params)[0]
    return (*growth(values), point, values)


def first_crossing(family, start, stop_below, stop_above, step, kind, tolerance, name,
                   xtol=1e-12) -> Crossing:
    """The value nearest ``start`` at which the stability of ``family(value)`` changes.

    Parameters
    ----------
    family : callable
        value → Parameters.
    start : float
        The design value; the scan runs from it toward ``stop_below`` and ``stop_above``
        (either may equal ``start``: one direction only) in steps of ``step``.
    kind, tolerance
        The trims' kind and tolerance.
    name : str
        The parameter in words, for the messages.

    Raises
    ------
    NoCrossing
        No change within the range, or a trim that does not exist stopped the scan
        first (the message names the value and the trim's error).
    """
    known = {}

    def at(value):        # each value trimmed once (the refinement asks for some again)
        if value not in known:
            known[value] = poles_at(family(value), kind, tolerance)
        return known[value]

    g0, lam0, _, _ = at(start)
    stable0 = g0 <= 0.0
    sides = [s for s, stop in ((-1, stop_below), (1, stop_above)) if stop != start]
    last = {s: (start, g0) for s in sides}
    stopped = {}
    counts = {s: int(math.ceil(abs((stop_below if s < 0 else stop_above) - start) / step
                               - 1e-9)) for s in sides}
    bracket = None
    for k in range(1, max(counts.values(), default=0) + 1):
        found = []
        for s in sides:
            if s in stopped or k > counts[s]:
                continue
            stop = stop_below if s < 0 else stop_above
            value = start + s * k * step
            value = max(value, stop) if s < 0 else min(value, stop)
            try:
                g, _, _, _ = at(value)
            except Exception as exc:          # no trim there: this direction ends
                stopped[s] = f"no trim at {name} = {value:.6g} ({type(exc).__name__}: {exc})"
                continue
            previous, g_previous = last[s]
            if (g > 0.0) != (g_previous > 0.0):
                found.append((previous, g_previous, value, g, s))
            last[s] = (value, g)
        if found:
            bracket = found[0] if len(found) == 1 else min(found, key=lambda b: -b[1])
            break
        if len(stopped) == len(sides):
            break
    if bracket is None:
        seen = ", ".join(f"{name} {start:.6g} to {last[s][0]:.6g}" for s in sides)
        state = "stable" if stable0 else f"unstable (pole {lam0:.4g})"
        why = "; ".join(stopped.values())
        raise NoCrossing(f"{state} at every trimmed value ({seen})"
                         + (f"; {why}" if why else ""), bool(stable0), not stopped)
    a, g_a, b, g_b, s = bracket
    value, lam = _refine(at, a, g_a, b, g_b, xtol)
    there = modes(trim(family(value), kind, tolerance=tolerance))
    names, lam = _names(there, lam)
    near_unstable = g_a > 0.0           # the design's side is the unstable one
    unstable_below = (s < 0) != near_unstable
    return Crossing(float(value), names, lam, "below" if unstable_below else "above",
                    bool(stable0))


def _neutral(lam) -> bool:
    """Whether λ is on the imaginary axis to the round-off allowance of :func:`unstable`."""
    return abs(lam.real) <= UNSTABLE * max(1.0, abs(lam))


def _refine(at, a, g_a, b, g_b, xtol):
    """The root of the crossing pole's Re λ between a and b (Brent), and that pole.

    A pole neutral at both ends, and at one place (the rate of a turn nothing resists:
    a cluster's undamped yaw, λ = 0 at every value), never crosses; on the stable side
    it is the largest Re λ, whose zero Brent's method would find in its round-off, so
    it is left out of the refinement (the crossing pole then leads on both sides)."""
    same = lambda lam, mu: abs(lam - mu) <= 1e-6 * max(1.0, abs(lam))
    neutral = [lam for lam in at(a)[3] if _neutral(lam)
               and any(_neutral(mu) and same(lam, mu) for mu in at(b)[3])]

    def leading(c):
        values = [lam for lam in at(c)[3] if not any(same(lam, nu) for nu in neutral)]
        return growth(values)[1] if values else at(c)[1]

    stable_end = a if g_a <= 0.0 else b
    # a pole neutral to round-off at the stable end (an undamped pendulum): that end
    raw = leading(stable_end).real
    if raw >= 0.0:
        return stable_end, leading(stable_end)
    value = brentq(lambda c: leading(c).real, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps)
    return value, leading(value)


def _names(found, lam) -> tuple[str, complex]:
    """The listed modes whose eigenvalue is λ (or its conjugate), joined, and the
    nearest one's eigenvalue (a real pole exactly real, as the modes list it)."""
    if not found:
        return "", lam
    distance = [min(abs(m.eigenvalue - lam), abs(m.eigenvalue - lam.conjugate()))
                for m in found]
    nearest = min(distance)
    tol = max(1e-6 * abs(lam), 1e3 * DEGENERATE * max(abs(lam), 1e-3), nearest * 1.001)
    best = found[int(np.argmin(distance))].eigenvalue
    return (" and ".join(m.name for m, d in zip(found, distance) if d <= tol),
            complex(best.real, math.copysign(best.imag, lam.imag) if best.imag else 0.0))
