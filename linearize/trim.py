"""Trim: equilibrium descents, glides, flyout equilibria and maypole orbits.

A descent is never an equilibrium of position, so a trim holds the capsule's position
where it starts (``init.h``) and solves for a state in which every body moves with one
common velocity (no canopy moves relative to the capsule) and no body accelerates.
The unknowns are that common velocity (the components a kind leaves free) and each
canopy's position relative to the capsule (its riser's direction and, for elastic
risers, its stretch; held where they start with locked risers). The conditions are
the accelerations of every body, the capsule's included, each divided by its force
scale S_b = (Σ |forces on body b|)/m_b ≥ g, solved by least squares
(Levenberg–Marquardt) on the model's own right-hand side (:mod:`.system`).

* **q free** (``aero.q_fixed`` = 0, the aerodynamics from the air speed): every body's
  acceleration vanishes, and the descent speed is solved. ``descent``, ``flyout`` and
  ``maypole`` hold the horizontal velocity at 0 (vertical descent; for the maypole in
  the frame turning with the orbit); ``glide`` holds North at 0 and solves East and
  Down.
* **q fixed** (``aero.q_fixed`` > 0: the speed does not enter the aerodynamics, and
  the prescribed q∞ need not balance the weight): every velocity is held at
  ``init.v_*``, the accelerations of the canopies relative to the capsule vanish,
  and the common acceleration that the prescribed q leaves (nothing can balance it)
  is reported as ``Trim.common_acceleration``, not hidden in the residual.

First guesses: the canopies at their ``chute[i].init_*`` angles (``flyout``: a canopy
at zero flyout starts at its trim angle, and canopies that start on one another are
spread evenly in azimuth), and, where no ``init.v_*`` is given, the closed-form
terminal velocity :func:`terminal_velocity` (Σ q_i S_i C_A,i = weight, q_i at the
density of canopy i's altitude; along the glide angle α_trim for a glide).

Canopies that inflate or reef are trimmed in one configuration, their drag areas held
(:mod:`.configuration`): by default the final one, full open; ``stage=k`` for reefed
stage k.

**A rigid capsule** (``capsule.model = rigid``) adds its attitude and, with a harness,
the confluence to the unknowns: a small turn δθ of the capsule from its starting
attitude (``init.phi|theta|psi``; body axes, q = q₀ ⊗ (1, δθ/2), :mod:`.coordinates`)
and the confluence's position relative to the capsule's CG; each canopy's position is
then taken relative to its riser's lower end (its attach point, or the confluence),
so that the canopies turn with the capsule. The body rates are held at the frame's
turn, ω = Rᵀ·Ω (zero but for a maypole), and the conditions gain the capsule's
angular acceleration as the moment it leaves, I·ω̇, divided by the moment scale
M_s = m_0·S_0·ρ_max (the capsule's force scale at its reach ρ_max, the farthest
attach point or the aerodynamic reference length, at least 1 m), and the
confluence's acceleration (by its own force scale: its weight, risers and legs). The
capsule's turn about the vertical, like a canopy's azimuth, is neutral and pinned
where it starts in the first solve. The hang attitude is the one in which the
risers' and legs' pull passes through the CG (with the capsule's own aerodynamic
moment, if any): a capsule whose attach point sits δ across and l above the CG hangs
pitched by atan(δ/l).

The residual is the largest |a_b|/S_b (relative to the canopy's own force scale, so
that a 300 lb canopy carrying 7000 lb is held to the same relative accuracy as the
capsule), and |I·ω̇|/M_s for a rigid capsule's turn; a trim whose residual exceeds
``tolerance`` raises :class:`TrimError`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from parafmu.model import layout
from parafmu.model.choices import AeroAngle, AlphaDot, RiserModel
from parafmu.model.atmosphere import density
from parafmu.model.initial import initial_state
from parafmu.model.report_units import to_report
from parafmu.model.workspace import A

from .configuration import configured
from .coordinates import Coordinates, quaternion_product, riser_ends
from .system import (derivatives, evaluation, input_names, nonlinear_system, output_list,
                     outputs, turning_to_inertial)

KINDS = ("descent", "glide", "flyout", "maypole")
#: Default largest accepted residual, relative to each body's force scale.
TOLERANCE = 1e-9


class TrimError(RuntimeError):
    """No trim was found (the message gives the residual)."""


@dataclass
class Trim:
    """An operating point of the model.

    Attributes
    ----------
    kind : str
    params : Parameters
    state, inputs : ndarray
        The trim state (in the turning frame for a maypole) and wind input.
    rate : float
        Turning rate of the state's frame [rad/s] (maypole), else 0.
    residual : float
        Largest remaining acceleration of the solved conditions, relative to the force
        scale of its body (see the module text).
    system : control.NonlinearIOSystem
        The system the trim belongs to.
    accelerations : ndarray, shape (B, 3)
        Every body's acceleration at the trim [m/s2] (capsule first, then the N
        canopies and a harness's confluence: B bodies; in the turning frame for a
        maypole).
    scales : ndarray, shape (B,)
        Each body's force scale S_b [m/s2].
    common_acceleration : ndarray, shape (3,)
        The capsule's acceleration when q is fixed (the prescribed q does not balance
        the weight exactly; every body shares it at the trim); zeros when q is free.
    tolerance : float
        The accepted residual.
    configuration : str
        The canopies' configuration, in words (:mod:`.configuration`); ``params`` are
        those of that configuration, every drag area held.
    angular_acceleration : ndarray, shape (3,)
        A rigid capsule's angular acceleration at the trim, body axes [rad/s2] (zeros
        for a point capsule).
    moment_scale : float
        A rigid capsule's moment scale M_s [N m] (see the module text; 0 for a point
        capsule).
    """

    kind: str
    params: object
    state: np.ndarray
    inputs: np.ndarray
    rate: float
    residual: float
    system: object = field(repr=False)
    accelerations: np.ndarray = field(default=None, repr=False)
    scales: np.ndarray = field(default=None, repr=False)
    common_acceleration: np.ndarray = field(default=None, repr=False)
    tolerance: float = TOLERANCE
    configuration: str = "full open (no inflation or reefing)"
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3), repr=False)
    moment_scale: float = 0.0

    @property
    def q_fixed(self) -> bool:
        return self.params.aero.q_fixed > 0.0

    def outputs(self) -> dict[str, float]:
        """Every output at the trim, by name (SI)."""
        y = self.system.output(0.0, self.state, self.inputs)
        return dict(zip(output_list(self.params.n_chutes), y))

    def residual_accelerations(self) -> np.ndarray:
        """The acceleration each body keeps at the trim [m/s2], shape (B, 3): every
        acceleration when q is free; relative to the capsule (and the capsule's own
        common acceleration) when q is fixed."""
        if not self.q_fixed:
            return self.accelerations.copy()
        out = self.accelerations - self.accelerations[0]
        out[0] = self.accelerations[0]
        return out

    def table(self):
        """The trim's key figures as a DataFrame: SI value, report value and unit."""
        import pandas as pd

        y = self.outputs()
        x = turning_to_inertial(self.state, self.rate, self.params)
        v = Coordinates(self.params).velocities(x)[0]
        speed = float(np.linalg.norm(v))
        path = math.atan2(math.hypot(v[0], v[1]), v[2])
        rows = [("descent speed", speed, "m/s"),
                ("flight-path angle from vertical", path, "rad"),
                ("mean dynamic pressure", y["q"], "Pa")]
        for i in range(1, self.params.n_chutes + 1):
            rows += [(f"chute[{i}] flyout", y[f"chute[{i}].flyout"], "rad"),
                     (f"chute[{i}] angle of attack", y[f"chute[{i}].alpha"], "rad"),
                     (f"chute[{i}] riser tension", y[f"chute[{i}].tension"], "N")]
        if self.params.rigid_capsule:
            rows += [("capsule roll (3-2-1 Euler angles)", y["capsule.phi"], "rad"),
                     ("capsule pitch", y["capsule.theta"], "rad"),
                     ("capsule yaw", y["capsule.psi"], "rad"),
                     ("capsule hang angle (body -z from the vertical)", y["capsule.tilt"],
                      "rad")]
            rows += [(f"harness.leg[{k}] tension", y[f"harness.leg[{k}].tension"], "N")
                     for k in range(1, self.params.harness.legs + 1)]
        if self.rate:
            rows.append(("orbit rate", self.rate, "rad/s"))
        rows = [(name, value, unit, *to_report(value, unit)) for name, value, unit in rows]
        left = self.residual_accelerations()
        n = self.params.n_chutes
        for b in range(len(left)):
            name = layout.body_name(b, n)
            a = float(np.linalg.norm(left[b]))
            if b == 0 and self.q_fixed:
                label = "common acceleration (q prescribed: not balanced)"
            elif self.q_fixed:
                label = f"{name} residual acceleration (relative to the capsule)"
            else:
                label = f"{name} residual acceleration"
            rows.append((label, a, "m/s2", a / self.params.environment.gravity, "g"))
        if self.params.rigid_capsule:
            turn = float(np.linalg.norm(self.angular_acceleration))
            rows.append(("capsule residual angular acceleration", turn, "rad/s2", turn,
                         "rad/s2"))
        rows.append(("trim residual (relative to the body's forces)", self.residual, "1",
                     self.residual, "1"))
        rows.append(("trim tolerance", self.tolerance, "1", self.tolerance, "1"))
        frame = pd.DataFrame(rows, columns=["quantity", "SI", "SI unit", "report", "report unit"])
        frame.attrs["configuration"] = self.configuration
        return frame


def _axial_coefficient(params, chute) -> float:
    table = params.aero.table
    if table:
        alphas = [row[0] for row in table]
        return float(np.interp(0.0, alphas, [row[1] for row in table]))
    return chute.CA


def terminal_velocity(params, flyouts=None) -> float:
    """The closed-form terminal speed [m/s]: Σ ½ρ_i·V²·S_i·C_A,i = W, ρ_i the density at
    canopy i's altitude h + ℓ_i·cos φ_i (φ_i = ``flyouts`` or the start angles).
    With ``aero.q_fixed`` the speed of that q at the canopies' density. ``nan`` when
    no canopy has drag."""
    atm = params.atmosphere
    if flyouts is None:
        flyouts = [c.init_flyout for c in params.chutes]
    rho = [density(int(atm.model), params.init.h + c.riser_length * math.cos(phi),
                   atm.rho0, atm.A, atm.B) for c, phi in zip(params.chutes, flyouts)]
    if params.aero.q_fixed > 0.0:
        return math.sqrt(2.0 * params.aero.q_fixed / float(np.mean(rho)))
    drag = sum(r * c.reference_area * _axial_coefficient(params, c) for r, c in zip(rho, params.chutes))
    if not drag > 0.0:
        return math.nan
    return math.sqrt(2.0 * params.total_mass * params.environment.gravity / drag)


def _guess_angles(params, kind):
    """(flyout, azimuth) of each canopy for the first guess."""
    angles = [(c.init_flyout, c.init_azimuth) for c in params.chutes]
    if kind != "flyout":
        return angles
    n = params.n_chutes
    angles = [(phi if phi > 0.0 else max(c.alpha_trim, 0.0), chi)
              for (phi, chi), c in zip(angles, params.chutes)]
    azimuths = [chi % (2 * math.pi) for _, chi in angles]
    if n > 1 and np.ptp(azimuths) < 1e-9 and max(phi for phi, _ in angles) > 0.0:
        angles = [(phi, azimuths[0] + 2 * math.pi * k / n) for k, (phi, _) in enumerate(angles)]
    return angles


def _guess_velocity(params, kind, angles) -> np.ndarray:
    given = np.array([params.init.v_n, params.init.v_e, params.init.v_d])
    if kind == "glide":
        if np.any(given[1:] != 0.0):
            return np.array([0.0, given[1], given[2]])
    elif params.aero.q_fixed > 0.0:
        if np.any(given != 0.0):
            return given
    elif given[2] != 0.0:
        return np.array([0.0, 0.0, given[2]])
    speed = terminal_velocity(params, [phi for phi, _ in angles])
    if not math.isfinite(speed):
        speed = 10.0      # no drag: no terminal speed; the solve will say so
    if kind == "glide":
        gamma = params.chutes[0].alpha_trim
        return np.array([0.0, speed * math.sin(gamma), speed * math.cos(gamma)])
    return np.array([0.0, 0.0, speed])


class _Problem:
    """The unknowns z → state map and the scaled conditions of one trim.

    z = (the free components of the common velocity, each canopy's position relative
    to its riser's lower end (unless the risers are locked), then, for a rigid
    capsule, its turn δθ from the starting attitude (body axes) and a harness's
    confluence relative to the capsule's CG)."""

    def __init__(self, params, kind, rate, start):
        self.params, self.kind, self.rate = params, kind, rate
        self.n = params.n_chutes
        self.q_fixed = params.aero.q_fixed > 0.0
        self.start = start                      # state: capsule position, guesses
        self.coords = Coordinates(params, start)
        self.count = self.coords.count
        self.rigid, self.harness = params.rigid_capsule, params.has_harness
        if self.q_fixed:
            self.free_velocity = []
        else:
            self.free_velocity = [1, 2] if kind == "glide" else [2]
        self.move_canopies = params.riser.model != RiserModel.LOCKED
        self.u = np.zeros(len(input_names(params)))
        self.masses = np.array([params.capsule.mass] + [c.mass for c in params.chutes]
                               + ([params.harness.confluence_mass] if self.harness else []))
        self.scales = np.ones(self.count)
        self.moment_scale = 1.0
        self.inertia = params.inertia if self.rigid else None
        attach = [np.linalg.norm(row) for row in params.capsule.attach]
        aero = [params.capsule.aero_ref_length] if params.capsule.aero_table else []
        self.reach = max([1.0] + attach + aero)
        # the canopies' horizontal tangents at the guess: a canopy's azimuth is neutral
        # (no force turns it), so the first solve pins it where it starts; so is the
        # capsule's turn about the vertical (δθ along R₀ᵀ·ẑ)
        self.pin = 0.0
        self.tangents = []
        ends = riser_ends(start, params)[0]
        for d in self.coords.positions(start)[1:self.n + 1] - ends:
            horizontal = math.hypot(d[0], d[1])
            self.tangents.append(np.array([-d[1], d[0], 0.0]) / horizontal ** 2
                                 if horizontal > 1e-9 * np.linalg.norm(d) else np.zeros(3))
        self.vertical = self.coords.rotation_of(start).T @ np.array([0.0, 0.0, 1.0])

    # -- the unknowns -----------------------------------------------------------------
    def _offsets(self):
        """(where the canopies' unknowns start, where the turn's, the confluence's)."""
        k = len(self.free_velocity)
        turn = k + (3 * self.n if self.move_canopies else 0)
        return k, turn, turn + (3 if self.rigid else 0)

    def z0(self):
        r, v = self.coords.positions(self.start), self.coords.velocities(self.start)
        z = [v[0][j] for j in self.free_velocity]
        if self.move_canopies:
            ends = riser_ends(self.start, self.params)[0]
            for i in range(1, self.n + 1):
                z.extend(r[i] - ends[i - 1])
        if self.rigid:
            z.extend([0.0, 0.0, 0.0])
        if self.harness:
            z.extend(r[self.n + 1] - r[0])
        return np.array(z, dtype=float)

    def state(self, z):
        x = self.start.copy()
        r, velocity = self.coords.positions(x), self.coords.velocities(x)
        v = velocity[0].copy()
        k, turn, confluence = self._offsets()
        v[self.free_velocity] = z[:k]
        if self.rigid:
            q = np.concatenate([[1.0], 0.5 * z[turn:turn + 3]])
            attitude = layout.attitude(x, self.n, self.harness)
            attitude[:4] = quaternion_product(self.coords.q0, q / np.linalg.norm(q))
            # turning with the frame (a maypole) or not at all
            R = self.coords.rotation_of(x)
            attitude[4:] = R.T @ np.array([0.0, 0.0, self.rate])
        if self.harness:
            r[self.n + 1] = r[0] + z[confluence:confluence + 3]
        velocity[:] = v
        if self.move_canopies:
            ends = riser_ends(x, self.params)[0]
            for b in range(1, self.n + 1):
                r[b] = ends[b - 1] + z[k + 3 * (b - 1):k + 3 * b]
        return x

    # -- the conditions -----------------------------------------------------------------
    def accelerations(self, x):
        """Every body's acceleration and a rigid capsule's angular acceleration (body
        axes; zeros for a point capsule)."""
        xdot = derivatives(0.0, x, self.u, self.params, self.rate)
        acc = self.coords.velocities(xdot).copy()
        turn = (np.array(layout.attitude(xdot, self.n, self.harness)[4:]) if self.rigid
                else np.zeros(3))
        return acc, turn

    def force_scales(self, x, acc):
        """S_b = (Σ |forces on body b|)/m_b: weight, riser tensions, aerodynamic force
        (a rigid capsule: its own loads, and a harness's legs; the confluence: its
        weight, risers and legs); and a rigid capsule's moment scale."""
        y = outputs(0.0, x, self.u, self.params, self.rate)
        names = output_list(self.n)
        xi = turning_to_inertial(x, self.rate, self.params) if self.rate else x
        scales = np.empty(self.count)
        g = self.params.environment.gravity
        capsule = self.masses[0] * g
        ends = riser_ends(xi, self.params)[0]
        risers = 0.0
        for i in range(1, self.n + 1):
            tension = y[names.index(f"chute[{i}].tension")]
            d = self.coords.positions(xi)[i] - ends[i - 1]
            e = d / (np.linalg.norm(d) or 1.0)
            m = self.masses[i]
            aero = m * (acc[i] - np.array([0.0, 0.0, g])) + tension * e
            scales[i] = (m * g + abs(tension) + np.linalg.norm(aero)) / m
            risers += abs(tension)
            capsule += abs(tension)     # (summed in this order: the point capsule's scale)
        if not self.rigid:
            scales[0] = capsule / self.masses[0]
            return scales, 0.0
        legs = sum(abs(y[names.index(f"harness.leg[{k}].tension")])
                   for k in range(1, self.params.harness.legs + 1))
        if self.harness:     # the legs pull on the capsule, not the risers
            capsule = self.masses[0] * g + legs
        _, work_acc = evaluation(0.0, xi, self.u, self.params)
        own = np.linalg.norm(work_acc[self.n + 1 + A.load_force])
        scales[0] = (capsule + own) / self.masses[0]
        if self.harness:
            mc = self.masses[-1]
            scales[-1] = (mc * g + risers + legs) / mc
        return scales, self.masses[0] * scales[0] * self.reach

    def conditions(self, acc, turn):
        """The scaled conditions: every acceleration (q free), or the accelerations
        of the canopies and the confluence relative to the capsule (q fixed); and a
        rigid capsule's unbalanced moment."""
        scaled = self.residual_matrix(acc)
        main = (scaled[1:] if self.q_fixed else scaled).ravel()
        if self.rigid:
            main = np.concatenate([main, self.turn_residual(turn)])
        return main

    def turn_residual(self, turn):
        """I·ω̇/M_s: the capsule's unbalanced moment relative to its moment scale."""
        return self.inertia @ turn / self.moment_scale

    def residual(self, z):
        main = self.conditions(*self.accelerations(self.state(z)))
        if not self.pin:
            return main
        k, turn, _ = self._offsets()
        pins = []
        if self.move_canopies:
            pins += [t @ (z[k + 3 * i:k + 3 * i + 3] - self.z_start[k + 3 * i:k + 3 * i + 3])
                     for i, t in enumerate(self.tangents)]
        if self.rigid:
            pins.append(self.vertical @ (z[turn:turn + 3] - self.z_start[turn:turn + 3]))
        if not pins:
            return main
        return np.concatenate([main, self.pin * np.array(pins)])

    def residual_matrix(self, acc):
        """Per body, the scaled acceleration the conditions leave (capsule first)."""
        if self.q_fixed:
            out = np.zeros_like(acc)
            out[1:] = (acc[1:] - acc[0]) / self.scales[1:, None]
            return out
        return acc / self.scales[:, None]

    def per_body(self, acc, turn):
        """The residual of each body (capsule, canopies, confluence), then a rigid
        capsule's turn."""
        out = list(np.linalg.norm(self.residual_matrix(acc), axis=1))
        if self.rigid:
            out.append(float(np.linalg.norm(self.turn_residual(turn))))
        return np.array(out)


def trim(params, kind: str = "descent", rate: float | None = None,
         tolerance: float = TOLERANCE, stage: int | None = None) -> Trim:
    """Find the trim of ``kind`` near the parameters' initial state.

    Parameters
    ----------
    params : Parameters
        The model; its ``init.*`` and ``chute[i].init_*`` values are the first guess
        (and the held velocity when q is fixed); ``init.h`` is the capsule's altitude.
    kind : {"descent", "glide", "flyout", "maypole"}
        ``descent``: vertical (capsule North and East velocity held at 0);
        ``glide``: North velocity held at 0, East and Down solved;
        ``flyout``: vertical, the canopies started flown out (see the module text);
        ``maypole``: canopies orbiting at ``rate`` (default
        ``chute[1].init_azimuth_rate``), solved in the turning frame.
    rate : float, optional
        The maypole's orbit rate Ω about the Down axis [rad/s] (default: the first
        canopy's ``init_azimuth_rate``); only for ``kind="maypole"``.
    tolerance : float
        Largest accepted residual, relative to each body's force scale (default
        :data:`TOLERANCE`).
    stage : int, optional
        The configuration of canopies that inflate or reef (:mod:`.configuration`):
        reefed stage k, from 1 to the largest ``reef_stages`` + 1; default the final
        one, every canopy full open. A case's inflation and disreef times play no part:
        every drag area is held.

    Returns
    -------
    Trim
        The equilibrium: ``state`` (in the turning frame for a maypole), ``rate``,
        ``outputs()`` (the FMU's outputs there), ``table()`` (key figures in SI and the
        report's units) and the nonlinear ``system`` it was found on.

    Raises
    ------
    TrimError
        The solver did not reach ``tolerance``.
    """
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: accepted {', '.join(KINDS)}")
    if not tolerance > 0.0:
        raise ValueError(f"tolerance = {tolerance!r}: a positive number")
    params, configuration = configured(params, stage)
    rate = _orbit_rate(params, kind, rate)
    best = None
    for start in _starting_states(params, kind):
        found = _solve(_Problem(params, kind, rate, start), tolerance)
        if best is None or not best[1] <= found[1]:
            best = found
        if found[1] <= tolerance:
            break
    problem, residual, x, (acc, turn), worst = best
    if not np.isfinite(residual) or residual > tolerance:
        raise _not_found(kind, problem, residual, acc, turn, worst, tolerance)
    common = acc[0].copy() if problem.q_fixed else np.zeros(3)
    return Trim(kind, params, x, problem.u.copy(), rate, float(residual),
                nonlinear_system(params, rate=rate), acc, problem.scales.copy(), common,
                float(tolerance), configuration, turn,
                float(problem.moment_scale) if problem.rigid else 0.0)


def _orbit_rate(params, kind, rate) -> float:
    """The turning frame's rate: the maypole's orbit rate, else 0."""
    if kind != "maypole":
        return 0.0
    rate = params.chutes[0].init_azimuth_rate if rate is None else float(rate)
    if rate == 0.0:
        raise ValueError("maypole trim: rate (or chute[1].init_azimuth_rate) must be nonzero")
    return rate


def _starting_states(params, kind):
    """The first guesses, best first: the canopies at their guessed angles, every body
    moving with the guessed common velocity (in the turning frame if turning); the
    parameters' own velocity, then the closed-form terminal speed if that differs."""
    angles = _guess_angles(params, kind)
    values = {"init.equilibrium": False}
    for i, (phi, chi) in enumerate(angles, start=1):
        values.update({f"chute[{i}].init_flyout": phi, f"chute[{i}].init_azimuth": chi,
                       f"chute[{i}].init_flyout_rate": 0.0,
                       f"chute[{i}].init_azimuth_rate": 0.0})
    velocities = [_guess_velocity(params, kind, angles)]
    if not params.aero.q_fixed > 0.0:
        # a given speed that leads nowhere: try the closed-form terminal speed too
        closed = _guess_velocity(params.with_values(
            {"init.v_n": 0.0, "init.v_e": 0.0, "init.v_d": 0.0}), kind, angles)
        if not np.allclose(closed, velocities[0]):
            velocities.append(closed)
    for v in velocities:
        start = initial_state(params.with_values({
            **values, "init.v_n": v[0], "init.v_e": v[1], "init.v_d": v[2]}))
        layout.velocities(start, layout.body_count(params.n_chutes, params.has_harness))[:] = v
        yield start


def _not_found(kind, problem, residual, acc, turn, worst, tolerance) -> "TrimError":
    """The error of a solve that did not reach the tolerance, naming the worst body
    (or a rigid capsule's turn)."""
    if worst == problem.count:     # the capsule's turn
        where = (f"largest at the capsule's turn, {np.linalg.norm(turn):.3g} rad/s2 "
                 f"(moment {np.linalg.norm(problem.inertia @ turn):.3g} N m unbalanced)")
    else:
        body = layout.body_name(worst, problem.n)
        left = np.linalg.norm(problem.residual_matrix(acc)[worst]) * problem.scales[worst]
        where = (f"largest at the {body}, {left:.3g} m/s2"
                 + (" relative to the capsule" if problem.q_fixed else ""))
    return TrimError(
        f"{kind} trim not found: residual {residual:.3g} (relative to the body's forces; "
        f"{where}) after the solve (tolerance {tolerance:g})"
        + ("" if np.isfinite(residual) else _singular_hint(problem.params)))


def _singular_hint(params) -> str:
    """Why the accelerations may be NaN: with ``aero.alphadot = angle_rate`` a negative
    C_N_alphadot takes up to ρ·S·ℓ_ref·|C_N_alphadot|/4 from a canopy's inertia across
    its riser (:mod:`parafmu.model.aerodynamics`; ρ here at the capsule's altitude)."""
    if params.aero.alphadot != AlphaDot.ANGLE_RATE or params.aero.angle == AeroAngle.GEOMETRIC:
        return ""
    atm = params.atmosphere
    rho = density(atm.model, params.init.h, atm.rho0, atm.A, atm.B)
    for i, chute in enumerate(params.chutes, 1):
        if chute.CN_alphadot >= 0.0:
            continue
        taken = rho * chute.reference_area * chute.damping_length * -chute.CN_alphadot / 4
        own = chute.mass + rho * (chute.enclosed_volume + chute.added_volume_normal)
        if taken >= own:
            return (f"; with aero.alphadot = angle_rate, chute[{i}].CN_alphadot = "
                    f"{chute.CN_alphadot:g} takes up to {taken:.4g} kg from the canopy's "
                    f"inertia across its riser, which has {own:.4g} kg (mass and normal air "
                    "mass): the model is singular there (C_N_alphadot above "
                    f"{-4 * own / (rho * chute.reference_area * chute.damping_length):.3g} "
                    "keeps it regular at any angle)")
    return ""


def _solve(problem, tolerance):
    """Solve one trim problem; (problem, residual, state, (accelerations, angular
    acceleration), worst body)."""
    z0 = problem.z0()
    problem.z_start = z0.copy()
    x = problem.state(z0)
    problem.scales, problem.moment_scale = problem.force_scales(
        x, problem.accelerations(x)[0])
    if z0.size:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            # first with the azimuths pinned (weakly: 1e-3 per radian, against conditions
            # of order one per riser length), then free, from there
            for pin in (1e-3, 1e-3, 0.0):
                problem.pin = pin
                try:
                    sol = least_squares(problem.residual, z0, method="lm", x_scale="jac",
                                        xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                        max_nfev=200 * (z0.size + 1))
                except ValueError:   # non-finite residual at the guess
                    break
                z0 = sol.x
                x = problem.state(z0)
                # the force scales at the solution: solve again if they moved
                acc, turn = problem.accelerations(x)
                scales, moment_scale = problem.force_scales(x, acc)
                moved = np.max(np.abs(scales / problem.scales - 1.0))
                if problem.rigid:
                    moved = max(moved, abs(moment_scale / problem.moment_scale - 1.0))
                problem.scales, problem.moment_scale = scales, moment_scale
                left = np.max(np.abs(problem.residual_matrix(acc)))
                if problem.rigid:
                    left = max(left, np.max(np.abs(problem.turn_residual(turn))))
                if pin and moved < 1e-6 and left <= 1e-3 * tolerance:
                    break    # converged with the azimuths where they started
            problem.pin = 0.0
    x = problem.state(z0)
    acc, turn = problem.accelerations(x)
    problem.scales, problem.moment_scale = problem.force_scales(x, acc)
    per_body = problem.per_body(acc, turn)
    worst = int(np.argmax(per_body))
    return problem, float(np.max(per_body)), x, (acc, turn), worst
