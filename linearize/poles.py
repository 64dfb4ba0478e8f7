"""The physical poles of a linear model: its symmetries' zeros removed by eigenvector.

The model has exact symmetries, each a family of trims and so a zero eigenvalue of A:
moving the whole system horizontally (and vertically in a uniform atmosphere), and,
where no force turns them, rotating canopies about the vertical through the capsule
(the heading of a cone; a cluster's tangential patterns m ≠ 1, which keep the risers'
horizontal forces in balance). Their eigenvalues are 0 to round-off, but poles of the
motion are slow too — a cluster's spin, a real pole, passes through 0 as C_Nα̇ changes,
its eigenvector then nearly a heading change — so neither the size of an eigenvalue
nor its eigenvector alone can tell them apart near a crossing.

They are told apart by the invariant subspace instead. The candidates are the
displacements of the symmetries: the three common translations (positions only) and
drifts (velocities only: neutral when q is prescribed), each canopy's position turned
about the vertical through its riser's lower end (the capsule; a rigid capsule's
attach point or a harness's confluence), and the whole state (positions and
velocities) turned about the vertical. A rigid capsule (its attitude in the small
rotations δθ of :mod:`.coordinates`) turns with the whole state, δθ = R₀ᵀ·ẑ·ε, its
body rates unchanged (they are the body's own), and is not moved by a translation;
and it adds its own turns about its three body axes, everything else held, which are
symmetries where nothing turns it back (every riser at the CG and no aerodynamics of
its own; about its axis when the risers end on it). Its body rates are not
candidates (with them the capsule's own rocking, where nothing couples it to the rest,
would be an invariant subspace of the span and be taken as a symmetry): S is extended
instead, at the end, by the body rates that A sends into S — a free spin about an
axis the capsule turns about freely, which adds only zeros (the rates' image is in
S, to NULL of the rates' own image, not of ‖A‖, which a stiff harness makes 10⁸).
The symmetry subspace S is the part of their
span that A maps into itself: from the span G, the right singular vectors of the part
of A·G outside G whose singular values are below ``NULL`` = 1e-8 times A's largest,
again until nothing more is dropped (the exact symmetries give 5e-11 at most, the
density's altitude drift, which only looks neutral, 4e-6 and more; a drift maps into
its translation when q is prescribed; in a maypole's turning frame the translations
turn at the orbit rate; with locked risers every canopy's offset is held). S is
invariant, so in an
orthonormal basis [S, P] A is block triangular, and the eigenvalues of P^T·A·P are
exactly A's others: every pole of the motion, a slow real one included, continuous in
the parameters through a crossing. With rigid risers the constraint's stabilisation
poles at λ = −β (:data:`parafmu.model.dynamics.CONSTRAINT_RATE`, numerical) are
dropped too.
"""

from __future__ import annotations

import numpy as np

from parafmu.model import layout
from parafmu.model.choices import RiserModel
from parafmu.model.dynamics import CONSTRAINT_RATE

from .coordinates import Coordinates, riser_ends

#: A candidate direction g is a symmetry when ‖A·g‖ ≤ NULL·‖A‖ (g unit): the exact
#: symmetries give 1e-16 to 5e-11 (round-off of the central differences), the gravity's
#: altitude gradient 1.5e-9 (neutral to the tools, and treated so), the density's
#: altitude drift 4e-6 and more (a pole of its own, kept).
NULL = 1e-8
#: A pole counts as unstable when Re λ > UNSTABLE·max(1, |λ|).
UNSTABLE = 1e-9


def _candidates(x, params):
    """The symmetries' displacements at state x, as columns of the linear state
    (:mod:`.coordinates`; see the module text)."""
    coords = Coordinates(params, x)
    n_chutes, size = params.n_chutes, coords.size
    r0 = coords.positions(x)[0]
    out = []
    # common translations; common drifts only where the aerodynamics ignore the speed
    # (q prescribed): a span of every state would leave nothing to tell apart
    parts = (coords.positions, coords.velocities) if params.aero.q_fixed > 0.0 else (
        coords.positions,)
    for part in parts:
        for axis in range(3):
            g = np.zeros(size)
            part(g)[:, axis] = 1.0
            out.append(g)

    def turned(vectors):                        # ẑ × vector (Down axis)
        return np.column_stack([-vectors[:, 1], vectors[:, 0], np.zeros(len(vectors))])

    rel = coords.positions(x) - r0
    ends = riser_ends(x, params)[0]
    for i in range(1, n_chutes + 1):     # one canopy about its riser's lower end's vertical
        g = np.zeros(size)
        coords.positions(g)[i] = turned(coords.positions(x)[i:i + 1] - ends[i - 1:i])[0]
        out.append(g)
    g = np.zeros(size)                          # everything, velocities included
    coords.positions(g)[:] = turned(rel)
    coords.velocities(g)[:] = turned(coords.velocities(x))
    if coords.rigid:     # the capsule turned with it (body rates unchanged)
        g[coords.rotation] = coords.rotation_of(x).T @ np.array([0.0, 0.0, 1.0])
        for axis in range(3):    # the capsule alone turned, where no moment turns it back
            h = np.zeros(size)
            h[coords.rotation.start + axis] = 1.0
            out.append(h)
    out.append(g)
    if params.riser.model == RiserModel.LOCKED:   # a canopy's offset is held, any offset
        for k in range(layout.BODY_SIZE, layout.BODY_SIZE * (n_chutes + 1)):
            g = np.zeros(size)
            g[k] = 1.0
            out.append(g)
    return np.column_stack(out)


def symmetry_subspace(A, x, params) -> np.ndarray:
    """Orthonormal basis (columns) of the symmetries' subspace of A at the (trim)
    state x: the largest subspace of the candidates' span that A maps into itself
    (V₀ the span, V_k+1 the part of V_k that A sends into V_k, to ``NULL``·‖A‖; with q
    prescribed a common velocity drifts into a translation, in a turning frame the
    translations turn at the orbit rate)."""
    G = _candidates(np.asarray(x, dtype=float), params)
    u, s, _ = np.linalg.svd(G, full_matrices=False)
    V = u[:, s > 1e-9 * s[0]]
    scale = np.linalg.norm(A, 2)
    while V.shape[1]:
        image = A @ V
        image -= V @ (V.T @ image)              # what A sends outside V
        _, sing, vt = np.linalg.svd(image)
        keep = np.ones(V.shape[1], dtype=bool)
        keep[:len(sing)] = sing <= NULL * scale
        if keep.all():
            break
        V = V @ vt[keep].T
    if params.rigid_capsule and V.shape[1]:
        V = _with_free_spins(A, V, Coordinates(params, x))
    return V


def _with_free_spins(A, V, coords):
    """S extended by the body rates A sends into S (to ``NULL`` times the rates'
    image's own norm, at least the unit turn each rate drives: ‖A‖ may be a stiff
    harness's): the capsule spinning at a constant rate about an axis it turns about
    freely. They add only zeros (A maps them into S), so no pole of the motion can be
    taken with them."""
    rates = np.zeros((coords.size, 3))
    rates[coords.rates, :] = np.eye(3)
    image = A @ rates
    scale = np.linalg.norm(image, 2)
    image -= V @ (V.T @ image)
    _, sing, vt = np.linalg.svd(image)
    free = rates @ vt[sing <= NULL * scale].T
    if not free.shape[1]:
        return V
    free -= V @ (V.T @ free)
    q, r = np.linalg.qr(free)
    return np.column_stack([V, q[:, np.abs(np.diag(r)) > 1e-9]])


def complement(S, size) -> np.ndarray:
    """Orthonormal basis of the complement of span(S) in R^size."""
    if S.shape[1] == 0:
        return np.eye(size)
    q, _ = np.linalg.qr(np.column_stack([S, np.eye(size)]))
    return q[:, S.shape[1]:size]


def physical_poles(A, x, params):
    """The eigenvalues and eigenvectors of the motion (see the module text).

    Returns
    -------
    values : ndarray, complex
    vectors : ndarray, complex, columns in the full state space
        Orthogonal to the symmetry subspace (their velocity parts are the modes').
    projected : ndarray
        A restricted to that complement, P·Pᵀ·A·P·Pᵀ, for which the vectors are exact
        eigenvectors.
    """
    A = np.asarray(A, dtype=float)
    S = symmetry_subspace(A, x, params)
    P = complement(S, A.shape[0])
    reduced = P.T @ A @ P
    values, y = np.linalg.eig(reduced)
    vectors = P @ y
    keep = np.ones(len(values), dtype=bool)
    if params.riser.model == RiserModel.RIGID:
        keep = np.abs(values + CONSTRAINT_RATE) >= 1e-2
    return values[keep], vectors[:, keep], P @ reduced @ P.T


def lifted(A, S, vector, lam) -> np.ndarray:
    """The eigenvector of the full A of a pole λ from its vector orthogonal to the
    symmetry subspace S (:func:`physical_poles`): v + S·z with
    (λ − SᵀAS)·z = SᵀA·v, what the block-triangular form leaves out — the common
    translation and drift that go with a motion (the bodies' absolute velocities, the
    centre of mass's). ``vector`` itself where λ is one of S's own eigenvalues."""
    vector = np.asarray(vector, dtype=complex)
    if S.shape[1] == 0:
        return vector
    A = np.asarray(A, dtype=float)
    block = lam * np.eye(S.shape[1]) - S.T @ A @ S
    right = S.T @ (A @ vector)
    if np.linalg.cond(block) > 1e10:
        return vector
    return vector + S @ np.linalg.solve(block, right)


def unstable(lam) -> bool:
    """Whether the pole λ is in the right half-plane (beyond round-off)."""
    return lam.real > UNSTABLE * max(1.0, abs(lam))


def growth(values) -> tuple[float, complex]:
    """The largest Re λ − the round-off allowance of :func:`unstable`, and that pole."""
    margins = [lam.real - UNSTABLE * max(1.0, abs(lam)) for lam in values]
    k = int(np.argmax(margins))
    return float(margins[k]), complex(values[k])
