"""Canopy aerodynamics: the force on one canopy particle (SI).

Axial force along the canopy axis e (unit vector from the load's attach point to the
canopy), away from the load, and a normal force along n ⟂ e::

    F = q·S·(C_A·e + C_N·n),   C_N = C_N0 + C_Nα·(α − α_trim) + C_Nα̇·α̇·ℓ_ref/(2V)

or, with ``aero.table``, C_A(α) and the static C_N(α) interpolated from the table.
The kernels here take numbers only — :func:`flow` (α, q and the normal direction),
:func:`damping_factor` (ℓ_ref/(2V) times C_Nα̇) and :func:`force` — and the caller
(:func:`.dynamics.canopy_loads`) picks the coefficients, from the law or the table,
in between.

A positive C_N turns the axis toward the direction it is restored to (the relative
wind, or the vertical), so C_Nα > 0 is statically stable and C_Nα̇ > 0 damps.

C_A is the coefficient of a flow from the load's side. When the air meets the canopy
from behind — the canopy's velocity relative to the air has a component along e (α >
90°: a downdraft faster than the descent, a canopy blown over) — the axial force acts
against that axial flow, −C_A·e, as a drag does. With the law unchanged there,
q·S·C_A·e would push the canopy along its motion through the air and feed the wind's
energy into the system, a runaway (a locked system starting at rest in a 16 m/s
downdraft overflowed within a second). So, with C_N ≥ 0, the aerodynamic force never
accelerates a canopy along its motion through the air. Only the ``geometric``
definition with ``q_fixed`` keeps the law as stated: its force is prescribed,
independent of the flow.
Beyond the linear range (``wind`` definition, the linear law: no table), the static
coefficients turn into the resultant along the relative wind w = cos α·e + sin α·n::

    C_A(α) = (1 − s)·C_A + s·C_A·cos α,   C_N(α) = (1 − s)·C_N,lin(α) + s·C_A·sin α,
    s = smoothstep((α − α_L)/(2α_L)) (0 up to α_L = ``aero.linear_limit``, 1 from 3α_L)

so that at any angle the force stays bounded and, past 3α_L, is the canopy's drag
q·S·C_A along w: the bluff-body limit of point-mass parachute models (drag along the
relative wind, C_D = C_A), which never lets the canopies lift a system in still air.
With C_Nα = C_A (the default) the linear law is this resultant's expansion to first
order in α; the linear law unchanged at large α would carry the full axial force C_A
along a riser the flow meets almost side-on (at α = 79° a drop at 50 m/s across and
10 m/s down climbed 14 m). Inside α_L the law is exactly the linear one.

The C_Nα̇ term is non-dimensionalised with ℓ_ref/(2V), ℓ_ref = D0 by default and
V = √(2q/ρ); the appendix does not state this choice, it is recorded in the cases.

What C_Nα̇ multiplies (``aero.alphadot``; the report's law says α̇ and does not say
which rate that is measured from). Both are vectors normal to the axis, so that the
term is continuous through α = 0 where n is not:

``axis_rate`` (0, the default)
    The rate of the riser axis, the flow direction held fixed:
    F_α̇ = −q·S·C_Nα̇·(ℓ_ref/2V)·ė. In a planar swing of riser angle θ this is θ̇, not
    the angle of attack's rate: a canopy moving sideways through the air at ẋ turns the
    flow it meets as well (its angle from the vertical ẋ/V, V the descent speed), so
    α = θ + ẋ/V and α̇ = θ̇ + ẍ/V; the ẍ/V part is left out. The right-hand side stays
    explicit.
``angle_rate`` (1)
    The rate of the angle of attack: the axis's rate relative to the flow's. The flow
    direction w = −v/|v| (v the canopy's velocity relative to the air) turns at
    ω_w = v × v̇/|v|², v̇ = a − Ẇ (a the canopy's acceleration, Ẇ = (∂W/∂h)·ḣ the air's
    along its path, from the altitude profile); the axis turns relative to it at
    ė − ω_w × e, and

        F_α̇ = −q·S·C_Nα̇·(ℓ_ref/2V)·(ė − ω_w × e),
        ω_w × e = P·v̇/|v|²,   P·x = (v·e)·x − (e·x)·v.

    In a planar motion |ė − ω_w × e| is exactly |α̇|, at any angle (the axis's and the
    flow's angles in the plane differ by α). The term is linear in the canopy's
    acceleration, F_α̇ = F_known + κ·P·a with κ = q·S·C_Nα̇·(ℓ_ref/2V)/|v|², and
    :mod:`.dynamics` moves κ·P·a to the left-hand side, beside the canopy's inertia:
    an exact, implicit formulation (no lag, no iteration) in which the C_Nα̇ term acts
    as an added mass κ·|v|·cos α = ρ·S·ℓ_ref·C_Nα̇·cos α/4 (the wind definition)
    normal to the riser and nothing along it (off the flow, the axial acceleration
    adds κ·|v|·sin α·(e·a) to the normal force). The flow's turning counts in full up to
    α = 60° (:data:`TURNING_FULL`) and is faded out by a smoothstep to nothing at 90°,
    the axis rate alone from there (air from behind): past 90° that inertia would be
    negative, and for a light canopy its total would vanish (a 120 kg, 35 m canopy
    without air mass, C_Nα̇ = 0.1, at 3000 m: near α = 99°) — a singular system. A
    negative C_Nα̇ lowers the inertia ahead of 90° as well; where the canopy's own
    normal inertia m + m_N plus κ·|v|·cos α reaches zero the accelerations are NaN and
    the run stops (a non-finite state); it never does for
    C_Nα̇ > −4·(m + m_N)/(ρ·S·ℓ_ref). The wind input and the step shear are held: their
    jumps turn the flow through the static law only. With the ``geometric`` angle the
    flow's direction is the fixed vertical, α̇ = −ė·n exactly: ``angle_rate`` is
    ``axis_rate``.

Angle-of-attack definitions (``aero.angle``):

``wind`` (0, physical)
    The flow seen by the canopy is w = −(v_canopy − W)/|v_canopy − W|. α is the total
    angle between e and w, n the unit component of w normal to e, and
    q = ½ρ|v_canopy − W|². The α̇ term is a vector, C_Nα̇·(ℓ_ref/2V)·(−ė) with the axis
    rate ė (``aero.alphadot = "axis_rate"``) or −(ė − ω_w × e) with the axis's rate
    relative to the flow's (``"angle_rate"``; above). At α = 0 with α_trim ≠ 0 the
    normal direction is undefined and the static normal force is taken as zero.
``geometric`` (1, prescribed, Appendix K)
    α is the riser's angle from the vertical, n lies in the vertical plane through
    the riser and points toward the vertical, α̇ = −ė·n exactly (no loop: α depends on
    positions only; both ``aero.alphadot`` values are this). q = q_fixed when it is
    set (V∞ = √(2q∞/ρ)).
``small_angle`` (2, linearised, Appendices D–E)
    The flow is split into its axial part w_a = w·e·|v_rel| and normal part; α = tan α
    = |w⟂|/|w·e|, and q = ½ρ·w_a² (the normal flow adds nothing to q). With the axis
    vertical this is Appendix E's C_X = C_Xα·(Ẋ + V_W)/Ż with q from the descent rate.
    (A flow from behind is measured from −e, so that q·α stays bounded through 90°.)
"""

import math

from .choices import AeroAngle
from .jit import inline

_TINY = 1e-12
#: ``aero.alphadot = "angle_rate"``: the flow's turning counts in full in α̇ up to this
#: angle of attack [rad], then fades out by a smoothstep to nothing at 90° (see the
#: module text).
TURNING_FULL = math.radians(60.0)


@inline
def flow(e0, e1, e2, vn, ve, vd, rho, angle, q_fixed):
    """The flow at a canopy of axis e (unit, load → canopy) moving at (vn, ve, vd)
    relative to the air [m/s] through air of density rho [kg/m3].

    Returns
    -------
    (moving, alpha, q, sin_a, p0, p1, p2, behind)
        ``moving``: False when the canopy is at rest in the air (``wind`` and
        ``small_angle``: no force); alpha [rad]; q [Pa]; sin α and the normal
        direction unnormalised, p = sin α·n; ``behind``: the air meets the canopy from
        behind (the axial force opposes it).
    """
    moving = True
    if angle == AeroAngle.GEOMETRIC:
        # restoring direction: the vertical (up is -D)
        cos_a = -e2
        p0, p1, p2 = -cos_a * e0, -cos_a * e1, -1.0 - cos_a * e2
        if q_fixed > 0.0:
            q = q_fixed
            behind = False
        else:
            speed = math.sqrt(vn * vn + ve * ve + vd * vd)
            q = 0.5 * rho * speed * speed
            behind = vn * e0 + ve * e1 + vd * e2 > 0.0
    else:
        speed = math.sqrt(vn * vn + ve * ve + vd * vd)
        moving = speed >= _TINY
        inverse = 1.0 / speed if moving else 0.0
        w0, w1, w2 = -vn * inverse, -ve * inverse, -vd * inverse
        cos_a = w0 * e0 + w1 * e1 + w2 * e2
        p0, p1, p2 = w0 - cos_a * e0, w1 - cos_a * e1, w2 - cos_a * e2
        if angle == AeroAngle.SMALL_ANGLE:
            axial_speed = speed * cos_a
            q = q_fixed if q_fixed > 0.0 else 0.5 * rho * axial_speed * axial_speed
        else:
            q = q_fixed if q_fixed > 0.0 else 0.5 * rho * speed * speed
        behind = cos_a < 0.0
    sin_a = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    if angle == AeroAngle.SMALL_ANGLE:
        alpha = sin_a / max(abs(cos_a), _TINY)
    else:
        alpha = math.atan2(sin_a, cos_a)
    if not moving:
        alpha, q = 0.0, 0.0
    return moving, alpha, q, sin_a, p0, p1, p2, behind


@inline
def damping_factor(gain, q, rho):
    """C_Nα̇·ℓ_ref/(2V), V = √(2q/ρ), of gain = C_Nα̇·ℓ_ref (0 when it is 0 or q = 0)."""
    damping = 0.0
    if gain != 0.0 and q > 0.0:
        v_ref = math.sqrt(2.0 * q / rho)
        if v_ref > 0.0:
            damping = gain / (2.0 * v_ref)
    return damping


@inline
def force(e0, e1, e2, r0, r1, r2, sin_a, p0, p1, p2, qs, c_axial, c_normal, damping, angle):
    """F = q·S·(C_A·e + C_N·n), with the C_Nα̇ term (see the module text) [N]; qs = q·S,
    (r0, r1, r2) the axis rate ė [1/s]."""
    axial = qs * c_axial
    f0, f1, f2 = axial * e0, axial * e1, axial * e2
    vector_damping = damping != 0.0
    if sin_a > _TINY:
        inverse = 1.0 / sin_a
        n0, n1, n2 = p0 * inverse, p1 * inverse, p2 * inverse
        if angle == AeroAngle.GEOMETRIC:
            # scalar law in the vertical plane of the riser: alpha-dot = -edot . n
            if damping != 0.0:
                c_normal -= damping * (r0 * n0 + r1 * n1 + r2 * n2)
            vector_damping = False
        normal = qs * c_normal
        f0 += normal * n0
        f1 += normal * n1
        f2 += normal * n2
    if vector_damping:  # the angle-of-attack vector turns at -edot
        turning = qs * damping
        f0 -= turning * r0
        f1 -= turning * r1
        f2 -= turning * r2
    return f0, f1, f2


@inline
def beyond_linear(c_axial, c_normal, alpha, c_drag, limit):
    """The static coefficients past the linear range (see the module text): the linear
    ones (c_axial, c_normal) up to ``limit`` [rad], the resultant along the relative
    wind C_D·(cos α, sin α) from 3·limit, a smoothstep between."""
    if alpha <= limit:
        return c_axial, c_normal
    x = min((alpha - limit) / (2.0 * limit), 1.0)
    s = x * x * (3.0 - 2.0 * x)
    return ((1.0 - s) * c_axial + s * c_drag * math.cos(alpha),
            (1.0 - s) * c_normal + s * c_drag * math.sin(alpha))


@inline
def turning_share(sin_a, behind):
    """The share of the flow's turning in α̇ (``angle_rate``) at the angle whose sine is
    ``sin_a``: 1 up to :data:`TURNING_FULL`, a smoothstep down to 0 at 90°, 0 with the
    air from ``behind``."""
    if behind:
        return 0.0
    alpha = math.asin(min(sin_a, 1.0))
    if alpha <= TURNING_FULL:
        return 1.0
    x = (alpha - TURNING_FULL) / (0.5 * math.pi - TURNING_FULL)
    return 1.0 - x * x * (3.0 - 2.0 * x)
