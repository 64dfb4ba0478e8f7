"""Equations of motion of the load and N canopy particles (SI, NED, flat Earth).

State x (6·(N+1) floats): for body b = 0 (capsule), 1..N (canopies) its position
r_b = x[6b:6b+3] and velocity v_b = x[6b+3:6b+6], NED [m, m/s]. Input u: the external
wind (N, E, D) [m/s].

Each canopy i carries its weight m_i·g and the aerodynamic force F_i
(:mod:`.aerodynamics`, with ρ and the wind at the canopy's own altitude); the capsule
carries its weight. Riser i joins the capsule to canopy i with tension T_i ≥ 0 along
e_i = d_i/|d_i|, d_i = r_i − r_0 (a canopy exactly on the attach point, d_i = 0, has no
direction: e_i is then taken vertical, up, and not turning)::

    m_i·a_i = m_i·g + F_i − T_i·e_i,     m_0·a_0 = m_0·g + Σ T_i·e_i

Riser models (``riser.model``):

``elastic`` (1)
    T_i = max(0, k·(|d_i| − ℓ_i) + c·(ḋ_i·e_i)) while |d_i| > ℓ_i, 0 when slack.
``rigid`` (0)
    |d_i| = ℓ_i, with the tensions solved from the constraint accelerations
    (Baumgarte-stabilised, g̈ + 2β·ġ + β²·g = 0 on g_i = ½(|d_i|² − ℓ_i²)): the N×N
    system Σ_j [δ_ij·|d_i|/m_i + (d_i·e_j)/m_0]·T_j = |ḋ_i|² + d_i·F_i/m_i
    + 2β·ġ_i + β²·g_i (gravity cancels). Tensions may come out negative (a rigid rod).
``locked`` (2)
    The appendices' "fixed system" (A–E): every body moves with the centre-of-mass
    acceleration a = (m·g + Σ F_i)/m; the riser tension is the axial part of the
    constraint force, T_i = e_i·(F_i + m_i·g − m_i·a).
"""

import math

import numpy as np

from .aerodynamics import canopy_force
from .atmosphere import density
from .jit import inline, kernel
from .parameters import G0, C, G
from .wind import wind_at
from .workspace import W, workspace

RIGID, ELASTIC, LOCKED = 0, 1, 2
#: Baumgarte rate of the rigid-riser constraint [1/s]: drift decays at this rate,
#: slow enough for RK4 steps up to 0.1 s to resolve it.
CONSTRAINT_RATE = 5.0


@inline
def norm3(a, b, c):
    """|(a, b, c)| without underflow or overflow of the squares (0, inf, NaN as they are)."""
    square = a * a + b * b + c * c
    if 1e-280 < square < 1e280:
        return math.sqrt(square)
    scale = max(abs(a), max(abs(b), abs(c)))
    if 0.0 < scale < math.inf:
        a, b, c = a / scale, b / scale, c / scale
        return scale * math.sqrt(a * a + b * b + c * c)
    return math.sqrt(square)


@inline
def canopy_loads(t, x, u, glob, chutes, tables, work):
    """External force on each canopy (aerodynamics + weight) and the riser geometry.

    Fills, per canopy i, the row work[i]: force [N], axis e_i, axis rate ė_i [1/s],
    length |d_i| [m], alpha [rad], q [Pa], rho [kg/m3] (see :mod:`.workspace`).
    """
    model = int(glob[G.atmosphere_model])
    for i in range(chutes.shape[0]):
        b = 6 * (i + 1)
        d0, d1, d2 = x[b] - x[0], x[b + 1] - x[1], x[b + 2] - x[2]
        w0, w1, w2 = x[b + 3] - x[3], x[b + 4] - x[4], x[b + 5] - x[5]
        dist = norm3(d0, d1, d2)
        work[i, W.length] = dist
        if dist == 0.0:
            # the canopy on the attach point: its direction is undefined; the limit
            # taken is the axis of an undisturbed descent (up), not turning
            work[i, W.axis_n], work[i, W.axis_e], work[i, W.axis_d] = 0.0, 0.0, -1.0
            work[i, W.rate_n] = work[i, W.rate_e] = work[i, W.rate_d] = 0.0
        else:
            e0, e1, e2 = d0 / dist, d1 / dist, d2 / dist
            radial = w0 * e0 + w1 * e1 + w2 * e2
            work[i, W.axis_n], work[i, W.axis_e], work[i, W.axis_d] = e0, e1, e2
            work[i, W.rate_n] = (w0 - radial * e0) / dist
            work[i, W.rate_e] = (w1 - radial * e1) / dist
            work[i, W.rate_d] = (w2 - radial * e2) / dist
        altitude = -x[b + 2]
        rho = density(model, altitude, glob[G.atmosphere_rho0],
                      glob[G.atmosphere_A], glob[G.atmosphere_B])
        work[i, W.rho] = rho
        an, ae, ad = wind_at(t, altitude, u, glob, tables)
        canopy_force(i, work, x[b + 3] - an, x[b + 4] - ae, x[b + 5] - ad, rho, glob, chutes,
                     tables)
        work[i, W.force_d] += chutes[i, C.mass] * G0


@inline
def _solve(a, b):
    """Solve a·x = b in place (b becomes x) by Gaussian elimination, partial pivoting.

    ``a`` is the n×n matrix stored row by row in a flat array.
    """
    n = b.shape[0]
    for k in range(n):
        p = k
        for r in range(k + 1, n):
            if abs(a[r * n + k]) > abs(a[p * n + k]):
                p = r
        if p != k:
            for c in range(n):
                a[k * n + c], a[p * n + c] = a[p * n + c], a[k * n + c]
            b[k], b[p] = b[p], b[k]
        for r in range(k + 1, n):
            m = a[r * n + k] / a[k * n + k]
            for c in range(k, n):
                a[r * n + c] -= m * a[k * n + c]
            b[r] -= m * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for c in range(k + 1, n):
            s -= a[k * n + c] * b[c]
        b[k] = s / a[k * n + k]


@inline
def riser_tensions(x, glob, chutes, work, acc, matrix):
    """Riser tensions T_i [N] into work[i, W.tension] (see the module text)."""
    n = chutes.shape[0]
    model = int(glob[G.riser_model])
    m0 = glob[G.capsule_mass]
    if model == ELASTIC:
        for i in range(n):
            stretch = work[i, W.length] - chutes[i, C.riser_length]
            if stretch <= 0.0:
                work[i, W.tension] = 0.0
                continue
            b = 6 * (i + 1)
            rate = ((x[b + 3] - x[3]) * work[i, W.axis_n] + (x[b + 4] - x[4]) * work[i, W.axis_e]
                    + (x[b + 5] - x[5]) * work[i, W.axis_d])
            work[i, W.tension] = max(0.0, chutes[i, C.riser_stiffness] * stretch
                                     + chutes[i, C.riser_damping] * rate)
    elif model == RIGID:
        beta = CONSTRAINT_RATE
        rhs_ = work[:, W.tension]
        for i in range(n):
            b = 6 * (i + 1)
            mi = chutes[i, C.mass]
            d0, d1, d2 = x[b] - x[0], x[b + 1] - x[1], x[b + 2] - x[2]
            w0, w1, w2 = x[b + 3] - x[3], x[b + 4] - x[4], x[b + 5] - x[5]
            gdot = d0 * w0 + d1 * w1 + d2 * w2
            # canopy minus capsule specific force: gravity cancels
            d_dot_f = (d0 * work[i, W.force_n] + d1 * work[i, W.force_e]
                       + d2 * work[i, W.force_d]) / mi - d2 * G0
            g = 0.5 * (work[i, W.length] ** 2 - chutes[i, C.riser_length] ** 2)
            rhs_[i] = (w0 * w0 + w1 * w1 + w2 * w2) + d_dot_f + 2.0 * beta * gdot \
                + beta * beta * g
            for k in range(n):
                dot = d0 * work[k, W.axis_n] + d1 * work[k, W.axis_e] + d2 * work[k, W.axis_d]
                matrix[i * n + k] = dot / m0 + (work[i, W.length] / mi if k == i else 0.0)
        _solve(matrix, rhs_)
    else:  # LOCKED
        total = m0
        sum_n, sum_e, sum_d = 0.0, 0.0, m0 * G0
        for i in range(n):
            total += chutes[i, C.mass]
            sum_n += work[i, W.force_n]
            sum_e += work[i, W.force_e]
            sum_d += work[i, W.force_d]
        for i in range(n):
            share = chutes[i, C.mass] / total
            work[i, W.tension] = (work[i, W.axis_n] * (work[i, W.force_n] - share * sum_n)
                                  + work[i, W.axis_e] * (work[i, W.force_e] - share * sum_e)
                                  + work[i, W.axis_d] * (work[i, W.force_d] - share * sum_d))


@inline
def accelerations(glob, chutes, work, acc):
    """Body accelerations acc[b] (b = 0 capsule, 1..N canopies) [m/s2]."""
    n = chutes.shape[0]
    m0 = glob[G.capsule_mass]
    if int(glob[G.riser_model]) == LOCKED:
        total = m0
        a0, a1, a2 = 0.0, 0.0, m0 * G0
        for i in range(n):
            total += chutes[i, C.mass]
            a0 += work[i, W.force_n]
            a1 += work[i, W.force_e]
            a2 += work[i, W.force_d]
        for b in range(n + 1):
            acc[b, 0], acc[b, 1], acc[b, 2] = a0 / total, a1 / total, a2 / total
        return
    a0, a1, a2 = 0.0, 0.0, G0
    for i in range(n):
        mi = chutes[i, C.mass]
        t = work[i, W.tension]
        e0, e1, e2 = work[i, W.axis_n], work[i, W.axis_e], work[i, W.axis_d]
        a0 += t * e0 / m0
        a1 += t * e1 / m0
        a2 += t * e2 / m0
        acc[i + 1, 0] = (work[i, W.force_n] - t * e0) / mi
        acc[i + 1, 1] = (work[i, W.force_e] - t * e1) / mi
        acc[i + 1, 2] = (work[i, W.force_d] - t * e2) / mi
    acc[0, 0], acc[0, 1], acc[0, 2] = a0, a1, a2


@inline
def evaluate(t, x, u, glob, chutes, tables, work, acc, matrix):
    """Loads, tensions and accelerations at (t, x, u), into the scratch arrays."""
    canopy_loads(t, x, u, glob, chutes, tables, work)
    riser_tensions(x, glob, chutes, work, acc, matrix)
    accelerations(glob, chutes, work, acc)


@inline
def rhs(t, x, u, glob, chutes, tables, xdot, work, acc, matrix):
    """The right-hand side ẋ = f(t, x, u), written into ``xdot`` (work, acc, matrix:
    scratch from :func:`.workspace.workspace`)."""
    evaluate(t, x, u, glob, chutes, tables, work, acc, matrix)
    for b in range(chutes.shape[0] + 1):
        for j in range(3):
            xdot[6 * b + j] = x[6 * b + 3 + j]
            xdot[6 * b + 3 + j] = acc[b, j]


@kernel
def rhs_kernel(t, x, u, glob, chutes, tables, xdot, work, acc, matrix):
    """:func:`rhs` compiled on its own, to be called from Python."""
    rhs(t, x, u, glob, chutes, tables, xdot, work, acc, matrix)


def f(t, x, u, params):
    """Pure right-hand side ``ẋ = f(t, x, u, params)`` (python-control style).

    Parameters
    ----------
    t : float
        Time [s].
    x : array_like, shape (6·(N+1),)
        State (see the module text).
    u : array_like, shape (3,)
        External wind (N, E, D) [m/s].
    params : Parameters
        The parameter set.

    Returns
    -------
    ndarray
        ẋ, a new array.
    """
    glob, chutes, tables = params.packed
    n = chutes.shape[0]
    xdot = np.empty(6 * (n + 1))
    rhs_kernel(float(t), np.ascontiguousarray(x, dtype=float),
               np.ascontiguousarray(u, dtype=float), glob, chutes, tables, xdot, *workspace(n))
    return xdot
