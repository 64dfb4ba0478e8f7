"""The state vector's layout, declared once.

The state of a capsule under N canopies holds, for each body b = 0 (the capsule), 1..N
(canopy i = b), its position and velocity in NED axes::

    x = [r_0, v_0, r_1, v_1, …, r_N, v_N],   r_b, v_b ∈ R³ [m, m/s]

so ``x.reshape(N + 1, 2, 3)[b]`` is (r_b, v_b). :data:`BODY_STATES` names the six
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


@inline
def body(b):
    """Index in x of the first state of body b (0 the capsule, i the canopy i)."""
    return BODY_SIZE * b


def state_size(n_chutes: int) -> int:
    """Length of the state vector for N canopies."""
    return BODY_SIZE * (n_chutes + 1)


def body_name(b: int) -> str:
    """``capsule`` for b = 0, ``chute[i]`` for canopy i = b."""
    return "capsule" if b == 0 else f"chute[{b}]"


def state_names(n_chutes: int) -> list[tuple[str, str, str]]:
    """(name, unit, description) of every state for N canopies, in vector order."""
    return [(f"{body_name(b)}.{name}", unit, f"{body_name(b)} {text}")
            for b in range(n_chutes + 1) for name, unit, text in BODY_STATES]


def bodies(x: np.ndarray) -> np.ndarray:
    """A view of x, shape (N + 1, 2, 3): ``[b, 0]`` the position, ``[b, 1]`` the
    velocity of body b."""
    return np.asarray(x).reshape(-1, 2, 3)


def positions(x: np.ndarray) -> np.ndarray:
    """A view of the bodies' positions, shape (N + 1, 3) [m] (writes go to x)."""
    return bodies(x)[:, 0]


def velocities(x: np.ndarray) -> np.ndarray:
    """A view of the bodies' velocities, shape (N + 1, 3) [m/s] (writes go to x)."""
    return bodies(x)[:, 1]
