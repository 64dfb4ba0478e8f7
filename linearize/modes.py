"""Linear models at a trim, and their modes named by the cluster's symmetry.

:func:`linearize` is ``control.linearize`` of the nonlinear system at the trim: a
``StateSpace`` with the named states, wind inputs and outputs of :mod:`.system`.

:func:`modes` takes its eigenvalues and eigenvectors and names each mode by the motion
of the canopies relative to the capsule (their relative velocities w_k in the
eigenvector), split for canopy k along its riser (radial: riser stretch), in the
riser's vertical plane (in and out of the flyout cone) and horizontally about the
vertical (tangential).

**Symmetry.** N identical canopies flown out at one flyout angle and evenly spaced in
azimuth (a descent or flyout trim) form a cluster whose linear model commutes with
turning the cluster by 2π/N (canopy k to k + 1) and with the mirror through canopy
1's vertical plane. Each eigenvalue's eigenvectors (or, for a degenerate set —
eigenvalues within 1e-6·|λ|, or the round-off 1e-7·max|λ| of the linearisation —
their span) are projected on the harmonic classes m = 0 … ⌊N/2⌋ of that rotation
(patterns ∝ cos(m·χ_k), sin(m·χ_k) over the canopies' azimuths χ_k; m and N − m are one
class) and split by the mirror into the pattern symmetric about canopy 1's plane
(``(a)``) and the antisymmetric one (``(b)``); the model is diagonalised within each
part. Canopies on one vertical (zero flyout, or a single canopy) are split instead into
the canopies moving together and against each other, and by the mirror North ↦ −North.
A cluster without that symmetry (unequal canopies, uneven azimuths, a glide, a turning
frame's Coriolis force for the mirror) is named by the harmonic holding most of each
eigenvector's motion (the discrete Fourier transform over the canopies).

**Names** (``Mode.pattern`` says it in words, ``Mode.harmonic`` is m, ``Mode.pair``
the member ``a``/``b`` of a degenerate pair, 0 < m < N/2):

* ``pendulum (North-Down)`` / ``(East-Down)``: m = 1, the symmetric pattern — the
  canopies move together, the cluster swinging in that plane (for N ≥ 3 and for
  canopies on one vertical a degenerate pair, whose members are combined to swing in
  the North-Down and the East-Down plane);
* ``breathing``: radial, m = 0 — every canopy in and out of the flyout cone together
  (for two canopies the report's ``scissors``: the pair opening and closing in its
  plane); ``breathing m=2 (a)`` …: the cone deforming with m lobes;
* ``yaw``: tangential, m = 0 — the cluster turning about the vertical (the maypole's
  rotation); ``scissors m=2 (a)`` …: tangential, m ≥ 2 — neighbouring canopies
  closing on one another;
* ``riser stretch`` (``riser stretch m=1 (a)`` …): mostly along the risers;
* ``lateral drift (North)`` / ``(East)``: m = 1 like a pendulum, but the capsule and
  the canopies slide horizontally together (their relative horizontal velocity less
  than half their common one), the canopies leaning into the flow —
  a wind-angle cluster's slow, heavily damped companions of its swing (the 66 s mode
  of ζ 0.84, and a real one), where the pendulum swings the capsule against them;
* ``heave``: the centre of mass's Down velocity dominates the relative motion (or is
  at least a third of it when that is along the risers); ``drift (North)`` /
  ``(East)``: the centre of mass moving horizontally with no relative motion to
  speak of (3 %; a turning frame shows it at the orbit rate);
* canopies on one vertical: ``pendulum`` when they move together, ``scissors
  (North-Down)`` / ``(East-Down)`` when opposed.

A class holds as many modes as it has states (the system pendulum, the canopies'
own swing relative to the flow, their overdamped companions): after the first,
modes of one name are numbered ``#2``, ``#3`` …: oscillatory before real, the least
damped oscillation first (so the plain ``pendulum`` is a cluster's classic swing, the
one that lasts), real ones slower first.

Left out: the zero eigenvalues of the model's symmetries — the common translation, the
heading, the canopies' tangential patterns no force restores — told apart from the
motion's poles by their eigenvectors, not their size (:mod:`.poles`: every pole of
the motion is kept, a slow real one passing through zero included, and the density's
altitude drift, about −V/(2H), is listed); and, with rigid risers, the constraint's
own stabilisation poles at λ = −β (Baumgarte rate), which are numerical, not physical. For each mode: ω_n = |λ|,
ζ = −Re λ/|λ|, damped period 2π/|Im λ|, time to half (Re λ < 0) or double amplitude
ln 2/|Re λ|. An eigenvalue with |Im λ| ≤ 1e-6·|λ| (or below the round-off
1e-7·max|λ|) is real — round-off gives real roots an imaginary part of 1e-9 — and has
no period (ζ = ±1; NaN in the table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from parafmu.model import layout

from .poles import physical_poles
from .system import derivatives, outputs, turning_to_inertial

#: |Im λ| ≤ REAL·|λ|: a real eigenvalue.
REAL = 1e-6
#: Eigenvalues within DEGENERATE·|λ| of each other form one degenerate set.
DEGENERATE = 1e-6
#: Round-off of a linearisation by finite differences, relative to the largest |λ|:
#: imaginary parts and differences below NOISE·max|λ| are not resolved.
NOISE = 1e-7
#: Families of modes (``Mode.family``); ``swing`` are those of the canopies' angles.
SWING_FAMILY = "swing"


def linearize(trim) -> control.StateSpace:
    """The linear model at a trim.

    Central differences of the model's right-hand side and outputs, the step of each
    state 1e-5·max(1, |x_j|) (python-control's own ``linearize`` takes forward steps
    of 1e-6: its error of ~1e-6 splits the symmetry's zero eigenvalues, the
    translations and the heading of a glide, into noise of 1e-3 rad/s, where a slow
    mode would be).

    Parameters
    ----------
    trim : Trim
        An equilibrium from :func:`parafmu.linearize.trim`.

    Returns
    -------
    control.StateSpace
        A, B, C, D with the states, inputs (``wind_n|e|d``) and outputs named as the
        nonlinear system's (SI; ``.`` written ``_``).
    """
    sys_ = trim.system
    x0 = np.asarray(trim.state, dtype=float)
    u0 = np.asarray(trim.inputs, dtype=float)
    rhs = lambda x, u: derivatives(0.0, x, u, trim.params, trim.rate)
    out = lambda x, u: outputs(0.0, x, u, trim.params, trim.rate)

    def jacobian(fun, z0, other, first):
        columns = []
        for j in range(len(z0)):
            h = 1e-5 * max(1.0, abs(z0[j]))
            up, down = z0.copy(), z0.copy()
            up[j] += h
            down[j] -= h
            a, b = (fun(up, other), fun(down, other)) if first else \
                (fun(other, up), fun(other, down))
            columns.append((a - b) / (2.0 * h))
        return np.column_stack(columns)

    A, C = jacobian(rhs, x0, u0, True), jacobian(out, x0, u0, True)
    B, D = jacobian(rhs, u0, x0, False), jacobian(out, u0, x0, False)
    return control.ss(A, B, C, D, states=sys_.state_labels, inputs=sys_.input_labels,
                      outputs=sys_.output_labels, name="linear")


@dataclass(frozen=True)
class Mode:
    """One mode of the linear model."""

    name: str
    eigenvalue: complex
    omega_n: float       # rad/s
    zeta: float
    damped_period: float  # s (inf for a real eigenvalue)
    time_to_half: float   # s (inf if not decaying)
    time_to_double: float  # s (inf if not growing)
    shape: dict           # fractions of the relative motion: radial, flyout (in and out
    #                       of the cone), azimuth, common, spread; heave's share
    pattern: str = ""     # the symmetry pattern, in words
    family: str = ""      # swing, stretch, heave or drift
    harmonic: int = -1    # m of the cluster pattern (-1: none)
    pair: str = ""        # "a" or "b" for a member of a degenerate pair, else ""
    vector: np.ndarray = field(default=None, repr=False, compare=False)

    @property
    def oscillatory(self) -> bool:
        return math.isfinite(self.damped_period)


_CHUTE_FIELDS = ("mass", "area", "D0", "CA", "CN0", "CN_alpha", "CN_alphadot", "alpha_trim",
                 "ref_length", "riser_length", "riser_stiffness", "riser_damping")


def _rotation(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class _Geometry:
    """The canopies' layout at the trim: local frames and the cluster's symmetry.

    ``layout`` is ``cone`` (canopies flown out and apart) or ``vertical`` (one canopy,
    or canopies on one vertical); ``symmetric`` says whether the cluster's symmetry
    operators (rotation by 2π/N and the mirror through canopy 1's plane for a cone;
    exchanging canopies and the mirror North ↦ −North on one vertical) commute with the
    linear model, so that its eigenspaces split by them.
    """

    def __init__(self, x, params, rate):
        n = self.n = params.n_chutes
        self.masses = np.array([params.capsule.mass] + [c.mass for c in params.chutes])
        self.frames, self.azimuths, self.flyouts = [], [], []
        relative = layout.positions(x)[1:] - layout.positions(x)[0]   # d_i, per canopy
        for d in relative:
            e = d / np.linalg.norm(d)
            horizontal = math.hypot(e[0], e[1])
            self.flyouts.append(math.atan2(horizontal, -e[2]))
            if horizontal < 1e-9:    # vertical riser: North and East
                cone, tangent, chi = np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), 0.0
            else:
                chi = math.atan2(e[1], e[0])
                tangent = np.array([-e[1], e[0], 0.0]) / horizontal
                cone = np.cross(tangent, e)      # outward and down, in the riser's plane
            self.frames.append((e, cone, tangent))
            self.azimuths.append(chi)
        positions = relative
        size = max(np.max(np.linalg.norm(positions, axis=1)), 1e-9)
        apart = n > 1 and min(np.linalg.norm(positions[a] - positions[b])
                              for a in range(n) for b in range(a)) > 1e-6 * size
        self.layout = "cone" if apart and min(self.flyouts) > 1e-6 else "vertical"
        offsets = np.mod(np.array(self.azimuths) - self.azimuths[0], 2 * math.pi)
        self.order = list(np.argsort(offsets)) if self.layout == "cone" else list(range(n))
        same = all(all(math.isclose(getattr(c, f), getattr(params.chutes[0], f),
                                    rel_tol=1e-12, abs_tol=1e-15) for f in _CHUTE_FIELDS)
                   for c in params.chutes)
        v = layout.velocities(x)[0]
        level = math.hypot(v[0], v[1]) <= 1e-9 * max(np.linalg.norm(v), 1e-12)
        self.mirror_ok = rate == 0.0       # a turning frame's Coriolis force has a sense
        if self.layout == "cone":
            spacing = np.mod(offsets[self.order] - 2 * math.pi * np.arange(n) / n + math.pi,
                             2 * math.pi) - math.pi
            self.symmetric = (same and level and np.max(np.abs(spacing)) < 1e-6
                              and np.ptp(self.flyouts) < 1e-6
                              and np.ptp(np.linalg.norm(positions, axis=1)) < 1e-6 * size)
        else:
            # on one vertical (or alone): symmetric about the vertical; the mirror
            # North -> -North needs no North velocity (true of every trim kind)
            self.symmetric = same and abs(v[0]) <= 1e-9 * max(np.linalg.norm(v), 1e-12)

    # -- symmetry operators on eigenvectors -------------------------------------
    def _apply(self, v, rot, perm):
        w = np.empty_like(v)
        source, target = layout.bodies(v), layout.bodies(w)
        for b_from, b_to in [(0, 0)] + [(k + 1, perm[k] + 1) for k in range(self.n)]:
            for part in range(2):       # position, velocity
                target[b_to, part] = rot @ source[b_from, part]
        return w

    def rotate(self, v):
        """The cluster turned by 2π/N (canopy order[j] to order[j+1])."""
        perm = [0] * self.n
        for j, k in enumerate(self.order):
            perm[k] = self.order[(j + 1) % self.n]
        return self._apply(v, _rotation(2 * math.pi / self.n), perm)

    def mirror(self, v):
        """Cone: reflected through canopy 1's vertical plane; one vertical: North ↦ −North."""
        if self.layout == "cone":
            psi = self.azimuths[0]
            rot = _rotation(psi) @ np.diag([1.0, -1.0, 1.0]) @ _rotation(-psi)
            perm = [0] * self.n
            for j, k in enumerate(self.order):
                perm[k] = self.order[(-j) % self.n]
            return self._apply(v, rot, perm)
        return self._apply(v, np.diag([-1.0, 1.0, 1.0]), list(range(self.n)))

    def classes(self):
        """The harmonic classes: (m, projector) with m = 0 … ⌊N/2⌋ for a cone; for one
        vertical m = 1 (the canopies together) and m = -1 (opposed)."""
        n = self.n
        if self.layout == "vertical":
            def together(v):
                w = v.copy()
                for b in range(6):
                    w[6 + b::6] = np.mean(v[6 + b::6])
                return w
            return [(1, together), (-1, lambda v: v - together(v))] if n > 1 \
                else [(1, lambda v: v)]
        out = []
        for m in range(n // 2 + 1):
            weight = 2.0 if 0 < m < n / 2 else 1.0

            def project(v, m=m, weight=weight):
                acc, w = np.zeros_like(v), v
                for j in range(n):
                    acc += weight * math.cos(2 * math.pi * m * j / n) * w
                    w = self.rotate(w)
                return acc / n
            out.append((m, project))
        return out

    # -- patterns ---------------------------------------------------------------
    def components(self, rel):
        """Per canopy (radial, cone, tangential) components of relative vectors."""
        return np.array([[r @ e, r @ c, r @ t] for r, (e, c, t) in zip(rel, self.frames)])

    def harmonics(self, values):
        """Power of the pattern ``values`` (one per canopy) in each harmonic m."""
        n = self.n
        power = np.abs(np.fft.fft(np.asarray(values)[self.order])) ** 2 / n
        out = np.zeros(n // 2 + 1)
        for k in range(n):
            out[min(k, n - k)] += power[k]
        return out


def _relative(vector, n):
    """Each canopy's velocity relative to the capsule in a state (or mode) vector."""
    velocity = layout.velocities(vector)
    return [velocity[i] - velocity[0] for i in range(1, n + 1)]


def _centre_of_mass_velocity(vector, masses):
    velocity = layout.velocities(vector)
    return sum(m * velocity[b] for b, m in enumerate(masses)) / sum(masses)


def _shape(vector, geo):
    """Fractions of the relative motion (and heave's share of the kinetic energy)."""
    n = geo.n
    rel = _relative(vector, n)
    comps = geo.components(rel)
    mean = sum(rel) / n
    relative = sum(np.linalg.norm(r) ** 2 for r in rel) or 1.0
    masses = geo.masses
    v_cm = _centre_of_mass_velocity(vector, masses)
    down, level = abs(v_cm[2]) ** 2, abs(v_cm[0]) ** 2 + abs(v_cm[1]) ** 2
    per_canopy = sum(np.linalg.norm(r) ** 2 for r in rel) / n
    return {"cm_down": down, "cm_level": level, "per_canopy": per_canopy,
            "heave": down / (down + per_canopy or 1.0),"radial": float(np.sum(np.abs(comps[:, 0]) ** 2)) / relative,
            "flyout": float(np.sum(np.abs(comps[:, 1]) ** 2)) / relative,
            "azimuth": float(np.sum(np.abs(comps[:, 2]) ** 2)) / relative,
            "common": n * np.linalg.norm(mean) ** 2 / relative,
            "spread": sum(np.linalg.norm(r - mean) ** 2 for r in rel) / relative,
            }, comps, mean


def _classify(vector, geo, m=None):
    """(family, m, component, shape): family heave | stretch | swing; m the harmonic
    (given when the vector was projected on its class, else the strongest); component
    1 (in and out of the cone) or 2 (tangential) for a cone's swing."""
    shape, comps, mean = _shape(vector, geo)
    # the centre of mass's motion against the canopies' relative motion (per canopy)
    if shape["cm_down"] > 10.0 * shape["per_canopy"] \
            or (shape["radial"] > 0.5 and shape["cm_down"] >= 0.1 * shape["per_canopy"]):
        return "heave", -1, None, shape
    if shape["cm_level"] > 1e3 * shape["per_canopy"]:
        return "drift", -1, None, shape
    if shape["radial"] > 0.5:
        if geo.layout == "cone" and m is None:
            m = int(np.argmax(geo.harmonics(comps[:, 0])))
        return "stretch", (m if geo.layout == "cone" else -1), 0, shape
    if geo.layout == "vertical":
        if m is None:
            m = 1 if shape["common"] >= shape["spread"] else -1
        return "swing", m, None, shape
    pc, pt = geo.harmonics(comps[:, 1]), geo.harmonics(comps[:, 2])
    if m is None:
        m = int(np.argmax(pc + pt))
    if m == 1:
        return "swing", 1, None, shape
    return "swing", m, 1 if pc[m] >= pt[m] else 2, shape


def _plane(vector, geo, spread=False):
    rel = _relative(vector, geo.n)
    mean = sum(rel) / geo.n
    if spread:
        north = sum(abs(r[0] - mean[0]) ** 2 for r in rel)
        east = sum(abs(r[1] - mean[1]) ** 2 for r in rel)
    else:
        north, east = abs(mean[0]) ** 2, abs(mean[1]) ** 2
    return "North" if north >= east else "East"


def _name(family, m, component, vector, geo, pair):
    """Name and pattern text of a classified mode."""
    n = geo.n
    suffix = f" ({pair})" if pair else ""
    member = ""
    if pair:
        member = (f"; member ({pair}) of the degenerate pair: "
                  + ("symmetric" if pair == "a" else "antisymmetric")
                  + " about canopy 1's vertical plane")
    if family == "heave":
        return "heave", "the centre of mass's Down motion, the risers stretching with it"
    if family == "drift":
        v_cm = _centre_of_mass_velocity(vector, geo.masses)
        way = "North" if abs(v_cm[0]) >= abs(v_cm[1]) else "East"
        return (f"drift ({way})", f"the whole system moving {way} (relative to the "
                "frame), the canopies with it: their relative motion below 3 % of the "
                "centre of mass's")
    if family == "stretch":
        if m < 0:
            return "riser stretch", "along the risers"
        if m == 0:
            return "riser stretch", "along the risers, m=0: every riser together"
        return (f"riser stretch m={m}{suffix}",
                f"along the risers, m={m} over the cluster{member}")
    if m == 1 and _sliding(vector):
        plane = _plane(vector, geo)
        return (f"lateral drift ({plane})",
                f"the whole system sliding {plane}, the canopies leaning with it: capsule "
                "and canopies moving together (relative motion under half the common), "
                "where a pendulum swings the capsule against them")
    if geo.layout == "vertical":
        if m == 1:
            plane = _plane(vector, geo)
            return (f"pendulum ({plane}-Down)",
                    f"symmetric: the canopies together, the system swinging in the "
                    f"{plane}-Down plane")
        plane = _plane(vector, geo, spread=True)
        return (f"scissors ({plane}-Down)",
                f"opposed: canopies on one vertical swinging against each other, "
                f"{plane}-Down")
    if m == 1:
        plane = _plane(vector, geo)
        return (f"pendulum ({plane}-Down)",
                f"symmetric m=1: the canopies together, the cluster swinging in the "
                f"{plane}-Down plane" + (" (one of a degenerate pair)" if n >= 3 else ""))
    if component == 1:
        if m == 0:
            return ("scissors" if n == 2 else "breathing",
                    "radial m=0: every canopy in and out of the flyout cone together"
                    + (" (two canopies: the report's scissors)" if n == 2 else ""))
        return (f"breathing m={m}{suffix}",
                f"radial m={m}: in and out of the flyout cone, {m} lobes{member}")
    if m == 0:
        return "yaw", "tangential m=0: the cluster turning about the vertical"
    return (f"scissors m={m}{suffix}",
            f"tangential m={m}: neighbouring canopies closing on one another{member}")


def _sliding(vector) -> bool:
    """Whether capsule and canopies slide horizontally together: the canopies' mean
    horizontal velocity relative to the capsule's less than half their common one
    (a pendulum moves them against each other, about a point between or above)."""
    v = layout.velocities(np.asarray(vector))[:, :2]
    capsule, canopies = v[0], v[1:].mean(axis=0)
    common = np.linalg.norm(capsule + canopies) / 2.0
    return common > 0.0 and np.linalg.norm(canopies - capsule) < 0.5 * common


def _basis(vectors, scale):
    """Orthonormal basis of the span of ``vectors`` (columns), rank at 1e-3·scale (the
    eigenvectors of slow modes carry a round-off of 1e-6 of the fast ones' scale)."""
    if vectors.shape[1] == 0:
        return vectors
    u, s, _ = np.linalg.svd(vectors, full_matrices=False)
    return u[:, s > 1e-3 * scale]


def _ritz(basis, A):
    """Eigenpairs of A restricted to the (invariant) span of ``basis`` (orthonormal)."""
    if basis.shape[1] == 1:
        v = basis[:, 0]
        return [(complex(np.vdot(v, A @ v)), v)]
    values, vectors = np.linalg.eig(basis.conj().T @ A @ basis)
    return [(complex(values[k]), basis @ vectors[:, k]) for k in range(len(values))]


def _split(group, geo, A, tol):
    """Members of a set of (nearly) degenerate eigenvectors, each in one symmetry
    class: (eigenvalue, vector, m, pair tag). The group's span is projected on each
    harmonic class (and mirror parity) and A is diagonalised in each part."""
    V = np.column_stack([v for _, v in group])
    if not geo.symmetric:
        return [(lam, v, None, "") for lam, v in group]
    scale = np.linalg.svd(V, compute_uv=False)[0]
    members = []
    for m, project in geo.classes():
        W = _basis(np.column_stack([project(V[:, k]) for k in range(V.shape[1])]), scale)
        if W.shape[1] == 0:
            continue
        paired = geo.layout == "cone" and 0 < m < geo.n / 2
        if geo.mirror_ok:
            parts = []
            for sign, tag in ((1.0, "a"), (-1.0, "b")):
                part = _basis(np.column_stack([(W[:, k] + sign * geo.mirror(W[:, k])) / 2
                                               for k in range(W.shape[1])]), 1.0)
                parts.append((part, tag if paired else ""))
        else:
            parts = [(W, "")]
        for basis, tag in parts:
            if basis.shape[1]:
                members += [[lam, v, m, tag] for lam, v in _ritz(basis, A)]
    if len(members) != len(group):
        return [(lam, v, None, "") for lam, v in group]
    # a degenerate pendulum pair: the members swinging North-Down and East-Down
    pend = [k for k, (_, _, m, _) in enumerate(members) if m == 1 and geo.layout == "cone"]
    if len(pend) == 2 and abs(members[pend[0]][0] - members[pend[1]][0]) <= tol:
        a, b = members[pend[0]][1], members[pend[1]][1]
        north = lambda v: sum(_relative(v, geo.n))[0]
        east = lambda v: sum(_relative(v, geo.n))[1]
        va, vb = east(b) * a - east(a) * b, north(b) * a - north(a) * b
        if np.linalg.norm(va) > 1e-9 and np.linalg.norm(vb) > 1e-9:
            for k, v in zip(pend, (va, vb)):
                members[k][1] = v
                members[k][0] = complex(np.vdot(v, A @ v) / np.vdot(v, v))
    return [tuple(m) for m in members]


def _normalised(v):
    v = np.asarray(v, dtype=complex)
    k = int(np.argmax(np.abs(v)))
    v = v / v[k]
    return v / np.linalg.norm(v)


def modes(trim, linear=None) -> list[Mode]:
    """The modes at a trim, least damped first.

    Parameters
    ----------
    trim : Trim
        An equilibrium from :func:`parafmu.linearize.trim`.
    linear : control.StateSpace, optional
        Its linear model (default: :func:`linearize` of it).

    Returns
    -------
    list of Mode
        One per complex pair and one per real eigenvalue: name (by the cluster's
        symmetry), eigenvalue [1/s], ω_n [rad/s], ζ, period [s] and a description of
        the motion.
    """
    linear = linearize(trim) if linear is None else linear
    n = trim.params.n_chutes
    # the symmetries' zeros removed by their eigenvectors, every pole of the motion kept
    values, vectors, A = physical_poles(np.asarray(linear.A), trim.state, trim.params)
    x = turning_to_inertial(trim.state, trim.rate)
    geo = _Geometry(x, trim.params, trim.rate)
    # the round-off of the eigenvalues: relative to each, and to the largest
    noise = NOISE * np.max(np.abs(values), initial=0.0)
    kept = []
    for k, lam in enumerate(values):
        real = abs(lam.imag) <= max(REAL * abs(lam), noise)
        if lam.imag < 0 and not real:
            continue   # the conjugate stands for the pair
        v = vectors[:, k]
        if real:      # the real eigenvector (its largest component made real)
            v = (v / v[int(np.argmax(np.abs(v)))]).real.astype(complex)
        kept.append((complex(lam.real, 0.0) if real else complex(lam), v))
    used = [False] * len(kept)
    found = []
    for a, (lam, _) in enumerate(kept):
        if used[a]:
            continue
        tol = max(DEGENERATE * abs(lam), noise)
        group = [b for b in range(a, len(kept)) if not used[b]
                 and abs(kept[b][0] - lam) <= tol]
        for b in group:
            used[b] = True
        for lam_, vec, m, tag in _split([kept[b] for b in group], geo, A, tol):
            if abs(lam_.imag) <= max(REAL * abs(lam_), noise):
                lam_ = complex(lam_.real, 0.0)
            family, m_, component, shape = _classify(vec, geo, m)
            paired = tag if (geo.layout == "cone" and family != "heave"
                             and 0 < m_ < n / 2 and not (family == "swing" and m_ == 1)) else ""
            name, pattern = _name(family, m_, component, vec, geo, paired)
            found.append(_mode(name, lam_, shape, pattern, family, m_, paired, vec))
    return sorted(_numbered(found), key=lambda m: (m.zeta, m.omega_n))


def _numbered(found):
    """Modes sharing a name (one symmetry class has as many modes as its states allow)
    numbered ``#2``, ``#3`` … after the first: oscillatory before real, least damped
    first (the plain name is the class's least-damped oscillation: a cluster's classic
    swing, not a slower but heavily damped companion), then slower first."""
    from dataclasses import replace
    out, groups = [], {}
    for m in found:
        groups.setdefault(m.name, []).append(m)
    for name, group in groups.items():
        group.sort(key=lambda m: (not m.oscillatory, round(m.zeta, 9) if m.oscillatory
                                  else 0.0, m.omega_n))
        out += [replace(m, name=f"{name} #{k + 1}") if k else m for k, m in enumerate(group)]
    return out


def _mode(name, lam, shape, pattern, family, m, pair, vector):
    w = abs(lam)
    zeta = -lam.real / w if w > 0 else 0.0
    real = lam.imag == 0.0
    return Mode(name, complex(lam), w, zeta,
                math.inf if real else 2 * math.pi / abs(lam.imag),
                math.log(2) / -lam.real if lam.real < 0 else math.inf,
                math.log(2) / lam.real if lam.real > 0 else math.inf, shape, pattern,
                family, m if m is not None else -1, pair, _normalised(vector))


def modes_table(found) -> "pandas.DataFrame":
    """The modes as a DataFrame (ω_n [rad/s], ζ, periods and times [s]; a real
    eigenvalue has no period: NaN)."""
    import pandas as pd
    return pd.DataFrame([{
        "mode": m.name, "pattern": m.pattern, "eigenvalue": m.eigenvalue,
        "omega_n [rad/s]": m.omega_n, "zeta": m.zeta,
        "damped period [s]": m.damped_period if m.oscillatory else math.nan,
        "time to half [s]": m.time_to_half, "time to double [s]": m.time_to_double}
        for m in found])
