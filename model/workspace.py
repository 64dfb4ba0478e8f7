"""Scratch memory of the numerical core.

The kernels share preallocated arrays instead of allocating (an allocation, or even
an array view, costs more than a canopy's whole force computation):

``work`` (N × len(W))
    one row per canopy, its columns named by :data:`W`: the external force on the
    canopy (aerodynamics + weight), the riser axis e and its rate ė, the riser
    length, the angle of attack, dynamic pressure, density and riser tension.
``acc`` ((N+1) × 3)
    body accelerations, capsule first.
``matrix`` (N·N)
    the rigid-riser system, row by row.
"""

from enum import IntEnum

import numpy as np

W = IntEnum("W", {name: k for k, name in enumerate((
    "force_n", "force_e", "force_d", "axis_n", "axis_e", "axis_d",
    "rate_n", "rate_e", "rate_d", "length", "alpha", "q", "rho", "tension"))})


def workspace(n_chutes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scratch arrays (work, acc, matrix) for N canopies."""
    return (np.zeros((n_chutes, len(W))), np.zeros((n_chutes + 1, 3)),
            np.zeros(n_chutes * n_chutes))
