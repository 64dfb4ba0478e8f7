"""Damping from C_Nα̇: sweeps of the modes and the neutral value of C_Nα̇.

:func:`sweep` re-trims and re-linearises for each value of C_Nα̇ (set on every canopy)
and tabulates ω_n and ζ of every mode. Each mode is followed from one value to the next
by continuity — of its eigenvalue and of its eigenvector (the modal assurance
criterion |v₁ᴴv₂|², the vectors unit) — not by its name: where a step is too coarse
for a certain match (the slow modes of a cluster reorganise within 0.1 of C_Nα̇), it
is halved and followed through the midpoint (:func:`follow`). The rows of one mode
carry one ``track`` number, and the figure joins a track's points.

:func:`find_neutral` scans C_Nα̇ outward from ``center`` (0 by default) in both
directions, following every mode, oscillatory or real, and returns the first value at
which any of them crosses into the right half-plane (Re λ from ≤ 0 to > 0, refined by
regula falsi on that mode, followed by continuity), with the mode's name; :func:`neutral_cn_alphadot` is
its value.

With the prescribed (geometric) aerodynamics the only damping of the swing is the
C_Nα̇ term (2ζω_n = Q·C_Nα̇·D0/(2V∞·m_B·L)), so the neutral value is 0. With the
wind-angle (physical) aerodynamics a canopy swinging relative to the flow at angular
rate θ̇ also changes its own angle of attack through its velocity, α ≈ θ + L·θ̇/V,
which damps through C_Nα (2ζω ∝ C_Nα·L/V); the C_Nα̇ term adds C_Nα̇·D0/(2V). For a
canopy whose riser is on the flow (zero trim angle: the merged canopies of the
report's system) the two cancel at about C_Nα̇ = −2·C_Nα·L/D0 (−2.13 for that system
with rigid 150 ft risers, against −2.20 from the estimate, which leaves out the
capsule's motion). That rule needs the canopy to swing about the flow direction: at a
trim angle the cluster's canopies sit in a cone, their tangential (yaw and scissors)
motions are damped by C_Nα̇ but not restored, and the first mode to go unstable can be
one of those, far nearer zero (see docs/analysis.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .modes import DEGENERATE, NOISE, SWING_FAMILY, modes
from .trim import TOLERANCE, trim

#: A mode counts as unstable when Re λ > UNSTABLE·max(1, |λ|) (round-off of a neutral
#: mode's real part is far below).
UNSTABLE = 1e-9


def _with_cn_alphadot(params, value):
    return params.with_values({f"chute[{i}].CN_alphadot": float(value)
                               for i in range(1, params.n_chutes + 1)})


def least_damped_swing(params, kind="descent", tolerance=TOLERANCE):
    """The least-damped swing mode (of the canopies' angles: pendulum, breathing,
    scissors, yaw; a real pole counts with ζ = ±1)."""
    found = [m for m in modes(trim(params, kind, tolerance=tolerance))
             if m.family == SWING_FAMILY]
    if not found:
        raise ValueError("no swing mode at this trim")
    return min(found, key=lambda m: m.zeta)


#: A match costing at most this is certain; a step with a less certain match is halved.
CERTAIN = 0.2


def _groups(found):
    """For each mode, the indices of the modes degenerate with it (itself included)."""
    scale = max((abs(m.eigenvalue) for m in found), default=0.0)
    out = []
    for m in found:
        tol = max(DEGENERATE * abs(m.eigenvalue), NOISE * scale)
        out.append([k for k, o in enumerate(found) if abs(o.eigenvalue - m.eigenvalue) <= tol])
    return out


def _costs(previous, current):
    """(assignment cost, certainty cost) of each pair: the eigenvalues' relative distance
    plus 1 − the modal assurance criterion, the latter against the span of the current
    mode's degenerate set for certainty (its members are any basis of it), and the
    member's own as a tie-breaker for the assignment."""
    groups = _groups(current)
    bases = []
    for group in groups:
        q, _ = np.linalg.qr(np.column_stack([current[k].vector for k in group]))
        bases.append(q)
    cost = np.empty((len(previous), len(current)))
    certain = np.empty_like(cost)
    for i, a in enumerate(previous):
        for j, b in enumerate(current):
            own = abs(np.vdot(a.vector, b.vector)) ** 2
            span = float(np.linalg.norm(bases[j].conj().T @ a.vector) ** 2)
            distance = abs(a.eigenvalue - b.eigenvalue) / (abs(a.eigenvalue)
                                                            + abs(b.eigenvalue) + 1e-9)
            certain[i, j] = distance + (1.0 - span)
            cost[i, j] = certain[i, j] + 0.1 * (1.0 - own)
    return cost, certain


def match(previous, current):
    """Pairs (i, j) of modes of ``previous`` and ``current`` that are one mode: an
    assignment minimising the eigenvalues' relative distance plus 1 − the modal
    assurance criterion; a pair costing more than 1 is no match."""
    if not previous or not current:
        return []
    cost, certain = _costs(previous, current)
    rows, cols = linear_sum_assignment(cost)
    return [(i, j) for i, j in zip(rows, cols) if certain[i, j] <= 1.0]


def _certain(previous, current):
    if len(previous) != len(current):
        return False
    if not previous:
        return True
    cost, certain = _costs(previous, current)
    rows, cols = linear_sum_assignment(cost)
    return bool(np.all(certain[rows, cols] <= CERTAIN))


def follow(at, a, found_a, b, found_b=None, depth=6):
    """The modes at ``b`` and, for each, the index of the same mode at ``a`` (None: a
    mode that has no counterpart, e.g. where two real roots meet and turn complex).
    ``at(value)`` gives the modes at a value; a step whose match is not certain is
    halved (down to 2^-depth of it) and followed through the midpoint."""
    found_b = at(b) if found_b is None else found_b
    if depth == 0 or _certain(found_a, found_b):
        mapping = [None] * len(found_b)
        for i, j in match(found_a, found_b):
            mapping[j] = i
        return found_b, mapping
    mid = 0.5 * (a + b)
    found_m, to_a = follow(at, a, found_a, mid, None, depth - 1)
    found_b, to_m = follow(at, mid, found_m, b, found_b, depth - 1)
    return found_b, [None if k is None else to_a[k] for k in to_m]


def sweep(params, values, kind="descent", tolerance=TOLERANCE):
    """The modes for each value of every canopy's C_Nα̇.

    Parameters
    ----------
    params : Parameters
        The model.
    values : array_like
        The C_Nα̇ values, applied to every canopy.
    kind : {"descent", "glide", "flyout", "maypole"}
        The trim at each value (see :func:`parafmu.linearize.trim`).
    tolerance : float
        The trims' relative tolerance.

    Returns
    -------
    pandas.DataFrame
        One row per mode and value: the value, the mode's ``track`` (the same mode
        across the values, followed by continuity through intermediate values where a
        step is too coarse to be certain), its name, eigenvalue, ω_n [rad/s] and ζ.
    """
    import pandas as pd

    def at(value):
        return modes(trim(_with_cn_alphadot(params, value), kind, tolerance=tolerance))

    values = [float(v) for v in values]
    rows, previous, previous_ids, next_id = [], None, [], 0
    for k, value in enumerate(values):
        if previous is None:
            current, mapping = at(value), None
        else:
            current, mapping = follow(at, values[k - 1], previous, value)
        ids = []
        for j in range(len(current)):
            i = None if mapping is None else mapping[j]
            if i is None:
                ids.append(next_id)
                next_id += 1
            else:
                ids.append(previous_ids[i])
        for m, track_id in zip(current, ids):
            rows.append({"CN_alphadot": value, "track": track_id, "mode": m.name,
                         "pattern": m.pattern, "eigenvalue": m.eigenvalue,
                         "omega_n [rad/s]": m.omega_n, "zeta": m.zeta})
        previous, previous_ids = current, ids
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class Neutral:
    """Where a mode first crosses into the right half-plane as C_Nα̇ moves from the
    centre of the search."""

    value: float          # C_Nα̇ at the crossing
    mode: str             # the mode's name there
    eigenvalue: complex   # its eigenvalue there (Re λ = 0)
    unstable_side: str    # "below" or "above": where the mode is unstable

    def __float__(self):
        return self.value


def _limit(m):
    return UNSTABLE * max(1.0, abs(m.eigenvalue))


def _carry(flags, mapping):
    """Flags (unstable since the centre) carried along a :func:`follow` mapping; a mode
    without a counterpart is not flagged."""
    return [False if i is None else flags[i] for i in mapping]


def _growth(found, flags):
    """The largest Re λ − threshold of the modes not flagged, and that mode."""
    best = None
    for m, flag in zip(found, flags):
        if not flag and (best is None or m.eigenvalue.real - _limit(m)
                         > best.eigenvalue.real - _limit(best)):
            best = m
    return (-math.inf, None) if best is None else (best.eigenvalue.real - _limit(best), best)


def find_neutral(params, kind="descent", limit=5.0, step=0.1, xtol=1e-12, center=0.0,
                 tolerance=TOLERANCE) -> Neutral:
    """The C_Nα̇ nearest ``center`` at which any mode crosses into the right half-plane.

    Every mode, oscillatory or real, is followed from ``center`` outward (center ±
    step, ± 2·step … up to ± limit, both sides) by :func:`follow`; those already
    unstable at the centre are set aside (followed, but not watched). Where a watched
    mode is stable (or not yet listed) at one scanned value and unstable at the next,
    regula falsi finds the root of its Re λ, the mode followed by continuity (see
    :func:`_refine`); the crossing nearest the centre is
    returned, with the mode's name. A mode neutral at the centre and unstable at the
    first step gives the centre itself. A mode that turns unstable and stable again
    within one step is not seen: make ``step`` smaller.

    Raises
    ------
    ValueError
        No mode crosses within ±limit (the message says what was seen).
    """
    def at(value):
        return modes(trim(_with_cn_alphadot(params, value), kind, tolerance=tolerance))

    start = at(center)
    start_flags = [m.eigenvalue.real > _limit(m) for m in start]
    sides = {-1: (center, start, start_flags), 1: (center, start, start_flags)}
    brackets = []
    for k in range(1, int(round(limit / step)) + 1):
        for sign in (-1, 1):
            near_value, near, near_flags = sides[sign]
            far_value = center + sign * k * step
            far, mapping = follow(at, near_value, near, far_value)
            far_flags = _carry(near_flags, mapping)
            if _growth(near, near_flags)[0] <= 0.0 < _growth(far, far_flags)[0]:
                brackets.append((near_value, near, near_flags, far_value, far, far_flags,
                                 mapping))
            sides[sign] = (far_value, far, far_flags)
        if brackets:
            break
    if not brackets:
        unstable = [m.name for m, flag in zip(start, start_flags) if flag]
        raise ValueError(
            f"no mode crosses into the right half-plane for C_N_alphadot within "
            f"{center:g} ± {limit:g}" + (f" (unstable throughout: {', '.join(unstable)})"
                                         if unstable else ""))
    results = []
    for near_value, near, near_flags, far_value, far, far_flags, mapping in brackets:
        for j, (culprit, flag) in enumerate(zip(far, far_flags)):
            if flag or not culprit.eigenvalue.real > _limit(culprit):
                continue
            value, lam = _refine(at, (near_value, near, mapping[j]), (far_value, far, j),
                                 xtol)
            # named where it crosses (the listed mode nearest in shape)
            there = modes(trim(_with_cn_alphadot(params, value), kind, tolerance=tolerance))
            name = max(there, key=lambda m: abs(np.vdot(culprit.vector, m.vector)) ** 2
                       - abs(m.eigenvalue - lam)).name if there else culprit.name
            results.append(Neutral(float(value), name, lam,
                                   "below" if far_value < near_value else "above"))
    return min(results, key=lambda r: (abs(r.value - center), -r.eigenvalue.imag))


def _refine(at, stable, unstable, xtol, iterations=100):
    """Where the mode followed from ``stable`` to ``unstable`` has Re λ = 0.

    Each end is (C_Nα̇, its modes, the mode's index in them, or None at the stable end
    for a mode that appeared within the step). The mode is followed into each trial
    value by :func:`follow` from the stable end (continuity of eigenvalue and shape,
    with halving where the match is not certain — a shape alone is not enough: a real
    mode nearing zero takes the shape of the symmetry's zero eigenvalue beside it, and
    a symmetric cluster's repeated eigenvalues have any basis of their eigenspace), and
    the trial values come from the Illinois variant of regula falsi on its Re λ
    (bisection where the mode is not seen: a real mode too slow to be listed, i.e.
    within the listing's noise of its crossing, counts as crossed). Returns the value
    and the mode's eigenvalue there."""
    (a, modes_a, index_a), (b, modes_b, index_b) = stable, unstable
    if index_a is None:      # born within the step (from among the too slow to list)
        # located to the listing's threshold on |λ| only: 20 halvings are plenty
        return _appearance(at, a, (b, modes_b, index_b), xtol, 20)
    fa = modes_a[index_a].eigenvalue.real
    fb = modes_b[index_b].eigenvalue.real
    if fa >= 0.0:            # neutral to round-off where the scan left it
        return a, complex(modes_a[index_a].eigenvalue)
    side = 0
    for _ in range(iterations):
        if abs(b - a) <= xtol:
            break
        trial = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not min(a, b) < trial < max(a, b):
            trial = 0.5 * (a + b)
        found, mapping = follow(at, a, modes_a, trial)
        seen = [k for k, i in enumerate(mapping) if i == index_a]
        ft = found[seen[0]].eigenvalue.real if seen else math.inf
        if ft > 0.0:         # crossed between a and the trial: the trial is the new b
            b, fb, modes_b, index_b = trial, ft if seen else fb, found, seen[0] if seen else None
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa, modes_a, index_a = trial, ft, found, seen[0]
            if side == 1:
                fb *= 0.5
            side = 1
        if not seen:
            fb = 0.5 * fb    # unseen: fall back toward bisection
    return 0.5 * (a + b), complex(modes_a[index_a].eigenvalue)


def _appearance(at, a, unstable, xtol, iterations):
    """Bisection for where a mode unstable at b, not listed at a (a real mode too slow
    to be listed there), is first listed and unstable: it is followed back from b."""
    b, modes_b, index_b = unstable
    for _ in range(iterations):
        if abs(b - a) <= xtol:
            break
        trial = 0.5 * (a + b)
        found, mapping = follow(at, b, modes_b, trial)
        seen = [k for k, i in enumerate(mapping) if i == index_b]
        if seen and found[seen[0]].eigenvalue.real > 0.0:
            b, modes_b, index_b = trial, found, seen[0]
        else:
            a = trial
    return 0.5 * (a + b), complex(modes_b[index_b].eigenvalue)


def neutral_cn_alphadot(params, kind="descent", limit=5.0, step=0.1, xtol=1e-12,
                        center=0.0, tolerance=TOLERANCE) -> float:
    """C_Nα̇ nearest ``center`` at which any mode turns unstable (see
    :func:`find_neutral`, which also names the mode)."""
    return find_neutral(params, kind, limit, step, xtol, center, tolerance).value


def sweep_figure(table, path):
    """ζ of each mode against C_Nα̇, and the root locus, to ``path`` (PNG); each line
    is one mode followed by continuity (``track``), labelled by its name where it
    starts."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    groups = table.groupby("track") if "track" in table else table.groupby("mode")
    for _, group in groups:
        group = group.sort_values("CN_alphadot")
        label = group["mode"].iloc[0]
        line, = ax1.plot(group["CN_alphadot"], group["zeta"], "o-", ms=3, label=label)
        lam = np.asarray(group["eigenvalue"].tolist())
        ax2.plot(lam.real, lam.imag, "o-", ms=3, color=line.get_color())
    ax1.axhline(0.0, color="k", lw=0.8)
    ax1.set_xlabel("C_N_alphadot")
    ax1.set_ylabel("damping ratio zeta")
    ax1.set_title("damping of each mode")
    ax2.axvline(0.0, color="k", lw=0.8)
    ax2.set_xlabel("Re(lambda) [1/s]")
    ax2.set_ylabel("Im(lambda) [rad/s]")
    ax2.set_title("root locus as C_N_alphadot varies")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
