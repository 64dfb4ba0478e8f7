"""What an identification can free and measure of the capsule, and what it cannot.

A rigid capsule (``capsule.model = 1``) has parameters a point capsule has not:

* its inertia ``capsule.inertia_xx|yy|zz`` and products ``inertia_xy|xz|yz`` [kg m2];
* its attach geometry, the cells ``capsule.attach[k].x|y|z`` [m] of the rows some riser
  (``chute[i].attach = k``) or harness leg (rows 1..``harness.legs``) ends at;
* its aerodynamics: ``capsule.aero_Cmq``, ``capsule.aero_ref_area``,
  ``capsule.aero_ref_length`` and the cells ``capsule.aero_table[k].alpha|CA|CN|Cm``,
  when the case has a ``capsule.aero_table`` (without one the capsule feels no air).

Each is in the model's equations only in those cases: freed elsewhere, its output
sensitivities would be zero and its Fisher information singular, so it is refused here
with the reason and what the case would need. Likewise the signals only a rigid
capsule has (attitude ``capsule.phi|theta|psi``, body rates ``capsule.p|q|r``, the hang
angle ``capsule.tilt``, ``capsule.drag``, the attach loads ``capsule.attach[k].force_*``
and the harness's ``harness.leg[k].tension``) are zero on a point capsule (or on an
attach point, leg or aerodynamics the case does not have): a measurement of one cannot
be fitted, and is refused.
"""

from __future__ import annotations

import re

from ..model.parameters import Parameters

#: The rigid capsule's own scalar parameters (``capsule.`` + key).
INERTIA = tuple(f"inertia_{axes}" for axes in ("xx", "yy", "zz", "xy", "xz", "yz"))
AERODYNAMICS = ("aero_Cmq", "aero_ref_area", "aero_ref_length")
#: Reference values a capsule with an aerodynamic table must keep above 0.
POSITIVE_WITH_TABLE = ("capsule.aero_ref_area", "capsule.aero_ref_length")

_ATTACH_CELL = re.compile(r"^capsule\.attach\[(\d+)\]\.[xyz]$")
_AERO_CELL = re.compile(r"^capsule\.aero_table\[\d+\]\.\w+$")
#: Signals a point capsule has as zeros.
_ATTITUDE = tuple(f"capsule.{k}" for k in ("phi", "theta", "psi", "p", "q", "r", "tilt"))
_ATTACH_LOAD = re.compile(r"^capsule\.attach\[(\d+)\]\.force_[xyz]$")
_LEG_TENSION = re.compile(r"^harness\.leg\[(\d+)\]\.tension$")

_RIGID = ("capsule.model must be 1 (rigid), and the case's capsule is a point mass "
          "(capsule.model = 0)")


def used_attach_rows(params: Parameters) -> list[int]:
    """The rows of ``capsule.attach`` (from 1) some riser or harness leg ends at."""
    rows = {chute.attach for chute in params.chutes if chute.attach} | set(
        range(1, params.harness.legs + 1))
    return sorted(rows)


def parameter_problem(params: Parameters, name: str) -> str | None:
    """Why the FMU parameter ``name`` cannot be freed on ``params`` (None: it can).

    Parameters
    ----------
    params : Parameters
        The model.
    name : str
        A capsule parameter or table cell (``capsule.inertia_yy``,
        ``capsule.attach[1].z``, ``capsule.aero_table[2].Cm``); other names pass.

    Returns
    -------
    str or None
        The reason (after the name in a message), with what the case would need.
    """
    key = name[len("capsule."):] if name.startswith("capsule.") else None
    attach = _ATTACH_CELL.match(name)
    aero = key in AERODYNAMICS or bool(_AERO_CELL.match(name))
    if not (key in INERTIA or attach or aero):
        return None
    if not params.rigid_capsule:
        what = ("inertia" if key in INERTIA else "attach points" if attach
                else "aerodynamics")
        return f"a rigid capsule's {what}: {_RIGID}, which has none"
    if attach:
        row, used = int(attach.group(1)), used_attach_rows(params)
        if row <= len(params.capsule.attach) and row not in used:
            ends = ", ".join(map(str, used)) or "none: every riser ends at the CG"
            return (f"no riser or harness leg ends at capsule.attach[{row}], so "
                    f"it moves nothing (rows in use: {ends}; chute[i].attach = {row} or "
                    f"harness.legs >= {row} would use it)")
    if aero and not params.capsule.aero_table:
        return ("no effect: the case's capsule has no aerodynamics "
                "(capsule.aero_table has no rows; give the [capsule.aero] table)")
    return None


def signal_problem(params: Parameters, signal: str) -> str | None:
    """Why ``signal`` cannot be measured on ``params``: an output that is zero on this
    model's capsule (None: it can be).

    Parameters
    ----------
    params : Parameters
    signal : str
        An FMU output name.

    Returns
    -------
    str or None
        The reason (after the name in a message), with what the case would need.
    """
    load, leg = _ATTACH_LOAD.match(signal), _LEG_TENSION.match(signal)
    if not (signal in _ATTITUDE or signal == "capsule.drag" or load or leg):
        return None
    if not params.rigid_capsule:
        return (f"a rigid capsule's output, zero on this model: {_RIGID}, which has no "
                "attitude, aerodynamics or attach points")
    if load and int(load.group(1)) not in used_attach_rows(params):
        return (f"zero on this model: no riser or harness leg ends at "
                f"capsule.attach[{load.group(1)}] (rows in use: "
                f"{', '.join(map(str, used_attach_rows(params))) or 'none'})")
    if leg and int(leg.group(1)) > params.harness.legs:
        return (f"zero on this model: the harness has "
                f"{params.harness.legs} legs (harness.legs)")
    if signal == "capsule.drag" and not params.capsule.aero_table:
        return ("zero on this model: the capsule has no aerodynamics "
                "(capsule.aero_table has no rows)")
    return None
