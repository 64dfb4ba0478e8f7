"""The capsule as a rigid body (``capsule.model = rigid``): attitude, attach points, a
harness, its own aerodynamics and the external loads (SI, NED, flat Earth).

Body axes: at zero attitude x North, y East, z Down; the symmetry axis is body z, the
heat shield at +z, the apex and the attach points at −z. The attitude is the unit
quaternion q = (w, x, y, z) with v_ned = R(q)·v_body (:mod:`.layout`), integrated as

    q̇ = ½·q ⊗ (0, ω),   I·ω̇ = M − ω × (I·ω)

with ω = (p, q, r) the body rates, I the inertia tensor about the CG (body axes) and M
the moment about the CG (body axes). R is computed from q/|q| (the quadratic form
divided by |q|²), so the integrator's drift of |q| never shows in the attitude. The
capsule's translation is m_0·a_0 = m_0·g + Σ F_k + F_aero + F_ext.

**Attach points** ρ_k (``capsule.attach`` row k, body axes from the CG): riser i ends
at r_0 + R·ρ_k (k = ``chute[i].attach``; 0: the CG), moving at v_0 + ω_n × R·ρ_k
(ω_n = R·ω). Its tension T_i·e_i acts there: a force on the CG and the moment
ρ_k × Rᵀ·(T_i·e_i).

**Harness** (``harness.legs`` = L ≥ 2): a confluence, a point mass m_c
(``confluence_mass``) at r_c, is joined to attach points 1..L by elastic legs,
T_k = max(0, k_l·(|d_k| − ℓ_l) + c_l·ḋ_k·u_k) while taut, d_k = r_c − r_A,k,
u_k = d_k/|d_k|; every riser ends at the confluence. So

    m_c·a_c = m_c·g + Σ_i T_i·e_i − Σ_k T_k·u_k,   the capsule takes T_k·u_k at A_k.

The confluence is a body of its own rather than massless: a massless one would be the
root of its force balance, with the legs' dampers an implicit equation in its velocity.
Its mass adds m_c to the system's (``Parameters.total_mass``) and one fast mode, its
bounce on the legs, ω² ≈ L·k_l/m_c, that the integrator's step follows
(:func:`.parameters.riser_rates`).

**Aerodynamics** (``capsule.aero_table`` rows (α_T, C_A, C_N, C_m), ``aero_ref_area``
S, ``aero_ref_length`` d, ``aero_Cmq``): v_b = Rᵀ·(v_0 − w) the velocity relative to
the air at the capsule's altitude, V = |v_b|, q̄ = ½ρV², the total angle of attack
cos α_T = v_b·ẑ/V (heat shield first: 0), and with n̂ = v_⊥/|v_⊥|, v_⊥ = v_b − (v_b·ẑ)ẑ,
â = (v_b × ẑ)/|v_b × ẑ|:

    F_b = −q̄·S·(C_A·ẑ + C_N·n̂),   M_b = q̄·S·d·(C_m·â + Cmq·(d/2V)·ω_⊥)

C_A along −z (a drag at α_T = 0), C_N normal to z away from the side the air comes
from, C_m positive where it increases α_T (a turn about â does), ω_⊥ = ω − (ω·ẑ)ẑ. At
α_T = 0 or π, n̂ and â are undefined and C_N, C_m vanish for any table of a symmetric
body; the model then takes them as 0. The output ``capsule.drag`` is −F·v/V.

**External loads** (inputs): a force at the CG (NED) and a moment (body axes).

**Rigid risers** keep |r_i − P_i| = ℓ_i for the lower end P_i (attach point or
confluence), whose acceleration is affine in the tensions: for an attach point
a_P = b + Σ_j T_j·(e_j/m_0 + (I_n⁻¹·(ρ_j × e_j)) × ρ_i), b = g + F_o/m_0 + α_o × ρ_i
+ ω_n × (ω_n × ρ_i) (F_o, α_o: the capsule's acceleration from everything but the
risers; I_n = R·I·Rᵀ); for the confluence a_P = g + (Σ_j T_j·e_j − Σ_k T_k·u_k)/m_c.
The N×N system of :mod:`.dynamics` follows with these.
"""

import math

from .air_mass import has_air_mass, solve3
from .atmosphere import density
from .choices import CapsuleModel
from .jit import inline, kernel
from .layout import FORCE_INPUT, MOMENT_INPUT, N_INPUTS, Q, S, attitude_start, body
from .parameters import C, G
from .tables import ATTACH, CAPSULE_AERO, count_rows, interpolate
from .wind import wind_at
from .workspace import A, W


@inline
def is_rigid(glob):
    """Whether the capsule is a rigid body."""
    return int(glob[G.capsule_model]) == CapsuleModel.RIGID


@inline
def harness_legs(glob):
    """The number of harness legs (0: none)."""
    return int(glob[G.harness_legs])


@kernel
def dcm(w, x, y, z):
    """R(q) of the quaternion (w, x, y, z), normalised: nine floats, row by row."""
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return (1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y),
            s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x),
            s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y))


@kernel
def _rotate(R, a, b, c):
    """R·(a, b, c)."""
    return (R[0] * a + R[1] * b + R[2] * c, R[3] * a + R[4] * b + R[5] * c,
            R[6] * a + R[7] * b + R[8] * c)


@kernel
def _rotate_back(R, a, b, c):
    """Rᵀ·(a, b, c)."""
    return (R[0] * a + R[3] * b + R[6] * c, R[1] * a + R[4] * b + R[7] * c,
            R[2] * a + R[5] * b + R[8] * c)


@kernel
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def _attitude(X, r, n, glob):
    """R (nine floats) and the body rates (p, q, r) of the capsule in row r of X."""
    at = attitude_start(n, harness_legs(glob) > 0)
    R = dcm(X[r, at + Q.quat_w], X[r, at + Q.quat_x], X[r, at + Q.quat_y],
            X[r, at + Q.quat_z])
    return R, X[r, at + Q.p], X[r, at + Q.q], X[r, at + Q.r]


@kernel
def _inertia_solve(glob, b0, b1, b2):
    """I⁻¹·b, body axes (I = [[Ixx, −Ixy, −Ixz], [−Ixy, Iyy, −Iyz], [−Ixz, −Iyz, Izz]])."""
    return solve3(glob[G.capsule_inertia_xx], -glob[G.capsule_inertia_xy],
                  -glob[G.capsule_inertia_xz], glob[G.capsule_inertia_yy],
                  -glob[G.capsule_inertia_yz], glob[G.capsule_inertia_zz], b0, b1, b2)


@kernel
def _inertia_times(glob, w0, w1, w2):
    """I·ω, body axes."""
    return (glob[G.capsule_inertia_xx] * w0 - glob[G.capsule_inertia_xy] * w1
            - glob[G.capsule_inertia_xz] * w2,
            -glob[G.capsule_inertia_xy] * w0 + glob[G.capsule_inertia_yy] * w1
            - glob[G.capsule_inertia_yz] * w2,
            -glob[G.capsule_inertia_xz] * w0 - glob[G.capsule_inertia_yz] * w1
            + glob[G.capsule_inertia_zz] * w2)


@inline
def relative(X, r, i, glob, work):
    """Canopy i's position and velocity relative to its riser's lower end, in row r of
    X: the capsule's CG, or for a rigid capsule the attach point or the confluence
    (work[i, W.end_*], from :func:`capsule_loads`)."""
    b = body(i + 1)
    if is_rigid(glob):
        return (X[r, b + S.r_n] - work[i, W.end_n], X[r, b + S.r_e] - work[i, W.end_e],
                X[r, b + S.r_d] - work[i, W.end_d], X[r, b + S.v_n] - work[i, W.end_vn],
                X[r, b + S.v_e] - work[i, W.end_ve], X[r, b + S.v_d] - work[i, W.end_vd])
    return (X[r, b + S.r_n] - X[r, S.r_n], X[r, b + S.r_e] - X[r, S.r_e],
            X[r, b + S.r_d] - X[r, S.r_d], X[r, b + S.v_n] - X[r, S.v_n],
            X[r, b + S.v_e] - X[r, S.v_e], X[r, b + S.v_d] - X[r, S.v_d])


@kernel
def _attach_point(tables, k, R):
    """Attach point k's offset from the CG in NED, R·ρ_k (0 for k = 0, the CG)."""
    if k == 0:
        return 0.0, 0.0, 0.0
    return _rotate(R, tables[ATTACH, k - 1, 0], tables[ATTACH, k - 1, 1],
                   tables[ATTACH, k - 1, 2])


@kernel
def capsule_loads(t, X, r, u, glob, chutes, tables, work, acc):
    """Before the canopies' loads: each riser's lower end into work[i, W.end_*], the
    harness legs' tensions, and the capsule's own loads (aerodynamics and the external
    force and moment) into the rows of acc after the bodies (:data:`.workspace.A`)."""
    n = chutes.shape[0]
    extra = n + 1
    R, p, q, rr = _attitude(X, r, n, glob)
    wn0, wn1, wn2 = _rotate(R, p, q, rr)   # ω in NED
    x0, x1, x2 = X[r, S.r_n], X[r, S.r_e], X[r, S.r_d]
    v0, v1, v2 = X[r, S.v_n], X[r, S.v_e], X[r, S.v_d]
    legs = harness_legs(glob)
    for j in range(3):
        acc[extra + A.legs1, j] = 0.0
        acc[extra + A.legs2, j] = 0.0
        acc[extra + A.legs3, j] = 0.0
    if legs > 0:
        c = body(n + 1)
        for i in range(n):
            work[i, W.end_n], work[i, W.end_e], work[i, W.end_d] = (
                X[r, c + S.r_n], X[r, c + S.r_e], X[r, c + S.r_d])
            work[i, W.end_vn], work[i, W.end_ve], work[i, W.end_vd] = (
                X[r, c + S.v_n], X[r, c + S.v_e], X[r, c + S.v_d])
        for k in range(legs):
            a0, a1, a2 = _attach_point(tables, k + 1, R)
            av0, av1, av2 = _cross(wn0, wn1, wn2, a0, a1, a2)
            d0 = X[r, c + S.r_n] - x0 - a0
            d1 = X[r, c + S.r_e] - x1 - a1
            d2 = X[r, c + S.r_d] - x2 - a2
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            stretch = length - glob[G.harness_leg_length]
            tension = 0.0
            if stretch > 0.0:
                rate = ((X[r, c + S.v_n] - v0 - av0) * d0 + (X[r, c + S.v_e] - v1 - av1) * d1
                        + (X[r, c + S.v_d] - v2 - av2) * d2) / length
                tension = max(0.0, glob[G.harness_leg_stiffness] * stretch
                              + glob[G.harness_leg_damping] * rate)
            acc[extra + A.legs1 + k // 3, k % 3] = tension
            # the leg's pull on the capsule at its attach point, NED (0 when slack):
            # capsule_accelerations turns it into body axes, the tensions read it
            scale = tension / length if tension > 0.0 else 0.0
            acc[extra + A.attach1 + k, 0] = scale * d0
            acc[extra + A.attach1 + k, 1] = scale * d1
            acc[extra + A.attach1 + k, 2] = scale * d2
    else:
        for i in range(n):
            a0, a1, a2 = _attach_point(tables, int(chutes[i, C.attach]), R)
            av0, av1, av2 = _cross(wn0, wn1, wn2, a0, a1, a2)
            work[i, W.end_n], work[i, W.end_e], work[i, W.end_d] = x0 + a0, x1 + a1, x2 + a2
            work[i, W.end_vn], work[i, W.end_ve], work[i, W.end_vd] = (v0 + av0, v1 + av1,
                                                                       v2 + av2)
    # the capsule's own loads: external force (NED) and moment (body)
    f0, f1, f2, m0, m1, m2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if u.shape[0] >= N_INPUTS:   # (a caller may give the wind alone)
        f0, f1, f2 = u[FORCE_INPUT], u[FORCE_INPUT + 1], u[FORCE_INPUT + 2]
        m0, m1, m2 = u[MOMENT_INPUT], u[MOMENT_INPUT + 1], u[MOMENT_INPUT + 2]
    rows = count_rows(tables, CAPSULE_AERO)
    if rows > 0:
        fa0, fa1, fa2, ma0, ma1, ma2, alpha_total, drag = _aerodynamics(
            t, X, r, u, glob, tables, rows, R, p, q, rr)
        f0, f1, f2 = f0 + fa0, f1 + fa1, f2 + fa2
        m0, m1, m2 = m0 + ma0, m1 + ma1, m2 + ma2
    else:
        alpha_total, drag = _flow_angle(t, X, r, u, glob, tables, R)
    acc[extra + A.load_force, 0], acc[extra + A.load_force, 1] = f0, f1
    acc[extra + A.load_force, 2] = f2
    acc[extra + A.load_moment, 0], acc[extra + A.load_moment, 1] = m0, m1
    acc[extra + A.load_moment, 2] = m2
    acc[extra + A.aero, 0], acc[extra + A.aero, 1], acc[extra + A.aero, 2] = (alpha_total,
                                                                              drag, 0.0)


@kernel
def _air_velocity(t, X, r, u, glob, tables, R):
    """The capsule's velocity relative to the air, body axes."""
    w0, w1, w2 = wind_at(t, -X[r, S.r_d], u, glob, tables)
    return _rotate_back(R, X[r, S.v_n] - w0, X[r, S.v_e] - w1, X[r, S.v_d] - w2)


@kernel
def _flow_angle(t, X, r, u, glob, tables, R):
    """α_T [rad] of the capsule (0 at rest relative to the air) and no drag."""
    b0, b1, b2 = _air_velocity(t, X, r, u, glob, tables, R)
    return math.atan2(math.sqrt(b0 * b0 + b1 * b1), b2) if b0 or b1 or b2 else 0.0, 0.0


@kernel
def _aerodynamics(t, X, r, u, glob, tables, rows, R, p, q, rr):
    """The capsule's aerodynamic force (NED) and moment (body), α_T and the drag
    (see the module text)."""
    b0, b1, b2 = _air_velocity(t, X, r, u, glob, tables, R)
    speed2 = b0 * b0 + b1 * b1 + b2 * b2
    if speed2 == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    speed = math.sqrt(speed2)
    side = math.sqrt(b0 * b0 + b1 * b1)
    alpha = math.atan2(side, b2)
    rho = density(int(glob[G.atmosphere_model]), -X[r, S.r_d], glob[G.atmosphere_rho0],
                  glob[G.atmosphere_A], glob[G.atmosphere_B])
    qs = 0.5 * rho * speed2 * glob[G.capsule_aero_ref_area]
    d = glob[G.capsule_aero_ref_length]
    ca = interpolate(tables, CAPSULE_AERO, rows, alpha, 1)
    cn = interpolate(tables, CAPSULE_AERO, rows, alpha, 2)
    cm = interpolate(tables, CAPSULE_AERO, rows, alpha, 3)
    fb0, fb1, fb2 = 0.0, 0.0, -qs * ca
    mb0, mb1 = 0.0, 0.0
    if side > 0.0:
        n0, n1 = b0 / side, b1 / side              # n̂ = v_⊥/|v_⊥|
        fb0, fb1 = -qs * cn * n0, -qs * cn * n1
        mb0, mb1 = qs * d * cm * n1, -qs * d * cm * n0   # â = v_b × ẑ/|…| = (n1, −n0, 0)
    damping = qs * d * glob[G.capsule_aero_Cmq] * d / (2.0 * speed)
    mb0 += damping * p
    mb1 += damping * q
    f0, f1, f2 = _rotate(R, fb0, fb1, fb2)
    drag = -(fb0 * b0 + fb1 * b1 + fb2 * b2) / speed
    return f0, f1, f2, mb0, mb1, 0.0, alpha, drag


@kernel
def capsule_accelerations(glob, chutes, tables, work, acc, X, r):
    """The capsule's acceleration acc[0] and angular acceleration (body axes), the
    confluence's, and each attach point's load (body axes), from the riser tensions
    in work and the loads of :func:`capsule_loads`; air-mass couples as the point
    capsule takes them."""
    n = chutes.shape[0]
    extra = n + 1
    R, p, q, rr = _attitude(X, r, n, glob)
    mass = glob[G.capsule_mass]
    f0, f1, f2 = (acc[extra + A.load_force, 0], acc[extra + A.load_force, 1],
                  acc[extra + A.load_force, 2])
    m0, m1, m2 = (acc[extra + A.load_moment, 0], acc[extra + A.load_moment, 1],
                  acc[extra + A.load_moment, 2])
    legs = harness_legs(glob)
    for k in range(legs, 8):   # (a harness's legs hold their pull, NED: below)
        for j in range(3):
            acc[extra + A.attach1 + k, j] = 0.0
    for i in range(n):   # the air-mass couples (the capsule takes −F_couple)
        if has_air_mass(chutes, i):
            f0 -= work[i, W.couple_n]
            f1 -= work[i, W.couple_e]
            f2 -= work[i, W.couple_d]
    if legs > 0:
        c0, c1, c2 = 0.0, 0.0, glob[G.harness_confluence_mass] * glob[G.environment_gravity]
        for i in range(n):
            t = work[i, W.tension]
            c0 += t * work[i, W.axis_n]
            c1 += t * work[i, W.axis_e]
            c2 += t * work[i, W.axis_d]
        for k in range(legs):   # each leg's pull on the capsule, NED (capsule_loads)
            l0, l1, l2 = (acc[extra + A.attach1 + k, 0], acc[extra + A.attach1 + k, 1],
                          acc[extra + A.attach1 + k, 2])
            if l0 == 0.0 and l1 == 0.0 and l2 == 0.0:   # slack: 0 in body axes too
                continue
            c0, c1, c2 = c0 - l0, c1 - l1, c2 - l2
            f0, f1, f2 = f0 + l0, f1 + l1, f2 + l2
            lb0, lb1, lb2 = _rotate_back(R, l0, l1, l2)   # the row now in body axes
            acc[extra + A.attach1 + k, 0] = lb0
            acc[extra + A.attach1 + k, 1] = lb1
            acc[extra + A.attach1 + k, 2] = lb2
            t0, t1, t2 = _cross(tables[ATTACH, k, 0], tables[ATTACH, k, 1],
                                tables[ATTACH, k, 2], lb0, lb1, lb2)
            m0, m1, m2 = m0 + t0, m1 + t1, m2 + t2
        inverse = 1.0 / glob[G.harness_confluence_mass]
        acc[extra + A.confluence, 0] = c0 * inverse
        acc[extra + A.confluence, 1] = c1 * inverse
        acc[extra + A.confluence, 2] = c2 * inverse
    else:
        for k in range(8):
            for j in range(3):
                acc[extra + A.attach1 + k, j] = 0.0
        for i in range(n):
            t = work[i, W.tension]
            l0, l1, l2 = t * work[i, W.axis_n], t * work[i, W.axis_e], t * work[i, W.axis_d]
            f0, f1, f2 = f0 + l0, f1 + l1, f2 + l2
            k = int(chutes[i, C.attach])
            if k == 0:
                continue
            lb0, lb1, lb2 = _rotate_back(R, l0, l1, l2)
            acc[extra + A.attach1 + k - 1, 0] += lb0
            acc[extra + A.attach1 + k - 1, 1] += lb1
            acc[extra + A.attach1 + k - 1, 2] += lb2
            t0, t1, t2 = _cross(tables[ATTACH, k - 1, 0], tables[ATTACH, k - 1, 1],
                                tables[ATTACH, k - 1, 2], lb0, lb1, lb2)
            m0, m1, m2 = m0 + t0, m1 + t1, m2 + t2
    acc[0, 0] = f0 / mass
    acc[0, 1] = f1 / mass
    acc[0, 2] = glob[G.environment_gravity] + f2 / mass
    h0, h1, h2 = _inertia_times(glob, p, q, rr)
    g0, g1, g2 = _cross(p, q, rr, h0, h1, h2)
    w0, w1, w2 = _inertia_solve(glob, m0 - g0, m1 - g1, m2 - g2)
    acc[extra + A.angular, 0], acc[extra + A.angular, 1] = w0, w1
    acc[extra + A.angular, 2] = w2


@kernel
def rigid_capsule_tensions(X, r, glob, chutes, tables, work, acc, matrix):
    """Inextensible risers ending at a rigid capsule's attach points or at the
    confluence: the linear system of the tensions that keep every |d_i| = ℓ_i
    (Baumgarte-stabilised, the constraint of :mod:`.dynamics`, with the lower ends'
    accelerations of the module text), into ``matrix`` and work[:, W.tension]."""
    n = chutes.shape[0]
    extra = n + 1
    beta = 5.0   # dynamics.CONSTRAINT_RATE
    R, p, q, rr = _attitude(X, r, n, glob)
    wn0, wn1, wn2 = _rotate(R, p, q, rr)
    legs = harness_legs(glob)
    gravity = glob[G.environment_gravity]
    b0, b1, b2 = 0.0, 0.0, gravity
    fo0, fo1, fo2, ao0, ao1, ao2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    ri0, ri1, ri2 = 0.0, 0.0, 0.0
    if legs > 0:
        mobility = 1.0 / glob[G.harness_confluence_mass]
        for k in range(legs):   # the legs pull the confluence toward the capsule
            b0 -= mobility * acc[extra + A.attach1 + k, 0]
            b1 -= mobility * acc[extra + A.attach1 + k, 1]
            b2 -= mobility * acc[extra + A.attach1 + k, 2]
    else:
        mobility = 1.0 / glob[G.capsule_mass]
        # the capsule's accelerations from everything but the risers
        fo0, fo1, fo2 = (acc[extra + A.load_force, 0], acc[extra + A.load_force, 1],
                         acc[extra + A.load_force, 2])
        for i in range(n):   # the capsule takes −Σ F_couple of the canopies' air masses
            if has_air_mass(chutes, i):
                fo0 -= work[i, W.couple_n]
                fo1 -= work[i, W.couple_e]
                fo2 -= work[i, W.couple_d]
        h0, h1, h2 = _inertia_times(glob, p, q, rr)
        g0, g1, g2 = _cross(p, q, rr, h0, h1, h2)
        ab0, ab1, ab2 = _inertia_solve(glob, acc[extra + A.load_moment, 0] - g0,
                                       acc[extra + A.load_moment, 1] - g1,
                                       acc[extra + A.load_moment, 2] - g2)
        ao0, ao1, ao2 = _rotate(R, ab0, ab1, ab2)
    for i in range(n):
        mi = chutes[i, C.mass]
        if has_air_mass(chutes, i):
            mi = mi + work[i, W.air_axial]
        d0, d1, d2, w0, w1, w2 = relative(X, r, i, glob, work)
        if legs == 0:   # the attach point's acceleration without the risers
            ri0, ri1, ri2 = _attach_point(tables, int(chutes[i, C.attach]), R)
            s0, s1, s2 = _cross(ao0, ao1, ao2, ri0, ri1, ri2)
            u0, u1, u2 = _cross(wn0, wn1, wn2, ri0, ri1, ri2)
            v0, v1, v2 = _cross(wn0, wn1, wn2, u0, u1, u2)
            b0 = fo0 * mobility + s0 + v0
            b1 = fo1 * mobility + s1 + v1
            b2 = gravity + fo2 * mobility + s2 + v2
        gdot = d0 * w0 + d1 * w1 + d2 * w2
        g = 0.5 * (work[i, W.length] ** 2 - chutes[i, C.riser_length] ** 2)
        work[i, W.tension] = (w0 * w0 + w1 * w1 + w2 * w2) + (
            d0 * work[i, W.force_n] + d1 * work[i, W.force_e] + d2 * work[i, W.force_d]) / mi \
            - (d0 * b0 + d1 * b1 + d2 * b2) + 2.0 * beta * gdot + beta * beta * g
        for k in range(n):
            e0, e1, e2 = work[k, W.axis_n], work[k, W.axis_e], work[k, W.axis_d]
            entry = (d0 * e0 + d1 * e1 + d2 * e2) * mobility
            if legs == 0:   # the turn the riser k gives the capsule moves attach point i
                rk0, rk1, rk2 = _attach_point(tables, int(chutes[k, C.attach]), R)
                t0, t1, t2 = _cross(rk0, rk1, rk2, e0, e1, e2)
                tb0, tb1, tb2 = _rotate_back(R, t0, t1, t2)
                ib0, ib1, ib2 = _inertia_solve(glob, tb0, tb1, tb2)
                in0, in1, in2 = _rotate(R, ib0, ib1, ib2)
                z0, z1, z2 = _cross(in0, in1, in2, ri0, ri1, ri2)
                entry += d0 * z0 + d1 * z1 + d2 * z2
            matrix[i * n + k] = entry + (work[i, W.length] / mi if k == i else 0.0)


@kernel
def attitude_rates(X, r, Y, out, n, glob, acc):
    """The attitude's derivative at X[r] into row ``out`` of Y: q̇ = ½·q ⊗ (0, ω) and
    ω̇."""
    at = attitude_start(n, harness_legs(glob) > 0)
    w, x, y, z = (X[r, at + Q.quat_w], X[r, at + Q.quat_x], X[r, at + Q.quat_y],
                  X[r, at + Q.quat_z])
    p, q, rr = X[r, at + Q.p], X[r, at + Q.q], X[r, at + Q.r]
    Y[out, at + Q.quat_w] = 0.5 * (-x * p - y * q - z * rr)
    Y[out, at + Q.quat_x] = 0.5 * (w * p + y * rr - z * q)
    Y[out, at + Q.quat_y] = 0.5 * (w * q + z * p - x * rr)
    Y[out, at + Q.quat_z] = 0.5 * (w * rr + x * q - y * p)
    for j in range(3):
        Y[out, at + Q.p + j] = acc[n + 1 + A.angular, j]


@kernel
def euler_angles(X, r, n, glob):
    """(φ, θ, ψ) 3-2-1 Euler angles [rad] and the tilt of body −z from the vertical of
    the capsule in row r of X."""
    R, _, _, _ = _attitude(X, r, n, glob)
    return euler_of(R)


@kernel
def euler_of(R):
    """(φ, θ, ψ) 3-2-1 Euler angles [rad] of R (nine floats, row by row, body to NED) and
    the tilt of body −z from the vertical."""
    pitch = math.asin(max(-1.0, min(1.0, -R[6])))
    return (math.atan2(R[7], R[8]), pitch, math.atan2(R[3], R[0]),
            math.atan2(math.sqrt(R[2] * R[2] + R[5] * R[5]), R[8]))
