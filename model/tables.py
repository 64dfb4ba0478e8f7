"""Tables of the numerical core: the wind profile, the canopy aerodynamics, a rigid
capsule's attach points and its aerodynamics.

All live in one array ``tables`` of shape (4, K, 4), rows padded with NaN:

``tables[PROFILE]``
    rows (h [m], wind n, e, d [m/s]), h increasing;
``tables[AERO]``
    rows (alpha [rad], C_A, C_N, unused), alpha increasing;
``tables[ATTACH]``
    rows (x, y, z [m], unused): the capsule's attach points in body axes, from its CG;
``tables[CAPSULE_AERO]``
    rows (alpha_T [rad], C_A, C_N, C_m), alpha_T increasing.

Lookups are linear between rows and held at the end rows outside the table. The
kernels index the whole array (:func:`count_rows`, :func:`interpolate`): a table taken
out of it, ``tables[PROFILE]``, would be an array view, which costs a reference count
in and out each time.
"""

import math

import numpy as np

from .jit import inline

PROFILE, AERO, ATTACH, CAPSULE_AERO = 0, 1, 2, 3


def pack_tables(profile, aero, attach=(), capsule_aero=()) -> np.ndarray:
    """The NaN-padded (4, K, 4) array of the four tables (K ≥ 1)."""
    size = max(1, len(profile), len(aero), len(attach), len(capsule_aero))
    tables = np.full((4, size, 4), np.nan)
    for which, rows_ in ((PROFILE, profile), (AERO, aero), (ATTACH, attach),
                         (CAPSULE_AERO, capsule_aero)):
        for k, row in enumerate(rows_):
            tables[which, k, :len(row)] = row
    return tables


@inline
def rows(table):
    """Number of rows in use (the table is NaN-padded)."""
    n = 0
    while n < table.shape[0] and not math.isnan(table[n, 0]):
        n += 1
    return n


@inline
def lookup(table, count, x, column):
    """Column ``column`` of ``table`` (``count`` rows) at abscissa x, linear."""
    if x <= table[0, 0]:
        return table[0, column]
    if x >= table[count - 1, 0]:
        return table[count - 1, column]
    k = 0
    while table[k + 1, 0] <= x:
        k += 1
    w = (x - table[k, 0]) / (table[k + 1, 0] - table[k, 0])
    return table[k, column] + w * (table[k + 1, column] - table[k, column])


@inline
def count_rows(tables, which):
    """Number of rows in use of table ``which`` (PROFILE or AERO) of ``tables``."""
    n = 0
    while n < tables.shape[1] and not math.isnan(tables[which, n, 0]):
        n += 1
    return n


@inline
def interpolate(tables, which, count, x, column):
    """:func:`lookup` in table ``which`` of ``tables`` (``count`` rows), without a view."""
    if x <= tables[which, 0, 0]:
        return tables[which, 0, column]
    last = count - 1
    if x >= tables[which, last, 0]:
        return tables[which, last, column]
    k = 0
    while tables[which, k + 1, 0] <= x:
        k += 1
    w = (x - tables[which, k, 0]) / (tables[which, k + 1, 0] - tables[which, k, 0])
    return tables[which, k, column] + w * (tables[which, k + 1, column] - tables[which, k, column])


@inline
def slope(tables, which, count, x, column):
    """d/dx of :func:`interpolate` at x: the slope of the row interval holding x (at a
    row, the interval above it), 0 outside the table (held there)."""
    last = count - 1
    if count < 2 or x < tables[which, 0, 0] or x >= tables[which, last, 0]:
        return 0.0
    k = 0
    while tables[which, k + 1, 0] <= x:
        k += 1
    return ((tables[which, k + 1, column] - tables[which, k, column])
            / (tables[which, k + 1, 0] - tables[which, k, 0]))
