"""The state vector's layout, declared once.

The state of a capsule under N canopies holds, for each body b = 0 (the capsule), 1..N
(canopy i = b), its position and velocity in NED axes::

    x = [r_0, v_0, r_1, v_1, …, r_N, v_N],   r_b, v_b ∈ R³ [m, m/s]

so ``x.reshape(N + 1, 2, 3)[b]`` is (r_b, v_b). A harness's confluence (``harness.legs``
> 0) is one more body, b = N + 1, after the canopies; a rigid capsule
(``capsule.model = rigid``) appends its attitude, :data:`ATTITUDE_STATES`: the unit
quaternion (w, x, y, z) turning body axes into NED, v_ned = R(q)·v_body, and the body
rates (p, q, r) [rad/s]::

    x = [r_0, v_0, …, r_N, v_N, (r_c, v_c), (q_w, q_x, q_y, q_z, p, q, r)]

:func:`attitude_start` gives where the attitude begins. :data:`BODY_STATES` names the six
values of a body; :class:`S` gives their offsets within a body, :data:`BODY_SIZE` a
body's length, and :func:`body` the first index of body b — the kernels index with
these (``x[body(b) + S.v_n]``), the Python side with the views of :func:`bodies`,
:func:`positions` and :func:`velocities`. :func:`state_names` derives the names
(``capsule.r_n``, ``chute[1].v_d`` …) used by the linearisation, the FMU's derivative
bookkeeping and the masters.
"""

from enum import IntEnum

import numpy as np

from .jit import inline

#: (name, unit, description) of the six states of a body, in vector order.
BODY_STATES = (
    ("r_n", "m", "position, North"),
    ("r_e", "m", "position, East"),
    ("r_d", "m", "position, Down"),
    ("v_n", "m/s", "velocity, North"),
    ("v_e", "m/s", "velocity, East"),
    ("v_d", "m/s", "velocity, Down"),
)
#: Offset of each state within a body's six, e.g. ``S.v_d`` = 5.
S = IntEnum("S", {name: k for k, (name, _, _) in enumerate(BODY_STATES)})
#: Number of states of one body.
BODY_SIZE = len(BODY_STATES)
#: Offset of the velocity within a body (the position is at 0).
VELOCITY = S.v_n


#: (name, unit, description) of a rigid capsule's attitude states, in vector order.
ATTITUDE_STATES = (
    ("quat_w", "1", "attitude quaternion body to NED, scalar part"),
    ("quat_x", "1", "attitude quaternion body to NED, x part"),
    ("quat_y", "1", "attitude quaternion body to NED, y part"),
    ("quat_z", "1", "attitude quaternion body to NED, z part"),
    ("p", "rad/s", "body rate about body x (roll)"),
    ("q", "rad/s", "body rate about body y (pitch)"),
    ("r", "rad/s", "body rate about body z (yaw, the symmetry axis)"),
)
#: Offset of each attitude state within the attitude block, e.g. ``Q.p`` = 4.
Q = IntEnum("Q", {name: k for k, (name, _, _) in enumerate(ATTITUDE_STATES)})
#: Number of attitude states.
ATTITUDE_SIZE = len(ATTITUDE_STATES)
#: Number of inputs: the wind (N, E, D) [m/s], then the external force at the capsule's CG
#: (N, E, D) [N] and moment (body x, y, z) [N m] (:mod:`.interface` names them).
N_INPUTS = 9
#: Offsets of the input groups in u.
WIND_INPUT, FORCE_INPUT, MOMENT_INPUT = 0, 3, 6


@inline
def attitude_start(n_chutes, harness):
    """Index in x of a rigid capsule's attitude: after the N canopies and the confluence
    (``harness`` true)."""
    return BODY_SIZE * (n_chutes + 1 + (1 if harness else 0))


@inline
def bodies_of(n_chutes, harness):
    """The number of bodies with a position and velocity (in a kernel): capsule,
    canopies and the confluence (``harness`` true); :func:`body_count` in Python."""
    return n_chutes + 1 + (1 if harness else 0)


@inline
def body(b):
    """Index in x of the first state of body b (0 the capsule, i the canopy i)."""
    return BODY_SIZE * b


def state_size(n_chutes: int, harness: bool = False, rigid: bool = False) -> int:
    """Length of the state vector for N canopies (a confluence, a rigid capsule)."""
    return BODY_SIZE * (n_chutes + 1 + int(harness)) + (ATTITUDE_SIZE if rigid else 0)


def body_count(n_chutes: int, harness: bool = False) -> int:
    """Number of bodies with a position and velocity: capsule, canopies, confluence."""
    return n_chutes + 1 + int(harness)


def body_name(b: int, n_chutes: int = -1) -> str:
    """``capsule`` for b = 0, ``chute[i]`` for canopy i = b, ``harness.confluence`` for
    b = N + 1 (with ``n_chutes`` N given)."""
    if b == 0:
        return "capsule"
    return "harness.confluence" if b == n_chutes + 1 else f"chute[{b}]"


def state_names(n_chutes: int, harness: bool = False,
                rigid: bool = False) -> list[tuple[str, str, str]]:
    """(name, unit, description) of every state for N canopies, in vector order."""
    names = [(f"{body_name(b, n_chutes)}.{name}", unit, f"{body_name(b, n_chutes)} {text}")
             for b in range(body_count(n_chutes, harness)) for name, unit, text in BODY_STATES]
    if rigid:
        names += [(f"capsule.{name}", unit, f"capsule {text}")
                  for name, unit, text in ATTITUDE_STATES]
    return names


def bodies(x: np.ndarray, count: int | None = None) -> np.ndarray:
    """A view of x, shape (count, 2, 3): ``[b, 0]`` the position, ``[b, 1]`` the
    velocity of body b (``count``: the bodies, :func:`body_count`; all of x by default,
    a state without attitude)."""
    x = np.asarray(x)
    if count is None:
        return x.reshape(-1, 2, 3)
    return x[:BODY_SIZE * count].reshape(count, 2, 3)


def positions(x: np.ndarray, count: int | None = None) -> np.ndarray:
    """A view of the bodies' positions, shape (count, 3) [m] (writes go to x)."""
    return bodies(x, count)[:, 0]


def velocities(x: np.ndarray, count: int | None = None) -> np.ndarray:
    """A view of the bodies' velocities, shape (count, 3) [m/s] (writes go to x)."""
    return bodies(x, count)[:, 1]


def attitude(x: np.ndarray, n_chutes: int, harness: bool = False) -> np.ndarray:
    """A view of a rigid capsule's attitude states (:data:`ATTITUDE_STATES`)."""
    start = BODY_SIZE * body_count(n_chutes, harness)
    return np.asarray(x)[start:start + ATTITUDE_SIZE]
