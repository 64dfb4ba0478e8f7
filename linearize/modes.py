"""Linear models at a trim, and their modes named by shape.

:func:`linearize` is ``control.linearize`` of the nonlinear system at the trim: a
``StateSpace`` with the named states, wind inputs and outputs of :mod:`.system`.

:func:`modes` takes its eigenvalues and eigenvectors and names each mode by the motion
of the canopies relative to the capsule, split for each canopy into the directions
along its riser (radial), in the riser's vertical plane (flyout) and about the vertical
(azimuth); with d̄ the mean and d_i − d̄ the spread of the canopies' displacements:

* ``riser stretch``: mostly radial (elastic risers);
* ``pendulum``: the canopies swing together (|d̄| dominates), in the plane given;
* ``scissors``: opposed, in their flyout planes; ``yaw``: opposed, about the vertical
  (the maypole's rotation);
* ``heave``: the relative motion is small beside the common Down velocity.

Left out: the integrator-like poles of the position states (|λ| < 1e-3 rad/s with a
shape that is almost all position: the common translation, and the slow altitude
drift of density), and, with rigid risers, the constraint's own stabilisation poles
at λ = −β (Baumgarte rate), which are numerical, not physical. For each mode: ω_n = |λ|,
ζ = −Re λ/|λ|, damped period 2π/|Im λ|, time to half (Re λ < 0) or double amplitude
ln 2/|Re λ|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from parafmu.model.dynamics import CONSTRAINT_RATE, RIGID

from .system import turning_to_inertial


def linearize(trim) -> control.StateSpace:
    """The linear model at ``trim`` (states, inputs and outputs named)."""
    return control.linearize(trim.system, trim.state, trim.inputs, name="linear",
                             copy_names=True)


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
    shape: dict           # fractions: radial, flyout, azimuth, common, spread, heave


def _directions(x, n):
    """Per canopy: unit vectors radial, flyout (in the riser's vertical plane) and
    azimuth (horizontal, normal to it)."""
    out = []
    for i in range(1, n + 1):
        d = x[6 * i:6 * i + 3] - x[0:3]
        e = d / np.linalg.norm(d)
        horizontal = math.hypot(e[0], e[1])
        if horizontal < 1e-9:   # vertical riser: any horizontal pair
            flyout, azimuth = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
        else:
            azimuth = np.array([-e[1], e[0], 0.0]) / horizontal
            flyout = np.cross(azimuth, e)
        out.append((e, flyout, azimuth))
    return out


def _classify(vector, x, n):
    """Name and shape fractions of one eigenvector (complex, over the states)."""
    v = np.abs(vector)
    scale = np.max(v) or 1.0
    vector = vector / vector[np.argmax(v)]
    pos = lambda b: vector[6 * b:6 * b + 3]
    vel = lambda b: vector[6 * b + 3:6 * b + 6]
    rel = [pos(i) - pos(0) for i in range(1, n + 1)]
    mean = sum(rel) / n
    spread = sum(np.linalg.norm(r - mean) ** 2 for r in rel)
    dirs = _directions(x, n)
    radial = sum(abs(np.dot(r, d[0])) ** 2 for r, d in zip(rel, dirs))
    flyout = sum(abs(np.dot(r - mean, d[1])) ** 2 for r, d in zip(rel, dirs))
    azimuth = sum(abs(np.dot(r - mean, d[2])) ** 2 for r, d in zip(rel, dirs))
    relative = sum(np.linalg.norm(r) ** 2 for r in rel)
    heave = abs(vel(0)[2]) ** 2
    total = relative + heave or 1.0
    shape = {"radial": radial / total, "common": n * np.linalg.norm(mean) ** 2 / total,
             "spread": spread / total, "flyout": flyout / total, "azimuth": azimuth / total,
             "heave": heave / total}
    if shape["heave"] > 0.5:
        name = "heave"
    elif shape["radial"] > 0.5:
        name = "riser stretch"
    elif shape["common"] >= shape["spread"]:
        lateral = mean - np.dot(mean, dirs[0][0]) * dirs[0][0]
        plane = "North" if abs(lateral[0]) >= abs(lateral[1]) else "East"
        name = f"pendulum ({plane}-Down)"
    else:
        name = "scissors" if shape["flyout"] >= shape["azimuth"] else "yaw"
    return name, shape


def _is_integrator(lam, vector, n):
    """An integrator-like pole of the position states."""
    pos = np.concatenate([vector[6 * b:6 * b + 3] for b in range(n + 1)])
    share = np.linalg.norm(pos) ** 2 / (np.linalg.norm(vector) ** 2 or 1.0)
    return abs(lam) < 1e-3 and share > 0.99


def modes(trim, linear=None) -> list[Mode]:
    """The modes at ``trim`` (one per complex pair), least damped first."""
    linear = linearize(trim) if linear is None else linear
    n = trim.params.n_chutes
    values, vectors = np.linalg.eig(linear.A)
    x = turning_to_inertial(trim.state, trim.rate)
    found = []
    for k, lam in enumerate(values):
        if lam.imag < -1e-12 * max(1.0, abs(lam)):
            continue   # the conjugate stands for the pair
        if _is_integrator(lam, vectors[:, k], n):
            continue
        if trim.params.riser.model == RIGID and abs(lam + CONSTRAINT_RATE) < 1e-2:
            continue
        name, shape = _classify(vectors[:, k], x, n)
        w = abs(lam)
        zeta = -lam.real / w if w > 0 else 0.0
        found.append(Mode(
            name, complex(lam), w, zeta,
            2 * math.pi / abs(lam.imag) if abs(lam.imag) > 1e-12 else math.inf,
            math.log(2) / -lam.real if lam.real < 0 else math.inf,
            math.log(2) / lam.real if lam.real > 0 else math.inf, shape))
    return sorted(found, key=lambda m: (m.zeta, m.omega_n))


def modes_table(found) -> "pandas.DataFrame":
    """The modes as a DataFrame (ω_n [rad/s], ζ, periods and times [s])."""
    import pandas as pd
    return pd.DataFrame([{
        "mode": m.name, "eigenvalue": m.eigenvalue, "omega_n [rad/s]": m.omega_n,
        "zeta": m.zeta, "damped period [s]": m.damped_period,
        "time to half [s]": m.time_to_half, "time to double [s]": m.time_to_double}
        for m in found])
