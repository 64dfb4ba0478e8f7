r"""Independent references for the capsule as a rigid body (SI: m, kg, s, N, Pa, rad).

Closed forms and separate high-accuracy integrations of reduced equations, written
from first principles for the tests of the rigid capsule. A reference never calls the
code it checks: this module imports numpy, scipy and math only, nothing of parafmu.

Conventions (the model's)
-------------------------
* Flat Earth, inertial NED axes (x North, y East, z Down), uniform gravity g along +D.
  Altitude h = -r_d.
* Capsule body axes coincide with NED at zero attitude. The symmetry axis is body z:
  the heat shield at body +z (down when hanging level), the apex and the parachute
  attach points at body -z.
* Attitude: unit quaternion q = (w, x, y, z), scalar first, rotating body vectors into
  NED, v_ned = R(q) v_body (Hamilton product, R(q) v = q (0, v) q*). Kinematics
  q' = 1/2 q (x) (0, omega_b), omega_b = (p, q, r) the body rates [rad/s].
* Euler angles 3-2-1: R = Rz(psi) Ry(theta) Rx(phi) (yaw psi, pitch theta, roll phi),
  with Rz(psi) = [[c, -s, 0], [s, c, 0], [0, 0, 1]] and so on (active rotations).
  With theta > 0 (and phi = psi = 0) body -z points to (-sin theta, 0, -cos theta).
* Rigid-body rotation about the CG in body axes: I omega_b' = M_b - omega_b x I omega_b.

Contents
--------
1. Attitude helpers and the torque-free rigid body (integration, the intermediate-axis
   growth rate, the symmetric top's precession in closed form).
2. The capsule hanging under one canopy in the North-Down plane ("geometric" canopy
   aerodynamics at a fixed dynamic pressure): linear M, C, K from the Lagrangian, its
   modes, the exact nonlinear planar equations, the point-capsule closed form.
3. The free capsule's own aerodynamics (table C_A, C_N, C_m of the total angle of
   attack, pitch damping): the 3-D loads, a planar integration, terminal and glide
   speeds, vertical fall in closed form, the linear pitch-plunge (short-period) system.

Section 2: the hanging capsule in the North-Down plane
------------------------------------------------------
Capsule CG r_G = (x, z) in (N, D), pitch theta; attach point r_A = r_G + l(-sin theta,
-cos theta) (body -z, at l >= 0 from the CG); canopy particle r_C = r_A + L e, riser
unit vector e = (sin beta, -cos beta), e_beta = de/dbeta = (cos beta, sin beta).

Canopy force, the model's "geometric" angle with q = q_fixed (model/aerodynamics.py,
``flow`` and ``force``): alpha = atan2(|p|, -e_D) is the angle of e from the upward
vertical u = (0, -1), n = p/|p| with p = u - (u.e) e points toward the vertical; in the
plane p = -sin(beta) e_beta, so alpha = |beta| and n = -sign(beta) e_beta. With
C_N0 = alpha_trim = 0, C_N = C_Nalpha alpha - D_N (edot . n), D_N = C_Nalphadot
ell_ref/(2V), V = sqrt(2 q/rho), and the axis rate edot = (w - (w.e)e)/L = betadot
e_beta (w = v_C - v_A = L betadot e_beta on a rigid riser), F = q S (C_A e + C_N n)
is, for |beta| < pi,

    F = q S [ C_A e - (C_Nalpha beta + D_N betadot) e_beta ]

(at beta = 0 the model's vector damping -q S D_N edot is the same). The axial force
is prescribed (``q_fixed``: never reversed). No capsule aerodynamics; gravity on both.

Section 3: the capsule's aerodynamics (the model's)
---------------------------------------------------
Air at rest, density rho. v_b = Rᵀ v the velocity relative to the air in body axes,
z = (0, 0, 1) body. Total angle of attack alpha_T = angle(v_b, z) in [0, pi] (heat
shield first: 0), q = 1/2 rho |v|². Table rows (alpha_T, C_A, C_N, C_m), linear in
alpha_T, held outside. With v_perp = v_b - (v_b.z) z, n = v_perp/|v_perp| and
a = (v_b x z)/|v_b x z| (both 0 when v_perp = 0):

    F_b = -q S C_A z - q S C_N n
    M_b =  q S d C_m a + q S d Cmq (d / 2V) (omega_b - (omega_b.z) z)

A rotation delta about a turns z by delta a x z, away from v_b: C_m > 0 raises
alpha_T. Statically stable: dC_m/dalpha_T < 0 at 0.

In the North-Down plane (pitch theta only, R = Ry(theta), omega_b = (0, q, 0)) the
signed angle of attack is alpha = atan2(v_bx, v_bz), alpha_T = |alpha|; n = sign(alpha)
x_b and a = -sign(alpha) y_b, so F_bx = -q S C_N(|alpha|) sign(alpha) and
M_y = -q S d C_m(|alpha|) sign(alpha) + q S d² Cmq q/(2V). Falling straight down with
pitch theta: v_b = V(-sin theta, 0, cos theta), alpha = -theta.
"""

import math

import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

# ====================================================================== 1. attitude


def quat_multiply(a, b):
    """Hamilton product a (x) b of quaternions (w, x, y, z), scalar first.

    Parameters
    ----------
    a, b : array_like, shape (4,)

    Returns
    -------
    numpy.ndarray, shape (4,)
        (a_w b_w - a_v.b_v,  a_w b_v + b_w a_v + a_v x b_v).
    """
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def quat_to_dcm(q):
    """Rotation matrix R(q), body -> NED (v_ned = R v_body), of q = (w, x, y, z).

    R = [[1-2(y²+z²), 2(xy-wz),   2(xz+wy)],
         [2(xy+wz),   1-2(x²+z²), 2(yz-wx)],
         [2(xz-wy),   2(yz+wx),   1-2(x²+y²)]]   of the unit quaternion q/|q|

    (q need not be unit: an integrated quaternion's norm drift does not leak into R).

    Parameters
    ----------
    q : array_like, shape (4,) or (n, 4)

    Returns
    -------
    numpy.ndarray, shape (3, 3) or (n, 3, 3)
    """
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


def euler_321_to_quat(psi, theta, phi):
    """Quaternion of the 3-2-1 Euler angles, R(q) = Rz(psi) Ry(theta) Rx(phi).

    q = q_z(psi) (x) q_y(theta) (x) q_x(phi), q_axis(a) = (cos a/2, sin a/2 axis).

    Parameters
    ----------
    psi, theta, phi : float
        Yaw, pitch, roll [rad].

    Returns
    -------
    numpy.ndarray, shape (4,)
        (w, x, y, z) with w >= 0 for |psi|, |theta|, |phi| <= pi/2.
    """
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    return np.array([cr * cp * cy + sr * sp * sy,
                     sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


def quat_to_euler_321(q):
    """3-2-1 Euler angles (psi, theta, phi) of q, from R = Rz(psi) Ry(theta) Rx(phi).

    psi = atan2(R21, R11), theta = -asin(R31), phi = atan2(R32, R33) (1-based
    indices), theta in [-pi/2, pi/2].

    Parameters
    ----------
    q : array_like, shape (4,)

    Returns
    -------
    tuple of float
        (psi, theta, phi) [rad].
    """
    r = quat_to_dcm(q)
    theta = -math.asin(min(1.0, max(-1.0, r[2, 0])))
    return math.atan2(r[1, 0], r[0, 0]), theta, math.atan2(r[2, 1], r[2, 2])


def torque_free(inertia, omega0_body, q0, t_eval, rtol=1e-12, atol=1e-14):
    """Torque-free rigid body: no gravity, no air, no canopy.

    Integrates q' = 1/2 q (x) (0, omega_b) and I omega_b' = -omega_b x I omega_b with
    solve_ivp (DOP853). The quaternion is never renormalised; its norm drift is
    reported. Invariants: kinetic energy E = 1/2 omega_bᵀ I omega_b and the angular
    momentum in NED, H = R(q) I omega_b.

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        Inertia tensor about the CG in body axes [kg m²].
    omega0_body : array_like, shape (3,)
        Initial body rates [rad/s].
    q0 : array_like, shape (4,)
        Initial attitude quaternion (w, x, y, z), body -> NED.
    t_eval : array_like
        Output times [s], increasing from 0.
    rtol, atol : float
        Integration tolerances.

    Returns
    -------
    dict
        ``t``; ``quaternion`` (n, 4); ``omega_body`` (n, 3) [rad/s]; ``energy`` (n,)
        [J]; ``angular_momentum_ned`` (n, 3) [kg m²/s]; ``norm_drift``, the largest
        | |q| - 1 | over the outputs.
    """
    inertia = np.asarray(inertia, dtype=float)
    inverse = np.linalg.inv(inertia)
    t_eval = np.asarray(t_eval, dtype=float)

    def rhs(_t, y):
        omega = y[4:]
        return np.concatenate([0.5 * quat_multiply(y[:4], (0.0, *omega)),
                               inverse @ -np.cross(omega, inertia @ omega)])

    y0 = np.concatenate([np.asarray(q0, float), np.asarray(omega0_body, float)])
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), y0, method="DOP853", t_eval=t_eval,
                    rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(sol.message)
    quaternion, omega = sol.y[:4].T, sol.y[4:].T
    body_momentum = omega @ inertia.T
    return {"t": sol.t, "quaternion": quaternion, "omega_body": omega,
            "energy": 0.5 * np.einsum("ij,ij->i", omega, body_momentum),
            "angular_momentum_ned": np.einsum("nij,nj->ni", quat_to_dcm(quaternion),
                                              body_momentum),
            "norm_drift": float(np.max(np.abs(np.linalg.norm(quaternion, axis=1) - 1)))}


def intermediate_axis_growth_rate(I1, I2, I3, omega):
    """Growth rate of a spin about the intermediate principal axis (I1 < I2 < I3).

    Euler's equations about the spin omega_2 = omega linearised in omega_1, omega_3:
    I1 omega_1' = (I2 - I3) omega omega_3, I3 omega_3' = (I1 - I2) omega omega_1, so
    omega_1'' = sigma² omega_1 with

        sigma = |omega| sqrt((I2 - I1)(I3 - I2) / (I1 I3))   [1/s]

    and from omega_1(0) = eps, omega_3(0) = 0: omega_1 = eps cosh(sigma t),
    omega_3 = eps (I1 - I2) omega / (I3 sigma) sinh(sigma t).

    Parameters
    ----------
    I1, I2, I3 : float
        Principal moments of inertia [kg m²], I1 < I2 < I3.
    omega : float
        Spin rate about axis 2 [rad/s].

    Returns
    -------
    float
        sigma [1/s]: small perturbations grow as e^{sigma t}.
    """
    if not I1 < I2 < I3:
        raise ValueError("need I1 < I2 < I3")
    return abs(omega) * math.sqrt((I2 - I1) * (I3 - I2) / (I1 * I3))


def symmetric_top_precession(I_transverse, I_axial, omega_axial, omega_transverse=0.0):
    """Precession rates of a torque-free symmetric body (I_x = I_y = I_t, I_z = I_a).

    Body frame: omega_z is constant and the transverse rate (p, q) turns about body z
    at

        Omega_body = (I_a - I_t) / I_t * omega_z      [rad/s]
        (p + i q)(t) = (p0 + i q0) e^{i Omega_body t}

    Space frame: the symmetry axis (and the body) precesses about the fixed angular
    momentum H at

        phi' = |H| / I_t,   |H| = sqrt((I_t omega_t)² + (I_a omega_z)²)

    keeping the nutation angle, cos(angle) = I_a omega_z / |H|, with a relative spin
    about the symmetry axis psi' = -Omega_body (see :func:`symmetric_top_motion`).

    Parameters
    ----------
    I_transverse, I_axial : float
        I_t and I_a [kg m²].
    omega_axial : float
        omega_z [rad/s].
    omega_transverse : float
        |(p, q)| [rad/s] (only |H| and the space-frame rate need it).

    Returns
    -------
    dict
        ``body_rate`` Omega_body, ``space_rate`` phi' [rad/s], ``momentum`` |H|
        [kg m²/s], ``nutation_angle`` [rad].
    """
    h = math.hypot(I_transverse * omega_transverse, I_axial * omega_axial)
    return {"body_rate": (I_axial - I_transverse) / I_transverse * omega_axial,
            "space_rate": h / I_transverse, "momentum": h,
            "nutation_angle": math.acos(I_axial * omega_axial / h) if h > 0 else 0.0}


def _axis_rotation(axis, angle):
    """Rodrigues: the rotation matrix by ``angle`` [rad] about the unit ``axis``."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * k @ k


def symmetric_top_motion(I_transverse, I_axial, omega0_body, q0, t):
    """Closed-form motion of the torque-free symmetric body (I = diag(I_t, I_t, I_a)).

    R(t) = Rot(H_hat, phi' t) R0 Rot(z_b, -Omega_body t),
    omega_b(t) = Rot(z_b, Omega_body t) omega_b(0),

    with H_hat = R0 I omega_b(0) / |H|, phi' = |H|/I_t and Omega_body = (I_a - I_t)
    omega_z/I_t (:func:`symmetric_top_precession`). Check: the body rate of R(t) is
    Rot(z, Omega t) (I omega0 / I_t) - Omega z_b, whose z part is I_a omega_z/I_t -
    Omega = omega_z and whose transverse part is the rotated (p0, q0).

    Parameters
    ----------
    I_transverse, I_axial : float
        I_t, I_a [kg m²].
    omega0_body : array_like, shape (3,)
        Initial body rates [rad/s].
    q0 : array_like, shape (4,)
        Initial attitude quaternion.
    t : array_like
        Times [s].

    Returns
    -------
    dict
        ``dcm`` (n, 3, 3) body -> NED, ``omega_body`` (n, 3) [rad/s],
        ``symmetry_axis_ned`` (n, 3) (R(t) z_b).
    """
    omega0 = np.asarray(omega0_body, dtype=float)
    r0 = quat_to_dcm(q0)
    h_ned = r0 @ (np.array([I_transverse, I_transverse, I_axial]) * omega0)
    rates = symmetric_top_precession(I_transverse, I_axial, omega0[2],
                                     math.hypot(omega0[0], omega0[1]))
    h_hat = h_ned / np.linalg.norm(h_ned)
    z_axis = np.array([0.0, 0.0, 1.0])
    dcm, omega = [], []
    for tk in np.asarray(t, dtype=float):
        spin = _axis_rotation(z_axis, rates["body_rate"] * tk)
        dcm.append(_axis_rotation(h_hat, rates["space_rate"] * tk) @ r0 @ spin.T)
        omega.append(spin @ omega0)
    dcm = np.array(dcm)
    return {"dcm": dcm, "omega_body": np.array(omega), "symmetry_axis_ned": dcm[:, :, 2]}


# ============================================================ 2. hanging capsule


def _normal_damping(q_bar, CN_alphadot, ref_length, rho):
    """D_N = C_Nalphadot ell_ref / (2 V), V = sqrt(2 q/rho) [s]."""
    if CN_alphadot == 0.0 or ref_length == 0.0:
        return 0.0
    return CN_alphadot * ref_length / (2.0 * math.sqrt(2.0 * q_bar / rho))


def hanging_capsule_matrices(m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g,
                             CN_alphadot=0.0, ref_length=0.0, rho=1.0):
    r"""Linear M q'' + C q' + K q = 0 of the hanging capsule about the vertical hang.

    Coordinates q = (x_N of the capsule CG, beta, theta) (geometry and canopy force in
    the module text, section 2). From T = 1/2 m0 |r_G'|² + 1/2 I_yy theta'²
    + 1/2 m1 |r_C'|², the gravity potential -g (m0 z + m1 z_C) and the generalised forces
    Q_j = F . dr_C/dq_j of the canopy force F = P [C_A e - c e_beta] (virtual work),
    with P = q S, D_N = C_Nalphadot ell_ref/(2 V), V = sqrt(2 q/rho), including gravity:

        Q_x     = P [C_A sin b - c cos b]
        Q_beta  = -P L c + m1 g L sin b
        Q_theta = P l [-C_A sin(b + th) + c cos(b + th)] + m1 g l sin th,
        c = C_Nalpha b + D_N b'

    The canopy's weight above the attach point destabilises (+m1 g L sin b). The depth
    z decouples at first order; it enters only through the zeroth-order descent
    acceleration a0 = g - P C_A/(m0 + m1) times the mass-matrix terms m1 L sin b and
    m1 l sin th, which makes g_e = g - a0 = P C_A/(m0 + m1) the effective gravity
    (g_e = g in steady descent, P C_A = (m0 + m1) g, the case of interest; g itself
    then drops out). Result:

        M = [[ m0 + m1,  m1 L,     -m1 l          ],
             [ m1 L,     m1 L²,    -m1 L l        ],
             [ -m1 l,    -m1 L l,  I_yy + m1 l²   ]]

        C = P D_N [[0, 1, 0], [0, L, 0], [0, -l, 0]]

        K = [[ 0,  P (C_Nalpha - C_A),       0                    ],
             [ 0,  L (P C_Nalpha - m1 g_e),  0                    ],
             [ 0,  -l P (C_Nalpha - C_A),    l (P C_A - m1 g_e)   ]]

    K_thth = l (P C_A - m1 g_e) = l m0 g_e: the riser tension m0 g_e at the attach point
    above the CG rights the capsule. K is not symmetric (the canopy force does work that
    is not a potential's). With l = 0 theta decouples (I_yy theta'' = 0) and the
    pendulum is the point-capsule one (:func:`point_capsule_pendulum`).

    Parameters
    ----------
    m0, I_yy : float
        Capsule mass [kg] and pitch inertia about its CG [kg m²].
    m1 : float
        Canopy mass [kg].
    L, l : float
        Riser length and CG-to-attach distance along body -z [m].
    q_bar, S, CA, CN_alpha : float
        Fixed dynamic pressure [Pa], canopy area [m²], C_A, C_Nalpha [1/rad].
    g : float
        Gravity [m/s²] (only its balance with P C_A matters; see above).
    CN_alphadot, ref_length, rho : float
        C_Nalphadot, ell_ref [m] and the density giving V = sqrt(2 q/rho) [kg/m³].

    Returns
    -------
    (M, C, K) : tuple of numpy.ndarray, each (3, 3)
    """
    P = q_bar * S
    d_n = _normal_damping(q_bar, CN_alphadot, ref_length, rho)
    g_e = P * CA / (m0 + m1)
    M = np.array([[m0 + m1, m1 * L, -m1 * l],
                  [m1 * L, m1 * L * L, -m1 * L * l],
                  [-m1 * l, -m1 * L * l, I_yy + m1 * l * l]])
    C = P * d_n * np.array([[0.0, 1.0, 0.0], [0.0, L, 0.0], [0.0, -l, 0.0]])
    K = np.array([[0.0, P * (CN_alpha - CA), 0.0],
                  [0.0, L * (P * CN_alpha - m1 * g_e), 0.0],
                  [0.0, -l * P * (CN_alpha - CA), l * (P * CA - m1 * g_e)]])
    return M, C, K


def hanging_capsule_modes(m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g,
                          CN_alphadot=0.0, ref_length=0.0, rho=1.0):
    """Eigenvalues of the linearised hanging capsule (:func:`hanging_capsule_matrices`).

    State (x, beta, theta, x', beta', theta'), A = [[0, 1], [-M⁻¹K, -M⁻¹C]]. The x
    translation is a neutral zero pair (no force depends on x or x'); the other two
    pairs are the pendulum and the capsule's rocking (theta another zero pair when l = 0).
    The undamped natural frequencies solve det(K - omega² M) = 0.

    Parameters
    ----------
    As :func:`hanging_capsule_matrices`.

    Returns
    -------
    dict
        ``eigenvalues`` (6,) complex [1/s], sorted by (|Im|, Re); ``oscillatory``: those
        with Im > 0, sorted by Im; ``vectors``: their state eigenvectors (6, k);
        ``omega_undamped``: the nonzero roots omega [rad/s] of det(K - omega² M) = 0,
        ascending (complex where M⁻¹K has complex or negative eigenvalues); ``A`` (6, 6).
    """
    M, C, K = hanging_capsule_matrices(m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g,
                                       CN_alphadot, ref_length, rho)
    A = np.block([[np.zeros((3, 3)), np.eye(3)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    values, vectors = np.linalg.eig(A)
    order = sorted(range(6), key=lambda k: (round(abs(values[k].imag), 12), values[k].real))
    values, vectors = values[order], vectors[:, order]
    up = [k for k in range(6) if values[k].imag > 1e-12 * max(1.0, abs(values[k]))]
    up.sort(key=lambda k: values[k].imag)
    squares = scipy.linalg.eigvals(K, M)
    squares = squares[np.abs(squares) > 1e-12 * max(1.0, np.max(np.abs(squares)))]
    omega = np.sort_complex(np.sqrt(squares.astype(complex)))
    if np.all(np.abs(omega.imag) <= 1e-12 * np.abs(omega)):
        omega = np.sort(omega.real)
    return {"eigenvalues": values, "oscillatory": values[up], "vectors": vectors[:, up],
            "omega_undamped": omega, "A": A}


def hanging_capsule_derivative(y, m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g,
                               CN_alphadot=0.0, ref_length=0.0, rho=1.0):
    r"""Exact nonlinear planar equations of the hanging capsule: y' for one state.

    Coordinates s = (x, z, beta, theta) (capsule CG in N, D; riser angle; pitch).
    The canopy's velocity is r_C' = J s', its acceleration J s'' + J' s', with

        J = [[1, 0, L cos b, -l cos th],
             [0, 1, L sin b,  l sin th]]
        J' s' = (-L sin b b'² + l sin th th'²,  L cos b b'² + l cos th th'²)

    Lagrange's equations (d'Alembert's virtual work, the riser rigid and massless):

        [diag(m0, m0, 0, I_yy) + m1 JᵀJ] s'' = Jᵀ(F + m1 g d) + (0, m0 g, 0, 0)
                                               - m1 Jᵀ (J' s')

    d = (0, 1) the downward unit vector, F the canopy force (module text, section 2) with
    beta wrapped into (-pi, pi] (alpha = |beta| in the model's geometric law). The 4x4
    mass matrix is solved at each call.

    Parameters
    ----------
    y : array_like, shape (8,)
        (x, z, beta, theta, x', z', beta', theta') [m, rad, m/s, rad/s].
    m0, ..., rho
        As :func:`hanging_capsule_matrices`.

    Returns
    -------
    numpy.ndarray, shape (8,)
    """
    return _hanging_accelerations(y, m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g,
                                  CN_alphadot, ref_length, rho)[0]


def _hanging_accelerations(y, m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g,
                           CN_alphadot, ref_length, rho):
    """(y', riser tension [N]) of :func:`hanging_capsule_derivative`'s equations."""
    _, _, beta, theta, _, _, beta_dot, theta_dot = y
    sb, cb, st, ct = math.sin(beta), math.cos(beta), math.sin(theta), math.cos(theta)
    jac = np.array([[1.0, 0.0, L * cb, -l * ct], [0.0, 1.0, L * sb, l * st]])
    convective = np.array([-L * sb * beta_dot**2 + l * st * theta_dot**2,
                           L * cb * beta_dot**2 + l * ct * theta_dot**2])
    e, e_beta = np.array([sb, -cb]), np.array([cb, sb])
    c_normal = (CN_alpha * math.atan2(sb, cb)
                + _normal_damping(q_bar, CN_alphadot, ref_length, rho) * beta_dot)
    force = q_bar * S * (CA * e - c_normal * e_beta)
    canopy_load = force + np.array([0.0, m1 * g])
    mass = np.diag([m0, m0, 0.0, I_yy]) + m1 * jac.T @ jac
    rhs = jac.T @ (canopy_load - m1 * convective) + np.array([0.0, m0 * g, 0.0, 0.0])
    accel = np.linalg.solve(mass, rhs)
    # the canopy's Newton law along e: m1 a_C = F + m1 g d - T e
    tension = e @ (canopy_load - m1 * (jac @ accel + convective))
    return np.concatenate([y[4:], accel]), tension


def hanging_capsule_nonlinear(m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g, beta0,
                              theta0, t_eval, betadot0=0.0, thetadot0=0.0,
                              xdot0=0.0, zdot0=0.0, CN_alphadot=0.0, ref_length=0.0,
                              rho=1.0, rtol=1e-11, atol=1e-13):
    """Nonlinear planar integration of the hanging capsule (DOP853).

    Equations of :func:`hanging_capsule_derivative`. Starts with the CG at the origin
    moving at (xdot0, zdot0) (by default at rest relative to a steady descent; the
    prescribed force makes the motion independent of zdot0 but for z), the riser at
    beta0, the capsule at theta0, with rates betadot0, thetadot0.

    Parameters
    ----------
    m0, ..., g : float
        As :func:`hanging_capsule_matrices`.
    beta0, theta0 : float
        Initial riser angle and pitch [rad].
    t_eval : array_like
        Output times [s], from 0.
    betadot0, thetadot0 : float
        Initial rates [rad/s].
    xdot0, zdot0 : float
        Initial velocity of the CG, North and Down [m/s].
    CN_alphadot, ref_length, rho : float
        As :func:`hanging_capsule_matrices`.
    rtol, atol : float
        Tolerances.

    Returns
    -------
    dict
        ``t``; ``x_N``, ``z_D``, ``beta``, ``theta`` and their rates ``x_N_dot``,
        ``z_D_dot``, ``beta_dot``, ``theta_dot``; ``tension`` [N], the riser's pull
        T = e . (F + m1 g d - m1 a_C); ``canopy`` (n, 2) and ``attach`` (n, 2) positions
        (N, D) [m].
    """
    params = (m0, I_yy, m1, L, l, q_bar, S, CA, CN_alpha, g, CN_alphadot, ref_length, rho)
    t_eval = np.asarray(t_eval, dtype=float)
    y0 = [0.0, 0.0, beta0, theta0, xdot0, zdot0, betadot0, thetadot0]
    sol = solve_ivp(lambda _t, y: _hanging_accelerations(y, *params)[0],
                    (0.0, t_eval[-1]), y0, method="DOP853", t_eval=t_eval, rtol=rtol,
                    atol=atol)
    if not sol.success:
        raise RuntimeError(sol.message)
    x, z, beta, theta = sol.y[:4]
    attach = np.stack([x - l * np.sin(theta), z - l * np.cos(theta)], axis=1)
    canopy = attach + L * np.stack([np.sin(beta), -np.cos(beta)], axis=1)
    names = ("x_N", "z_D", "beta", "theta", "x_N_dot", "z_D_dot", "beta_dot", "theta_dot")
    out = {"t": sol.t, **dict(zip(names, sol.y))}
    out["tension"] = np.array([_hanging_accelerations(y, *params)[1] for y in sol.y.T])
    out["attach"], out["canopy"] = attach, canopy
    return out


def point_capsule_pendulum(m0, m1, L, q_bar, S, CA, CN_alpha, t, beta0, betadot0=0.0,
                           CN_alphadot=0.0, ref_length=0.0, rho=1.0):
    r"""Closed form of the point capsule (l = 0) on a rigid riser, at any amplitude.

    Two point masses, capsule m0 and canopy m1, riser tension T. The relative
    acceleration rho'' = a_C - a_A (gravity cancels) along e_beta gives exactly

        L beta'' = F . e_beta / m1 = -(q S / m1)(C_Nalpha beta + D_N beta')

    a linear oscillator at any |beta| < pi: omega_n² = q S C_Nalpha / (m1 L),
    2 zeta omega_n = q S D_N / (m1 L), D_N = C_Nalphadot ell_ref/(2V), V = sqrt(2q/rho).
    Along e, rho'' . e = -L beta'² = F.e/m1 - T (1/m0 + 1/m1), so

        T = mu (q S C_A / m1 + L beta'²),   mu = m0 m1 / (m0 + m1)

    (= m0 g at rest in steady descent). With a = zeta omega_n, k = omega_n²:
    beta = e^{-a t}[beta0 cos(w_d t) + (beta0' + a beta0) sin(w_d t)/w_d],
    w_d = sqrt(k - a²) (underdamped; cosh/sinh or t when not).

    Parameters
    ----------
    m0, m1 : float
        Capsule and canopy masses [kg].
    L : float
        Riser length [m].
    q_bar, S, CA, CN_alpha : float
        Dynamic pressure [Pa], area [m²], C_A, C_Nalpha [1/rad].
    t : array_like
        Times [s].
    beta0, betadot0 : float
        Initial riser angle [rad] and rate [rad/s].
    CN_alphadot, ref_length, rho : float
        As :func:`hanging_capsule_matrices`.

    Returns
    -------
    dict
        ``beta``, ``beta_dot``, ``tension`` [N], ``omega_n`` [rad/s], ``zeta``.
    """
    t = np.asarray(t, dtype=float)
    k = q_bar * S * CN_alpha / (m1 * L)
    a = 0.5 * q_bar * S * _normal_damping(q_bar, CN_alphadot, ref_length, rho) / (m1 * L)
    kappa = a * a - k
    if kappa < 0:
        w = math.sqrt(-kappa)
        cos_part, sin_part = np.cos(w * t), np.sin(w * t) / w
        sin_rate = -w * np.sin(w * t)
    elif kappa > 0:
        w = math.sqrt(kappa)
        cos_part, sin_part = np.cosh(w * t), np.sinh(w * t) / w
        sin_rate = w * np.sinh(w * t)
    else:
        cos_part, sin_part, sin_rate = np.ones_like(t), t, np.zeros_like(t)
    decay = np.exp(-a * t)
    beta = decay * (beta0 * cos_part + (betadot0 + a * beta0) * sin_part)
    # d/dt of the bracket: beta0 sin_rate + (betadot0 + a beta0) cos_part
    beta_dot = -a * beta + decay * (beta0 * sin_rate + (betadot0 + a * beta0) * cos_part)
    mu = m0 * m1 / (m0 + m1)
    return {"beta": beta, "beta_dot": beta_dot,
            "tension": mu * (q_bar * S * CA / m1 + L * beta_dot**2),
            "omega_n": math.sqrt(k), "zeta": a / math.sqrt(k)}


# ==================================================== 3. the capsule's aerodynamics


def capsule_aerodynamics(v_body, omega_body, rho, S, d, table, Cmq):
    """The capsule's aerodynamic force and moment in body axes, in 3-D.

    The model of the module text, section 3.

    Parameters
    ----------
    v_body : array_like, shape (3,)
        Velocity relative to the air in body axes [m/s].
    omega_body : array_like, shape (3,)
        Body rates [rad/s].
    rho, S, d : float
        Density [kg/m³], reference area [m²] and length [m].
    table : array_like, shape (k, 4)
        Rows (alpha_T [rad], C_A, C_N, C_m), alpha_T increasing.
    Cmq : float
        Pitch damping derivative (Cmq < 0 damps).

    Returns
    -------
    (force, moment, alpha_T, q_bar)
        force [N] and moment about the CG [N m] in body axes, alpha_T [rad], q [Pa].
    """
    v = np.asarray(v_body, dtype=float)
    omega = np.asarray(omega_body, dtype=float)
    table = np.asarray(table, dtype=float)
    speed = float(np.linalg.norm(v))
    if speed == 0.0:
        return np.zeros(3), np.zeros(3), 0.0, 0.0
    z = np.array([0.0, 0.0, 1.0])
    q_bar = 0.5 * rho * speed * speed
    v_perp = v - v[2] * z
    lateral = float(np.linalg.norm(v_perp))
    alpha_t = math.atan2(lateral, v[2])
    ca, cn, cm = (float(np.interp(alpha_t, table[:, 0], table[:, k])) for k in (1, 2, 3))
    normal = v_perp / lateral if lateral > 0.0 else np.zeros(3)
    moment_axis = np.cross(v, z) / lateral if lateral > 0.0 else np.zeros(3)
    force = -q_bar * S * (ca * z + cn * normal)
    omega_perp = omega - omega[2] * z
    moment = q_bar * S * d * (cm * moment_axis + Cmq * d / (2.0 * speed) * omega_perp)
    return force, moment, alpha_t, q_bar


def free_capsule_planar(m, I_yy, S, d, table, Cmq, rho, g, state0, t_eval,
                        rtol=1e-11, atol=1e-12):
    """The free capsule (no canopy) in the North-Down plane, pitch only (DOP853).

    m (v_N', v_D') = (R F_b)_{N,D} + (0, m g),  theta' = q,  I_yy q' = M_y,
    R = Ry(theta), v_b = Rᵀ (v_N, 0, v_D), omega_b = (0, q, 0), F_b and M_b from
    :func:`capsule_aerodynamics` (3-D vectors, then the plane's components).

    Parameters
    ----------
    m, I_yy : float
        Mass [kg], pitch inertia about the CG [kg m²].
    S, d, table, Cmq, rho : float, array_like
        As :func:`capsule_aerodynamics`.
    g : float
        Gravity [m/s²].
    state0 : array_like, shape (6,)
        (x_N, z_D, v_N, v_D, theta, q) [m, m/s, rad, rad/s].
    t_eval : array_like
        Output times [s], from 0.
    rtol, atol : float
        Tolerances.

    Returns
    -------
    dict
        ``t``, ``x_N``, ``z_D``, ``v_N``, ``v_D``, ``theta``, ``q``; ``alpha`` the signed
        angle of attack atan2(v_bx, v_bz), ``alpha_T`` = |alpha| [rad]; ``speed`` [m/s];
        ``path_angle`` atan2(v_N, v_D), the velocity's angle from the downward vertical
        toward North [rad].
    """
    table = np.asarray(table, dtype=float)

    def rhs(_t, y):
        _, _, vn, vd, theta, q = y
        c, s = math.cos(theta), math.sin(theta)
        rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        force, moment, _, _ = capsule_aerodynamics(rot.T @ (vn, 0.0, vd), (0.0, q, 0.0),
                                                   rho, S, d, table, Cmq)
        f_ned = rot @ force
        return [vn, vd, f_ned[0] / m, f_ned[2] / m + g, q, moment[1] / I_yy]

    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), np.asarray(state0, float), method="DOP853",
                    t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(sol.message)
    out = {"t": sol.t, **dict(zip(("x_N", "z_D", "v_N", "v_D", "theta", "q"), sol.y))}
    v_bx = np.cos(out["theta"]) * out["v_N"] - np.sin(out["theta"]) * out["v_D"]
    v_bz = np.sin(out["theta"]) * out["v_N"] + np.cos(out["theta"]) * out["v_D"]
    out["alpha"] = np.arctan2(v_bx, v_bz)
    out["alpha_T"] = np.abs(out["alpha"])
    out["speed"] = np.hypot(out["v_N"], out["v_D"])
    out["path_angle"] = np.arctan2(out["v_N"], out["v_D"])
    return out


def terminal_speed_axial(m, g, rho, S, CA0):
    """Terminal speed heat shield first: weight = axial drag, V = sqrt(2 m g/(rho S C_A(0))).

    Parameters
    ----------
    m, g, rho, S : float
        Mass [kg], gravity [m/s²], density [kg/m³], area [m²].
    CA0 : float
        C_A at alpha_T = 0.

    Returns
    -------
    float
        [m/s].
    """
    return math.sqrt(2.0 * m * g / (rho * S * CA0))


def vertical_fall(m, g, rho, S, CA0, V0, t):
    """Closed-form fall heat shield first (alpha_T = 0, no rotation) from speed V0 down.

    m V' = m g - 1/2 rho S C_A V², V_t = :func:`terminal_speed_axial`, tau = g t/V_t:

        V0 <  V_t:  V = V_t tanh(tau + artanh(V0/V_t)),  z = (V_t²/g) ln(cosh(tau + c)/cosh c)
        V0 >  V_t:  V = V_t coth(tau + arcoth(V0/V_t)),  z = (V_t²/g) ln(sinh(tau + c)/sinh c)

    (z the distance fallen [m], c the artanh/arcoth term; V0 = V_t: V = V_t).

    Parameters
    ----------
    m, g, rho, S, CA0 : float
        As :func:`terminal_speed_axial`.
    V0 : float
        Initial descent speed [m/s], >= 0.
    t : array_like
        Times [s].

    Returns
    -------
    (V, z) : tuple of numpy.ndarray
        Descent speed [m/s] and distance fallen [m].
    """
    t = np.asarray(t, dtype=float)
    v_t = terminal_speed_axial(m, g, rho, S, CA0)
    tau, scale = g * t / v_t, v_t * v_t / g
    ratio = V0 / v_t
    if ratio < 1.0:
        c = math.atanh(ratio)
        return v_t * np.tanh(tau + c), scale * np.log(np.cosh(tau + c) / math.cosh(c))
    if ratio > 1.0:
        c = math.atanh(1.0 / ratio)
        return v_t / np.tanh(tau + c), scale * np.log(np.sinh(tau + c) / math.sinh(c))
    return np.full_like(t, v_t), v_t * t


def trim_angle(table):
    """The first statically stable trim of a table: C_m(alpha0) = 0, C_m falling.

    On the linear interpolant: the first row pair with C_m,i > 0 >= C_m,i+1 gives
    alpha0 = alpha_i + C_m,i (alpha_i+1 - alpha_i)/(C_m,i - C_m,i+1); 0 when C_m(0) = 0
    and the first segment falls.

    Parameters
    ----------
    table : array_like, shape (k, 4)
        Rows (alpha_T, C_A, C_N, C_m).

    Returns
    -------
    float
        alpha0 [rad].
    """
    table = np.asarray(table, dtype=float)
    alpha, cm = table[:, 0], table[:, 3]
    if cm[0] == 0.0 and cm[1] < 0.0:
        return 0.0
    for i in range(len(alpha) - 1):
        if cm[i] > 0.0 >= cm[i + 1]:
            return float(alpha[i] + cm[i] * (alpha[i + 1] - alpha[i]) / (cm[i] - cm[i + 1]))
    raise ValueError("no stable trim in the table")


def glide_speed(m, g, rho, S, CA, CN):
    """Steady glide speed at a trim alpha0 (C_m(alpha0) = 0, no rotation).

    The aerodynamic force balances the weight: q S sqrt(C_A² + C_N²) = m g, so

        V = sqrt(2 m g / (rho S sqrt(C_A² + C_N²)))

    with C_A, C_N the table's values at alpha0 (:func:`glide_angles` for the attitude).

    Parameters
    ----------
    m, g, rho, S : float
        Mass [kg], gravity [m/s²], density [kg/m³], area [m²].
    CA, CN : float
        Coefficients at the trim.

    Returns
    -------
    float
        [m/s].
    """
    return math.sqrt(2.0 * m * g / (rho * S * math.hypot(CA, CN)))


def glide_angles(alpha0, CA, CN):
    """Pitch and flight path of the steady planar glide at the signed trim angle alpha0.

    With alpha = +alpha0 (v_b = V(sin alpha0, 0, cos alpha0), n = x_b), F_b = -q S
    (C_N x_b + C_A z_b); R = Ry(theta) makes it point straight up when
    C_N cos theta + C_A sin theta = 0:

        theta = -atan2(C_N, C_A),   chi = alpha0 + theta

    chi the velocity's angle from the downward vertical toward North, v = V(sin chi, 0,
    cos chi). The mirrored glide (alpha = -alpha0) has -theta, -chi.

    Parameters
    ----------
    alpha0 : float
        Signed trim angle of attack [rad].
    CA, CN : float
        Coefficients at |alpha0|.

    Returns
    -------
    (theta, chi) : tuple of float
        [rad].
    """
    theta = -math.atan2(CN, CA)
    return theta, alpha0 + theta


def short_period(m, I_yy, S, d, rho, V, CA, CN_alpha, Cm_alpha, Cmq):
    r"""Linear pitch-plunge dynamics about the steady vertical descent heat shield first.

    Steady: v = (0, 0, V), theta = 0, alpha_T = 0 (weight = drag for a steady state).
    Perturbed in the plane: v = (u, 0, V + w), theta, q. To first order the signed
    angle of attack is alpha = u/V - theta, C_N = C_Nalpha alpha, C_m = C_malpha alpha,
    and (with q = 1/2 rho V², C_A flat at 0)

        m u'    = -q S [C_Nalpha alpha + C_A theta]        (normal force + tilted drag)
        I_yy q' = -q S d C_malpha alpha + q S d² Cmq q/(2V)
        theta'  = q
        m w'    = -rho V S C_A w                             (decoupled: -2g/V at steady)

    so, in x = (u, theta, q):

        A = [[-q S C_Nalpha/(m V),   -q S (C_A - C_Nalpha)/m,  0                     ],
             [ 0,                     0,                        1                     ],
             [-q S d C_malpha/(I V),  q S d C_malpha/I,        q S d² Cmq/(2 I V)    ]]

    With the flight-path angle gamma = u/V and alpha = gamma - theta:
    V gamma' = -(q S/m)(C_Nalpha - C_A) alpha - (q S C_A/m) gamma, the lift slope
    C_Nalpha - C_A and (q S C_A/m = g in steady descent) the weathercock term. The
    classical short-period approximation drops the gamma term (Z_alpha/V):

        alpha' = Z_alpha/V alpha - q,   Z_alpha/V = -q S (C_Nalpha - C_A)/(m V)
        q'     = M_alpha alpha + M_q q, M_alpha = -q S d C_malpha/I, M_q = q S d² Cmq/(2 I V)

    and the simplest estimate is omega = sqrt(q S d |C_malpha| / I_yy).

    Parameters
    ----------
    m, I_yy : float
        Mass [kg], pitch inertia [kg m²].
    S, d, rho, V : float
        Area [m²], reference length [m], density [kg/m³], descent speed [m/s].
    CA, CN_alpha, Cm_alpha, Cmq : float
        C_A(0), dC_N/dalpha_T, dC_m/dalpha_T (< 0 stable) [1/rad], Cmq.

    Returns
    -------
    dict
        ``A`` (3, 3) and its ``eigenvalues`` (sorted by Im); ``A2`` (2, 2), the classical
        (alpha, q) matrix, and ``eigenvalues2``; ``vertical`` = -rho V S C_A/m [1/s];
        ``omega_simple`` [rad/s].
    """
    qs = 0.5 * rho * V * V * S
    A = np.array([[-qs * CN_alpha / (m * V), -qs * (CA - CN_alpha) / m, 0.0],
                  [0.0, 0.0, 1.0],
                  [-qs * d * Cm_alpha / (I_yy * V), qs * d * Cm_alpha / I_yy,
                   qs * d * d * Cmq / (2.0 * I_yy * V)]])
    A2 = np.array([[-qs * (CN_alpha - CA) / (m * V), -1.0],
                   [-qs * d * Cm_alpha / I_yy, qs * d * d * Cmq / (2.0 * I_yy * V)]])
    by_imag = lambda values: values[np.argsort(values.imag, kind="stable")]  # noqa: E731
    return {"A": A, "eigenvalues": by_imag(np.linalg.eigvals(A)), "A2": A2,
            "eigenvalues2": by_imag(np.linalg.eigvals(A2)),
            "vertical": -rho * V * S * CA / m,
            "omega_simple": math.sqrt(qs * d * abs(Cm_alpha) / I_yy)}
