"""The report's figure of a case: each compared output, FMU against reference, in the
report's units (ft, ft/s, psf, deg, lbf), with its error panel underneath.

Every value panel has an error panel under it on the same time axis: FMU − reference
in the same unit, with the accepted band (the case's tolerance times the error
scale) shaded where the case states a tolerance. Names and units come from the one
table in :mod:`.labels`; axis limits and tick labels from :mod:`.panels`. A history
that oscillates through many periods is shown as its range over one period for the
whole run, beside the first and the last few periods.

:func:`comparisons` turns a case's run into :class:`Comparison` objects (plain
arrays); :func:`comparison_figure` draws any list of them, so figures can be built
and checked without an FMU.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .figures import error_basis, history
from .labels import REPORT_UNITS, Quantity, describe, display_unit, to_report
from .panels import (ZOOM_PERIODS, error_limits, error_ticks, oscillation_period,
                     plain_ticks, running_range, value_limits, windows)

__all__ = ["Comparison", "comparisons", "comparison_figure", "case_figure", "to_report"]

_FMU = dict(color="tab:blue", lw=2.2, label="parafmu FMU")
_REFERENCE = dict(color="tab:red", lw=1.4, ls="--", label="analytic reference")
_ERROR = dict(color="tab:purple", lw=1.2, label="FMU − reference")


@dataclass(frozen=True)
class Comparison:
    """One FMU-versus-reference comparison, histories in SI.

    ``tolerance`` is the accepted relative error (None: the case states none) and
    ``scale`` what it is relative to (``basis``: ``"largest magnitude"`` or
    ``"half amplitude"``). With ``x`` (and ``fmu_x``/``reference_x``) the histories are
    drawn against that quantity instead of time. ``extras``: (legend label, SI
    history) drawn beside the reference.
    """

    quantity: Quantity
    fmu: np.ndarray
    reference: np.ndarray
    scale: float
    basis: str = "largest magnitude"
    tolerance: float | None = None
    x: Quantity | None = None
    fmu_x: np.ndarray | None = None
    reference_x: np.ndarray | None = None
    extras: tuple = ()

    @property
    def error(self) -> np.ndarray:
        """FMU − reference, SI."""
        return np.asarray(self.fmu) - np.asarray(self.reference)

    @property
    def relative_error(self) -> float:
        """max |FMU − reference| over the scale."""
        return float(np.max(np.abs(self.error)) / self.scale) if self.scale else 0.0


def comparisons(case, result, reference: dict) -> list[Comparison]:
    """The comparisons of ``case``'s run ``result`` with its ``reference`` histories:
    each compared output, and for an updraft case deceleration versus air-relative
    velocity (Fig. C-2)."""
    metric = case.reference.get("metric", "magnitude")
    tolerance = case.reference.get("tolerance")
    tolerance = None if tolerance is None else float(tolerance)
    out = []
    for name in case.reference["compare"]:
        ref = np.asarray(reference[name])
        extras = ()
        if name == "h" and "h_stepped" in reference:
            appendix = case.meta.get("appendix")
            label = f"appendix {appendix} 5 s stepping" if appendix else "appendix 5 s stepping"
            extras = ((label, np.asarray(reference["h_stepped"])),)
        out.append(Comparison(describe(name), history(result, name), ref,
                              *error_basis(ref, metric), tolerance, extras=extras))
    if case.reference["kind"] == "updraft_descent":
        decel = -np.asarray(reference["capsule.a_d"])
        out.append(Comparison(Quantity("capsule deceleration", "m/s2", REPORT_UNITS["m/s2"]),
                              -np.asarray(result["capsule.a_d"]), decel,
                              *error_basis(decel, metric), tolerance,
                              x=describe("capsule.vrel_d"),
                              fmu_x=np.asarray(result["capsule.vrel_d"]),
                              reference_x=np.asarray(reference["capsule.vrel_d"])))
    return out


def case_figure(case, result, reference: dict, path: Path) -> Path:
    """Draw ``case``'s comparisons (see :func:`comparisons`) and save them to ``path``."""
    title = f"{case.id} — {case.title} (Appendix {case.meta.get('appendix', '?')})"
    fig = comparison_figure(title, np.asarray(result["time"]), comparisons(case, result, reference))
    fig.savefig(path, dpi=100)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def comparison_figure(title: str, t, items: list[Comparison]):
    """A matplotlib figure with, for each comparison, a value panel and its error
    panel; long oscillations get whole-run range and first/last-period panels.

    Parameters
    ----------
    title : str
        The figure's title.
    t : array
        Time [s] of the histories.
    items : list of Comparison

    Returns
    -------
    matplotlib.figure.Figure
        Not yet saved; the caller closes it.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not items:
        raise ValueError(f"{title}: no comparison to draw (the case's [reference] compare is empty)")
    t = np.asarray(t, dtype=float)
    periods = [None if c.x is not None else oscillation_period(t, c.reference) for c in items]
    zoomed = any(period is not None for period in periods)
    cols = 1 if zoomed else min(2, len(items))   # a zoomed case: one comparison a row
    rows = (len(items) + cols - 1) // cols
    # a fixed layout in inches (constrained layout would triple the drawing time)
    width = _ZOOMED_WIDTH if zoomed else _CELL_WIDTH * cols
    height = _TITLE + _ROW * rows + _LEGEND
    fig = plt.figure(figsize=(width, height))
    # subfigures fill their gridspec cells whatever its margins: the title and the
    # legend get rows of their own
    outer = fig.add_gridspec(rows + 2, cols, height_ratios=[_TITLE] + [_ROW] * rows + [_LEGEND],
                             hspace=0.0, wspace=0.0)
    cells = []
    for k, (item, period) in enumerate(zip(items, periods)):
        cell = fig.add_subfigure(outer[1 + k // cols, k % cols])
        cells.append(cell)
        panes = windows(t, period)
        cell_width = width / cols
        pane_width = (cell_width - _LEFT - _RIGHT - _GAP * (len(panes) - 1)) / len(panes)
        grid = cell.add_gridspec(1, len(panes), left=_LEFT / cell_width,
                                 right=1.0 - _RIGHT / cell_width, top=1.0 - _HEAD / _ROW,
                                 bottom=_FOOT / _ROW, wspace=_GAP / pane_width)
        for j, pane in enumerate(panes):
            _draw(cell, grid[0, j], t, item, pane, period)
        cell.suptitle(_title(item, zoomed), fontsize=9.5, y=1.0 - 0.08 / _ROW, va="top")
    fig.suptitle(title, fontsize=12, fontweight="bold", y=1.0 - 0.12 / height, va="top")
    handles = {}
    for ax in [a for cell in cells for a in cell.axes]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    fig.legend(handles.values(), handles.keys(), loc="center",
               bbox_to_anchor=(0.5, 0.5 * _LEGEND / height), ncol=min(len(handles), 4),
               fontsize=9, frameon=False)
    return fig


# layout [in]: figure width (zoomed rows, or per column), band for the title, a row
# per comparison, band for the legend; in a row: the heading, the x labels, the left
# margin (y label and ticks), the right margin and the gap between windows
_ZOOMED_WIDTH, _CELL_WIDTH = 15.0, 6.6
_TITLE, _ROW, _LEGEND = 0.45, 3.9, 0.6
_HEAD, _FOOT, _LEFT, _RIGHT, _GAP = 0.62, 0.5, 1.0, 0.15, 1.0


def _draw(fig, cell, t, item: Comparison, pane, period) -> None:
    """Value panel and error panel of one comparison in one window (``pane``: kind,
    start, end; ``period``: of the oscillation, for the whole-run range) in the
    gridspec ``cell`` of (sub)figure ``fig``."""
    kind, start, end = pane
    inner = cell.subgridspec(2, 1, height_ratios=[2.3, 1.0], hspace=0.06)
    ax = fig.add_subplot(inner[0])
    err_ax = fig.add_subplot(inner[1], sharex=ax)
    q = item.quantity
    fmu, unit = to_report(item.fmu, q.si_unit)
    ref, _ = to_report(item.reference, q.si_unit)
    error = fmu - ref
    band = to_report(item.tolerance * item.scale, q.si_unit)[0] if item.tolerance else None
    extras = [(label, to_report(h, q.si_unit)[0]) for label, h in item.extras]

    if item.x is not None:        # against another quantity: the whole run
        x_fmu, x_unit = to_report(item.fmu_x, item.x.si_unit)
        x_ref, _ = to_report(item.reference_x, item.x.si_unit)
        ax.plot(x_fmu, fmu, **_FMU)
        ax.plot(x_ref, ref, **_REFERENCE)
        err_ax.plot(x_ref, error, **_ERROR)
        err_ax.set_xlabel(f"{item.x.label} [{display_unit(x_unit)}]")
    else:
        inside = (t >= start - 1e-9) & (t <= end + 1e-9)
        tw = t[inside]
        if kind == "range":       # whole run of a long oscillation: range over one period
            samples = max(3, int(round(period / (t[1] - t[0]))))
            lo, hi = running_range(fmu, samples)
            ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.35, lw=0,
                            label="parafmu FMU, range over one period")
            r_lo, r_hi = running_range(ref, samples)
            ax.plot(t, r_lo, color="tab:red", lw=1.0, ls="--",
                    label="analytic reference, range over one period")
            ax.plot(t, r_hi, color="tab:red", lw=1.0, ls="--")
            e_lo, e_hi = running_range(error, samples)
            err_ax.fill_between(t, e_lo, e_hi, color="tab:purple", alpha=0.5, lw=0,
                                label="FMU − reference, range over one period")
        else:
            ax.plot(tw, fmu[inside], **_FMU)
            ax.plot(tw, ref[inside], **_REFERENCE)
            for label, h in extras:
                ax.plot(tw, h[inside], ":", color="tab:green", lw=1.6, label=label)
            err_ax.plot(tw, error[inside], **_ERROR)
        ax.set_xlim(start, end)
        err_ax.set_xlabel("time [s]")

    if band:
        err_ax.axhspan(-band, band, color="tab:green", alpha=0.15, lw=0,
                       label=f"accepted error: tolerance × {item.basis}")
    err_ax.axhline(0.0, color="0.4", lw=0.6)
    # the whole run's limits in every window: the windows of a row compare directly
    ax.set_ylim(*value_limits(fmu, ref, *(h for _, h in extras)))
    err_ax.set_ylim(*error_limits(error, band))
    plain_ticks(ax.xaxis)
    plain_ticks(ax.yaxis)
    plain_ticks(err_ax.xaxis)
    error_ticks(err_ax.yaxis)
    ax.tick_params(labelbottom=False)
    shown_unit = display_unit(unit)
    ax.set_ylabel(textwrap.fill(f"{q.label} [{shown_unit}]", 30), fontsize=8)
    err_ax.set_ylabel(f"FMU − ref.\n[{shown_unit}]", fontsize=8)
    for a in (ax, err_ax):
        a.grid(alpha=0.3)
        a.tick_params(labelsize=8)
    if kind in _WINDOW_TITLES:
        ax.set_title(_WINDOW_TITLES[kind], fontsize=9)


_WINDOW_TITLES = {"range": "whole run: range over one period",
                  "first": f"first {ZOOM_PERIODS} periods", "last": f"last {ZOOM_PERIODS} periods"}


def _title(item: Comparison, wide: bool) -> str:
    """A comparison's heading: what it is, its largest error, the accepted error."""
    q = item.quantity
    unit = display_unit(q.unit)
    largest = float(np.max(np.abs(to_report(item.error, q.si_unit)[0])))
    text = (f"{q.label} — max |FMU − ref.| = {largest:.2g} {unit} "
            f"= {item.relative_error:.1e} × {item.basis}")
    if item.tolerance:
        accepted = to_report(item.tolerance * item.scale, q.si_unit)[0]
        text += f"; accepted ±{accepted:.2g} {unit} (tolerance {item.tolerance:g})"
    return textwrap.fill(text, 150 if wide else 75)
