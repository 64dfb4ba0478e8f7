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


def history(result, name: str) -> np.ndarray:
    """An output of ``result`` or a quantity derived from the outputs:

    ``swing_e`` / ``swing_n``: signed angle of canopy 1's riser from the vertical in the
    East–Down / North–Down plane (positive: canopy East / North of the capsule);
    ``chute[i].azimuth_unwrapped``: the azimuth made continuous.
    """
    if name in result.dtype.names:
        return np.asarray(result[name])
    if name in ("swing_e", "swing_n"):
        axis = name[-1]
        return np.arctan2(result[f"chute[1].r_{axis}"] - result[f"capsule.r_{axis}"],
                          result["capsule.r_d"] - result["chute[1].r_d"])
    if name.endswith(".azimuth_unwrapped"):
        return np.unwrap(result[name.replace("_unwrapped", "")])
    raise KeyError(f"no output or derived quantity {name!r}")


def relative_errors(result, reference: dict, names, metric: str = "magnitude") -> dict[str, float]:
    """max_t |FMU − reference| over a scale, for each compared output.

    The scale is the reference history's largest magnitude (``magnitude``), or its
    half peak-to-peak amplitude (``amplitude``: the size of the motion), falling back
    to the magnitude for a history that does not move (amplitude below 1e-9 of it).
    """
    out = {}
    for name in names:
        ref = np.asarray(reference[name])
        scale = np.max(np.abs(ref))
        if metric == "amplitude":
            amplitude = 0.5 * (np.max(ref) - np.min(ref))
            if amplitude > 1e-9 * scale:
                scale = amplitude
        out[name] = float(np.max(np.abs(history(result, name) - ref)) / scale)
    return out
