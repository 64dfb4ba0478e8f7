"""Tests of the swing / flyout / maypole / proximity references (model/references/swing.py).

Each reference is checked against something independent of it: a separate numerical
integration of the same reduced equation written out here from the equations in the module text of the references, an independent
Cartesian rigid-riser multibody integration written from Newton's law, a numerical
linearisation, Newton residuals of the steady orbit, hand-computed proximity
configurations, and the stated figures of the design and of NESC Appendices F-J.

The module is loaded by file path so that nothing else under model/ is imported.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

_PATH = Path(__file__).resolve().parents[1] / "model" / "references" / "swing.py"
_spec = importlib.util.spec_from_file_location("parafmu_reference_swing_under_test", _PATH)
sw = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sw)

# ---------------------------------------------------------------- report data (SI)
G = 9.80665
LBF = 4.4482216152605        # N
FT = 0.3048                  # m
PSF = 47.88025898            # Pa
SLUG_FT3 = 515.3788184       # kg/m^3
DEG = np.pi / 180.0

M_P = 328.087 * LBF / G                 # one parachute
M_L = 20862.9 * LBF / G                 # capsule
S = 10562.9 * FT**2                     # one canopy
D0 = np.sqrt(4.0 * S / np.pi)           # ~116 ft
L = 150.0 * FT
RHO = 2.05e-3 * SLUG_FT3

CASE6 = dict(mass_load=M_L, mass_canopies=2.0 * M_P, riser_length=L, q_inf=1.20 * PSF,
             area_total=2.0 * S, CA=0.85, CN_alpha=0.85, D0=D0, rho=RHO,
             theta0=0.0, theta_dot0=0.02, v_cm_h0=5.94 * FT, v_cm_d0=34.17 * FT)

FLY = dict(mass_load=M_L, mass_canopy=M_P, riser_length=L, q_inf=1.24 * PSF, area=S,
           CA=0.85, CN_alpha=0.225, alpha_trim=13.33 * DEG)
FLY_IC = dict(phi0=13.33 * DEG, phi_dot0=0.0, v_load_d0=34.17 * FT)

MAYPOLE = dict(mass_load=M_L, mass_canopy=M_P, riser_length=L, radius=40.0 * FT,
               rate=5.0 * DEG, area=S, CA=0.85, CN_alpha=0.225, rho=RHO)


def _cnad_for_zeta(zeta, p=CASE6):
    """CN_alphadot that gives damping ratio ``zeta`` for the case-6 data."""
    q_big = p["q_inf"] * p["area_total"]
    mbl = p["mass_canopies"] * p["riser_length"]
    omega = np.sqrt(q_big * p["CN_alpha"] / mbl)
    v_inf = np.sqrt(2.0 * p["q_inf"] / p["rho"])
    return 2.0 * zeta * omega * mbl * 2.0 * v_inf / (q_big * p["D0"])


# ---------------------------------------------- independent Cartesian multibody model
def _cartesian_rigid(t, *, m_load, canopies, q, rho, CA, CN_alpha, CN_alphadot, D0,
                     alpha_trim, r0, v0):
    """Integrate load + canopy point masses on rigid risers, written from Newton's law.

    Geometric aerodynamics in the North-Down plane: for canopy i with side s_i (+1 North,
    -1 South), theta_i = atan2(rho_n, -rho_d) of rho_i = r_i - r_load, flyout
    phi_i = s_i theta_i, C_N = CN_alpha (phi_i - alpha_trim) + CN_alphadot phidot_i D0/(2V),
    force q S (C_A u_i - C_N s_i e_theta), e_theta = (cos theta, 0, sin theta).
    Riser tensions from the constraint rhoddot_i . rho_i = -|rhodot_i|^2 (linear solve).
    Returns (positions (n_bodies, 3, n_t), velocities, tensions (n_canopies, n_t)).
    Body 0 is the load.
    """
    masses = np.array([m_load] + [c["mass"] for c in canopies])
    n = len(canopies)
    v_inf = np.sqrt(2.0 * q / rho)

    def forces(y):
        r = y[: 3 * (n + 1)].reshape(n + 1, 3)
        v = y[3 * (n + 1):].reshape(n + 1, 3)
        f = np.zeros((n + 1, 3))
        u = np.zeros((n, 3))
        b = np.zeros(n)
        for i, c in enumerate(canopies):
            rho_i = r[i + 1] - r[0]
            rhod_i = v[i + 1] - v[0]
            ell = np.linalg.norm(rho_i)
            u[i] = rho_i / ell
            th = np.arctan2(rho_i[0], -rho_i[2])
            thd = (rho_i[0] * rhod_i[2] - rho_i[2] * rhod_i[0]) / (rho_i[0]**2 + rho_i[2]**2)
            side = c["side"]
            cn = CN_alpha * (side * th - alpha_trim) + CN_alphadot * side * thd * D0 / (2 * v_inf)
            e_th = np.array([np.cos(th), 0.0, np.sin(th)])
            f[i + 1] = q * c["area"] * (CA * u[i] - cn * side * e_th)
            b[i] = u[i] @ f[i + 1] / masses[i + 1] + rhod_i @ rhod_i / ell
        a_mat = (u @ u.T) / m_load + np.diag(1.0 / masses[1:])
        tens = np.linalg.solve(a_mat, b)
        for i in range(n):
            f[i + 1] -= tens[i] * u[i]
            f[0] += tens[i] * u[i]
        return f, tens

    def rhs(_t, y):
        f, _ = forces(y)
        acc = f / masses[:, None] + np.array([0.0, 0.0, G])
        return np.concatenate([y[3 * (n + 1):], acc.ravel()])

    y0 = np.concatenate([np.asarray(r0, float).ravel(), np.asarray(v0, float).ravel()])
    sol = solve_ivp(rhs, (0.0, t[-1]), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=t)
    assert sol.success
    y = sol.y
    pos = y[: 3 * (n + 1)].reshape(n + 1, 3, -1)
    vel = y[3 * (n + 1):].reshape(n + 1, 3, -1)
    tens = np.array([forces(y[:, k])[1] for k in range(y.shape[1])]).T
    return pos, vel, tens


# =============================================================== case 6: pendulum
@pytest.mark.parametrize(
    "label, cnad, theta0, theta_dot0, t_end",
    [
        ("undamped", 0.0, 0.0, 0.02, 30.0),
        ("damped 0.304", 0.304, 0.0, 0.02, 30.0),
        ("divergent -0.160", -0.160, 0.0, 0.02, 5.0),
        ("critical zeta=1", _cnad_for_zeta(1.0), 0.1, -0.3, 10.0),
        ("zeta=1-1e-9", _cnad_for_zeta(1.0 - 1e-9), 0.1, 0.2, 10.0),
        ("zeta=1+1e-9", _cnad_for_zeta(1.0 + 1e-9), 0.1, 0.2, 10.0),
        ("overdamped zeta=2.5", _cnad_for_zeta(2.5), 0.1, 0.2, 10.0),
        ("overdivergent zeta=-1.5", _cnad_for_zeta(-1.5), 0.01, 0.0, 1.0),
        ("offset start", 0.304, 0.3, 0.0, 20.0),
    ],
)
def test_pendulum_closed_form_matches_integrated_theta_equation(label, cnad, theta0,
                                                                  theta_dot0, t_end):
    p = dict(CASE6, CN_alphadot=cnad, theta0=theta0, theta_dot0=theta_dot0)
    t = np.linspace(0.0, t_end, 801)
    ref = sw.planar_pendulum(t, **p)
    # thetaddot = -(Q/(m_B L)) (CN_alpha theta + CN_alphadot thetadot D0/(2 V_inf))
    q_big = p["q_inf"] * p["area_total"]
    mbl = p["mass_canopies"] * p["riser_length"]
    v_inf = np.sqrt(2.0 * p["q_inf"] / p["rho"])

    def rhs(_t, y):
        return [y[1], -(q_big / mbl) * (p["CN_alpha"] * y[0]
                                        + cnad * y[1] * p["D0"] / (2.0 * v_inf))]

    sol = solve_ivp(rhs, (0.0, t_end), [theta0, theta_dot0], method="DOP853",
                    rtol=1e-13, atol=1e-16, t_eval=t)
    scale = np.max(np.abs(sol.y[0]))
    assert np.max(np.abs(ref["theta"] - sol.y[0])) <= 1e-9 * scale
    assert np.max(np.abs(ref["theta_dot"] - sol.y[1])) <= 1e-9 * np.max(np.abs(sol.y[1]))


@pytest.mark.parametrize("cnad, zeta_stated", [(0.0, 0.0), (0.304, 0.80), (-0.160, -0.42)])
def test_pendulum_frequency_and_damping_stated_figures(cnad, zeta_stated):
    ref = sw.planar_pendulum(np.array([0.0]), **dict(CASE6, CN_alphadot=cnad))
    assert round(ref["omega_n"], 2) == 2.65          # stated: 2.65 rad/s
    assert round(ref["zeta"], 2) == zeta_stated      # stated: 0.80, -0.42
    w_d = ref["omega_n"] * np.sqrt(1.0 - ref["zeta"] ** 2)
    assert ref["damped_period"] == pytest.approx(2.0 * np.pi / w_d, rel=1e-12)


def test_pendulum_overdamped_has_no_period():
    ref = sw.planar_pendulum(np.array([0.0, 1.0]), **dict(CASE6, CN_alphadot=_cnad_for_zeta(2.0)))
    assert ref["zeta"] == pytest.approx(2.0, rel=1e-12)
    assert np.isinf(ref["damped_period"])


@pytest.mark.parametrize(
    "cnad, theta0, theta_dot0, t_end",
    [(0.0, 0.0, 0.02, 20.0), (0.304, 0.0, 0.02, 20.0), (-0.160, 0.0, 0.02, 4.0),
     (0.0, 0.6, 0.0, 20.0)],   # large angle: exercises the nonlinear sin/cos of F_aero
)
def test_pendulum_against_cartesian_two_body(cnad, theta0, theta_dot0, t_end):
    p = dict(CASE6, CN_alphadot=cnad, theta0=theta0, theta_dot0=theta_dot0)
    t = np.linspace(0.0, t_end, 401)
    ref = sw.planar_pendulum(t, **p)
    m_b, m_l = p["mass_canopies"], p["mass_load"]
    m_tot = m_b + m_l
    # initial state built from the geometry: canopy at L(sin, -cos) from the load (h, d)
    rel = L * np.array([np.sin(theta0), 0.0, -np.cos(theta0)])
    rel_d = L * theta_dot0 * np.array([np.cos(theta0), 0.0, np.sin(theta0)])
    v_cm = np.array([p["v_cm_h0"], 0.0, p["v_cm_d0"]])
    r0 = [-(m_b / m_tot) * rel, (m_l / m_tot) * rel]
    v0 = [v_cm - (m_b / m_tot) * rel_d, v_cm + (m_l / m_tot) * rel_d]
    pos, vel, tens = _cartesian_rigid(
        t, m_load=m_l, canopies=[dict(mass=m_b, area=p["area_total"], side=+1)],
        q=p["q_inf"], rho=p["rho"], CA=p["CA"], CN_alpha=p["CN_alpha"],
        CN_alphadot=cnad, D0=p["D0"], alpha_trim=0.0, r0=r0, v0=v0)
    rho_b = pos[1] - pos[0]
    theta = np.arctan2(rho_b[0], -rho_b[2])
    v_cm_c = (m_l * vel[0] + m_b * vel[1]) / m_tot
    r_cm_c = (m_l * pos[0] + m_b * pos[1]) / m_tot
    amp_v = L * np.max(np.abs(ref["theta_dot"]))          # swing velocity amplitude
    amp_th = np.max(np.abs(ref["theta"]))
    assert np.max(np.abs(theta - ref["theta"])) <= 1e-8 * amp_th
    for key, arr in [("v_canopy_h", vel[1, 0]), ("v_canopy_d", vel[1, 2]),
                     ("v_load_h", vel[0, 0]), ("v_load_d", vel[0, 2]),
                     ("v_cm_h", v_cm_c[0]), ("v_cm_d", v_cm_c[2])]:
        assert np.max(np.abs(ref[key] - arr)) <= 1e-8 * amp_v, key
    for key, arr in [("r_canopy_h", pos[1, 0]), ("r_canopy_d", pos[1, 2]),
                     ("r_load_h", pos[0, 0]), ("r_load_d", pos[0, 2]),
                     ("r_cm_h", r_cm_c[0]), ("r_cm_d", r_cm_c[2])]:
        assert np.max(np.abs(ref[key] - arr)) <= 1e-6, key          # metres
    assert np.max(np.abs(ref["tension"] - tens[0])) <= 1e-9 * np.max(ref["tension"])


# ================================================================ case 7: flyout
def _reduced_flyout(phi, phi_dot, *, fixed_load=False, p=FLY):
    """The case-7 reduced equations, written here independently: (phiddot, zddot)."""
    m_l, m_p, ell = p["mass_load"], p["mass_canopy"], p["riser_length"]
    qs = p["q_inf"] * p["area"]
    c, s = np.cos(phi), np.sin(phi)
    if fixed_load:
        zdd = 0.0
    else:
        zdd = (m_l * G - 2 * c * (qs * p["CA"] - m_p * G * c + m_p * ell * phi_dot**2)) \
            / (m_l + 2 * m_p * c**2)
    cn = p["CN_alpha"] * (phi - p["alpha_trim"])
    return (m_p * (G - zdd) * s - qs * cn) / (m_p * ell), zdd


def _numerical_omega(phi_eq, **kw):
    h = 1e-6
    d = (_reduced_flyout(phi_eq + h, 0.0, **kw)[0] - _reduced_flyout(phi_eq - h, 0.0, **kw)[0])
    return np.sqrt(-d / (2 * h))


def test_flyout_equilibrium_angle():
    eq = sw.flyout_equilibrium(**FLY)
    assert round(eq["phi_eq"] / DEG, 2) == 14.98                    # stated (case 7)
    pdd, zdd = _reduced_flyout(eq["phi_eq"], 0.0)
    assert abs(pdd) < 1e-12                                          # it is an equilibrium
    assert eq["a_load_d_eq"] == pytest.approx(zdd, rel=1e-12)
    # and it is the one above alpha_trim, near it
    assert FLY["alpha_trim"] < eq["phi_eq"] < FLY["alpha_trim"] + 5 * DEG


def test_flyout_frequency_against_numerical_linearisation():
    eq = sw.flyout_equilibrium(**FLY)
    w_num = _numerical_omega(eq["phi_eq"])
    w_num_fixed = _numerical_omega(eq["phi_eq"], fixed_load=True)
    assert eq["omega_n"] == pytest.approx(w_num, rel=1e-7)
    assert eq["omega_n_fixed_load"] == pytest.approx(w_num_fixed, rel=1e-7)
    assert round(w_num_fixed, 4) == 1.3113                           # stated (fixed load)
    # the design states 1.3163 for the free load; the linearised reduced equations give
    # 1.31650 (its own formula, which drops zddot0 = -0.016 m/s^2, gives 1.31663).
    assert round(w_num, 4) == 1.3165
    assert round(eq["omega_n_formula"], 4) == 1.3166
    # "0.4 % low"
    assert round(1.0 - w_num_fixed / w_num, 3) == 0.004


def test_flyout_spec_formula_is_exact_in_vertical_balance():
    """At the q_inf where zddot0 = 0 the balance formula equals the linearisation."""
    eq0 = sw.flyout_equilibrium(**FLY)            # phi_eq does not depend on q_inf
    c = np.cos(eq0["phi_eq"])
    q_bal = (M_L * G + 2 * M_P * G * c**2) / (2 * S * FLY["CA"] * c)
    p = dict(FLY, q_inf=q_bal)
    eq = sw.flyout_equilibrium(**p)
    assert eq["phi_eq"] == pytest.approx(eq0["phi_eq"], rel=1e-12)
    assert abs(eq["a_load_d_eq"]) < 1e-10
    w_num = _numerical_omega(eq["phi_eq"], p=p)
    assert eq["omega_n_formula"] == pytest.approx(w_num, rel=1e-7)
    assert eq["omega_n"] == pytest.approx(w_num, rel=1e-7)


def _zero_crossing_omega(t, x):
    idx = np.flatnonzero(np.sign(x[:-1]) != np.sign(x[1:]))
    tz = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    assert tz.size >= 10
    return np.pi * (tz.size - 1) / (tz[-1] - tz[0])


@pytest.mark.parametrize(
    "phi0_offset, rel_tol",
    [
        (None, 5e-5),    # report start at alpha_trim: 1.65 deg amplitude, shift 2.7e-5
        (1e-5, 1e-7),    # small amplitude: the linear frequency
    ],
)
def test_flyout_oscillates_about_equilibrium_at_omega_n(phi0_offset, rel_tol):
    eq = sw.flyout_equilibrium(**FLY)
    phi0 = FLY_IC["phi0"] if phi0_offset is None else eq["phi_eq"] + phi0_offset
    t = np.linspace(0.0, 100.0, 100001)
    ref = sw.symmetric_flyout(t, **FLY, **dict(FLY_IC, phi0=phi0))
    d = ref["phi"] - eq["phi_eq"]
    w = _zero_crossing_omega(t, d)
    assert w == pytest.approx(eq["omega_n"], rel=rel_tol)
    amp = abs(phi0 - eq["phi_eq"])
    # oscillates about phi_eq: the extremes are symmetric to 1 % of the amplitude
    assert abs(0.5 * (d.max() + d.min())) <= 0.01 * amp
    assert d.max() == pytest.approx(amp, rel=0.01)


def test_flyout_linear_close_to_nonlinear():
    t = np.linspace(0.0, 30.0, 3001)
    lin = sw.flyout_linear(t, **FLY, phi0=FLY_IC["phi0"], phi_dot0=0.0)
    ref = sw.symmetric_flyout(t, **FLY, **FLY_IC)
    amp = abs(FLY_IC["phi0"] - lin["phi_eq"])
    assert np.max(np.abs(lin["phi"] - ref["phi"])) <= 0.01 * amp      # the 1 % bar
    assert lin["phi"][0] == pytest.approx(FLY_IC["phi0"], rel=1e-14)
    assert round(np.degrees(ref["phi"].max()), 2) == 16.63          # 13.33 + 2*1.65


def test_flyout_against_cartesian_three_body():
    t = np.linspace(0.0, 20.0, 401)
    ic = dict(FLY_IC, phi_dot0=0.01)
    ref = sw.symmetric_flyout(t, **FLY, **ic)
    phi0, phid0, vz0 = ic["phi0"], ic["phi_dot0"], ic["v_load_d0"]
    s, c = np.sin(phi0), np.cos(phi0)
    r0 = [[0, 0, 0], [L * s, 0, -L * c], [-L * s, 0, -L * c]]
    v0 = [[0, 0, vz0], [L * phid0 * c, 0, vz0 + L * phid0 * s],
          [-L * phid0 * c, 0, vz0 + L * phid0 * s]]
    pos, vel, tens = _cartesian_rigid(
        t, m_load=M_L, canopies=[dict(mass=M_P, area=S, side=+1), dict(mass=M_P, area=S, side=-1)],
        q=FLY["q_inf"], rho=RHO, CA=FLY["CA"], CN_alpha=FLY["CN_alpha"], CN_alphadot=0.0,
        D0=D0, alpha_trim=FLY["alpha_trim"], r0=r0, v0=v0)
    rho1 = pos[1] - pos[0]
    rho2 = pos[2] - pos[0]
    phi1 = np.arctan2(rho1[0], -rho1[2])
    phi2 = np.arctan2(-rho2[0], -rho2[2])
    amp = np.max(np.abs(ref["phi"] - ref["phi"].mean()))
    amp_v = L * np.max(np.abs(ref["phi_dot"]))
    assert np.max(np.abs(phi1 - ref["phi"])) <= 1e-8 * amp
    assert np.max(np.abs(phi2 - ref["phi"])) <= 1e-8 * amp
    assert np.max(np.abs(pos[0, 0])) <= 1e-9                          # load stays on axis
    for key, arr in [("v_canopy1_h", vel[1, 0]), ("v_canopy2_h", vel[2, 0]),
                     ("v_canopy_d", vel[1, 2]), ("v_load_d", vel[0, 2])]:
        assert np.max(np.abs(ref[key] - arr)) <= 1e-8 * amp_v, key
    assert np.max(np.abs(ref["z_load"] - pos[0, 2])) <= 1e-6
    assert np.max(np.abs(ref["tension"] - tens[0])) <= 1e-9 * np.max(ref["tension"])
    assert np.max(np.abs(ref["tension"] - tens[1])) <= 1e-9 * np.max(ref["tension"])


# ================================================================ case 8: maypole
def test_maypole_stated_numbers():
    m = sw.maypole_orbit(np.array([0.0]), **MAYPOLE)
    assert round(m["q_inf"], 2) == 59.40                  # Pa
    assert round(m["q_inf"] / PSF, 2) == 1.24             # NESC App. G/J q_inf
    # the design quotes 1.2407 psf; the full balance gives 1.24061 (1.2407 only without
    # the centripetal term, see test_maypole_explanations_of_stated_values)
    assert round(m["q_inf"] / PSF, 4) == 1.2406
    assert round(m["CN_required"], 4) == 0.0069           # stated (case 8)
    assert round(m["CN_required"], 2) == 0.01             # NESC App. H, to its digits
    assert m["phi"] == pytest.approx(np.arcsin(40.0 / 150.0), rel=1e-14)
    assert m["alpha_trim"] == pytest.approx(m["phi"] - m["CN_required"] / 0.225, rel=1e-14)
    assert m["v_inf"] == pytest.approx(np.sqrt(2 * m["q_inf"] / RHO), rel=1e-14)


@pytest.mark.parametrize(
    "change, cn_expected, q_psf_expected",
    [
        (dict(riser_length=96.921 * FT), 0.0100, 1.3087),     # R/L = 0.413
        (dict(radius=61.047 * FT), 0.0100, 1.3051),           # R/L = 0.407
        (dict(rate=19.042 * DEG), 0.0100, 1.2394),
        (dict(rate=0.0), 0.0067, 1.2407),                     # centripetal term dropped
    ],
)
def test_maypole_explanations_of_stated_values(change, cn_expected, q_psf_expected):
    m = sw.maypole_orbit(np.array([0.0]), **dict(MAYPOLE, **change))
    assert round(m["CN_required"], 4) == cn_expected
    assert round(m["q_inf"] / PSF, 4) == q_psf_expected


def test_maypole_newton_residuals():
    """Independent check: Newton's law for both canopies and the load in 3-D NED."""
    t = np.linspace(0.0, 80.0, 9)
    m = sw.maypole_orbit(t, **MAYPOLE)
    phi, q, cn, tension = m["phi"], m["q_inf"], m["CN_required"], m["tension"]
    R, Om = MAYPOLE["radius"], MAYPOLE["rate"]
    down = np.array([0.0, 0.0, 1.0])
    for k in range(t.size):
        f_load = M_L * G * down
        for p in (0, 1):
            chi = m["chi_unwrapped"][k, p]
            radial = np.array([np.cos(chi), np.sin(chi), 0.0])
            rho_p = np.array([m[f"r_canopy{p + 1}_n_rel"][k], m[f"r_canopy{p + 1}_e_rel"][k],
                              m["r_canopy_d_rel"]])
            assert np.linalg.norm(rho_p) == pytest.approx(L, rel=1e-14)
            u = rho_p / L
            e_phi = np.cos(phi) * radial + np.sin(phi) * down
            assert e_phi @ u == pytest.approx(0.0, abs=1e-15)
            force = (q * S * MAYPOLE["CA"] * u - q * S * cn * e_phi - tension * u
                     + M_P * G * down)
            accel = -R * Om**2 * radial
            assert np.max(np.abs(force - M_P * accel)) <= 1e-9 * M_P * G
            f_load = f_load + tension * u
        assert np.max(np.abs(f_load)) <= 1e-9 * M_L * G        # load: no acceleration


def test_maypole_azimuth_and_velocity_kinematics():
    t = np.linspace(0.0, 200.0, 2001)
    m = sw.maypole_orbit(t, **MAYPOLE)
    for p in (1, 2):
        rn, re = m[f"r_canopy{p}_n_rel"], m[f"r_canopy{p}_e_rel"]
        # NESC Eq. H-1 from the positions
        assert np.allclose(m["chi"][:, p - 1], np.arctan2(re, rn), atol=1e-12)
        # velocity = time derivative of the position (central differences)
        dt = t[1] - t[0]
        vn_fd = (rn[2:] - rn[:-2]) / (2 * dt)
        ve_fd = (re[2:] - re[:-2]) / (2 * dt)
        speed = MAYPOLE["radius"] * MAYPOLE["rate"]
        tol = speed * (MAYPOLE["rate"] * dt) ** 2               # O(dt^2) truncation
        assert np.max(np.abs(vn_fd - m[f"v_canopy{p}_n_rel"][1:-1])) <= tol
        assert np.max(np.abs(ve_fd - m[f"v_canopy{p}_e_rel"][1:-1])) <= tol
    assert m["chi"][0, 0] == 0.0 and m["chi"][0, 1] == pytest.approx(np.pi)
    # chi grows at Omega: 5 deg/s
    assert np.diff(m["chi_unwrapped"][:, 0])[0] / (t[1] - t[0]) == pytest.approx(5 * DEG)


# ============================================================ proximity (App. J)
_S6, _C8 = 0.6, 0.8          # sin, cos of the flyout angle in the hand configurations
_HAND = [
    # r_p1, r_p2, r_load, v_p1, v_p2, d_prox, phi_prox1, phi_prox2 (worked by hand)
    ([_S6, 0, -_C8], [-_S6, 0, -_C8], [0, 0, 0], [0, 3, 20 / 3], [0, 3, 20 / 3],
     1.2, np.arctan2(3, 4), -np.arctan2(3, 4)),
    ([_S6, 0, -_C8], [-_S6, 0, -_C8], [0, 0, 0], [0, 0, 5], [0, 0, 5], 1.2, 0.0, 0.0),
    ([0, 0, -10], [0, 5, -10], [0, 0, 0], [1, 0, 0], [1, 0, 0], 5.0, np.pi / 2, -np.pi / 2),
    # degenerate: zero velocity / velocity along the riser -> j undefined -> 0
    ([0, 0, -10], [0, 5, -10], [0, 0, 0], [0, 0, 0], [0, 5, -10], 5.0, 0.0, 0.0),
]


@pytest.mark.parametrize("r1, r2, rl, v1, v2, d_exp, p1_exp, p2_exp", _HAND)
def test_proximity_hand_configurations(r1, r2, rl, v1, v2, d_exp, p1_exp, p2_exp):
    out = sw.proximity(np.array(r1, float), np.array(r2, float), np.array(rl, float),
                       np.array(v1, float), np.array(v2, float))
    assert np.all(np.isfinite([out["d_prox"], out["phi_prox1"], out["phi_prox2"]]))
    assert out["d_prox"] == pytest.approx(d_exp, rel=1e-14)
    assert out["phi_prox1"] == pytest.approx(p1_exp, abs=1e-14)
    assert out["phi_prox2"] == pytest.approx(p2_exp, abs=1e-14)


def test_proximity_vectorised_over_time():
    cols = list(zip(*_HAND))
    arrays = [np.array(c, float) for c in cols[:5]]
    out = sw.proximity(*arrays)
    assert out["phi_prox1"].shape == (len(_HAND),)
    assert np.allclose(out["d_prox"], cols[5], rtol=1e-14)
    assert np.allclose(out["phi_prox1"], cols[6], atol=1e-14)
    assert np.allclose(out["phi_prox2"], cols[7], atol=1e-14)


def test_proximity_axes_follow_appendix_k():
    """phi_prox of the pendulum geometry of App. K equals atan2 of K-4/K-5 components."""
    th, thd, v2, v3 = 0.3, -0.05, 1.8, 10.4
    i_hat = np.array([-np.sin(th), 0.0, np.cos(th)])
    v = np.array([L * thd * np.cos(th), v2, v3 + L * thd * np.sin(th)])      # K-2
    r_p1 = -L * i_hat
    r_p2 = r_p1 + np.array([-2.0, 1.0, 0.5])                                  # arbitrary
    out = sw.proximity(r_p1, r_p2, np.zeros(3), v, v)
    w = L * thd + v3 * np.sin(th)
    den = np.hypot(v2, w)
    j_k4 = np.array([v2 * np.cos(th), -w, v2 * np.sin(th)]) / den                # K-4
    k_k5 = np.array([w * np.cos(th), v2, w * np.sin(th)]) / den                  # K-5
    d12 = r_p1 - r_p2
    assert out["phi_prox1"] == pytest.approx(np.arctan2(d12 @ j_k4, d12 @ k_k5), abs=1e-13)


# ====================================================== cases 9, 10: nonplanar motion
def test_nonplanar_pendulum_is_planar_swing_plus_east_translation():
    t = np.linspace(0.0, 20.0, 401)
    p = dict(CASE6, theta_dot0=0.08726, CN_alphadot=0.0)
    planar = sw.planar_pendulum(t, **p)
    kw = {k: v for k, v in p.items() if k not in ("v_cm_h0",)}
    kw["v_cm_d0"] = 34.17 * FT
    nonp = sw.nonplanar_pendulum(t, **kw, v_east=5.94 * FT)
    p_n = dict(p, v_cm_h0=0.0)
    ref_n = sw.planar_pendulum(t, **p_n)
    for a, b in [("v_canopy_n", "v_canopy_h"), ("v_load_n", "v_load_h"),
                 ("v_canopy_d", "v_canopy_d"), ("v_load_d", "v_load_d"), ("theta", "theta")]:
        assert np.allclose(nonp[a], ref_n[b], rtol=0, atol=1e-12), a
    for key in ("v_canopy_e", "v_load_e", "v_cm_e"):
        assert np.all(nonp[key] == 5.94 * FT)
    assert np.allclose(nonp["r_canopy"][:, 1], 5.94 * FT * t, rtol=1e-15)
    # swing in N-D: canopy North of the load while theta > 0, azimuth 0 / pi
    th = nonp["theta"]
    assert np.all(nonp["azimuth"][th > 1e-9] == 0.0)
    assert np.allclose(nonp["azimuth"][th < -1e-9], np.pi)
    assert np.allclose(nonp["flyout"], np.abs(th))
    # the planar case-6 horizontal velocity (with its 5.94 East) differs only by a constant
    assert np.allclose(planar["v_canopy_h"] - ref_n["v_canopy_h"], 5.94 * FT, atol=1e-9)
    assert nonp["omega_n"] == pytest.approx(2.654, abs=5e-4)


def test_nonplanar_flyout_against_cartesian_and_closed_form_proximity():
    t = np.linspace(0.0, 20.0, 401)
    v_e = 5.94 * FT
    ref = sw.nonplanar_flyout(t, **FLY, **FLY_IC, v_east=v_e)
    phi0, vz0 = FLY_IC["phi0"], FLY_IC["v_load_d0"]
    s, c = np.sin(phi0), np.cos(phi0)
    r0 = [[0, 0, 0], [L * s, 0, -L * c], [-L * s, 0, -L * c]]
    v0 = [[0, v_e, vz0]] * 3
    pos, vel, _ = _cartesian_rigid(
        t, m_load=M_L, canopies=[dict(mass=M_P, area=S, side=+1), dict(mass=M_P, area=S, side=-1)],
        q=FLY["q_inf"], rho=RHO, CA=FLY["CA"], CN_alpha=FLY["CN_alpha"], CN_alphadot=0.0,
        D0=D0, alpha_trim=FLY["alpha_trim"], r0=r0, v0=v0)
    for body, key in [(0, "r_load"), (1, "r_canopy1"), (2, "r_canopy2")]:
        assert np.max(np.abs(ref[key] - pos[body].T)) <= 1e-6, key
    amp_v = L * np.max(np.abs(ref["phi_dot"]))
    for body, name in [(0, "load"), (1, "canopy1"), (2, "canopy2")]:
        for j, ax in enumerate("ned"):
            assert np.max(np.abs(ref[f"v_{name}_{ax}"] - vel[body, j])) <= 1e-8 * amp_v, (name, ax)
    # proximity: closed form phi_prox1 = atan2(V_2, L phidot + zdot sin phi) = -phi_prox2
    closed = np.arctan2(v_e, L * ref["phi_dot"] + ref["v_load_d"] * np.sin(ref["phi"]))
    assert np.max(np.abs(ref["phi_prox1"] - closed)) <= 1e-12
    assert np.max(np.abs(ref["phi_prox2"] + closed)) <= 1e-12
    assert np.allclose(ref["d_prox"], 2 * L * np.sin(ref["phi"]), rtol=1e-14)
    # at the start (phidot = 0): atan2(5.94, 34.17 sin 13.33 deg) = 37.02 deg
    assert round(np.degrees(ref["phi_prox1"][0]), 2) == 37.02
    assert np.all(ref["azimuth1"] == 0.0) and np.allclose(ref["azimuth2"], np.pi)


# ================================================================= argument checks
@pytest.mark.parametrize("bad", [dict(mass_load=0.0), dict(riser_length=-1.0),
                                 dict(q_inf=np.nan)])
def test_nonphysical_arguments_are_rejected(bad):
    with pytest.raises(ValueError, match=list(bad)[0]):
        sw.planar_pendulum(np.array([0.0, 1.0]), **dict(CASE6, CN_alphadot=0.0, **bad))
    with pytest.raises(ValueError):
        sw.symmetric_flyout(np.array([0.0, 1.0]), **dict(FLY, **FLY_IC, **{
            k.replace("mass_canopies", "mass_canopy"): v for k, v in bad.items()}))
