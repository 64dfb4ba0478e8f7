"""Independent reference solutions of the verification cases.

:func:`histories` turns a case's parameters into the arguments of its reference
(named by ``[reference] kind`` in the case file) and returns the reference's values
of the compared outputs, keyed by the FMU output names. The reference functions
themselves (:mod:`.descent`, :mod:`.swing`) know nothing of the simulator.
"""

from __future__ import annotations

import numpy as np

from ..parameters import G0, Parameters
from . import descent


def _cluster(p: Parameters) -> dict:
    """The fixed-system view of the parameters the descent references need."""
    chute = p.chutes[0]
    return dict(mass=p.total_mass, weight=p.total_mass * G0,
                area=sum(c.area for c in p.chutes), cz=chute.CA)


def histories(case, t) -> dict[str, np.ndarray]:
    """Reference values of the outputs ``case.reference['compare']`` at times ``t``.

    Raises
    ------
    KeyError
        The case names no reference, or an unknown kind.
    """
    p = case.params
    kind = case.reference["kind"]
    t = np.asarray(t, dtype=float)
    c = _cluster(p)
    h0 = p.init.h
    if kind == "terminal_descent":
        r = descent.terminal_descent(t, weight=c["weight"], area=c["area"], cz=c["cz"],
                                     rho=p.atmosphere.rho0, h0=h0)
        return {"h": r["h"], "capsule.v_d": r["v_down"], "q": np.full_like(t, r["q"])}
    if kind == "exponential_descent":
        # the drag acts at the canopies, a riser length above the capsule (rigid risers)
        r = descent.exponential_descent(t, **c, a=p.atmosphere.A, b=p.atmosphere.B, h0=h0,
                                        v0=p.init.v_d, drag_offset=p.chutes[0].riser_length)
        return {"h": r["h"], "capsule.v_d": r["v_down"], "q": r["q"],
                "h_quasi_steady": r["h_quasi_steady"], "h_stepped": r["h_stepped"]}
    if kind == "updraft_descent":
        r = descent.updraft_descent(t, **c, rho=p.atmosphere.rho0, h0=h0,
                                    updraft=-p.windfield.shear_d)
        return {"h": r["h"], "capsule.v_d": r["v_down"], "capsule.vrel_d": r["v_air"],
                "capsule.a_d": -r["decel"]}
    if kind == "steady_glide":
        r = descent.steady_glide(t, weight=c["weight"], area=c["area"], cr=c["cz"],
                                 rho=p.atmosphere.rho0,
                                 lift_to_drag=np.tan(p.chutes[0].alpha_trim), h0=h0)
        return {"h": r["h"], "capsule.r_e": r["x"], "capsule.v_e": np.full_like(t, r["v_horizontal"]),
                "capsule.v_d": np.full_like(t, r["v_down"]), "q": np.full_like(t, r["q"])}
    if kind == "horizontal_shear":
        r = descent.horizontal_shear(t, **c, cx_alpha=p.chutes[0].CN_alpha,
                                     rho=p.atmosphere.rho0, v_w=-p.windfield.shear_n)
        return {"h": h0 - r["v_term"] * t, "capsule.r_n": r["x"], "capsule.v_n": r["v_x"],
                "capsule.a_n": r["a_x"]}
    raise KeyError(f"{case.path.name}: unknown reference kind {kind!r}")
