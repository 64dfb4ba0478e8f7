"""Stated figures computed from a run: what a case's ``[expected]`` entries name.

Each function takes the FMU's result history (fmpy structured array) and returns the
figure in SI together with its SI unit; the report converts to the stated unit.
"""

from __future__ import annotations

import math

import numpy as np


def _speed(r, k):
    return math.sqrt(r["capsule.v_n"][k] ** 2 + r["capsule.v_e"][k] ** 2 + r["capsule.v_d"][k] ** 2)


#: name → (function(result) → SI value, SI unit, meaning)
FIGURES = {
    "q_start": (lambda r: r["q"][0], "Pa", "mean canopy dynamic pressure at t = 0"),
    "q_end": (lambda r: r["q"][-1], "Pa", "mean canopy dynamic pressure at the end"),
    "v_down_start": (lambda r: r["capsule.v_d"][0], "m/s", "capsule Down velocity at t = 0"),
    "v_down_end": (lambda r: r["capsule.v_d"][-1], "m/s", "capsule Down velocity at the end"),
    "v_north_end": (lambda r: r["capsule.v_n"][-1], "m/s", "capsule North velocity at the end"),
    "v_air_start": (lambda r: r["capsule.vrel_d"][0], "m/s",
                    "capsule air-relative Down velocity at t = 0"),
    "v_air_end": (lambda r: r["capsule.vrel_d"][-1], "m/s",
                  "capsule air-relative Down velocity at the end"),
    "decel_start": (lambda r: -r["capsule.a_d"][0], "m/s2", "capsule deceleration at t = 0"),
    "speed_start": (lambda r: _speed(r, 0), "m/s", "capsule speed at t = 0"),
    "glide_angle": (lambda r: math.atan2(math.hypot(r["capsule.v_n"][-1], r["capsule.v_e"][-1]),
                                         r["capsule.v_d"][-1]), "rad",
                    "flight-path angle from the vertical at the end"),
    "lift_to_drag": (lambda r: math.hypot(r["capsule.v_n"][-1], r["capsule.v_e"][-1])
                     / r["capsule.v_d"][-1], "1", "horizontal over vertical speed (L/D)"),
    "shear_rate": (lambda r: -r["capsule.a_n"][0] / r["capsule.vrel_n"][0], "1/s",
                   "k = -a_n/v_rel,n at t = 0"),
}


def figure(name: str, result) -> tuple[float, str]:
    """The figure ``name`` of ``result`` in SI, and its SI unit."""
    try:
        fn, unit, _ = FIGURES[name]
    except KeyError:
        raise KeyError(f"unknown figure {name!r} (known: {', '.join(sorted(FIGURES))})") from None
    return float(fn(result)), unit


def relative_errors(result, reference: dict, names) -> dict[str, float]:
    """max_t |FMU − reference| / max_t |reference| for each compared output."""
    out = {}
    for name in names:
        ref = np.asarray(reference[name])
        scale = np.max(np.abs(ref))
        out[name] = float(np.max(np.abs(np.asarray(result[name]) - ref)) / scale)
    return out
