"""``parafmu run --plot``: the main histories of a run, in plain words with units."""

from __future__ import annotations

import math
from pathlib import Path

#: (title, y-axis label, columns: a name, a tuple of names, or a pattern over the
#: canopies ``{i}`` or the harness legs ``{k}``)
PANELS = (
    ("Altitude of the capsule", "altitude", "h"),
    ("Descent rate of the capsule", "descent rate (Down velocity)", "capsule.v_d"),
    ("Riser angle from the vertical (flyout angle)", "flyout angle", "chute[{i}].flyout"),
    ("Riser tension", "tension", "chute[{i}].tension"),
)
#: The panels of a rigid capsule (``capsule.model = rigid``), after those; a harness's
#: leg tensions too.
RIGID_PANELS = (
    ("Capsule attitude (3-2-1 Euler angles)", "angle",
     ("capsule.phi", "capsule.theta", "capsule.psi")),
    ("Capsule hang angle and total angle of attack", "angle",
     ("capsule.tilt", "capsule.alpha_total")),
)
LEG_PANEL = ("Harness leg tension", "tension", "harness.leg[{k}].tension")


def panels(table) -> list:
    """The panels of a run's table: every run's, less the canopies' without canopies,
    plus a rigid capsule's attitude and a harness's legs."""
    n = table.attrs["n_chutes"]
    chosen = [p for p in PANELS if n > 0 or "{i}" not in p[2]]
    if table.attrs.get("rigid_capsule"):
        chosen += list(RIGID_PANELS)
        if table.attrs.get("harness_legs"):
            chosen.append(LEG_PANEL)
    return chosen


def _columns(pattern, table) -> list[str]:
    if isinstance(pattern, tuple):
        return list(pattern)
    if "{i}" in pattern:
        return [pattern.format(i=i) for i in range(1, table.attrs["n_chutes"] + 1)]
    if "{k}" in pattern:
        return [pattern.format(k=k) for k in range(1, table.attrs["harness_legs"] + 1)]
    return [pattern]


def time_window(text: str, stop_time: float) -> tuple[float, float]:
    """The (T0, T1) [s] of ``--window T0:T1``.

    Raises
    ------
    ValueError
        Not two numbers with 0 <= T0 < T1 <= ``stop_time`` (the message says the form).
    """
    form = (f"accepted T0:T1 in seconds with 0 <= T0 < T1 <= {stop_time:g} (the case's "
            "stop time), e.g. --window 0:12")
    parts = text.split(":")
    try:
        t0, t1 = (float(part) for part in parts) if len(parts) == 2 else (math.nan,) * 2
    except ValueError:
        t0 = t1 = math.nan
    if not (0.0 <= t0 < t1 <= stop_time):
        raise ValueError(f"--window {text!r}: {form}")
    return t0, t1


def plot_histories(table, path, title: str = "", window=None) -> Path:
    """Draw altitude, descent rate, each canopy's flyout angle and riser tension (and a
    rigid capsule's attitude, hang angle, angle of attack and harness legs: :func:`panels`)
    against time from a results ``table`` (see :mod:`.results`) into ``path`` (PNG).

    The units are the table's (``table.attrs["units"]``); a touchdown is marked.
    ``window`` = (T0, T1) [s] draws only that time (an opening of 2 s in a 300 s run)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if window is not None:
        inside = (table["time"] >= window[0]) & (table["time"] <= window[1])
        attrs, table = table.attrs, table[inside]
        table.attrs = attrs
        if table.empty:
            raise ValueError(f"--window {window[0]:g}:{window[1]:g}: no results in that "
                             "time (the run ended before it)")
    units = table.attrs["units"]
    chosen = panels(table)
    rows = (len(chosen) + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(11, 3.75 * rows), sharex=True, squeeze=False)
    for ax in axes.flat[len(chosen):]:
        ax.set_visible(False)
    for ax, (heading, label, pattern) in zip(axes.flat, chosen):
        names = _columns(pattern, table)
        for name in names:
            ax.plot(table["time"], table[name],
                    label=(name if isinstance(pattern, tuple) else name.split(".")[0])
                    if len(names) > 1 else None)
        ax.set_title(heading)
        _readable_limits(ax, table[names].to_numpy())
        ax.set_ylabel(f"{label} [{units[names[0]]}]")
        ax.grid(True, alpha=0.3)
        if len(names) > 1:
            ax.legend(fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
        if window is not None:
            ax.set_xlim(*window)
    td = table.attrs.get("touchdown")
    if td and (window is None or window[0] <= td["time"] <= window[1]):
        for ax in axes.flat:
            ax.axvline(td["time"], color="0.4", linestyle=":", linewidth=1)
        axes.flat[0].text(0.97, 0.95, f"touchdown at {td['time']:.2f} s", ha="right",
                          va="top", transform=axes.flat[0].transAxes, fontsize="small")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    target = Path(path)
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def _readable_limits(ax, values) -> None:
    """Plain tick labels; a history constant to within 0.1 % drawn as the flat line it
    is, not as its rounding noise blown up to the axis height."""
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    low, high = float(values.min()), float(values.max())
    middle, pad = 0.5 * (low + high), 1e-3 * max(abs(low), abs(high))
    if high - low < 2 * pad:
        pad = pad or 1.0
        ax.set_ylim(middle - pad * 10, middle + pad * 10)
