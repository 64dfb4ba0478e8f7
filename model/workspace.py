"""Scratch memory of the numerical core.

The kernels share preallocated arrays instead of allocating (an allocation, or even
an array view, costs more than a canopy's whole force computation):

``work`` (N × len(W))
    one row per canopy, its columns named by :data:`W`: the external force on the
    canopy (aerodynamics + weight), the riser axis e and its rate ė, the riser
    length, the angle of attack, dynamic pressure, density, riser tension, the
    air velocity at the canopy, and (a canopy with air mass only: see
    :mod:`.air_mass`) its air masses along and normal to the axis and the couple,
    and (``aero.alphadot = "angle_rate"`` only: see :mod:`.dynamics`) the gain of the
    flow's turning in the C_Nα̇ term and the canopy's velocity relative to the air;
    and, not scratch but the run's memory (kept by :mod:`.integrator`), each riser's
    peak tension so far (``peak_tension``) and the peak including the step under way
    (``peak_trial``, equal to it between steps); with a rigid capsule, the position
    and velocity of the riser's lower end (its attach point, or the confluence).
``acc`` ((N + 1 + len(A)) × 3)
    body accelerations, capsule first, then the canopies'; then (a rigid capsule only,
    rows N + 1 + :data:`A`): the confluence's acceleration, the capsule's angular
    acceleration (body axes), the capsule's own loads (aerodynamic and external force
    at the CG, NED; moment, body axes), its total angle of attack and drag, the
    load at each attach point (body axes) and the harness legs' tensions.
``matrix`` (N·N)
    the rigid-riser system, row by row.

Inside a step the kernels work on :func:`borrow`-ed arrays: numba counts the
references of every array it passes to an inlined function, with an atomic increment
and decrement each time (at each canopy of each stage, most of the cost of a step
before). A borrowed array is the same memory without a reference count: it is valid
while the caller holds the array, which is the whole kernel call, and is never kept.
"""

from enum import IntEnum

import numpy as np

from .jit import JIT

W = IntEnum("W", {name: k for k, name in enumerate((
    "force_n", "force_e", "force_d", "axis_n", "axis_e", "axis_d",
    "rate_n", "rate_e", "rate_d", "length", "alpha", "q", "rho", "tension",
    "wind_n", "wind_e", "wind_d", "air_axial", "air_normal", "couple_n", "couple_e",
    "couple_d", "turn_gain", "flow_n", "flow_e", "flow_d", "peak_tension", "peak_trial",
    "end_n", "end_e", "end_d", "end_vn", "end_ve", "end_vd"))})


#: The rows of ``acc`` after the bodies' (row N + 1 + A.x): a rigid capsule's scratch.
#: ``aero`` holds (alpha_T [rad], drag [N], 0); ``legs1..3`` the leg tensions 1..8 [N],
#: three a row; ``attach1..8`` the load at attach point k [N], body axes.
A = IntEnum("A", {name: k for k, name in enumerate(
    ["confluence", "angular", "load_force", "load_moment", "aero", "legs1", "legs2", "legs3"]
    + [f"attach{k}" for k in range(1, 9)])})


def workspace(n_chutes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scratch arrays (work, acc, matrix) for N canopies; the peak tensions start
    at -inf (nothing seen yet)."""
    work = np.zeros((n_chutes, len(W)))
    work[:, W.peak_tension] = work[:, W.peak_trial] = -np.inf
    return work, np.zeros((n_chutes + 1 + len(A), 3)), np.zeros(n_chutes * n_chutes)


if JIT:
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def borrow(typingctx, array):
        """The array, its memory borrowed: no reference count (see the module text)."""
        def codegen(context, builder, signature, args):
            source = context.make_array(signature.args[0])(context, builder, value=args[0])
            view = context.make_array(signature.return_type)(context, builder)
            for name in ("nitems", "itemsize", "data", "shape", "strides"):
                setattr(view, name, getattr(source, name))
            view.meminfo = cgutils.get_null_value(source.meminfo.type)
            view.parent = cgutils.get_null_value(source.parent.type)
            return view._getvalue()
        return array(array), codegen
else:
    def borrow(array):
        """The array itself (no compiler: nothing is counted)."""
        return array
