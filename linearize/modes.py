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
  (North-Down)`` / ``(East-Down)`` when opposed;
* a rigid capsule (``capsule.model = rigid``; its linear attitude in
  :mod:`.coordinates`): ``capsule roll rock``, ``capsule pitch rock``, ``capsule yaw``
  — the capsule's own modes, where its rotation holds more of the mode's kinetic
  energy (in the centre of mass's frame, the mode's full eigenvector,
  :func:`.poles.lifted`) than the canopies (with their normal air mass) or its
  translation, and at least :data:`OWN_SHARE` of it, named by the body axis it turns
  about most (the rocking couples to the pendulum of its plane); ``confluence
  bounce`` / ``confluence sway (North|East)``: a harness's confluence moving on its
  legs (relative to the capsule's rigid motion) faster than every other body moves,
  along or across the vertical. The risers are then taken from their lower ends
  (attach point or confluence); on one vertical the mirror East ↦ −East splits the
  patterns further (roll from pitch and yaw), and a split is kept only where its
  parts are eigenvectors (the operators are symmetries of that capsule). A point
  capsule's names are unchanged.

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
from parafmu.model.air_mass import has_air_mass
from parafmu.model.workspace import W

from .coordinates import Coordinates, riser_ends
from .poles import lifted, physical_poles, symmetry_subspace
from .steps import linear_steps
from .system import derivatives, evaluation, outputs, signal, turning_to_inertial

#: |Im λ| ≤ REAL·|λ|: a real eigenvalue.
REAL = 1e-6
#: Eigenvalues within DEGENERATE·|λ| of each other form one degenerate set.
DEGENERATE = 1e-6
#: Round-off of a linearisation by finite differences, relative to the largest |λ|:
#: imaginary parts and differences below NOISE·max|λ| are not resolved.
NOISE = 1e-7
#: A rigid capsule's own mode: its rotation holds more of the mode's kinetic energy (in
#: the centre of mass's frame) than the canopies or its translation, and at least
#: OWN_SHARE of the whole.
OWN_SHARE = 0.1
#: Families of modes (``Mode.family``); ``swing`` are those of the canopies' angles.
SWING_FAMILY = "swing"


def linearize(trim) -> control.StateSpace:
    """The linear model at a trim.

    Central differences of the model's right-hand side and outputs, the step of each
    state 1e-5·max(1, |x_j|) (python-control's own ``linearize`` takes forward steps
    of 1e-6: its error of ~1e-6 splits the symmetry's zero eigenvalues, the
    translations and the heading of a glide, into noise of 1e-3 rad/s, where a slow
    mode would be). A rigid capsule's model is linearised in the minimal attitude of
    :mod:`.coordinates` (three small rotations and the body rates; the steps of
    :func:`.steps.linear_steps`).

    Parameters
    ----------
    trim : Trim
        An equilibrium from :func:`parafmu.linearize.trim`.

    Returns
    -------
    control.StateSpace
        A, B, C, D with the states, inputs (``wind_n|e|d``; a rigid capsule's external
        loads too) and outputs named as the nonlinear system's (SI; ``.`` written
        ``_``; a rigid capsule's linear states ``capsule_rot_x`` …, :mod:`.coordinates`).
    """
    if trim.params.rigid_capsule:
        return _linearize_rigid(trim)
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


def _linearize_rigid(trim) -> control.StateSpace:
    """:func:`linearize` of a rigid capsule's system, in the linear state ξ of
    :mod:`.coordinates` about the trim's attitude: ξ̇ = ξ̇(x(ξ), f(x(ξ))), each step
    the one the floating-point state really takes, (ξ_j + h) − ξ_j."""
    sys_ = trim.system
    coords = Coordinates(trim.params, trim.state)
    xi0 = coords.to_linear(trim.state)
    u0 = np.asarray(trim.inputs, dtype=float)

    def rhs(xi, u):
        x = coords.to_full(xi)
        return coords.linear_rate(x, derivatives(0.0, x, u, trim.params, trim.rate))

    def out(xi, u):
        return outputs(0.0, coords.to_full(xi), u, trim.params, trim.rate)

    def jacobian(fun, z0, other, first, steps):
        columns = []
        for j in range(len(z0)):
            up, down = z0.copy(), z0.copy()
            up[j] += steps[j]
            down[j] -= steps[j]
            a, b = (fun(up, other), fun(down, other)) if first else \
                (fun(other, up), fun(other, down))
            columns.append((a - b) / (up[j] - down[j]))
        return np.column_stack(columns)

    state_steps, input_steps = linear_steps(trim, coords)
    A = jacobian(rhs, xi0, u0, True, state_steps)
    C = jacobian(out, xi0, u0, True, state_steps)
    B = jacobian(rhs, u0, xi0, False, input_steps)
    D = jacobian(out, u0, xi0, False, input_steps)
    return control.ss(A, B, C, D, states=[signal(s) for s in coords.names()],
                      inputs=sys_.input_labels, outputs=sys_.output_labels, name="linear")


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
    linear model, so that its eigenspaces split by them. With a rigid capsule the risers
    are taken from their lower ends (attach point or confluence), the operators turn
    the capsule's attitude with the bodies (a pseudovector: −M for a mirror M, in the
    body axes of the trim's attitude) and, on one vertical, the mirror East ↦ −East
    splits the patterns further (roll from pitch and yaw); whether they are symmetries
    of the model is checked on each split (:func:`_split`).
    """

    def __init__(self, x, params, rate):
        n = self.n = params.n_chutes
        self.coords = Coordinates(params, x)
        self.rigid, self.harness = params.rigid_capsule, params.has_harness
        self.masses = np.array([params.capsule.mass] + [c.mass for c in params.chutes]
                               + ([params.harness.confluence_mass] if self.harness else []))
        self.frames, self.azimuths, self.flyouts = [], [], []
        self.R0 = self.coords.rotation_of(x)
        self.ends = riser_ends(x, params)[0]
        # each riser from its lower end: d_i, per canopy
        relative = self.coords.positions(x)[1:n + 1] - self.ends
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
        v = self.coords.velocities(x)[0]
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

        # a rigid capsule's riser arms (NED, from the CG) and the inertias its modes'
        # kinetic energies weigh: each canopy's across its riser (its mass and the
        # normal air mass the model holds with it), the capsule's rotation's
        r = self.coords.positions(x)
        self.arms = self.ends - r[0]
        self.confluence_arm = r[n + 1] - r[0] if self.harness else None
        if self.rigid:
            self.inertia = params.inertia
            self.reach = max([0.0] + [float(np.linalg.norm(a)) for a in self.arms]
                             + ([float(np.linalg.norm(self.confluence_arm))]
                                if self.harness else []))
            work, _ = evaluation(0.0, x, np.zeros(3), params)
            glob, chutes, _ = params.packed
            self.swing_masses = np.array([
                c.mass + (work[i, W.air_normal] if has_air_mass(chutes, i) else 0.0)
                for i, c in enumerate(params.chutes)])

    def lift(self, vector):
        """A mode's vector with the common translation and drift that go with it
        (:func:`.poles.lifted`; set :attr:`full_A`, :attr:`symmetry` first)."""
        vector = np.asarray(vector, dtype=complex)
        lam = complex(np.vdot(vector, self.projected @ vector) / np.vdot(vector, vector))
        return lifted(self.full_A, self.symmetry, vector, lam)

    def end_velocities(self, vector):
        """Each riser's lower end's velocity in a vector of the linear state, to first
        order: the capsule's, its attach point's v_0 + (R₀·ω) × R₀·ρ_k, or the
        confluence's."""
        v = self.coords.velocities(vector)
        if self.harness:
            return [v[self.n + 1]] * self.n
        if not self.rigid:
            return [v[0]] * self.n
        omega = self.R0 @ vector[self.coords.rates]
        return [v[0] + np.cross(omega, arm) for arm in self.arms]

    def energies(self, vector):
        """Shares of a rigid capsule's mode's kinetic energy, in the centre of mass's
        frame: ``rotation`` ½·ωᴴ·I·ω (``axes``: each body axis's I_kk·|ω_k|²),
        ``canopies`` Σ ½·m_i·|v_i − v_cm|² (m_i with the normal air mass the model
        holds with it), ``translation`` the capsule's ½·m_0·|v_0 − v_cm|²,
        ``confluence`` ½·m_c·|v_c − v_0 − ω × (r_c − r_0)|² (on its legs) and
        ``centre`` ½·M·|v_cm|²; and the speeds the confluence family compares: the
        confluence's on its legs, the largest of the other bodies' relative to the
        centre of mass and of the capsule's turn at its farthest riser or leg end."""
        omega = np.asarray(vector[self.coords.rates])
        v = self.coords.velocities(vector)
        v_cm = _centre_of_mass_velocity(vector, self.masses)
        rotation = 0.5 * float(np.real(np.conj(omega) @ self.inertia @ omega))
        canopies = 0.5 * sum(m * float(np.linalg.norm(v[i] - v_cm)) ** 2
                             for i, m in enumerate(self.swing_masses, start=1))
        translation = 0.5 * self.masses[0] * float(np.linalg.norm(v[0] - v_cm)) ** 2
        confluence = 0.0
        if self.harness:
            own = v[self.n + 1] - v[0] - np.cross(self.R0 @ omega, self.confluence_arm)
            confluence = 0.5 * self.masses[-1] * float(np.linalg.norm(own)) ** 2
        centre = 0.5 * float(np.sum(self.masses)) * float(np.linalg.norm(v_cm)) ** 2
        total = rotation + canopies + translation + confluence + centre or 1.0
        other = [float(np.linalg.norm(v[b] - v_cm)) for b in range(self.n + 1)]
        other.append(float(np.linalg.norm(omega)) * self.reach)
        return {"rotation": rotation / total, "canopies": canopies / total,
                "translation": translation / total, "confluence": confluence / total,
                "centre": centre / total, "axes": np.diag(self.inertia) * np.abs(omega) ** 2,
                "confluence_speed": (2.0 * confluence / self.masses[-1]) ** 0.5
                if self.harness else 0.0, "other_speed": max(other)}

    # -- symmetry operators on eigenvectors -------------------------------------
    def _apply(self, v, rot, perm):
        w = np.empty_like(v)
        count = self.coords.count
        source, target = layout.bodies(v, count), layout.bodies(w, count)
        pairs = [(0, 0)] + [(k + 1, perm[k] + 1) for k in range(self.n)]
        if self.harness:
            pairs.append((self.n + 1, self.n + 1))
        for b_from, b_to in pairs:
            for part in range(2):       # position, velocity
                target[b_to, part] = rot @ source[b_from, part]
        if self.rigid:      # the capsule's turn and rates: pseudovectors, body axes
            turn = np.linalg.det(rot) * (self.R0.T @ rot @ self.R0)
            for part in (self.coords.rotation, self.coords.rates):
                w[part] = turn @ v[part]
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

    def mirrors(self):
        """The mirrors the eigenspaces split by: :meth:`mirror`; on one vertical under a
        rigid capsule, East ↦ −East too (roll apart from pitch and yaw)."""
        if not self.mirror_ok:
            return []
        if self.rigid and self.layout == "vertical":
            east = lambda v: self._apply(v, np.diag([1.0, -1.0, 1.0]), list(range(self.n)))
            return [self.mirror, east]
        return [self.mirror]

    def classes(self):
        """The harmonic classes: (m, projector) with m = 0 … ⌊N/2⌋ for a cone; for one
        vertical m = 1 (the canopies together) and m = -1 (opposed)."""
        n = self.n
        if self.layout == "vertical":
            def together(v):
                w = v.copy()      # the canopies' states (bodies 1..N) at their mean
                for b in range(6):
                    w[6 + b:6 * (n + 1):6] = np.mean(v[6 + b:6 * (n + 1):6])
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


def _relative(vector, geo):
    """Each canopy's velocity relative to its riser's lower end (the capsule; a rigid
    capsule's attach point, moving with its rates, or a harness's confluence) in a
    state (or mode) vector of the linear state."""
    velocity = geo.coords.velocities(vector)
    ends = geo.end_velocities(vector)
    return [velocity[i] - ends[i - 1] for i in range(1, geo.n + 1)]


def _centre_of_mass_velocity(vector, masses):
    velocity = layout.velocities(vector, len(masses))
    return sum(m * velocity[b] for b, m in enumerate(masses)) / sum(masses)


def _shape(vector, geo):
    """Fractions of the relative motion (and heave's share of the kinetic energy)."""
    n = geo.n
    rel = _relative(vector, geo)
    comps = geo.components(rel)
    mean = sum(rel) / n
    relative = sum(np.linalg.norm(r) ** 2 for r in rel) or 1.0
    masses = geo.masses
    v_cm = _centre_of_mass_velocity(vector, masses)
    down, level = abs(v_cm[2]) ** 2, abs(v_cm[0]) ** 2 + abs(v_cm[1]) ** 2
    per_canopy = sum(np.linalg.norm(r) ** 2 for r in rel) / n
    shape = {"cm_down": down, "cm_level": level, "per_canopy": per_canopy,
             "heave": down / (down + per_canopy or 1.0),
             "radial": float(np.sum(np.abs(comps[:, 0]) ** 2)) / relative,
             "flyout": float(np.sum(np.abs(comps[:, 1]) ** 2)) / relative,
             "azimuth": float(np.sum(np.abs(comps[:, 2]) ** 2)) / relative,
             "common": n * np.linalg.norm(mean) ** 2 / relative,
             "spread": sum(np.linalg.norm(r - mean) ** 2 for r in rel) / relative,
             }
    if geo.rigid:
        shape.update(geo.energies(geo.lift(vector)))
    return shape, comps, mean


def _classify(vector, geo, m=None):
    """(family, m, component, shape): family capsule | confluence | heave | stretch |
    swing; m the harmonic (given when the vector was projected on its class, else the
    strongest); component 1 (in and out of the cone) or 2 (tangential) for a cone's
    swing; a rigid capsule's mode its axis (0, 1, 2: body x, y, z) as the component."""
    shape, comps, mean = _shape(vector, geo)
    if geo.rigid:
        # a confluence moving on its legs, faster than any other body moves (the
        # light fitting's own modes: the others barely move); else the capsule's own
        # rotation when it holds more of the kinetic energy (centre-of-mass frame) than
        # the canopies and the capsule's translation, and at least OWN_SHARE of it
        if geo.harness and shape["confluence_speed"] > shape["other_speed"]:
            return "confluence", -1, None, shape
        if shape["rotation"] >= max(shape["canopies"], shape["translation"], OWN_SHARE):
            return "capsule", -1, int(np.argmax(shape["axes"])), shape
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
    rel = _relative(vector, geo)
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
    if family == "capsule":
        return _capsule_name(component)
    if family == "confluence":
        return _confluence_name(vector, geo)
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
    if m == 1 and _sliding(vector, geo):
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


#: A rigid capsule's modes by the body axis its rotation holds most energy about.
_CAPSULE_MODES = (
    ("capsule roll rock", "the capsule rocking about its body x axis (roll), its "
     "rotation holding most of the motion's kinetic energy"),
    ("capsule pitch rock", "the capsule rocking about its body y axis (pitch), its "
     "rotation holding most of the motion's kinetic energy"),
    ("capsule yaw", "the capsule turning about its body z axis (its symmetry axis, "
     "yaw), its rotation holding most of the motion's kinetic energy"))


def _capsule_name(axis):
    """Name and pattern of a rigid capsule's own mode about body ``axis`` (0, 1, 2)."""
    return _CAPSULE_MODES[axis]


def _confluence_name(vector, geo):
    """Name and pattern of a harness's confluence moving on its legs: ``confluence
    bounce`` along the Down axis, ``confluence sway (North|East)`` across it."""
    v = geo.coords.velocities(vector)
    omega = geo.R0 @ np.asarray(vector[geo.coords.rates])
    own = np.abs(v[geo.n + 1] - v[0] - np.cross(omega, geo.confluence_arm)) ** 2
    if own[2] >= own[0] + own[1]:
        return ("confluence bounce", "the harness's confluence bouncing up and down on "
                "its legs, relative to the capsule")
    way = "North" if own[0] >= own[1] else "East"
    return (f"confluence sway ({way})", f"the harness's confluence swaying {way} on its "
            "legs, relative to the capsule")


def _sliding(vector, geo) -> bool:
    """Whether capsule and canopies slide horizontally together: the canopies' mean
    horizontal velocity relative to the capsule's less than half their common one
    (a pendulum moves them against each other, about a point between or above)."""
    v = geo.coords.velocities(np.asarray(vector))[:, :2]
    capsule, canopies = v[0], v[1:geo.n + 1].mean(axis=0)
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
        parts = [(W, "")]
        for number, mirror in enumerate(geo.mirrors()):
            split = []
            for part, tag in parts:
                if not part.shape[1]:
                    continue
                for sign, half in ((1.0, "a"), (-1.0, "b")):
                    basis = _basis(np.column_stack([(part[:, k] + sign * mirror(part[:, k]))
                                                    / 2 for k in range(part.shape[1])]), 1.0)
                    split.append((basis, half if paired and number == 0 else tag))
            parts = split
        for basis, tag in parts:
            if basis.shape[1]:
                members += [[lam, v, m, tag] for lam, v in _ritz(basis, A)]
    if len(members) != len(group):
        return [(lam, v, None, "") for lam, v in group]
    if geo.rigid and any(np.linalg.norm(A @ v - lam * v) > tol * np.linalg.norm(v)
                         for lam, v, _, _ in members):
        # the operators are not symmetries of this capsule (its inertia, attach points
        # or hang attitude): the parts are not eigenvectors
        return [(lam, v, None, "") for lam, v in group]
    # a degenerate pendulum pair: the members swinging North-Down and East-Down
    pend = [k for k, (_, _, m, _) in enumerate(members) if m == 1 and geo.layout == "cone"]
    if len(pend) == 2 and abs(members[pend[0]][0] - members[pend[1]][0]) <= tol:
        a, b = members[pend[0]][1], members[pend[1]][1]
        north = lambda v: sum(_relative(v, geo))[0]
        east = lambda v: sum(_relative(v, geo))[1]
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
    x = turning_to_inertial(trim.state, trim.rate, trim.params)
    geo = _Geometry(x, trim.params, trim.rate)
    if geo.rigid:    # the energies of a rigid capsule's modes, from the full vectors
        geo.full_A, geo.projected = np.asarray(linear.A), A
        geo.symmetry = symmetry_subspace(geo.full_A, trim.state, trim.params)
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
