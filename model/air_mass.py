"""Enclosed and added (apparent) air mass of a canopy (SI, NED).

A canopy accelerating through the air accelerates air with it: the air inside it
(``chute[i].enclosed_volume`` V_i, carried along: inertia ρV_i, its weight carried by
the surrounding air's pressure, so no net weight) and the air around it that the
motion sets moving (the added volumes V_A along the riser axis e and V_N normal to
it). With ρ the density at the canopy and v = v_i − w its velocity relative to the air,
the air's momentum is P = M·v with the air-mass tensor

    M = m_N·I + (m_A − m_N)·e·eᵀ,   m_A = ρ·(V_i + V_A),   m_N = ρ·(V_i + V_N)

(the enclosed air moves with the canopy in every direction; the added masses are the
potential-flow tensor of a body symmetric about e: Lamb, *Hydrodynamics*, §§ 121–124;
for parachutes Cockrell, *The Aerodynamics of Parachutes*, AGARDograph 295, ch. 6,
and Ibrahim, *J. Aircraft* 2 (1965) 110). The enclosed air counts relative to the
air too: in air that accelerates, the pressure gradient driving it acts on the
enclosed air as on the air it replaces.

The air acts on the canopy with −dP/dt and, because M turns with the riser, with a
couple (the Munk moment of a body whose orientation is its riser's): from the air's
kinetic energy T = ½·vᵀ·M·v, which depends on the riser vector d = r_i − r_0 through
e = d/|d|, Lagrange's equations give the force ∂T/∂d on the canopy and −∂T/∂d on the
capsule,

    F_couple = ∂T/∂d = (m_A − m_N)·(e·v)·(v − (e·v)·e)/|d|.

So, with a_i the canopy's acceleration,

    F_air = −dP/dt + F_couple = −M·a_i + [M·ẇ − Ṁ·v + F_couple],
    Ṁ·v = (ρ̇/ρ)·M·v + (m_A − m_N)·((e·v)·ė + (ė·v)·e),

where ρ̇ = (dρ/dh)·ḣ_i along the canopy's path, ẇ = (∂w/∂h)·ḣ_i the acceleration of
the air the canopy passes through (the altitude profile; wind that steps in time —
the step shear, a changed wind input — acts through the aerodynamics only, its
impulse on the air mass is not applied) and ė the riser axis rate. The bracket is
what :func:`air_force` returns; −M·a_i joins the canopy's own inertia. While the
canopy inflates or is reefed (:mod:`.reefing`), its volumes are the full canopy's
scaled by s = σ^{3/2}, σ = S/S0 its area ratio (size³ against size²), and Ṁ also
carries ṡ: Ṁ·v = (ρ̇/ρ + ṡ/s)·M·v + …, the momentum given to the air the opening
canopy takes in (the added-mass share of the opening load):

    (m_i·I + M)·a_i = m_i·g + F_aero + [M·ẇ − Ṁ·v + F_couple] − T_i·e,

and (m_i·I + M)⁻¹·x = [x − (m_A − m_N)/(m_i + m_A)·(e·x)·e]/(m_i + m_N)
(:func:`apply_inverse`).

The pendulum (case 6's system: the canopies merged, mass m_B, on a rigid riser of
length L above a load m_L, geometric aerodynamics at fixed q, Q = q·S), linear in the
swing angle θ, the load's horizontal velocity u relative to the air, in a vertical
descent at V with the axial force carrying the weight. Relative to the load the canopy
accelerates by L·θ̈ = ẍ_c − u̇; the load is pulled by the riser's horizontal part,
m_L·u̇ = m_L·g·θ (+ the couple's reaction); the canopy by its axial force (the weight
(m_L + m_B)·g) tilted by θ, the riser (−m_L·g·θ), the normal force −Q·(C_Nα·θ +
C_Nα̇·D0/(2V∞)·θ̇) and the air. With V_A = V_N the tensor does not turn: the air adds
−m_a·ẍ_c (m_a = ρ·(V_i + V_N)), so

    (m_B + m_a)·ẍ_c = m_B·g·θ − Q·(C_Nα·θ + C_Nα̇·D0/(2V∞)·θ̇),   u̇ = g·θ
    ⇒ (m_B + m_a)·L·θ̈ = −(Q·C_Nα + g·m_a)·θ − Q·C_Nα̇·D0/(2V∞)·θ̇

ω² = (Q·C_Nα + g·m_a)/((m_B + m_a)·L), 2ζω = Q·C_Nα̇·D0/(2V∞·(m_B + m_a)·L): the air's
inertia without weight restores like a buoyancy (the load and the canopy fall alike,
the air does not fall). With V_A ≠ V_N (β = ρ·(V_A − V_N)) the air's momentum along x
is m_N·v_x − β·V·θ and the couple's x part −β·V·(u + L·θ̇ + V·θ)/L: their θ̇ terms cancel,
and what is left adds the stiffness β·V²/L and a coupling to the load's drift u,

    (m_B + m_N)·ẍ_c = m_B·g·θ − Q·(C_Nα·θ + C_Nα̇·D0/(2V∞)·θ̇) − β·V·(u + V·θ)/L
    m_L·u̇ = m_L·g·θ + β·V·(u + L·θ̇ + V·θ)/L

(an axial air mass larger than the normal one stiffens the swing; a slender body's,
V_N > V_A, is Munk's destabilising moment). Checked: tests/test_air_mass.py.

Energy: with constant density, still air and no aerodynamic force, the bodies'
kinetic and potential energy plus T is conserved (the couple is what makes it so when
m_A ≠ m_N: −dP/dt alone would leave a power ½·vᵀ·Ṁ·v). The Lagrangian would also give
a vertical ½·(∂M/∂h)·v·v from the density gradient; it is left out, as the stated
force −d/dt(M·v) leaves it (in a stratified atmosphere the air is not a potential
flow; the term is about V_A·(dρ/dh)/(ρ·C_A·S) ≈ 1e-3 of the drag for a large main).
"""

from .jit import inline
from .parameters import C


@inline
def has_air_mass(chutes, i):
    """Whether canopy i carries enclosed or added air."""
    return (chutes[i, C.enclosed_volume] > 0.0 or chutes[i, C.added_volume_axial] > 0.0
            or chutes[i, C.added_volume_normal] > 0.0)


@inline
def air_masses(chutes, i, rho, scale):
    """(m_A, m_N) [kg]: canopy i's air mass along and normal to its riser axis, its
    volumes scaled by ``scale`` (σ^{3/2} while the canopy inflates or is reefed)."""
    enclosed = chutes[i, C.enclosed_volume]
    return (rho * scale * (enclosed + chutes[i, C.added_volume_axial]),
            rho * scale * (enclosed + chutes[i, C.added_volume_normal]))


@inline
def volume_scale(ratio, ratio_rate):
    """The volumes' scale s = σ^{3/2} for the area ratio σ = S/S0 (a canopy's volume
    grows as its size cubed, its area as its size squared) and ṡ/s [1/s] (0 at σ = 0,
    where the air mass and its force vanish)."""
    if ratio <= 0.0:
        return 0.0, 0.0
    return ratio * ratio ** 0.5, 1.5 * ratio_rate / ratio


@inline
def air_force(m_axial, m_normal, e0, e1, e2, r0, r1, r2, dist, v0, v1, v2,
              dw0, dw1, dw2, rho_rate_ratio):
    """The air mass's force on the canopy beyond −M·a_i, and the couple (see the
    module text): returns (M·ẇ − Ṁ·v + F_couple, F_couple), six floats [N].

    e, ė (r0..r2): riser axis and its rate; ``dist`` |d| [m]; v: the canopy's velocity
    relative to the air; ẇ (dw0..dw2): the air's acceleration along the canopy's path;
    ``rho_rate_ratio`` Ṁ's own share, (ρ̇/ρ + ṡ/s) [1/s]: the density's change along
    the path and the volumes' growth.
    """
    beta = m_axial - m_normal
    along = e0 * v0 + e1 * v1 + e2 * v2               # e·v
    # M·x = m_N·x + β·(e·x)·e
    along_dw = e0 * dw0 + e1 * dw1 + e2 * dw2
    f0 = m_normal * dw0 + beta * along_dw * e0
    f1 = m_normal * dw1 + beta * along_dw * e1
    f2 = m_normal * dw2 + beta * along_dw * e2
    if rho_rate_ratio != 0.0:
        mv0 = m_normal * v0 + beta * along * e0
        mv1 = m_normal * v1 + beta * along * e1
        mv2 = m_normal * v2 + beta * along * e2
        f0 -= rho_rate_ratio * mv0
        f1 -= rho_rate_ratio * mv1
        f2 -= rho_rate_ratio * mv2
    c0, c1, c2 = 0.0, 0.0, 0.0
    if beta != 0.0:
        rate_v = r0 * v0 + r1 * v1 + r2 * v2           # ė·v
        f0 -= beta * (along * r0 + rate_v * e0)
        f1 -= beta * (along * r1 + rate_v * e1)
        f2 -= beta * (along * r2 + rate_v * e2)
        if dist > 0.0:
            scale = beta * along / dist
            c0 = scale * (v0 - along * e0)
            c1 = scale * (v1 - along * e1)
            c2 = scale * (v2 - along * e2)
    return f0 + c0, f1 + c1, f2 + c2, c0, c1, c2


@inline
def apply_inverse(mass, m_axial, m_normal, e0, e1, e2, x0, x1, x2):
    """(m·I + M)⁻¹·x for a canopy of mass ``mass`` with air masses m_A, m_N along and
    normal to the axis e."""
    along = (m_axial - m_normal) / (mass + m_axial) * (e0 * x0 + e1 * x1 + e2 * x2)
    inverse = 1.0 / (mass + m_normal)
    return (x0 - along * e0) * inverse, (x1 - along * e1) * inverse, (x2 - along * e2) * inverse


@inline
def solve3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """x with A·x = b for the symmetric 3×3 matrix A (its upper triangle given), by
    Cramer's rule (A is positive definite here: a mass matrix)."""
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    inverse = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    return ((c00 * b0 + c01 * b1 + c02 * b2) * inverse,
            (c01 * b0 + c11 * b1 + c12 * b2) * inverse,
            (c02 * b0 + c12 * b1 + c22 * b2) * inverse)
