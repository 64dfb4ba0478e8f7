"""A canopy's drag-area schedule: inflation from zero, reefed stages, disreefing.

(The schedule and its change times are compiled functions of their own, called only
for a canopy that has a schedule: inlined into every kernel that evaluates the
forces, their loops over the stages made the core's compilation four times longer.)

Canopy i's aerodynamic force is that of its full canopy, C_A·S0 (``chute[i].CA``,
``.area``), scaled by its current *share* φ(t) = (C_A S)(t)/(C_A S0) of that drag area
(:mod:`.dynamics` multiplies q·S0 by it: drag, normal force and damping alike). Its
area ratio σ(t) = S(t)/S0 is returned with it, for what follows the canopy's size (the
added air masses, volume ∝ σ^{3/2}).

Line stretch t_ls is when the canopy starts to inflate, ``fill_start`` = t_s ≥ 0, or
t = 0 for a canopy open from the start (``fill_start`` < 0, the default). A canopy with
K = ``reef_stages`` reefed stages holds, in stage k = 1..K, the area ratio
σ_k = ``reef<k>_ratio`` and the coefficient C_A,k = ``reef<k>_CA`` on that area, so the
drag area (C_A S)_k = σ_k·C_A,k·S0, φ_k = σ_k·C_A,k/C_A; stage K + 1 is the full canopy
(σ = φ = 1). Stage k disreefs at τ_k: ``reef<k>_disreef`` itself (``reef<k>_trigger`` =
time) or that long after line stretch (= line_stretch). Each transition grows the drag
area by the inflation law of Pflanz's opening-load analysis (the fill curves of
Knacke, *Parachute Recovery Systems Design Manual*, 1992, for a canopy opening from
zero and for a reefed canopy's further opening)::

    (C_A S)(t) = (C_A S)_a + [(C_A S)_b − (C_A S)_a]·g(t),
    g(t) = ((t − t_0)/t_fill)^n clipped to [0, 1]

from stage a to stage b: from zero (before line stretch) to stage 1 (or the full canopy
when K = 0) at t_0 = t_s with ``fill_time``, ``fill_exponent``; from stage k to k + 1
at t_0 = τ_k with ``reef<k>_fill_time``, ``reef<k>_fill_exponent``. The area ratio
follows the same g, σ = σ_a + (σ_b − σ_a)·g. The parameters require each disreef to
come after the transition into its stage has ended (:func:`.parameters._check_reefing`),
so the drag area is continuous and only one law acts at a time. Knacke gives the
reefed canopy's drag-area ratio φ_k against its reefing ratio (reefing-line to nominal
diameter); here σ_k and C_A,k are given, and φ_k = σ_k·C_A,k/C_A follows.

The stage (an output) counts the phases: 0 before line stretch (t ≤ t_s), k while the
canopy fills toward or holds reefed stage k (from line stretch, or from τ_(k−1),
exclusive, to τ_k, inclusive), K + 1 once disreefed to the full canopy (t > τ_K); an
unreefed canopy is at stage 1, full, from line stretch.
"""

from .choices import DisreefTrigger
from .jit import inline, kernel
from .parameters import C, REEF_STAGE_FIELDS


@inline
def has_schedule(chutes, i):
    """Whether canopy i's drag area follows a schedule (it inflates from ``fill_start``
    ≥ 0, or it is reefed): else it is the full canopy's at every time."""
    return chutes[i, C.fill_start] >= 0.0 or chutes[i, C.reef_stages] > 0.0


@inline
def inflation(t, start, fill_time, exponent):
    """The fill fraction g at time t [s]: 0 before ``start``, ((t − start)/t_fill)^n
    while it fills, 1 after (the inflation law of Pflanz's opening-load analysis)."""
    if t <= start:
        return 0.0
    if t >= start + fill_time:
        return 1.0
    return ((t - start) / fill_time) ** exponent


@inline
def _stage(chutes, i, k, column):
    """Canopy i's field ``column`` (a ``C.reef1_*`` column) of reefed stage k (1-based)."""
    return chutes[i, column + (k - 1) * REEF_STAGE_FIELDS]


@inline
def _held(chutes, i, k, stages):
    """(share φ, area ratio σ) of stage k of a canopy with ``stages`` reefed stages
    (k = stages + 1: the full canopy)."""
    if k > stages:
        return 1.0, 1.0
    ratio = _stage(chutes, i, k, C.reef1_ratio)
    return ratio * _stage(chutes, i, k, C.reef1_CA) / chutes[i, C.CA], ratio


@inline
def _grown(low, high, g):
    """low + (high − low)·g, and high itself once the transition is complete."""
    if g == 1.0:
        return high
    return low + (high - low) * g


@inline
def inflation_rate(t, start, fill_time, exponent):
    """dg/dt [1/s] of :func:`inflation`: n/t_fill·((t − start)/t_fill)^(n−1) while it
    fills, 0 outside (the right-hand value at the ends: the integrator evaluates a
    segment that ends at one from its left, :mod:`.integrator`)."""
    if t <= start or t >= start + fill_time:
        return 0.0
    return exponent / fill_time * ((t - start) / fill_time) ** (exponent - 1.0)


@inline
def drag_area_schedule(t, chutes, i):
    """Canopy i's drag-area share, area ratio and stage at time t [s].

    Returns
    -------
    share : float
        (C_A S)(t)/(C_A S0) [-]: the factor on the full canopy's aerodynamic force.
    ratio : float
        S(t)/S0 [-].
    stage : float
        0 before line stretch, k in reefed stage k, K + 1 full (see the module text).
    """
    share, ratio, stage, _ = drag_area_schedule_rate(t, chutes, i)
    return share, ratio, stage


@kernel
def drag_area_schedule_rate(t, chutes, i):
    """:func:`drag_area_schedule` and the rate of the area ratio dσ/dt [1/s]."""
    start = chutes[i, C.fill_start]
    stages = int(chutes[i, C.reef_stages])
    if start >= 0.0 and t <= start:
        return 0.0, 0.0, 0.0, 0.0
    share, ratio = _held(chutes, i, 1, stages)
    rate = 0.0
    if start >= 0.0:   # inflating from zero toward stage 1
        g = inflation(t, start, chutes[i, C.fill_time], chutes[i, C.fill_exponent])
        rate = ratio * inflation_rate(t, start, chutes[i, C.fill_time],
                                      chutes[i, C.fill_exponent])
        share, ratio = _grown(0.0, share, g), _grown(0.0, ratio, g)
    stretch = start if start >= 0.0 else 0.0
    stage = 1
    for k in range(1, stages + 1):
        tau = _stage(chutes, i, k, C.reef1_disreef)
        if int(_stage(chutes, i, k, C.reef1_trigger)) == DisreefTrigger.LINE_STRETCH:
            tau += stretch
        if t <= tau:
            break
        low_share, low_ratio = _held(chutes, i, k, stages)
        high_share, high_ratio = _held(chutes, i, k + 1, stages)
        fill_time = _stage(chutes, i, k, C.reef1_fill_time)
        exponent = _stage(chutes, i, k, C.reef1_fill_exponent)
        g = inflation(t, tau, fill_time, exponent)
        rate = (high_ratio - low_ratio) * inflation_rate(t, tau, fill_time, exponent)
        share, ratio = _grown(low_share, high_share, g), _grown(low_ratio, high_ratio, g)
        stage = k + 1
    return share, ratio, float(stage), rate


@inline
def _earlier(best, candidate, t):
    """``candidate`` if it lies in (t, best), else ``best``."""
    return candidate if t < candidate < best else best


@kernel
def next_change(t, t_end, chutes, i):
    """The first instant in (t, t_end) at which canopy i's schedule changes law (line
    stretch, the end of a fill, a disreef, the end of a disreef's fill), else t_end:
    the integrator steps to it, never across it (the area is continuous there, but
    its rate, and with it the force of a growing air mass, is not)."""
    best = t_end
    start = chutes[i, C.fill_start]
    if start >= 0.0:
        best = _earlier(best, start, t)
        best = _earlier(best, start + chutes[i, C.fill_time], t)
    stretch = start if start >= 0.0 else 0.0
    for k in range(1, int(chutes[i, C.reef_stages]) + 1):
        tau = _stage(chutes, i, k, C.reef1_disreef)
        if int(_stage(chutes, i, k, C.reef1_trigger)) == DisreefTrigger.LINE_STRETCH:
            tau += stretch
        best = _earlier(best, tau, t)
        best = _earlier(best, tau + _stage(chutes, i, k, C.reef1_fill_time), t)
    return best
