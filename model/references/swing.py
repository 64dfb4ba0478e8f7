r"""Independent reference solutions for the swing, flyout and maypole cases (6-10).

These references are written from the report's equations and from first principles
only; they never call, import or share code with the simulator. They use numpy and
scipy only. SI units in and out (m, kg, s, N, Pa, rad); the caller converts.

Sources
-------
[NESC] NASA NESC, "Application of System Identification to Parachute Modeling",
       Vol. II, Appendices F-K (2019) -- ``reference/nesc-parachute-sysid-appendices.md``.
[Design] this project's modelling choices where the appendices are silent (the riser
       length L = 150 ft, the C_Nalphadot non-dimensionalisation and the "geometric"
       aerodynamics, written out below and in ``model/README.md``; Volume I of the
       report, which holds Eqs. 6.3.1-5, 6.3.1-7, 6.3.2-1 and 6.3.2-22, is not
       available).

Constants: standard gravity ``G0`` = 9.80665 m/s^2 (defined here, not imported).

Geometric aerodynamics [Design, NESC App. K]
--------------------------------------------
A canopy whose riser makes the signed angle alpha with the downward vertical in a fixed
vertical plane carries, at the fixed dynamic pressure q on area S,

* an axial force  q S C_A  along the riser, away from the load (unit vector u, from the
  load to the canopy);
* a normal force of magnitude q S C_N perpendicular to the riser in that plane, with
  C_N = C_Nalpha (alpha - alpha_trim) + C_Nalphadot alphadot D0 / (2 V_inf),
  V_inf = sqrt(2 q / rho), directed so that a positive C_N turns the riser back toward
  the vertical: F_N = -q S C_N e_alpha, e_alpha = du/dalpha.

Case 6 -- planar pendulum [NESC App. F; Design]
-----------------------------------------------------------
Both canopies merged into one particle B of mass m_B (= 2 m_chute) on a rigid riser of
length L to the load point mass m_L; m_tot = m_B + m_L, Q = q_inf S_total. Axes in the
swing plane: h (horizontal) and d (down). theta is signed; the canopy sits at

    r_B - r_L = L (sin theta, -cos theta)                              (h, d)

so the unit vector from the canopy to the load is i = (-sin theta, cos theta)
(NESC Eq. K-1), u = -i, e_theta = (cos theta, sin theta) and
d/dt (r_B - r_L) = L thetadot (cos theta, sin theta) (the relative part of NESC Eq. K-2).

Aerodynamic force on the canopy (C_N = C_Nalpha theta + C_Nalphadot thetadot D0/(2 V_inf)):

    F_h = Q (C_A sin theta - C_N cos theta)
    F_d = -Q (C_A cos theta + C_N sin theta)

Newton for B and L with riser tension T (pulling B toward L and L toward B):
m_B a_B = m_B g e_d + F - T u,  m_L a_L = m_L g e_d + T u. The relative acceleration
along e_theta gives (gravity cancels, tension and axial force are along u):

    L thetaddot = F . e_theta / m_B = -Q C_N / m_B
    thetaddot = -(Q/(m_B L)) (C_Nalpha theta + C_Nalphadot thetadot D0/(2 V_inf))

exactly (no small-angle step): thetaddot + 2 zeta omega_n thetadot + omega_n^2 theta = 0
with omega_n^2 = Q C_Nalpha/(m_B L), 2 zeta omega_n = Q C_Nalphadot D0/(2 V_inf m_B L).
Closed form, with a = zeta omega_n, k = omega_n^2, kappa = a^2 - k:

    theta(t)    = e^{-a t} [ theta0 C(t) + (thetadot0 + a theta0) S(t) ]
    thetadot(t) = e^{-a t} [ thetadot0 C(t) - (a thetadot0 + k theta0) S(t) ]

    kappa < 0 (|zeta| < 1, any sign):  C = cos(w_d t),  S = sin(w_d t)/w_d,  w_d = sqrt(-kappa)
    kappa = 0 (|zeta| = 1):            C = 1,           S = t
    kappa > 0 (|zeta| > 1):            C = cosh(b t),   S = sinh(b t)/b,     b = sqrt(kappa)

(C' = kappa S, S' = C, which verifies both lines.) Damped period 2 pi / w_d (inf when
kappa >= 0). The tension along u: T = mu (Q C_A / m_B + L thetadot^2), mu = m_B m_L/m_tot.

Centre of mass, by quadrature of the known theta(t) (DOP853, rtol 1e-12):

    m_tot dv_cm/dt = m_tot g e_d + F(theta, thetadot),      dr_cm/dt = v_cm

Body velocities from r_B = r_cm + (m_L/m_tot)(r_B - r_L), r_L = r_cm - (m_B/m_tot)(r_B - r_L):

    v_B = v_cm + (m_L/m_tot) L thetadot (cos theta, sin theta)
    v_L = v_cm - (m_B/m_tot) L thetadot (cos theta, sin theta)         (h, d)

[These are the horizontal components of the two velocities.]

Case 7 -- planar symmetric flyout ("scissors") [NESC App. G; Design]
---------------------------------------------------------------------------------
Two canopies of mass m_p at +phi and -phi in one vertical plane, rigid risers L, load m_L
free vertically (horizontal forces on it cancel), z = Down coordinate of the load.
Canopy 1: r_1 = (L sin phi, z - L cos phi), canopy 2 mirrored. Per canopy
C_N = C_Nalpha (phi - alpha_trim). Components of Newton for canopy 1 along e_phi and u,
and Newton for the load (m_L zddot = m_L g - 2 T cos phi), give

    m_p L phiddot = m_p (g - zddot) sin phi - q S C_N(phi)
    zddot (m_L + 2 m_p cos^2 phi) = m_L g - 2 cos phi (q S C_A - m_p g cos phi + m_p L phidot^2)
    T = q S C_A - m_p g cos phi + m_p L phidot^2 + m_p zddot cos phi

(the reduced equations of the symmetric flyout, derived here). Integrated for
(phi, phidot, z, zdot) with DOP853, rtol 1e-12. Canopy velocities:
v_1 = (L phidot cos phi, zdot + L phidot sin phi), v_2 = (-L phidot cos phi, same down).

Equilibrium (phidot = 0, phiddot = 0, zddot from the load equation): g - zddot =
2 q S C_A cos phi / D, so  m_p C_A sin(2 phi) / D(phi) = C_Nalpha (phi - alpha_trim),
D = m_L + 2 m_p cos^2 phi (independent of q and g).  The report's data give 14.98 deg.

Linearisation about phi0 = phi_eq, with N(phi) = m_L g - 2 q S C_A cos phi + 2 m_p g cos^2 phi,
zddot0 = N/D, N' = 2 sin phi0 (q S C_A - 2 m_p g cos phi0), D' = -4 m_p sin phi0 cos phi0
(the phidot^2 term is second order):

    exact:          omega_n^2 L = q S C_Nalpha/m_p - (g - zddot0) cos phi0 + sin phi0 (N' - zddot0 D')/D
    balance form:   omega_n^2 L = q S C_Nalpha/m_p - g cos phi0 + sin phi0 N'/D     (zddot0 = 0)
    load fixed:     omega_n^2 L = q S C_Nalpha/m_p - g cos phi0

The balance form assumes the system is in vertical balance (zddot0 = 0). With the report's
q_inf = 1.24 psf it is not quite (zddot0 = -0.0158 m/s^2), and the exact value is
1.31650 rad/s where the balance form gives 1.31663 (the quoted 1.3163 is reproduced
by neither; the fixed-load 1.3113 is). Linear solution:
phi = phi_eq + (phi0 - phi_eq) cos(omega_n t) + (phidot0/omega_n) sin(omega_n t).

Case 8 -- maypole [NESC App. H]
-----------------------------------------------
Both canopies orbit at radius R about the vertical through the load at rate Omega,
chi = chi0 + Omega t with chi = atan2(dr_east, dr_north) (NESC Eq. H-1), sin phi = R/L,
load in steady descent (zddot = 0). With radial unit r = (cos chi, sin chi, 0) (NED),
u = (sin phi r, -cos phi), e_phi = (cos phi r, sin phi), and the canopy acceleration
-R Omega^2 r:

    e_phi:  -m_p R Omega^2 cos phi = m_p g sin phi - q S C_N
            =>  q S C_N = m_p (g sin phi + R Omega^2 cos phi)
    u:      T = q S C_A - m_p g cos phi + m_p R Omega^2 sin phi
    load:   2 T cos phi = m_L g     <=>  (whole system)
            2 q S (C_A cos phi + C_N sin phi) = (m_L + 2 m_p) g

hence q_inf = [(m_L + 2 m_p) g - 2 m_p (g sin phi + R Omega^2 cos phi) sin phi] / (2 S C_A cos phi),
C_N = m_p (g sin phi + R Omega^2 cos phi)/(q_inf S). The restoring law
C_N = C_Nalpha (phi - alpha_trim) then needs alpha_trim = phi - C_N/C_Nalpha.
Canopy velocity relative to the load (north, east) = R Omega (-sin chi, cos chi).
The steady descent speed is V_inf = sqrt(2 q_inf / rho).

Report data (L = 150 ft, R = 40 ft, Omega = 5 deg/s): q_inf = 1.24061 psf = 59.4006 Pa,
C_N = 0.006905, alpha_trim = 13.708 deg. NESC App. H states C_N = 0.01. That is 0.0069
rounded to two decimals: an exact 0.01 would need R/L = 0.41 (L = 96.9 ft at R = 40 ft,
or R = 61.0 ft at L = 150 ft, both with q_inf = 1.31 psf, not the stated 1.24), or
Omega = 19 deg/s. The design value "1.2407 psf" is what the balance gives when the
centripetal term R Omega^2 is dropped from C_N (1.24070 psf); with it, 1.24061 psf.

Proximity angles [NESC App. J, App. K Eqs. K-1, K-3]
----------------------------------------------------
Per canopy p, wind axes: i_p = unit vector from canopy p to the load (K-1),
j_p = (-i_p x v_p)/|-i_p x v_p| with v_p the canopy's air-relative velocity (K-3),
k_p = i_p x j_p. With dr_12 = r_p1 - r_p2 and dr_21 = r_p2 - r_p1 (NED):

    phi_prox1 = atan2(dr_12 . j_1, dr_12 . k_1),   phi_prox2 = atan2(dr_21 . j_2, dr_21 . k_2)
    D_prox = |r_p1 - r_p2|

(j_p is set to zero, hence phi_prox to 0, where -i_p x v_p vanishes.) For the symmetric
flyout in the North-Down plane with uniform East speed V_2 this gives the closed form
phi_prox1 = atan2(V_2, L phidot + zdot sin phi) = -phi_prox2 (from K-4, K-5).

Cases 9 and 10 -- nonplanar pendulum / flyout [NESC App. I, J, K]
-------------------------------------------------------------------------
With geometric aerodynamics every force lies in the North-Down plane, so the motion is
the planar case 6 / case 7 motion in that plane plus a uniform East translation V_2 of
every body (NESC Eq. K-2 with V_2 constant). Azimuth chi = atan2(dr_east, dr_north) of a
canopy relative to the load is 0 on the North side and pi on the South side.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

__all__ = [
    "G0",
    "planar_pendulum",
    "symmetric_flyout",
    "flyout_equilibrium",
    "flyout_linear",
    "maypole_orbit",
    "proximity",
    "nonplanar_pendulum",
    "nonplanar_flyout",
]

#: Standard gravity [m/s^2].
G0 = 9.80665

_RTOL = 1e-12


# --------------------------------------------------------------------------- helpers
def _time_array(t):
    """Return ``t`` as a 1-D float array of non-negative, finite times."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1:
        raise ValueError("t must be a scalar or a 1-D array")
    if not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise ValueError("t must be finite and >= 0 (the initial state is at t = 0)")
    return t


def _positive(**kw):
    """Raise ``ValueError`` naming any argument that is not a finite positive number."""
    for name, value in kw.items():
        if not (np.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value!r}")


def _integrate(rhs, y0, t, atol):
    """Integrate ``y' = rhs(t, y)`` from 0 with DOP853 (rtol 1e-12); return y at ``t``.

    Returns an array of shape ``(len(y0), len(t))``.
    """
    y0 = np.asarray(y0, dtype=float)
    t_end = float(np.max(t)) if t.size else 0.0
    if t_end == 0.0:
        return np.repeat(y0[:, None], t.size, axis=1)
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=_RTOL,
                    atol=atol, dense_output=True)
    if not sol.success:  # pragma: no cover - defensive
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return sol.sol(t)


def _oscillator(t, theta0, theta_dot0, a, k):
    """Closed form of ``x'' + 2 a x' + k x = 0``; returns ``(x, x')`` at ``t``.

    Uses ``kappa = a**2 - k`` and the functions C, S of the module docstring, written
    so that they are accurate for any sign of ``kappa`` and as ``kappa -> 0``.
    """
    kappa = a * a - k
    beta = np.sqrt(abs(kappa))
    x = beta * t
    if kappa < 0.0:
        c_fun = np.cos(x)
        s_fun = t * np.sinc(x / np.pi)          # sin(beta t)/beta, exact at beta -> 0
    elif kappa > 0.0:
        c_fun = np.cosh(x)
        small = np.abs(x) < 1e-4
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            ratio = np.where(small, 1.0 + x * x / 6.0, np.sinh(x) / np.where(small, 1.0, x))
        s_fun = t * ratio                       # sinh(beta t)/beta
    else:
        c_fun = np.ones_like(t)
        s_fun = t.copy()
    env = np.exp(-a * t)
    theta = env * (theta0 * c_fun + (theta_dot0 + a * theta0) * s_fun)
    theta_dot = env * (theta_dot0 * c_fun - (a * theta_dot0 + k * theta0) * s_fun)
    return theta, theta_dot


# ------------------------------------------------------------------ case 6: pendulum
def _oscillator_figures(k, a):
    """omega_n, zeta and the damped period of theta'' + 2a theta' + k theta = 0 (NaN
    omega_n for k < 0, NaN zeta for omega_n 0 or NaN, an infinite period unless the
    motion oscillates)."""
    omega_n = float(np.sqrt(k)) if k >= 0.0 else float("nan")
    zeta = float(a / omega_n) if omega_n > 0.0 else float("nan")
    kappa = a * a - k
    damped_period = float(2.0 * np.pi / np.sqrt(-kappa)) if kappa < 0.0 else float("inf")
    return omega_n, zeta, damped_period


def _two_bodies(theta, theta_dot, ell, m_b, m_l, v_cm_h, v_cm_d, r_cm_h, r_cm_d) -> dict:
    """Velocities and positions of the canopy and the load from the centre of mass's and
    the riser's (angle theta from the down vertical, length ell), in the swing plane."""
    m_tot = m_b + m_l
    c, s = np.cos(theta), np.sin(theta)
    rel_vh, rel_vd = ell * theta_dot * c, ell * theta_dot * s     # d/dt (r_B - r_L)
    rel_h, rel_d = ell * s, -ell * c                              # r_B - r_L
    fb, fl = m_l / m_tot, m_b / m_tot
    return {
        "v_cm_h": v_cm_h,
        "v_cm_d": v_cm_d,
        "v_canopy_h": v_cm_h + fb * rel_vh,
        "v_canopy_d": v_cm_d + fb * rel_vd,
        "v_load_h": v_cm_h - fl * rel_vh,
        "v_load_d": v_cm_d - fl * rel_vd,
        "r_cm_h": r_cm_h,
        "r_cm_d": r_cm_d,
        "r_canopy_h": r_cm_h + fb * rel_h,
        "r_canopy_d": r_cm_d + fb * rel_d,
        "r_load_h": r_cm_h - fl * rel_h,
        "r_load_d": r_cm_d - fl * rel_d,
    }


def planar_pendulum(t, *, mass_load, mass_canopies, riser_length, q_inf, area_total, CA,
                    CN_alpha, CN_alphadot, D0, rho, theta0, theta_dot0, v_cm_h0, v_cm_d0):
    """Planar pendulum of the merged canopies on a rigid riser (case 6, NESC App. F).

    Parameters
    ----------
    t : array_like
        Times [s] (>= 0; the initial state is at t = 0), any order.
    mass_load : float
        Load (capsule) mass m_L [kg].
    mass_canopies : float
        Mass of the merged canopy particle m_B [kg] (twice one parachute's mass).
    riser_length : float
        Rigid riser length L from the load to the canopy particle [m].
    q_inf : float
        Fixed dynamic pressure [Pa].
    area_total : float
        Total reference area S_total (both canopies) [m^2]; Q = q_inf * area_total.
    CA : float
        Axial-force coefficient (force along the riser, away from the load).
    CN_alpha : float
        Normal-force slope [1/rad].
    CN_alphadot : float
        Normal-force damping coefficient, multiplying thetadot * D0 / (2 V_inf).
    D0 : float
        Reference length of the damping term [m] (nominal diameter of one canopy).
    rho : float
        Air density [kg/m^3], used only for V_inf = sqrt(2 q_inf / rho).
    theta0, theta_dot0 : float
        Initial signed swing angle [rad] and rate [rad/s]; theta > 0 puts the canopy on
        the +h side of the load.
    v_cm_h0, v_cm_d0 : float
        Initial centre-of-mass velocity, horizontal (swing-plane h axis) and down [m/s].

    Returns
    -------
    dict
        Arrays at ``t``: ``theta``, ``theta_dot``, ``theta_ddot`` [rad, rad/s, rad/s^2],
        ``v_cm_h``, ``v_cm_d``, ``v_canopy_h``, ``v_canopy_d``, ``v_load_h``,
        ``v_load_d`` [m/s], ``r_cm_h``, ``r_cm_d`` [m] (displacement of the centre of
        mass from its position at t = 0), ``r_canopy_h``, ``r_canopy_d``, ``r_load_h``,
        ``r_load_d`` [m] (same origin), ``tension`` [N]; floats ``omega_n`` [rad/s]
        (NaN if Q C_Nalpha < 0), ``zeta`` (NaN if omega_n is 0 or NaN),
        ``damped_period`` [s] (inf unless the motion oscillates), ``v_inf`` [m/s].

    Notes
    -----
    Equations and their derivation are in the module docstring (case 6).
    """
    t = _time_array(t)
    _positive(mass_load=mass_load, mass_canopies=mass_canopies, riser_length=riser_length,
              q_inf=q_inf, area_total=area_total, D0=D0, rho=rho)
    m_b, m_l, ell = float(mass_canopies), float(mass_load), float(riser_length)
    m_tot = m_b + m_l
    big_q = q_inf * area_total
    v_inf = np.sqrt(2.0 * q_inf / rho)
    damp = CN_alphadot * D0 / (2.0 * v_inf)          # C_N = CN_alpha*theta + damp*thetadot
    k = big_q * CN_alpha / (m_b * ell)
    a = 0.5 * big_q * damp / (m_b * ell)             # = zeta * omega_n
    omega_n, zeta, damped_period = _oscillator_figures(k, a)

    def theta_of(tt):
        return _oscillator(np.atleast_1d(np.asarray(tt, dtype=float)), theta0, theta_dot0, a, k)

    def aero(th, thd):
        cn = CN_alpha * th + damp * thd
        f_h = big_q * (CA * np.sin(th) - cn * np.cos(th))
        f_d = -big_q * (CA * np.cos(th) + cn * np.sin(th))
        return f_h, f_d

    def rhs(tt, y):
        th, thd = theta_of(tt)
        f_h, f_d = aero(th[0], thd[0])
        return [f_h / m_tot, G0 + f_d / m_tot, y[0], y[1]]

    v_scale = max(1.0, abs(v_cm_h0), abs(v_cm_d0))
    y = _integrate(rhs, [v_cm_h0, v_cm_d0, 0.0, 0.0], t,
                   atol=np.array([1e-13, 1e-13, 1e-12, 1e-12]) * v_scale)
    v_cm_h, v_cm_d, r_cm_h, r_cm_d = y
    theta, theta_dot = theta_of(t)
    cn = CN_alpha * theta + damp * theta_dot
    theta_ddot = -big_q * cn / (m_b * ell)
    mu = m_b * m_l / m_tot
    return {
        "theta": theta,
        "theta_dot": theta_dot,
        "theta_ddot": theta_ddot,
        **_two_bodies(theta, theta_dot, ell, m_b, m_l, v_cm_h, v_cm_d, r_cm_h, r_cm_d),
        "tension": mu * (big_q * CA / m_b + ell * theta_dot**2),
        "omega_n": omega_n,
        "zeta": zeta,
        "damped_period": damped_period,
        "v_inf": float(v_inf),
    }


# -------------------------------------------------------------------- case 7: flyout
def _flyout_accels(phi, phi_dot, m_l, m_p, ell, qs, CA, CN_alpha, alpha_trim):
    """Reduced flyout equations: return ``(phiddot, zddot, tension)``."""
    c, s = np.cos(phi), np.sin(phi)
    den = m_l + 2.0 * m_p * c * c
    zdd = (m_l * G0 - 2.0 * c * (qs * CA - m_p * G0 * c + m_p * ell * phi_dot**2)) / den
    cn = CN_alpha * (phi - alpha_trim)
    pdd = ((G0 - zdd) * s - qs * cn / m_p) / ell
    tension = qs * CA - m_p * G0 * c + m_p * ell * phi_dot**2 + m_p * zdd * c
    return pdd, zdd, tension


def symmetric_flyout(t, *, mass_load, mass_canopy, riser_length, q_inf, area, CA, CN_alpha,
                     alpha_trim, phi0, phi_dot0, v_load_d0, z_load0=0.0):
    """Planar symmetric flyout (scissors) of two canopies, load free vertically (case 7).

    Parameters
    ----------
    t : array_like
        Times [s] (>= 0; the initial state is at t = 0).
    mass_load : float
        Load mass m_L [kg].
    mass_canopy : float
        Mass of one canopy m_p [kg].
    riser_length : float
        Rigid riser length L [m].
    q_inf : float
        Fixed dynamic pressure [Pa].
    area : float
        Reference area of one canopy S [m^2].
    CA : float
        Axial-force coefficient.
    CN_alpha : float
        Normal-force slope [1/rad]; C_N = CN_alpha (phi - alpha_trim).
    alpha_trim : float
        Trim angle [rad].
    phi0, phi_dot0 : float
        Initial flyout angle [rad] (canopy 1 at +phi, canopy 2 at -phi) and rate [rad/s].
    v_load_d0 : float
        Initial down velocity of the load [m/s].
    z_load0 : float, optional
        Initial down coordinate of the load [m] (default 0).

    Returns
    -------
    dict
        Arrays at ``t``: ``phi``, ``phi_dot``, ``phi_ddot``; ``z_load``, ``v_load_d``,
        ``a_load_d`` (load down position, velocity, acceleration); ``v_canopy1_h``,
        ``v_canopy2_h`` (horizontal velocity of canopy 1 at +phi and canopy 2 at -phi,
        positive toward canopy 1's side), ``v_canopy_d`` (down velocity of both);
        ``r_canopy1_h``, ``r_canopy2_h``, ``r_canopy_d`` (positions, load at h = 0);
        ``tension`` [N] (each riser).
    """
    t = _time_array(t)
    _positive(mass_load=mass_load, mass_canopy=mass_canopy, riser_length=riser_length,
              q_inf=q_inf, area=area)
    m_l, m_p, ell = float(mass_load), float(mass_canopy), float(riser_length)
    qs = q_inf * area
    args = (m_l, m_p, ell, qs, CA, CN_alpha, alpha_trim)

    def rhs(_tt, y):
        pdd, zdd, _ = _flyout_accels(y[0], y[1], *args)
        return [y[1], pdd, y[3], zdd]

    v_scale = max(1.0, abs(v_load_d0))
    y = _integrate(rhs, [phi0, phi_dot0, z_load0, v_load_d0], t,
                   atol=np.array([1e-15, 1e-15, 1e-12 * v_scale, 1e-13 * v_scale]))
    phi, phi_dot, z, zd = y
    pdd, zdd, tension = _flyout_accels(phi, phi_dot, *args)
    return {"phi": phi, "phi_dot": phi_dot, "phi_ddot": pdd, "z_load": z, "v_load_d": zd,
            "a_load_d": zdd, **_scissors_canopies(phi, phi_dot, z, zd, ell),
            "tension": tension}


def _scissors_canopies(phi, phi_dot, z, zd, ell) -> dict:
    """The two canopies' velocities and positions in the swing plane, mirror images
    about the load's vertical (load at h = 0, depth z, riser angle phi)."""
    c, s = np.cos(phi), np.sin(phi)
    return {"v_canopy1_h": ell * phi_dot * c, "v_canopy2_h": -ell * phi_dot * c,
            "v_canopy_d": zd + ell * phi_dot * s, "r_canopy1_h": ell * s,
            "r_canopy2_h": -ell * s, "r_canopy_d": z - ell * c}


def flyout_equilibrium(*, mass_load, mass_canopy, riser_length, q_inf, area, CA, CN_alpha,
                       alpha_trim):
    """Symmetric flyout equilibrium and its linearised natural frequency (case 7).

    Parameters
    ----------
    mass_load, mass_canopy, riser_length, q_inf, area, CA, CN_alpha, alpha_trim : float
        As in :func:`symmetric_flyout`. ``alpha_trim`` must lie in (0, pi/2) and
        ``CN_alpha`` must be > 0 (then the equilibrium lies in (alpha_trim, pi/2)).

    Returns
    -------
    dict
        ``phi_eq`` [rad]: the smallest root above alpha_trim of
        m_p C_A sin(2 phi)/(m_L + 2 m_p cos^2 phi) = C_Nalpha (phi - alpha_trim);
        ``a_load_d_eq`` [m/s^2]: the load's acceleration zddot0 there;
        ``omega_n`` [rad/s]: exact linearisation of the reduced equations (includes
        zddot0); ``omega_n_formula``: the balance form (zddot0 taken as 0);
        ``omega_n_fixed_load``: the same without the load term; ``period`` = 2 pi/omega_n.
        NaN frequencies where omega_n^2 < 0.
    """
    _positive(mass_load=mass_load, mass_canopy=mass_canopy, riser_length=riser_length,
              q_inf=q_inf, area=area, CN_alpha=CN_alpha)
    if not (0.0 < alpha_trim < 0.5 * np.pi):
        raise ValueError(f"alpha_trim must lie in (0, pi/2), got {alpha_trim!r}")
    m_l, m_p, ell = float(mass_load), float(mass_canopy), float(riser_length)
    qs = q_inf * area

    def h(phi):
        return (m_p * CA * np.sin(2.0 * phi) / (m_l + 2.0 * m_p * np.cos(phi) ** 2)
                - CN_alpha * (phi - alpha_trim))

    # h(alpha_trim) >= 0 and h(pi/2) < 0: scan for the first sign change, then refine.
    grid = np.linspace(alpha_trim, 0.5 * np.pi, 2001)
    hv = h(grid)
    if hv[0] == 0.0:
        phi_eq = float(alpha_trim)
    else:
        idx = int(np.flatnonzero(np.sign(hv[1:]) != np.sign(hv[0]))[0])
        phi_eq = float(brentq(h, grid[idx], grid[idx + 1], xtol=1e-16, rtol=1e-15))

    c, s = np.cos(phi_eq), np.sin(phi_eq)
    den = m_l + 2.0 * m_p * c * c
    n_fun = m_l * G0 - 2.0 * qs * CA * c + 2.0 * m_p * G0 * c * c
    zdd0 = n_fun / den
    n_prime = 2.0 * s * (qs * CA - 2.0 * m_p * G0 * c)
    d_prime = -4.0 * m_p * s * c
    stiff = qs * CN_alpha / m_p
    w2_exact = (stiff - (G0 - zdd0) * c + s * (n_prime - zdd0 * d_prime) / den) / ell
    w2_formula = (stiff - G0 * c + s * n_prime / den) / ell
    w2_fixed = (stiff - G0 * c) / ell

    def root(w2):
        return float(np.sqrt(w2)) if w2 >= 0.0 else float("nan")

    omega_n = root(w2_exact)
    return {
        "phi_eq": phi_eq,
        "a_load_d_eq": float(zdd0),
        "omega_n": omega_n,
        "omega_n_formula": root(w2_formula),
        "omega_n_fixed_load": root(w2_fixed),
        "period": float(2.0 * np.pi / omega_n) if omega_n > 0.0 else float("nan"),
    }


def flyout_linear(t, *, mass_load, mass_canopy, riser_length, q_inf, area, CA, CN_alpha,
                  alpha_trim, phi0, phi_dot0, which="exact"):
    """Linearised flyout angle about the equilibrium (case 7).

    Parameters
    ----------
    t : array_like
        Times [s].
    mass_load, mass_canopy, riser_length, q_inf, area, CA, CN_alpha, alpha_trim : float
        As in :func:`symmetric_flyout`.
    phi0, phi_dot0 : float
        Initial flyout angle [rad] and rate [rad/s].
    which : {"exact", "formula", "fixed_load"}, optional
        Which natural frequency of :func:`flyout_equilibrium` to use (default the exact
        linearisation).

    Returns
    -------
    dict
        ``phi``, ``phi_dot`` arrays: phi_eq + (phi0 - phi_eq) cos(w t) + (phi_dot0/w) sin(w t)
        and its derivative; floats ``phi_eq``, ``omega_n`` (the frequency used).
    """
    t = _time_array(t)
    eq = flyout_equilibrium(mass_load=mass_load, mass_canopy=mass_canopy,
                            riser_length=riser_length, q_inf=q_inf, area=area, CA=CA,
                            CN_alpha=CN_alpha, alpha_trim=alpha_trim)
    key = {"exact": "omega_n", "formula": "omega_n_formula",
           "fixed_load": "omega_n_fixed_load"}[which]
    w = eq[key]
    d0 = phi0 - eq["phi_eq"]
    return {
        "phi": eq["phi_eq"] + d0 * np.cos(w * t) + (phi_dot0 / w) * np.sin(w * t),
        "phi_dot": -d0 * w * np.sin(w * t) + phi_dot0 * np.cos(w * t),
        "phi_eq": eq["phi_eq"],
        "omega_n": w,
    }


# ------------------------------------------------------------------- case 8: maypole
def _maypole_balance(m_l, m_p, ell, radius, rate, area, CA, n_can):
    """The orbit's force balance (module text, case 8): riser angle phi [rad], the
    dynamic pressure q_inf [Pa] that carries the weight, the normal-force coefficient
    C_N the orbit needs and the riser tension [N]."""
    s = radius / ell
    phi = float(np.arcsin(s))
    c = float(np.cos(phi))
    normal_force = m_p * (G0 * s + radius * rate**2 * c)          # q S C_N
    weight = (m_l + n_can * m_p) * G0
    q_inf = (weight - n_can * normal_force * s) / (n_can * area * CA * c)
    cn = normal_force / (q_inf * area)
    tension = q_inf * area * CA - m_p * G0 * c + m_p * radius * rate**2 * s
    return phi, q_inf, cn, tension


def maypole_orbit(t, *, mass_load, mass_canopy, riser_length, radius, rate, area, CA,
                  CN_alpha, rho, chi0=(0.0, np.pi)):
    """Steady maypole orbit of two canopies about the vertical through the load (case 8).

    Parameters
    ----------
    t : array_like
        Times [s].
    mass_load, mass_canopy : float
        Load mass m_L and one canopy's mass m_p [kg].
    riser_length : float
        Riser length L [m]; must exceed ``radius``.
    radius : float
        Orbit radius R [m]; sin(phi) = R/L.
    rate : float
        Orbit rate Omega [rad/s] (sign gives the sense; chi increases for Omega > 0).
    area : float
        Reference area of one canopy S [m^2].
    CA : float
        Axial-force coefficient.
    CN_alpha : float
        Restoring normal-force slope [1/rad], used only for ``alpha_trim``.
    rho : float
        Air density [kg/m^3], used only for the descent speed V_inf = sqrt(2 q_inf/rho).
    chi0 : sequence of float, optional
        Initial azimuths of the canopies [rad] (default (0, pi): opposed).

    Returns
    -------
    dict
        ``chi`` array (n, n_canopies), wrapped to (-pi, pi] like atan2 (NESC Eq. H-1);
        ``chi_unwrapped`` (n, n_canopies) = chi0 + Omega t; floats ``phi`` [rad],
        ``CN_required``, ``q_inf`` [Pa], ``v_inf`` [m/s], ``alpha_trim`` [rad],
        ``tension`` [N]; canopy-p velocity and position relative to the load,
        ``v_canopy{p}_n_rel``, ``v_canopy{p}_e_rel`` [m/s] = R Omega (-sin chi, cos chi),
        ``r_canopy{p}_n_rel``, ``r_canopy{p}_e_rel`` [m] = R (cos chi, sin chi) and the
        float ``r_canopy_d_rel`` = -L cos(phi), for p = 1, 2, ...
    """
    t = _time_array(t)
    _positive(mass_load=mass_load, mass_canopy=mass_canopy, riser_length=riser_length,
              radius=radius, area=area, CN_alpha=CN_alpha, rho=rho)
    if radius >= riser_length:
        raise ValueError("radius must be smaller than riser_length")
    chi0 = np.atleast_1d(np.asarray(chi0, dtype=float))
    n_can = chi0.size
    ell = float(riser_length)
    phi, q_inf, cn, tension = _maypole_balance(float(mass_load), float(mass_canopy), ell,
                                               radius, rate, area, CA, n_can)
    c = float(np.cos(phi))
    chi_u = chi0[None, :] + rate * t[:, None]
    out = {
        "chi": np.arctan2(np.sin(chi_u), np.cos(chi_u)),
        "chi_unwrapped": chi_u,
        "phi": phi,
        "CN_required": float(cn),
        "q_inf": float(q_inf),
        "v_inf": float(np.sqrt(2.0 * q_inf / rho)),
        "alpha_trim": float(phi - cn / CN_alpha),
        "tension": float(tension),
        "r_canopy_d_rel": -ell * c,
    }
    for p in range(n_can):
        ch = chi_u[:, p]
        out[f"v_canopy{p + 1}_n_rel"] = -radius * rate * np.sin(ch)
        out[f"v_canopy{p + 1}_e_rel"] = radius * rate * np.cos(ch)
        out[f"r_canopy{p + 1}_n_rel"] = radius * np.cos(ch)
        out[f"r_canopy{p + 1}_e_rel"] = radius * np.sin(ch)
    return out


# ----------------------------------------------------------------- proximity (App. J)
def _wind_axes(r_p, r_load, v_p):
    """Wind axes (i, j, k) of a canopy per NESC Eqs. K-1, K-3; zeros where undefined."""
    d = r_load - r_p
    dn = np.linalg.norm(d, axis=-1, keepdims=True)
    i_hat = np.divide(d, dn, out=np.zeros_like(d), where=dn > 0.0)
    w = np.cross(-i_hat, v_p)
    wn = np.linalg.norm(w, axis=-1, keepdims=True)
    vn = np.linalg.norm(v_p, axis=-1, keepdims=True)
    ok = wn > 1e-14 * vn
    j_hat = np.divide(w, wn, out=np.zeros_like(w), where=ok & (wn > 0.0))
    k_hat = np.cross(i_hat, j_hat)
    return i_hat, j_hat, k_hat


def proximity(r_p1, r_p2, r_load, v_p1, v_p2):
    """Proximity distance and angles of two canopies (NESC App. J, App. K).

    Parameters
    ----------
    r_p1, r_p2 : array_like, shape (..., 3)
        NED positions of canopy particles 1 and 2 [m].
    r_load : array_like, shape (..., 3)
        NED position of the load (riser confluence) [m].
    v_p1, v_p2 : array_like, shape (..., 3)
        Air-relative NED velocities of the canopies [m/s] (inertial velocity minus wind).

    Returns
    -------
    dict
        ``d_prox`` = |r_p1 - r_p2| [m]; ``phi_prox1`` = atan2(dr_12 . j_1, dr_12 . k_1)
        with dr_12 = r_p1 - r_p2 and ``phi_prox2`` = atan2(dr_21 . j_2, dr_21 . k_2) with
        dr_21 = r_p2 - r_p1 [rad], each in (-pi, pi]; 0 where j_p is undefined (canopy
        velocity along its riser, zero velocity, or canopy at the load). Arrays of the
        leading shape of the inputs.
    """
    r_p1, r_p2, r_load, v_p1, v_p2 = (np.asarray(a, dtype=float)
                                      for a in (r_p1, r_p2, r_load, v_p1, v_p2))
    r_p1, r_p2, r_load, v_p1, v_p2 = np.broadcast_arrays(r_p1, r_p2, r_load, v_p1, v_p2)
    if r_p1.shape[-1] != 3:
        raise ValueError("positions and velocities must have a last axis of length 3")
    _, j1, k1 = _wind_axes(r_p1, r_load, v_p1)
    _, j2, k2 = _wind_axes(r_p2, r_load, v_p2)
    d12 = r_p1 - r_p2
    d21 = -d12
    phi1 = np.arctan2(np.sum(d12 * j1, axis=-1), np.sum(d12 * k1, axis=-1))
    phi2 = np.arctan2(np.sum(d21 * j2, axis=-1), np.sum(d21 * k2, axis=-1))
    return {
        "d_prox": np.linalg.norm(d12, axis=-1),
        "phi_prox1": phi1,
        "phi_prox2": phi2,
    }


# ------------------------------------------------------ cases 9, 10: nonplanar motion
def nonplanar_pendulum(t, *, mass_load, mass_canopies, riser_length, q_inf, area_total, CA,
                       CN_alpha, D0, rho, theta0, theta_dot0, v_cm_d0, v_east,
                       v_cm_n0=0.0, CN_alphadot=0.0):
    """Nonplanar pendulum: case 6 swing in the North-Down plane plus uniform East speed (case 9).

    Parameters
    ----------
    t : array_like
        Times [s].
    mass_load, mass_canopies, riser_length, q_inf, area_total, CA, CN_alpha, D0, rho :
        As in :func:`planar_pendulum` (``D0`` and ``rho`` matter only if CN_alphadot != 0).
    theta0, theta_dot0 : float
        Initial swing angle in the North-Down plane [rad] (> 0: canopy North of the load)
        and its rate [rad/s].
    v_cm_d0 : float
        Initial down velocity of the centre of mass [m/s].
    v_east : float
        Constant East velocity of every body [m/s].
    v_cm_n0 : float, optional
        Initial North velocity of the centre of mass [m/s] (default 0).
    CN_alphadot : float, optional
        Damping coefficient (default 0, as in case 9).

    Returns
    -------
    dict
        Arrays: ``theta`` (signed swing angle), ``theta_dot``, ``flyout`` (|theta|),
        ``azimuth`` (chi = atan2(dr_e, dr_n) of the canopy relative to the load: 0 North,
        pi South; 0 at theta = 0); ``v_canopy_n|e|d``, ``v_load_n|e|d``, ``v_cm_n|e|d``
        [m/s]; ``r_canopy`` and ``r_load`` (n, 3) NED positions [m] relative to the
        centre of mass at t = 0; floats ``omega_n``, ``zeta``, ``damped_period``.
    """
    p = planar_pendulum(t, mass_load=mass_load, mass_canopies=mass_canopies,
                        riser_length=riser_length, q_inf=q_inf, area_total=area_total,
                        CA=CA, CN_alpha=CN_alpha, CN_alphadot=CN_alphadot, D0=D0, rho=rho,
                        theta0=theta0, theta_dot0=theta_dot0, v_cm_h0=v_cm_n0,
                        v_cm_d0=v_cm_d0)
    t = _time_array(t)
    east = np.full_like(t, float(v_east))
    r_e = v_east * t
    theta = p["theta"]
    return {
        "theta": theta,
        "theta_dot": p["theta_dot"],
        "flyout": np.abs(theta),
        "azimuth": np.arctan2(np.zeros_like(theta), riser_length * np.sin(theta)),
        "v_canopy_n": p["v_canopy_h"], "v_canopy_e": east, "v_canopy_d": p["v_canopy_d"],
        "v_load_n": p["v_load_h"], "v_load_e": east.copy(), "v_load_d": p["v_load_d"],
        "v_cm_n": p["v_cm_h"], "v_cm_e": east.copy(), "v_cm_d": p["v_cm_d"],
        "r_canopy": np.column_stack([p["r_canopy_h"], r_e, p["r_canopy_d"]]),
        "r_load": np.column_stack([p["r_load_h"], r_e, p["r_load_d"]]),
        "omega_n": p["omega_n"],
        "zeta": p["zeta"],
        "damped_period": p["damped_period"],
    }


def nonplanar_flyout(t, *, mass_load, mass_canopy, riser_length, q_inf, area, CA, CN_alpha,
                     alpha_trim, phi0, phi_dot0, v_load_d0, v_east, z_load0=0.0):
    """Nonplanar flyout: case 7 scissors in the North-Down plane plus uniform East speed (case 10).

    Parameters
    ----------
    t : array_like
        Times [s].
    mass_load, mass_canopy, riser_length, q_inf, area, CA, CN_alpha, alpha_trim,
    phi0, phi_dot0, v_load_d0, z_load0 :
        As in :func:`symmetric_flyout`; canopy 1 at +phi toward North, canopy 2 South.
    v_east : float
        Constant East velocity of every body [m/s].

    Returns
    -------
    dict
        Arrays: ``phi``, ``phi_dot``; ``flyout1``, ``flyout2`` (|phi|); ``azimuth1``,
        ``azimuth2`` (0 and pi while phi > 0); ``v_canopy1_n|e|d``, ``v_canopy2_n|e|d``,
        ``v_load_n|e|d`` [m/s]; ``r_load``, ``r_canopy1``, ``r_canopy2`` (n, 3) NED
        positions [m] (load at north 0, east v_east t, down z_load0 + ...); ``tension``
        [N]; ``d_prox``, ``phi_prox1``, ``phi_prox2`` from :func:`proximity` with the
        canopies' inertial velocities (no wind).
    """
    f = symmetric_flyout(t, mass_load=mass_load, mass_canopy=mass_canopy,
                         riser_length=riser_length, q_inf=q_inf, area=area, CA=CA,
                         CN_alpha=CN_alpha, alpha_trim=alpha_trim, phi0=phi0,
                         phi_dot0=phi_dot0, v_load_d0=v_load_d0, z_load0=z_load0)
    t = _time_array(t)
    east = np.full_like(t, float(v_east))
    r_e = v_east * t
    zeros = np.zeros_like(t)
    r_load = np.column_stack([zeros, r_e, f["z_load"]])
    r_c1 = np.column_stack([f["r_canopy1_h"], r_e, f["r_canopy_d"]])
    r_c2 = np.column_stack([f["r_canopy2_h"], r_e, f["r_canopy_d"]])
    v_c1 = np.column_stack([f["v_canopy1_h"], east, f["v_canopy_d"]])
    v_c2 = np.column_stack([f["v_canopy2_h"], east, f["v_canopy_d"]])
    prox = proximity(r_c1, r_c2, r_load, v_c1, v_c2)
    phi = f["phi"]
    return {
        "phi": phi,
        "phi_dot": f["phi_dot"],
        "flyout1": np.abs(phi),
        "flyout2": np.abs(phi),
        "azimuth1": np.arctan2(zeros, f["r_canopy1_h"]),
        "azimuth2": np.arctan2(zeros, f["r_canopy2_h"]),
        "v_canopy1_n": v_c1[:, 0], "v_canopy1_e": v_c1[:, 1], "v_canopy1_d": v_c1[:, 2],
        "v_canopy2_n": v_c2[:, 0], "v_canopy2_e": v_c2[:, 1], "v_canopy2_d": v_c2[:, 2],
        "v_load_n": zeros.copy(), "v_load_e": east.copy(), "v_load_d": f["v_load_d"],
        "r_load": r_load,
        "r_canopy1": r_c1,
        "r_canopy2": r_c2,
        "tension": f["tension"],
        "d_prox": prox["d_prox"],
        "phi_prox1": prox["phi_prox1"],
        "phi_prox2": prox["phi_prox2"],
    }
