"""The linear state: the bodies' positions and velocities, and a rigid capsule's
attitude as a minimal perturbation (declared once, for every tool of the package).

The model's state holds a rigid capsule's attitude as a unit quaternion q (four
numbers for three rotational degrees of freedom; :mod:`parafmu.model.layout`). The
model computes R from q/|q|, so a change of |q| changes nothing: a Jacobian in q has a
zero eigenvalue that no motion has. The linear state replaces q by three small
rotation angles δθ about the body axes of the reference attitude q₀ (the trim's),

    q = q₀ ⊗ (1, δθ/2) / |(1, δθ/2)|,     δθ = 2·v/w  with (w, v) = q₀* ⊗ q,

the two maps exact inverses (δθ/2 is the Gibbs vector of the turn from q₀, q's norm
dropping out), R = R₀·(I + [δθ]×) to first order: δθ = (0, ε, 0) pitches the capsule by
ε about its own y axis. Its rate follows from q̇ (q₀ fixed): with (ẇ, v̇) = q₀* ⊗ q̇,

    δθ̇ = 2·(w·v̇ − ẇ·v)/w²        (= ω at δθ = 0: the body rates).

So the linear state is, in order (:meth:`Coordinates.names`)::

    [r_0, v_0, r_1, v_1, …, r_N, v_N, (r_c, v_c), (rot_x, rot_y, rot_z, p, q, r)]

the bodies as the model holds them (capsule, canopies, a harness's confluence) and,
for a rigid capsule, ``capsule.rot_x|rot_y|rot_z`` [rad] and the body rates
``capsule.p|q|r`` [rad/s]: one state fewer than the model's. A point capsule's linear
state is the model's state itself.

:func:`riser_ends` gives each riser's lower end (the capsule's CG, an attach point
r_0 + R·ρ_k, or the confluence) and its velocity, v_0 + ω_n × R·ρ_k.
"""

from __future__ import annotations

import numpy as np

from parafmu.model import layout
from parafmu.model.initial import quaternion_matrix

#: (name, unit, description) of a rigid capsule's linear attitude states, in order.
LINEAR_ATTITUDE_STATES = (
    ("rot_x", "rad", "small rotation about body x of the reference attitude (roll)"),
    ("rot_y", "rad", "small rotation about body y of the reference attitude (pitch)"),
    ("rot_z", "rad", "small rotation about body z of the reference attitude (yaw)"),
    ("p", "rad/s", "body rate about body x (roll)"),
    ("q", "rad/s", "body rate about body y (pitch)"),
    ("r", "rad/s", "body rate about body z (yaw, the symmetry axis)"),
)


def quaternion_product(a, b) -> np.ndarray:
    """The Hamilton product a ⊗ b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def _conjugate(q) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


class Coordinates:
    """The linear state of one system (see the module text).

    Parameters
    ----------
    params : Parameters
        The system: its canopies, harness and capsule model fix the layout.
    reference : array_like, optional
        A model state whose attitude is the reference q₀ (the trim); a rigid capsule's
        maps need it.
    """

    def __init__(self, params, reference=None):
        self.n = params.n_chutes
        self.harness = params.has_harness
        self.rigid = params.rigid_capsule
        self.count = layout.body_count(self.n, self.harness)
        self.full_size = layout.state_size(self.n, self.harness, self.rigid)
        start = layout.BODY_SIZE * self.count
        self.size = start + (6 if self.rigid else 0)
        #: slices of the rotation angles and of the body rates in the linear state
        self.rotation = slice(start, start + 3)
        self.rates = slice(start + 3, start + 6)
        self.q0 = None
        if self.rigid and reference is not None:
            q = np.array(layout.attitude(reference, self.n, self.harness)[:4], dtype=float)
            self.q0 = q / np.linalg.norm(q)

    # -- views --------------------------------------------------------------------
    def positions(self, v) -> np.ndarray:
        """The bodies' positions in a (linear or model) state, shape (count, 3) (a view)."""
        return layout.positions(v, self.count)

    def velocities(self, v) -> np.ndarray:
        """The bodies' velocities in a (linear or model) state, shape (count, 3) (a view)."""
        return layout.velocities(v, self.count)

    def names(self) -> list[str]:
        """The linear states' names, in order (see the module text)."""
        names = [name for name, _, _ in layout.state_names(self.n, self.harness)]
        if self.rigid:
            names += [f"capsule.{name}" for name, _, _ in LINEAR_ATTITUDE_STATES]
        return names

    # -- maps -----------------------------------------------------------------------
    def _attitude(self, x):
        return layout.attitude(x, self.n, self.harness)

    def to_full(self, xi) -> np.ndarray:
        """The model state of a linear state ξ."""
        xi = np.asarray(xi, dtype=float)
        if not self.rigid:
            return xi.copy()
        x = np.empty(self.full_size)
        body = layout.BODY_SIZE * self.count
        x[:body] = xi[:body]
        turn = np.concatenate([[1.0], 0.5 * xi[self.rotation]])
        attitude = self._attitude(x)
        attitude[:4] = quaternion_product(self.q0, turn / np.linalg.norm(turn))
        attitude[4:] = xi[self.rates]
        return x

    def to_linear(self, x) -> np.ndarray:
        """The linear state ξ of a model state x."""
        x = np.asarray(x, dtype=float)
        if not self.rigid:
            return x.copy()
        body = layout.BODY_SIZE * self.count
        xi = np.empty(self.size)
        xi[:body] = x[:body]
        attitude = self._attitude(x)
        turn = quaternion_product(_conjugate(self.q0), attitude[:4])
        xi[self.rotation] = 2.0 * turn[1:] / turn[0]
        xi[self.rates] = attitude[4:]
        return xi

    def linear_rate(self, x, xdot) -> np.ndarray:
        """ξ̇ of the model's ẋ at the model state x (see the module text)."""
        xdot = np.asarray(xdot, dtype=float)
        if not self.rigid:
            return xdot.copy()
        body = layout.BODY_SIZE * self.count
        out = np.empty(self.size)
        out[:body] = xdot[:body]
        turn = quaternion_product(_conjugate(self.q0), self._attitude(x)[:4])
        rate = quaternion_product(_conjugate(self.q0), self._attitude(xdot)[:4])
        out[self.rotation] = 2.0 * (turn[0] * rate[1:] - rate[0] * turn[1:]) / turn[0] ** 2
        out[self.rates] = self._attitude(xdot)[4:]
        return out

    def rotation_of(self, x) -> np.ndarray:
        """R (body to NED) of a model state x (the identity for a point capsule)."""
        if not self.rigid:
            return np.eye(3)
        return quaternion_matrix(self._attitude(x)[:4])

    def body_rates(self, x) -> np.ndarray:
        """The body rates ω (body axes) of a model state x (zeros for a point capsule)."""
        if not self.rigid:
            return np.zeros(3)
        return np.array(self._attitude(x)[4:], dtype=float)


def riser_ends(x, params) -> tuple[np.ndarray, np.ndarray]:
    """Each riser's lower end and its velocity in the model state x, shape (N, 3)
    each [m, m/s]: the capsule's CG (a point capsule, or ``chute[i].attach`` = 0), the
    attach point r_0 + R·ρ_k moving at v_0 + ω_n × R·ρ_k, or a harness's confluence."""
    coords = Coordinates(params)
    r, v = coords.positions(x), coords.velocities(x)
    n = params.n_chutes
    if coords.harness:
        return np.tile(r[n + 1], (n, 1)), np.tile(v[n + 1], (n, 1))
    R = coords.rotation_of(x)
    omega = R @ coords.body_rates(x)
    ends, rates = np.empty((n, 3)), np.empty((n, 3))
    for i, chute in enumerate(params.chutes):
        arm = (R @ np.array(params.capsule.attach[chute.attach - 1], dtype=float)
               if coords.rigid and chute.attach else np.zeros(3))
        ends[i] = r[0] + arm
        rates[i] = v[0] + np.cross(omega, arm)
    return ends, rates
