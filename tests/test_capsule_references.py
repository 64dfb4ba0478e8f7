"""Tests of the rigid-capsule references (tests/capsule_references.py) against each other.

Closed forms against integrations, hand-derived linearisations against the numerical
Jacobian of the nonlinear equations and against small-amplitude runs (eigenvalues fitted
by Prony's method, which needs no initial guess), invariants of the torque-free body.
Nothing here imports parafmu.
"""

import ast
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

import capsule_references as ref

G = 9.80665


def _prony(signals, dt, order):
    """Continuous-time eigenvalues of sums of ``order`` damped exponentials sampled at dt.

    Each signal obeys s[k + order] = sum_j c_j s[k + order - 1 - j] with the same c
    (least squares over all of them); the roots z of z^order - c_1 z^(order-1) - ...
    - c_order are e^{lambda dt}. Sorted by Im lambda.
    """
    rows, rhs = [], []
    for signal in signals:
        s = np.asarray(signal) / np.max(np.abs(signal))
        rows += [s[k:k + order][::-1] for k in range(len(s) - order)]
        rhs.append(s[order:])
    coefficients = np.linalg.lstsq(np.array(rows), np.concatenate(rhs), rcond=None)[0]
    roots = np.roots(np.concatenate([[1.0], -coefficients]))
    values = np.log(roots.astype(complex)) / dt
    return values[np.argsort(values.imag, kind="stable")]


def _axis_rotation(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def test_references_import_only_numpy_scipy_and_math():
    """A reference never calls the code it checks."""
    tree = ast.parse(Path(ref.__file__).read_text())
    imported = [alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                for alias in node.names]
    imported += [node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    assert imported and all(name.split(".")[0] in {"math", "numpy", "scipy"}
                            for name in imported), imported


# ============================================================ 1. attitude, torque-free
def test_euler_quaternion_dcm_conventions():
    psi, theta, phi = 0.3, -0.4, 1.1
    q = ref.euler_321_to_quat(psi, theta, phi)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
    expected = _axis_rotation("z", psi) @ _axis_rotation("y", theta) @ _axis_rotation("x", phi)
    np.testing.assert_allclose(ref.quat_to_dcm(q), expected, atol=1e-15)
    np.testing.assert_allclose(ref.quat_to_euler_321(q), (psi, theta, phi), atol=1e-15)
    # pitch up: body -z (the apex) leans to (-sin theta, 0, -cos theta) in NED
    r = ref.quat_to_dcm(ref.euler_321_to_quat(0.0, 0.2, 0.0))
    np.testing.assert_allclose(r @ [0, 0, -1], [-math.sin(0.2), 0, -math.cos(0.2)], atol=1e-16)
    # q' = 1/2 q (x) (0, w) is R' = R [w x] (body rates)
    omega, dt = np.array([0.3, -0.7, 1.9]), 1e-6
    q_next = q + dt * 0.5 * ref.quat_multiply(q, (0.0, *omega))
    q_prev = q - dt * 0.5 * ref.quat_multiply(q, (0.0, *omega))
    r_dot = (ref.quat_to_dcm(q_next) - ref.quat_to_dcm(q_prev)) / (2 * dt)
    cross = np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]],
                      [-omega[1], omega[0], 0]])
    np.testing.assert_allclose(r_dot, ref.quat_to_dcm(q) @ cross, atol=1e-9)


def test_torque_free_conserves_energy_momentum_and_norm():
    inertia = np.array([[120.0, 4.0, -7.0], [4.0, 150.0, 3.0], [-7.0, 3.0, 90.0]])
    run = ref.torque_free(inertia, [0.4, -1.1, 2.3], ref.euler_321_to_quat(0.5, 0.2, -0.9),
                          np.linspace(0.0, 30.0, 301))
    h = run["angular_momentum_ned"]
    assert np.max(np.abs(run["energy"] / run["energy"][0] - 1)) < 1e-11
    assert np.max(np.linalg.norm(h - h[0], axis=1)) / np.linalg.norm(h[0]) < 1e-11
    assert run["norm_drift"] < 1e-11
    assert np.ptp(run["omega_body"][:, 0]) > 0.1      # the motion is not trivial


def test_intermediate_axis_spin_grows_at_the_closed_form_rate():
    I1, I2, I3, omega, eps = 80.0, 100.0, 130.0, 2.0, 1e-7
    sigma = ref.intermediate_axis_growth_rate(I1, I2, I3, omega)
    assert sigma == pytest.approx(2.0 * math.sqrt(20.0 * 30.0 / (80.0 * 130.0)), rel=1e-15)
    t = np.linspace(0.0, 6.0 / sigma, 61)     # grows by e^6 / 2 = 200
    run = ref.torque_free(np.diag([I1, I2, I3]), [eps, omega, 0.0], [1, 0, 0, 0], t,
                          atol=1e-18)
    w1, w3 = run["omega_body"][:, 0], run["omega_body"][:, 2]
    np.testing.assert_allclose(w1, eps * np.cosh(sigma * t), rtol=1e-8)
    np.testing.assert_allclose(w3, eps * (I1 - I2) * omega / (I3 * sigma) * np.sinh(sigma * t),
                               rtol=1e-8, atol=1e-20)
    with pytest.raises(ValueError):
        ref.intermediate_axis_growth_rate(I2, I1, I3, omega)


def test_symmetric_top_precession_rates_and_motion():
    it, ia = 300.0, 180.0                    # a capsule: flatter than long
    omega0 = np.array([0.6, -0.25, 1.5])
    q0 = ref.euler_321_to_quat(0.4, -0.3, 0.8)
    t = np.linspace(0.0, 25.0, 501)
    run = ref.torque_free(np.diag([it, it, ia]), omega0, q0, t)
    rates = ref.symmetric_top_precession(it, ia, omega0[2], math.hypot(*omega0[:2]))
    assert rates["body_rate"] == pytest.approx((ia - it) / it * 1.5, rel=1e-15)
    assert rates["momentum"] == pytest.approx(np.linalg.norm(run["angular_momentum_ned"][0]),
                                              rel=1e-14)
    # body frame: (p, q) turns about body z at Omega_body
    w = run["omega_body"]
    turn = np.unwrap(np.arctan2(w[:, 1], w[:, 0]))
    np.testing.assert_allclose(turn - turn[0], rates["body_rate"] * t, atol=1e-9)
    np.testing.assert_allclose(w[:, 2], omega0[2], rtol=1e-13)
    # space frame: the symmetry axis turns about H at |H|/I_t, at the nutation angle
    h_hat = run["angular_momentum_ned"][0] / rates["momentum"]
    axis = ref.quat_to_dcm(run["quaternion"])[:, :, 2]
    np.testing.assert_allclose(axis @ h_hat, math.cos(rates["nutation_angle"]), atol=1e-12)
    e1 = np.cross(h_hat, axis[0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(h_hat, e1)
    sweep = np.unwrap(np.arctan2(axis @ e2, axis @ e1))
    np.testing.assert_allclose(sweep - sweep[0], rates["space_rate"] * t, atol=1e-9)
    # and the whole attitude in closed form
    closed = ref.symmetric_top_motion(it, ia, omega0, q0, t)
    np.testing.assert_allclose(ref.quat_to_dcm(run["quaternion"]), closed["dcm"], atol=1e-10)
    np.testing.assert_allclose(w, closed["omega_body"], atol=1e-11)


# ============================================================ 2. hanging capsule
def _hanging(l=1.2, I_yy=1500.0, steady=True, damped=True):
    p = dict(m0=2000.0, I_yy=I_yy, m1=100.0, L=20.0, l=l, S=300.0, CA=0.8, CN_alpha=0.6,
             g=G, rho=1.1)
    p["q_bar"] = (p["m0"] + p["m1"]) * G / (p["S"] * p["CA"]) * (1.0 if steady else 1.3)
    if damped:
        p.update(CN_alphadot=0.1, ref_length=19.5)
    return p


@pytest.mark.parametrize("steady", [True, False])
def test_hanging_linear_matrices_are_the_jacobian_of_the_nonlinear_equations(steady):
    p = _hanging(steady=steady)
    A = ref.hanging_capsule_modes(**p)["A"]
    y0 = np.array([3.0, -50.0, 0.0, 0.0, 0.0, 30.0, 0.0, 0.0])
    jac, h = np.zeros((8, 8)), 1e-5
    for k in range(8):
        step = np.zeros(8)
        step[k] = h
        jac[:, k] = (ref.hanging_capsule_derivative(y0 + step, **p)
                     - ref.hanging_capsule_derivative(y0 - step, **p)) / (2 * h)
    kept = [0, 2, 3, 4, 6, 7]                # z decouples at first order
    np.testing.assert_allclose(jac[np.ix_(kept, kept)], A, rtol=0, atol=1e-9 * np.abs(A).max())
    np.testing.assert_allclose(jac[5], 0.0, atol=1e-9)          # z'' of nothing
    np.testing.assert_allclose(jac[4:, [1, 5]], 0.0, atol=1e-9)  # nothing of z, z'
    assert jac[1, 5] == pytest.approx(1.0, rel=1e-9)


def test_hanging_modes_are_those_of_small_amplitude_runs():
    p = _hanging()
    modes = ref.hanging_capsule_modes(**p)
    assert len(modes["oscillatory"]) == 2
    np.testing.assert_allclose(modes["eigenvalues"][:2], 0.0, atol=1e-12)   # x: neutral
    eps, dt = 1e-5, 0.05
    t = np.arange(0.0, 12.0 + dt / 2, dt)
    tight = dict(rtol=1e-13, atol=1e-18)
    for k, value in enumerate(modes["oscillatory"]):
        shape = modes["vectors"][:, k].real
        _, beta, theta, xd, betad, thetad = eps * shape / np.max(np.abs(shape[1:3]))
        run = ref.hanging_capsule_nonlinear(**p, beta0=beta, theta0=theta, t_eval=t,
                                            xdot0=xd, betadot0=betad, thetadot0=thetad,
                                            **tight)
        fitted = _prony([run["beta"], run["theta"], run["beta_dot"]], dt, 2)
        np.testing.assert_allclose(fitted[1], value, rtol=1e-8)
    # a release from rest excites both; the linear response is the run's to O(eps^2)
    run = ref.hanging_capsule_nonlinear(**p, beta0=eps, theta0=-eps, t_eval=t[::10])
    linear = np.array([expm(modes["A"] * tk) @ [0, eps, -eps, 0, 0, 0] for tk in run["t"]])
    for column, name in enumerate(("x_N", "beta", "theta")):
        np.testing.assert_allclose(run[name], linear[:, column], rtol=0, atol=1e-7 * eps)


def test_hanging_undamped_frequencies_solve_det_k_minus_w2_m():
    p = _hanging(damped=False)
    modes = ref.hanging_capsule_modes(**p)
    M, C, K = ref.hanging_capsule_matrices(**p)
    assert not C.any()
    np.testing.assert_allclose(modes["oscillatory"].real, 0.0, atol=1e-12)
    np.testing.assert_allclose(modes["oscillatory"].imag, modes["omega_undamped"], rtol=1e-12)
    for omega in modes["omega_undamped"]:
        det = np.linalg.det(K - omega**2 * M)
        assert abs(det) < 1e-10 * np.linalg.det(M) * omega**6
    # steady: the capsule is righted by the tension m0 g at l above its CG
    assert K[2, 2] == pytest.approx(p["l"] * p["m0"] * G, rel=1e-14)


@pytest.mark.parametrize("I_yy", [1e-6, 500.0])
def test_point_capsule_limit_is_the_exact_two_mass_pendulum(I_yy):
    p = _hanging(l=0.0, I_yy=I_yy)
    t = np.linspace(0.0, 15.0, 151)
    beta0, betadot0 = 0.6, -0.2                # large: the relative motion is linear anyway
    run = ref.hanging_capsule_nonlinear(**p, beta0=beta0, theta0=0.1, t_eval=t,
                                        betadot0=betadot0, thetadot0=0.05, zdot0=25.0)
    closed = ref.point_capsule_pendulum(p["m0"], p["m1"], p["L"], p["q_bar"], p["S"],
                                        p["CA"], p["CN_alpha"], t, beta0, betadot0,
                                        p["CN_alphadot"], p["ref_length"], p["rho"])
    np.testing.assert_allclose(run["beta"], closed["beta"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(run["beta_dot"], closed["beta_dot"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(run["tension"], closed["tension"], rtol=1e-10)
    np.testing.assert_allclose(run["theta"], 0.1 + 0.05 * t, rtol=1e-10)   # decoupled
    # the linear modes: omega_n^2 = q S C_Nalpha/(m1 L), and its damping ratio
    omega_n = math.sqrt(p["q_bar"] * p["S"] * p["CN_alpha"] / (p["m1"] * p["L"]))
    assert closed["omega_n"] == pytest.approx(omega_n, rel=1e-15)
    (value,) = ref.hanging_capsule_modes(**p)["oscillatory"]
    zeta = closed["zeta"]
    assert 0.1 < zeta < 0.5
    assert value == pytest.approx(omega_n * complex(-zeta, math.sqrt(1 - zeta**2)), rel=1e-12)
    undamped = ref.hanging_capsule_modes(**_hanging(l=0.0, I_yy=I_yy, damped=False))
    np.testing.assert_allclose(undamped["omega_undamped"], [omega_n], rtol=1e-12)


# ======================================================== 3. the capsule's aerodynamics
M_CAP, I_CAP, S_CAP, D_CAP, RHO, CMQ = 100.0, 10.0, 1.0, 1.13, 1.2, -0.6
# C_A flat near 0 (axisymmetric), C_N and C_m linear to 0.5 rad: C_Nalpha 0.2, C_malpha -0.12
STABLE = np.array([[0.0, 1.3, 0.0, 0.0], [0.5, 1.3, 0.1, -0.06], [1.0, 1.1, 0.15, -0.09],
                   [math.pi, 0.8, 0.0, 0.0]])
# C_m rises from 0 and falls through 0 at alpha0 = 0.3 rad, inside the row pair (0.1, 0.5)
TRIMMED = np.array([[0.0, 1.3, 0.0, 0.0], [0.1, 1.3, 0.01, 0.02], [0.5, 1.2, -0.05, -0.02],
                    [1.0, 1.0, 0.0, -0.08], [math.pi, 0.8, 0.0, 0.0]])


def _free(table, state0, t):
    return ref.free_capsule_planar(M_CAP, I_CAP, S_CAP, D_CAP, table, CMQ, RHO, G, state0, t)


def test_capsule_aerodynamics_directions_in_3d():
    v_b, omega = np.array([3.0, -4.0, 20.0]), np.array([0.2, -0.1, 5.0])
    force, moment, alpha_t, q_bar = ref.capsule_aerodynamics(v_b, omega, RHO, S_CAP, D_CAP,
                                                             STABLE, CMQ)
    assert alpha_t == pytest.approx(math.atan2(5.0, 20.0), rel=1e-15)
    assert q_bar == pytest.approx(0.5 * RHO * 425.0, rel=1e-15)
    ca, cn, cm = (np.interp(alpha_t, STABLE[:, 0], STABLE[:, k]) for k in (1, 2, 3))
    qs = q_bar * S_CAP
    np.testing.assert_allclose(force, -qs * np.array([cn * 0.6, -cn * 0.8, ca]), rtol=1e-14)
    # C_m > 0 would raise alpha_T: the static moment (C_m < 0 here) lowers it
    damping = qs * D_CAP * CMQ * D_CAP / (2 * math.sqrt(425.0)) * np.array([0.2, -0.1, 0.0])
    static = moment - damping
    axis = static / np.linalg.norm(static)
    z_turned = np.array([0, 0, 1.0]) + 1e-6 * np.cross(axis, [0, 0, 1.0])
    turned = math.acos(v_b @ z_turned / (np.linalg.norm(v_b) * np.linalg.norm(z_turned)))
    assert turned < alpha_t and np.linalg.norm(static) == pytest.approx(-qs * D_CAP * cm)
    # axisymmetry: turning v_b and omega about body z turns the loads alike
    spin = _axis_rotation("z", 0.7)
    force2, moment2, _, _ = ref.capsule_aerodynamics(spin @ v_b, spin @ omega, RHO, S_CAP,
                                                     D_CAP, STABLE, CMQ)
    np.testing.assert_allclose(force2, spin @ force, atol=1e-12)
    np.testing.assert_allclose(moment2, spin @ moment, atol=1e-12)
    # heat shield first: drag only, no moment
    force0, moment0, _, _ = ref.capsule_aerodynamics([0, 0, 30.0], [0, 0, 1.0], RHO, S_CAP,
                                                     D_CAP, STABLE, CMQ)
    np.testing.assert_allclose(force0, [0, 0, -0.5 * RHO * 900.0 * S_CAP * 1.3], rtol=1e-15)
    np.testing.assert_allclose(moment0, 0.0, atol=0)


@pytest.mark.parametrize("ratio", [0.0, 1.6])
def test_vertical_fall_is_the_closed_form(ratio):
    v_t = ref.terminal_speed_axial(M_CAP, G, RHO, S_CAP, 1.3)
    assert v_t == pytest.approx(math.sqrt(2 * M_CAP * G / (RHO * S_CAP * 1.3)), rel=1e-15)
    t = np.linspace(0.0, 10.0, 41)
    run = _free(STABLE, [0.0, 0.0, 0.0, ratio * v_t, 0.0, 0.0], t)
    speed, fallen = ref.vertical_fall(M_CAP, G, RHO, S_CAP, 1.3, ratio * v_t, t)
    np.testing.assert_allclose(run["v_D"], speed, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(run["z_D"], fallen, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(run["theta"], 0.0, atol=0)


def test_short_period_eigenvalues_are_those_of_a_small_amplitude_run():
    v_t = ref.terminal_speed_axial(M_CAP, G, RHO, S_CAP, 1.3)
    sp = ref.short_period(M_CAP, I_CAP, S_CAP, D_CAP, RHO, v_t, 1.3, 0.2, -0.12, CMQ)
    eps, dt = 1e-5, 0.1
    t = np.arange(0.0, 20.0 + dt / 2, dt)
    run = ref.free_capsule_planar(M_CAP, I_CAP, S_CAP, D_CAP, STABLE, CMQ, RHO, G,
                                  [0.0, 0.0, 0.0, v_t, eps, 0.0], t, rtol=1e-13, atol=1e-16)
    fitted = _prony([run["theta"], run["v_N"], run["q"]], dt, 3)
    np.testing.assert_allclose(fitted, sp["eigenvalues"], rtol=1e-8)
    linear = np.array([expm(sp["A"] * tk) @ [0.0, eps, 0.0] for tk in t])
    np.testing.assert_allclose(run["v_N"], linear[:, 0], rtol=0, atol=1e-7 * eps * v_t)
    np.testing.assert_allclose(run["theta"], linear[:, 1], rtol=0, atol=1e-7 * eps)
    np.testing.assert_allclose(run["q"], linear[:, 2], rtol=0, atol=1e-7 * eps * 4)
    # the weathercock (slow, real) root is near -g/V, the pair near the simple estimates
    real_root = sp["eigenvalues"][1]
    assert real_root.imag == 0 and real_root.real == pytest.approx(-G / v_t, rel=0.02)
    np.testing.assert_allclose(sp["eigenvalues"][[0, 2]], sp["eigenvalues2"], rtol=0.01)
    assert abs(sp["eigenvalues"][2]) == pytest.approx(sp["omega_simple"], rel=0.02)
    # the plunge: a speed disturbance decays at -rho V S C_A/m = -2 g/V
    assert sp["vertical"] == pytest.approx(-2 * G / v_t, rel=1e-14)
    speed, _ = ref.vertical_fall(M_CAP, G, RHO, S_CAP, 1.3, v_t * (1 + 1e-6), [1.0])
    assert math.log((speed[0] - v_t) / (1e-6 * v_t)) == pytest.approx(sp["vertical"], rel=1e-5)


def test_tilted_release_settles_heat_shield_first_at_terminal_speed():
    v_t = ref.terminal_speed_axial(M_CAP, G, RHO, S_CAP, 1.3)
    run = _free(STABLE, [0.0, 0.0, 0.0, v_t, math.radians(20.0), 0.0], [0.0, 25.0, 50.0])
    assert run["alpha_T"][1] > 1e-4                     # not settled half-way
    assert run["alpha_T"][-1] < 1e-6
    assert abs(run["speed"][-1] / v_t - 1.0) < 1e-6
    assert abs(run["theta"][-1]) < 1e-6 and abs(run["path_angle"][-1]) < 1e-6


def test_trimmed_capsule_glides_at_the_glide_speed():
    alpha0 = ref.trim_angle(TRIMMED)
    assert alpha0 == pytest.approx(0.3, rel=1e-14)
    ca, cn = (np.interp(alpha0, TRIMMED[:, 0], TRIMMED[:, k]) for k in (1, 2))
    speed = ref.glide_speed(M_CAP, G, RHO, S_CAP, ca, cn)
    theta, chi = ref.glide_angles(alpha0, ca, cn)
    assert 0.5 * RHO * speed**2 * S_CAP * math.hypot(ca, cn) == pytest.approx(M_CAP * G)
    # the stated glide is an equilibrium of the integration
    start = [0.0, 0.0, speed * math.sin(chi), speed * math.cos(chi), theta, 0.0]
    held = _free(TRIMMED, start, [0.0, 5.0])
    assert abs(held["speed"][-1] / speed - 1) < 1e-12
    assert abs(held["alpha"][-1] - alpha0) < 1e-12 and abs(held["theta"][-1] - theta) < 1e-12
    # and it is reached from a vertical fall tilted to alpha = +0.2 (the unstable alpha = 0
    # pushes it out to the trim)
    v_t = ref.terminal_speed_axial(M_CAP, G, RHO, S_CAP, 1.3)
    run = _free(TRIMMED, [0.0, 0.0, 0.0, v_t, -0.2, 0.0], [0.0, 60.0])
    assert abs(run["alpha"][-1] - alpha0) < 1e-6
    assert abs(run["speed"][-1] / speed - 1) < 1e-6
    assert abs(run["theta"][-1] - theta) < 1e-6
    assert abs(run["path_angle"][-1] - chi) < 1e-6
    assert chi > 0.3                                    # a real glide, North
