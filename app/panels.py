"""Axis helpers for the report's figures: honest limits, plain tick labels, and
readable windows onto long oscillations.

A history that is constant to 1e-9 must look constant: the value axis never uses an
offset or a scientific multiplier, and its span is at least
:data:`MIN_RELATIVE_SPAN` of the history's magnitude (so round-off is not drawn as a
transient). An error axis labels every tick with its own exponent instead of a
shared multiplier. A history that oscillates through many periods is drawn as its
range over one period for the whole run plus the first and last few periods.
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import FuncFormatter, ScalarFormatter

#: smallest span of a value axis, relative to the largest magnitude shown
MIN_RELATIVE_SPAN = 1e-3
#: smallest span of a value axis of a history that is zero throughout (report units)
MIN_ABSOLUTE_SPAN = 1e-6
#: periods a run must hold before it is shown as whole-run range plus zooms
MIN_PERIODS_FOR_ZOOM = 8
#: periods each zoom window shows
ZOOM_PERIODS = 3


def value_limits(*histories, pad: float = 0.05) -> tuple[float, float]:
    """y-limits showing ``histories`` with ``pad`` of their span either side, widened
    about their middle to at least :data:`MIN_RELATIVE_SPAN` of their magnitude."""
    values = np.concatenate([np.ravel(h) for h in histories])
    lo, hi = float(np.min(values)), float(np.max(values))
    span = hi - lo
    least = max(MIN_RELATIVE_SPAN * float(np.max(np.abs(values))), MIN_ABSOLUTE_SPAN)
    if span < least:
        middle = 0.5 * (lo + hi)
        return middle - 0.5 * least, middle + 0.5 * least
    return lo - pad * span, hi + pad * span


def error_limits(error, band: float | None) -> tuple[float, float]:
    """Symmetric y-limits for an error history: its own size, so its shape shows; the
    accepted band ±``band`` is included whole only when the error reaches 5 % of it
    (otherwise the band shades the whole panel)."""
    largest = float(np.max(np.abs(error))) if np.size(error) else 0.0
    if band and largest >= 0.05 * band:
        half = 1.1 * max(largest, band)
    elif largest > 0.0:
        half = 1.25 * largest
    else:  # an error exactly zero: a small axis about zero
        half = 0.05 * band if band else 1.0
    return -half, half


def plain_ticks(axis) -> None:
    """Tick labels of a matplotlib axis (``ax.xaxis``/``ax.yaxis``) as plain numbers:
    no offset, no scientific multiplier."""
    formatter = ScalarFormatter(useOffset=False)
    formatter.set_scientific(False)
    axis.set_major_formatter(formatter)


def error_ticks(axis) -> None:
    """Tick labels of an error axis with their own exponent (``-2e-09``), never a
    multiplier shared at the axis' end."""
    axis.set_major_formatter(FuncFormatter(lambda v, _: "0" if v == 0 else f"{v:.2g}"))


def oscillation_period(t, y) -> float | None:
    """The period of ``y`` when it oscillates visibly through at least
    :data:`MIN_PERIODS_FOR_ZOOM` periods, else None.

    The period comes from the crossings of the mid-range line; a history whose span
    is below :data:`MIN_RELATIVE_SPAN` of its magnitude counts as constant.
    """
    t, y = np.asarray(t), np.asarray(y)
    lo, hi = float(np.min(y)), float(np.max(y))
    if hi - lo < MIN_RELATIVE_SPAN * max(abs(lo), abs(hi)) or hi == lo:
        return None
    side = np.sign(y - 0.5 * (lo + hi))
    off_line = side != 0            # samples exactly on the line do not cross it
    side, times = side[off_line], t[off_line]
    crossings = np.nonzero(side[1:] != side[:-1])[0]
    if len(crossings) < 2 * MIN_PERIODS_FOR_ZOOM:
        return None
    first, last = times[crossings[0]], times[crossings[-1]]
    return 2.0 * (last - first) / (len(crossings) - 1)


def windows(t, period: float | None) -> list[tuple[str, float, float]]:
    """(kind, start, end) of the panels showing a history: ``("run", …)`` alone, or
    ``("range", …)`` for the whole run plus ``("first", …)`` and ``("last", …)``
    windows of :data:`ZOOM_PERIODS` periods."""
    start, end = float(t[0]), float(t[-1])
    if period is None:
        return [("run", start, end)]
    width = ZOOM_PERIODS * period
    return [("range", start, end), ("first", start, start + width), ("last", end - width, end)]


def running_range(y, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) of ``y`` over a window of ``samples`` centred on each sample.

    Within half a window of either end of the run the first (last) whole window's
    range is used: a cut window would show a range shrinking to the end value.
    """
    y = np.asarray(y, dtype=float)
    samples = max(1, min(int(samples), len(y)))
    view = np.lib.stride_tricks.sliding_window_view(y, samples)
    before = samples // 2
    after = len(y) - len(view) - before
    return (np.pad(view.min(axis=1), (before, after), mode="edge"),
            np.pad(view.max(axis=1), (before, after), mode="edge"))
