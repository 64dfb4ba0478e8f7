"""Analytic references for the fixed-system descent cases 1–5 (NESC Vol. II, App. A–E).

Each function is written from the appendix's equations alone, in SI, with numpy and
scipy; none calls the simulator. The cluster is one body of mass m and weight W with
total canopy area S; Z is positive down, h = h0 − Z.

Case 1 (A.1.4) constant density, terminal descent::

    q = W/(S·C_Z),  V = √(2q/ρ),  h = h0 − V·t

Case 2 (B.1.4) exponential density ρ(h) = A·e^(−B·h). The true motion is the 1-DOF
equation m·V̇ = W − ½ρ(h_d)·V²·S·C_Z, ḣ = −V, integrated here with DOP853 to
rtol 1e-12; h_d = h + Δh is the altitude where the drag acts (the canopies, Δh above
the capsule). Beside it the appendix's quasi-steady solution (V̇ neglected,
q = W/(S·C_Z) at every instant), whose closed form is
e^(−B·h_d/2) = e^(−B·h_d0/2) + (B/2)·√(2q/A)·t, and the appendix's own 5 s stepping.

Case 3 (C.1.4) vertical updraft of speed w, constant density. With u the air-relative
descent speed, u̇ = k·(V_t² − u²), k = ρ·S·C_Z/(2m), u(0) = V_t + w::

    u(t) = V_t·(1 + c·e^(−λt))/(1 − c·e^(−λt)),  c = (u0 − V_t)/(u0 + V_t),  λ = 2k·V_t
    Z(t) = ∫(u − w) dt = (V_t − w)·t + (1/k)·ln[(1 − c·e^(−λt))/(1 − c)]

(the appendix's "tanh" solution, in its coth branch since u0 > V_t); the deceleration
is k·(u² − V_t²), 22 fps² at the start for the report's data.

Case 4 (D.1.4) steady glide at α = atan(L/D): q = W/(S·C_R), V = √(2q/ρ),
Ẋ = V·sin α, Ż = V·cos α.

Case 5 (E.1.4) horizontal shear: Ẍ = −k·(Ẋ + V_W), k = q·S·C_Xα/(m·V_t), with the
appendix's V_W (the relative velocity is Ẋ + V_W: the air moves at −V_W)::

    Ẋ = V_W·(e^(−kt) − 1),  X = V_W·[(1 − e^(−kt))/k − t],  Ẍ = −k·V_W·e^(−kt)
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp


def terminal_descent(t, *, weight, area, cz, rho, h0):
    """Case 1: constant-density terminal descent.

    Parameters
    ----------
    t : array_like
        Times [s].
    weight : float
        Total weight W [N].
    area : float
        Total canopy reference area S [m2].
    cz : float
        Axial (drag) coefficient C_Z.
    rho : float
        Air density [kg/m3].
    h0 : float
        Initial altitude [m].

    Returns
    -------
    dict
        ``h`` [m], ``v_down`` [m/s] (arrays), ``q`` [Pa], ``v_term`` [m/s] (floats).
    """
    t = np.asarray(t, dtype=float)
    q = weight / (area * cz)
    v = math.sqrt(2.0 * q / rho)
    return {"h": h0 - v * t, "v_down": np.full_like(t, v), "q": q, "v_term": v}


def exponential_descent(t, *, mass, weight, area, cz, a, b, h0, v0, drag_offset=0.0,
                        interval=5.0):
    """Case 2: descent through ρ = A·e^(−B·h).

    Parameters
    ----------
    t : array_like
        Times [s], increasing from 0.
    mass, weight : float
        Total mass [kg] and weight [N].
    area, cz : float
        Total area [m2] and axial coefficient.
    a, b : float
        A [kg/m3], B [1/m].
    h0, v0 : float
        Initial altitude of the capsule [m] and descent speed [m/s].
    drag_offset : float
        Height of the canopies above the capsule [m]; density is taken there.
    interval : float
        Step of the appendix's piecewise-constant-density solution [s].

    Returns
    -------
    dict
        ``h``, ``v_down``, ``q`` of the true motion; ``h_quasi_steady`` (closed form)
        and ``h_stepped`` (appendix stepping) for comparison.
    """
    t = np.asarray(t, dtype=float)
    k = area * cz / (2.0 * mass)

    def motion(_, y):
        h, v = y
        rho = a * math.exp(-b * (h + drag_offset))
        return [-v, weight / mass - k * rho * v * v]

    sol = solve_ivp(motion, (0.0, float(t[-1])), [h0, v0], method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=True)
    h, v = sol.sol(t)
    q = 0.5 * a * np.exp(-b * (h + drag_offset)) * v * v

    q_term = weight / (area * cz)
    hd0 = h0 + drag_offset
    quasi = -2.0 / b * np.log(np.exp(-b * hd0 / 2.0) + b / 2.0 * math.sqrt(2.0 * q_term / a) * t)

    stepped = np.empty_like(t)
    h_k, t_k = hd0, 0.0
    for j, tj in enumerate(t):
        while tj >= t_k + interval - 1e-12:
            h_k -= math.sqrt(2.0 * q_term / (a * math.exp(-b * h_k))) * interval
            t_k += interval
        stepped[j] = h_k - math.sqrt(2.0 * q_term / (a * math.exp(-b * h_k))) * (tj - t_k)
    return {"h": h, "v_down": v, "q": q, "h_quasi_steady": quasi - drag_offset,
            "h_stepped": stepped - drag_offset, "q_term": q_term}


def updraft_descent(t, *, mass, weight, area, cz, rho, h0, updraft):
    """Case 3: terminal descent meeting a constant updraft at t = 0.

    Parameters
    ----------
    t : array_like
        Times [s].
    mass, weight, area, cz, rho : float
        Total mass [kg], weight [N], area [m2], axial coefficient, density [kg/m3].
    h0 : float
        Initial altitude [m].
    updraft : float
        Upward air speed w [m/s] (> 0 up).

    Returns
    -------
    dict
        ``h``, ``v_down`` (inertial), ``v_air`` (air-relative descent speed),
        ``decel`` (deceleration, > 0 slowing) arrays; ``v_term``, ``decel0`` floats.
    """
    t = np.asarray(t, dtype=float)
    k = rho * area * cz / (2.0 * mass)
    v_term = math.sqrt(weight / (mass * k))
    u0 = v_term + updraft
    c = (u0 - v_term) / (u0 + v_term)
    lam = 2.0 * k * v_term
    decay = c * np.exp(-lam * t)
    u = v_term * (1.0 + decay) / (1.0 - decay)
    z = (v_term - updraft) * t + np.log((1.0 - decay) / (1.0 - c)) / k
    return {"h": h0 - z, "v_down": u - updraft, "v_air": u, "decel": k * (u * u - v_term ** 2),
            "v_term": v_term, "decel0": k * (u0 * u0 - v_term ** 2)}


def steady_glide(t, *, weight, area, cr, rho, lift_to_drag, h0):
    """Case 4: equilibrium glide at α = γ = atan(L/D).

    Returns
    -------
    dict
        ``h``, ``x`` (horizontal distance) arrays [m]; ``v_horizontal``, ``v_down``,
        ``speed`` [m/s], ``q`` [Pa], ``alpha`` [rad] floats.
    """
    t = np.asarray(t, dtype=float)
    alpha = math.atan(lift_to_drag)
    q = weight / (area * cr)
    speed = math.sqrt(2.0 * q / rho)
    vx, vz = speed * math.sin(alpha), speed * math.cos(alpha)
    return {"h": h0 - vz * t, "x": vx * t, "v_horizontal": vx, "v_down": vz,
            "speed": speed, "q": q, "alpha": alpha}


def horizontal_shear(t, *, mass, weight, area, cz, cx_alpha, rho, v_w):
    """Case 5: response to a horizontal shear from t = 0.

    Parameters
    ----------
    v_w : float
        The appendix's V_W [m/s]: the horizontal air-relative velocity is Ẋ + V_W.

    Returns
    -------
    dict
        ``x``, ``v_x``, ``a_x`` arrays; ``k`` [1/s], ``q`` [Pa], ``v_term`` [m/s].
    """
    t = np.asarray(t, dtype=float)
    q = weight / (area * cz)
    v_term = math.sqrt(2.0 * q / rho)
    k = q * area * cx_alpha / (mass * v_term)
    decay = np.exp(-k * t)
    return {"x": v_w * ((1.0 - decay) / k - t), "v_x": v_w * (decay - 1.0),
            "a_x": -k * v_w * decay, "k": k, "q": q, "v_term": v_term}
