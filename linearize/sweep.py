"""Damping from C_Nα̇: sweeps of the modes and the neutral value of C_Nα̇.

:func:`sweep` re-trims and re-linearises for each value of C_Nα̇ (set on every canopy)
and tabulates ω_n and ζ of every mode. Each mode is followed from one value to the next
by continuity — of its eigenvalue and of its eigenvector (the modal assurance
criterion |v₁ᴴv₂|², the vectors unit) — not by its name: where a step is too coarse
for a certain match (the slow modes of a cluster reorganise within 0.1 of C_Nα̇), it
is halved and followed through the midpoint (:func:`follow`). The rows of one mode
carry one ``track`` number, and the figure joins a track's points.

:func:`find_neutral` scans C_Nα̇ outward from the design value in both directions and
returns the first value at which any pole of the motion, oscillatory or real, crosses
into the right half-plane (:mod:`.crossing`: the sign change of the largest Re λ,
refined by Brent's method), with the mode's name; :func:`neutral_cn_alphadot` is its
value.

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

import numpy as np
from scipy.optimize import linear_sum_assignment

from .configuration import configured
from .crossing import Crossing, first_crossing
from .modes import DEGENERATE, NOISE, SWING_FAMILY, modes
from .trim import TOLERANCE, trim

def _with_cn_alphadot(params, value):
    return params.with_values({f"chute[{i}].CN_alphadot": float(value)
                               for i in range(1, params.n_chutes + 1)})


def least_damped_swing(params, kind="descent", tolerance=TOLERANCE, stage=None):
    """The least-damped swing mode (of the canopies' angles: pendulum, breathing,
    scissors, yaw; a real pole counts with ζ = ±1)."""
    found = [m for m in modes(trim(params, kind, tolerance=tolerance, stage=stage))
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


def sweep(params, values, kind="descent", tolerance=TOLERANCE, stage=None):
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
    stage : int, optional
        The configuration of canopies that inflate or reef (see
        :func:`parafmu.linearize.trim`; default full open).

    Returns
    -------
    pandas.DataFrame
        One row per mode and value: the value, the mode's ``track`` (the same mode
        across the values, followed by continuity through intermediate values where a
        step is too coarse to be certain), its name, eigenvalue, ω_n [rad/s] and ζ.
    """
    import pandas as pd

    params = configured(params, stage)[0]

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


#: The result of :func:`find_neutral` (value, mode, eigenvalue, unstable_side,
#: design_stable).
Neutral = Crossing


def design_cn_alphadot(params) -> float:
    """The design value the neutral search starts from: the canopies' C_Nα̇ (their
    mean if they differ; the sweep sets one value on every canopy)."""
    return float(np.mean([c.CN_alphadot for c in params.chutes]))


def find_neutral(params, kind="descent", limit=5.0, step=0.1, xtol=1e-12, center=None,
                 tolerance=TOLERANCE, stage=None) -> Neutral:
    """The C_Nα̇ nearest the design value at which the stability changes: the first
    crossing of any pole into the right half-plane (or, from an unstable design, out
    of it), every canopy's C_Nα̇ set to the value.

    Every pole of the motion counts, real ones included; the symmetries' zeros are
    told apart by their eigenvectors (:mod:`.poles`); the search scans ``center`` ±
    ``step``, ± 2·step … up to ± ``limit`` and refines the first sign change of the
    largest Re λ (:func:`.crossing.first_crossing`), naming the mode that crosses.

    Parameters
    ----------
    center : float, optional
        Where the scan starts; default the design value :func:`design_cn_alphadot`.
    stage : int, optional
        The configuration of canopies that inflate or reef (default full open).

    Returns
    -------
    Neutral
        ``value``, ``mode``, ``eigenvalue`` (Re λ = 0), ``unstable_side`` ("below" or
        "above" the value) and ``design_stable``.

    Raises
    ------
    ValueError
        No change within ±limit (the message says what was seen, and which trim
        failed if one stopped the scan).
    """
    params = configured(params, stage)[0]
    center = design_cn_alphadot(params) if center is None else float(center)
    return first_crossing(lambda value: _with_cn_alphadot(params, value), center,
                          center - limit, center + limit, step, kind, tolerance,
                          "C_N_alphadot", xtol)


def neutral_cn_alphadot(params, kind="descent", limit=5.0, step=0.1, xtol=1e-12,
                        center=None, tolerance=TOLERANCE, stage=None) -> float:
    """C_Nα̇ nearest the design value at which a mode turns unstable (see
    :func:`find_neutral`, which also names the mode)."""
    return find_neutral(params, kind, limit, step, xtol, center, tolerance, stage).value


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
