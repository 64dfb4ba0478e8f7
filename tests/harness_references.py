r"""Independent reference: the steady descent of a rigid capsule hanging level from a
symmetric L-leg harness under N equal canopies in a symmetric cone (SI).

Closed forms and one small root find, written from the force balances of each body
for the shipped case 14 (cases/case14_rigid_capsule_harness.toml) and its tests. A
reference never calls the code it checks: this module imports math and scipy only,
nothing of parafmu.

The system, in steady vertical descent at speed V through still air
---------------------------------------------------------------------
* US Standard Atmosphere 1976 below 11 km, as the standard defines it: geopotential
  H = r0·h/(r0 + h), T = T0 + L·H, P = P0·(T/T0)^(−g0·M0/(R*·L)), ρ = P·M0/(R*·T)
  (T0 = 288.15 K, P0 = 101,325 Pa, L = −0.0065 K/m, R* = 8.31432 J/(mol K),
  M0 = 28.9644 g/mol, g0 = 9.80665 m/s2, r0 = 6,356,766 m).
* The capsule (mass m0) hangs level (hang angle 0, heat shield down: α_T = 0), so its
  own aerodynamic force is the drag D0 = ½·ρ(h)·V²·S_c·C_A(0) straight up.
* L legs from attach points on a circle of radius a (a distance z_a above the CG)
  meet at the confluence (mass m_c) on the axis; leg tension T_l, stretched length
  ℓ_l' = ℓ_l + T_l/k_l, angle from the vertical β with sin β = a/ℓ_l'.
* N canopies (mass m_p each, area S, C_A, normal-force law C_N = C_Nα·(α − α_trim))
  sit in a cone at the angle φ from the vertical about the confluence, on risers of
  tension T_r, stretched length ℓ_r' = ℓ_r + T_r/k_r, at the altitude
  h_p = h + z_a + ℓ_l'·cos β + ℓ_r'·cos φ, where q_p = ½·ρ(h_p)·V².

The relative wind at each canopy is vertical, so its angle of attack is φ and its
force q_p·S·(C_A·e + C_N·n) has e along the riser (outward and up) and n normal to it
toward the vertical. The balances:

    canopy, across its riser:  q_p·S·C_Nα·(φ − α_trim) = m_p·g·sin φ
    canopy, along its riser:   T_r = q_p·S·C_A − m_p·g·cos φ
    confluence, vertical:      N·T_r·cos φ = L·T_l·cos β + m_c·g
    capsule, vertical:         L·T_l·cos β = m0·g − D0

and together (the system):  (m0 + m_c + N·m_p)·g = N·q_p·S·(C_A·cos φ + C_N·sin φ) + D0,
which gives V (no enclosed or added air: the model's air mass has a Munk couple across
the riser and the momentum of the air taken in as the density grows, which this
reference leaves out).

Quasi-steady descent: the density grows as the system sinks, so V(h) falls and every
body decelerates alike at a_d = dV/dt = −V·dV/dh (down positive, h falling at V). In
the frame falling with them that is gravity g − a_d: :func:`quasi_steady_descent`
solves the balances with it (−a_d is about 3e-3 m/s2 near the ground for a 8 m/s
descent; it moves the tensions by 3e-4).
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

G0 = 9.80665
_R_STAR, _M0 = 8.31432, 28.9644e-3
_T0, _P0, _LAPSE = 288.15, 101325.0, -0.0065
_EARTH = 6356766.0


def us1976_density(h: float) -> float:
    """ρ [kg/m3] of the US Standard Atmosphere 1976 at geometric altitude h [m] < 11 km."""
    if not -1000.0 <= h < 11000.0:
        raise ValueError(f"h = {h} m: this reference holds in the troposphere only")
    geopotential = _EARTH * h / (_EARTH + h)
    temperature = _T0 + _LAPSE * geopotential
    pressure = _P0 * (temperature / _T0) ** (-G0 * _M0 / (_R_STAR * _LAPSE))
    return pressure * _M0 / (_R_STAR * temperature)


def harness_steady_descent(h, *, m0, S_c, CA_c, m_c, legs, radius, z_attach, leg_length,
                           leg_stiffness, canopies, m_p, S, CA, CN_alpha, alpha_trim,
                           riser_length, riser_stiffness, g=G0):
    """The steady state of the module text with the capsule at altitude ``h`` [m].

    Returns
    -------
    dict
        ``V`` [m/s] descent rate, ``phi`` [rad] canopy cone angle, ``beta`` [rad] leg
        angle, ``drag`` [N] capsule drag D0, ``leg_tension`` T_l [N],
        ``legs_vertical`` L·T_l·cos β [N], ``riser_tension`` T_r [N],
        ``risers_vertical`` N·T_r·cos φ [N], ``h_canopy`` [m], ``q_canopy`` [Pa].
    """
    weight = (m0 + m_c + canopies * m_p) * g
    rho0 = us1976_density(h)

    def state(V, phi):
        drag = 0.5 * rho0 * V * V * S_c * CA_c
        legs_vertical = m0 * g - drag
        # leg tension and angle together: T·cos β = F with sin β = a/(ℓ + T/k)
        per_leg = legs_vertical / legs
        tension = brentq(lambda T: T * math.sqrt(1.0 - (radius / (leg_length + T / leg_stiffness)) ** 2)
                         - per_leg, per_leg, 10.0 * per_leg + 1.0)
        stretched = leg_length + tension / leg_stiffness
        beta = math.asin(radius / stretched)
        riser_tension = (legs_vertical + m_c * g) / (canopies * math.cos(phi))
        h_canopy = (h + z_attach + stretched * math.cos(beta)
                    + (riser_length + riser_tension / riser_stiffness) * math.cos(phi))
        q_canopy = 0.5 * us1976_density(h_canopy) * V * V
        return dict(V=V, phi=phi, beta=beta, drag=drag, leg_tension=tension,
                    legs_vertical=legs_vertical, riser_tension=riser_tension,
                    risers_vertical=canopies * riser_tension * math.cos(phi),
                    h_canopy=h_canopy, q_canopy=q_canopy)

    # fixed point in (V, φ): each balance solved for one unknown at the other's value
    V = math.sqrt(2.0 * weight / (rho0 * (canopies * S * CA + S_c * CA_c)))
    phi = alpha_trim
    for _ in range(200):
        s = state(V, phi)
        q = s["q_canopy"]
        phi_new = brentq(lambda f: q * S * CN_alpha * (f - alpha_trim) - m_p * g * math.sin(f),
                         alpha_trim - 0.5, alpha_trim + 1.0)
        CN = CN_alpha * (phi_new - alpha_trim)
        lift = S * (CA * math.cos(phi_new) + CN * math.sin(phi_new))   # per unit q_p
        rho_p = s["q_canopy"] / (0.5 * V * V)
        V_new = math.sqrt(2.0 * weight / (canopies * rho_p * lift + rho0 * S_c * CA_c))
        if abs(V_new - V) < 1e-13 * V and abs(phi_new - phi) < 1e-14:
            break
        V, phi = V_new, phi_new
    else:
        raise RuntimeError("the steady state did not converge")
    s = state(V_new, phi_new)
    # the canopy's own axial balance gives the same riser tension (a consistency check)
    axial = s["q_canopy"] * S * CA - m_p * g * math.cos(phi_new)
    if abs(axial - s["riser_tension"]) > 1e-9 * axial:
        raise RuntimeError(f"inconsistent balances: {axial} vs {s['riser_tension']}")
    return s


def quasi_steady_descent(h, g=G0, dh=1.0, **system):
    """:func:`harness_steady_descent` at altitude ``h`` with gravity g − a_d, a_d =
    −V·dV/dh the quasi-steady deceleration (dV/dh by a central difference over ±``dh``
    [m]); the result also holds ``a_d`` [m/s2]."""
    def rate(height):
        return harness_steady_descent(height, g=g, **system)["V"]

    a_d = -rate(h) * (rate(h + dh) - rate(h - dh)) / (2.0 * dh)
    state = harness_steady_descent(h, g=g - a_d, **system)
    state["a_d"] = a_d
    return state


def quasi_steady_altitude(t_end, h_start, rate) -> float:
    """Altitude [m] at ``t_end`` [s] of a descent from ``h_start`` [m] at the
    quasi-steady rate ``rate(h)`` [m/s] (dh/dt = −rate(h)), integrated with scipy."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, y: [-rate(y[0])], (0.0, t_end), [h_start], rtol=1e-10,
                    atol=1e-9, method="DOP853")
    return float(sol.y[0, -1])
