"""Independent reference solutions of the verification cases.

:func:`histories` turns a case's parameters into the arguments of its reference
(named by ``[reference] kind`` in the case file) and returns the reference's values
of the compared outputs, keyed by the FMU output names. The reference functions
themselves (:mod:`.descent`, :mod:`.swing`) know nothing of the simulator.
"""

from __future__ import annotations

import numpy as np

from ..parameters import G0, Parameters
from . import descent, swing


def _cluster(p: Parameters) -> dict:
    """The fixed-system view of the parameters the descent references need: its inertia
    along the vertical includes the canopies' enclosed and axial air (ρ0 of the
    constant atmosphere; the references with air are vertical descents in it), its
    weight does not."""
    chute = p.chutes[0]
    air = sum(c.enclosed_volume + c.added_volume_axial for c in p.chutes)
    inertia = p.total_mass + (p.atmosphere.rho0 * air if air > 0.0 else 0.0)
    return dict(mass=inertia, weight=p.total_mass * p.environment.gravity,
                area=sum(c.reference_area for c in p.chutes), cz=chute.CA)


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
    if kind in _SWING:
        if p.environment.gravity != G0:   # the swing references are written for Earth's g
            raise ValueError(f"{case.path.name}: reference {kind!r} assumes standard gravity "
                             f"{G0} m/s2; environment.gravity = {p.environment.gravity:g} m/s2")
        return _SWING[kind](p, t)
    raise KeyError(f"{case.path.name}: unknown reference kind {kind!r}")


def _pendulum_args(p: Parameters) -> dict:
    chute = p.chutes[0]
    return dict(mass_load=p.capsule.mass, mass_canopies=sum(c.mass for c in p.chutes),
                riser_length=chute.riser_length, q_inf=p.aero.q_fixed,
                area_total=sum(c.reference_area for c in p.chutes), CA=chute.CA,
                CN_alpha=chute.CN_alpha, CN_alphadot=chute.CN_alphadot, D0=chute.damping_length,
                rho=p.atmosphere.rho0, theta0=chute.init_flyout,
                theta_dot0=chute.init_flyout_rate)


def _flyout_args(p: Parameters) -> dict:
    chute = p.chutes[0]
    return dict(mass_load=p.capsule.mass, mass_canopy=chute.mass,
                riser_length=chute.riser_length, q_inf=p.aero.q_fixed, area=chute.reference_area,
                CA=chute.CA, CN_alpha=chute.CN_alpha, alpha_trim=chute.alpha_trim,
                phi0=chute.init_flyout, phi_dot0=chute.init_flyout_rate,
                v_load_d0=p.init.v_d)


def _planar_pendulum(p: Parameters, t) -> dict:
    # the swing plane is the vertical plane of the initial azimuth (East in case 6)
    r = swing.planar_pendulum(t, **_pendulum_args(p), v_cm_h0=p.init.v_e, v_cm_d0=p.init.v_d)
    return {"swing_e": r["theta"], "chute[1].flyout": np.abs(r["theta"]),
            "chute[1].v_e": r["v_canopy_h"], "capsule.v_e": r["v_load_h"],
            "chute[1].v_d": r["v_canopy_d"], "capsule.v_d": r["v_load_d"],
            "chute[1].tension": r["tension"] / len(p.chutes), "_modes": r}


def _symmetric_flyout(p: Parameters, t) -> dict:
    r = swing.symmetric_flyout(t, **_flyout_args(p))
    return {"chute[1].flyout": r["phi"], "chute[2].flyout": r["phi"],
            "capsule.v_d": r["v_load_d"], "chute[1].v_n": r["v_canopy1_h"],
            "chute[2].v_n": r["v_canopy2_h"], "chute[1].tension": r["tension"]}


def _maypole(p: Parameters, t) -> dict:
    chute = p.chutes[0]
    r = swing.maypole_orbit(t, mass_load=p.capsule.mass, mass_canopy=chute.mass,
                            riser_length=chute.riser_length,
                            radius=chute.riser_length * np.sin(chute.init_flyout),
                            rate=chute.init_azimuth_rate, area=chute.reference_area, CA=chute.CA,
                            CN_alpha=chute.CN_alpha, rho=p.atmosphere.rho0,
                            chi0=tuple(c.init_azimuth for c in p.chutes))
    out = {f"chute[{i + 1}].azimuth_unwrapped": r["chi_unwrapped"][:, i]
           for i in range(len(p.chutes))}
    out.update({"chute[1].v_e": r["v_canopy1_e_rel"], "chute[1].v_n": r["v_canopy1_n_rel"],
                "chute[1].flyout": np.full_like(t, r["phi"]), "_orbit": r})
    return out


def _nonplanar_pendulum(p: Parameters, t) -> dict:
    args = _pendulum_args(p)
    r = swing.nonplanar_pendulum(t, **args, v_cm_d0=p.init.v_d, v_east=p.init.v_e,
                                 v_cm_n0=p.init.v_n)
    return {"chute[1].v_e": r["v_canopy_e"], "chute[1].v_n": r["v_canopy_n"],
            "capsule.v_e": r["v_load_e"], "capsule.v_n": r["v_load_n"],
            "swing_n": r["theta"], "chute[1].flyout": r["flyout"], "_modes": r}


def _nonplanar_flyout(p: Parameters, t) -> dict:
    r = swing.nonplanar_flyout(t, **_flyout_args(p), v_east=p.init.v_e)
    return {"chute[1].v_e": r["v_canopy1_e"], "chute[1].v_n": r["v_canopy1_n"],
            "chute[1].prox_angle": r["phi_prox1"], "chute[2].prox_angle": r["phi_prox2"],
            "chute[1].prox_distance": r["d_prox"],
            "chute[1].flyout": r["flyout1"], "chute[2].flyout": r["flyout2"],
            "capsule.v_d": r["v_load_d"]}


_SWING = {"planar_pendulum": _planar_pendulum, "symmetric_flyout": _symmetric_flyout,
          "maypole_orbit": _maypole, "nonplanar_pendulum": _nonplanar_pendulum,
          "nonplanar_flyout": _nonplanar_flyout}
