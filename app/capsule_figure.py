"""The report's figure of a case with a rigid capsule: its attitude and its loads.

A rigid capsule under its canopies (``capsule.model = rigid``) is read off four panels
against time, in the report's units: its 3-2-1 Euler angles (roll φ, pitch θ, yaw ψ,
``capsule.phi|theta|psi``), its hang angle (body −z, heat shield to apex, from the
upward vertical, ``capsule.tilt``) with its total angle of attack (``alpha_total``),
the tension of each harness leg (or, without a harness, of each riser), and its own
aerodynamic drag (``capsule.drag``). A step change of the wind (``windfield.shear_time``
with a shear) is marked on every panel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .labels import describe, display_unit, to_report


def _line_loads(case) -> list[str]:
    """The outputs whose tensions carry the capsule: its harness legs, else its risers."""
    legs = case.params.harness.legs
    if legs:
        return [f"harness.leg[{k}].tension" for k in range(1, legs + 1)]
    return [f"chute[{i}].tension" for i in range(1, case.params.n_chutes + 1)]


def _gust_time(case) -> float | None:
    """The time of the wind field's step shear, if it has one within the run."""
    w = case.params.windfield
    if (w.shear_n, w.shear_e, w.shear_d) != (0.0, 0.0, 0.0) and 0.0 < w.shear_time < case.stop_time:
        return w.shear_time
    return None


def _panel(ax, t, result, names, labels, ylabel) -> None:
    """Draw the outputs ``names`` of ``result`` against time ``t`` on ``ax`` in the
    report's units, labelled ``labels``, the y axis ``ylabel [unit]``."""
    unit = None
    for name, label in zip(names, labels):
        values, unit = to_report(np.asarray(result[name]), describe(name).si_unit)
        ax.plot(t, values, lw=1.2, label=label)
    ax.set_ylabel(f"{ylabel} [{display_unit(unit)}]")
    ax.ticklabel_format(axis="y", useOffset=False, style="plain")
    if len(names) > 1:
        ax.legend(fontsize=7, ncol=len(names), loc="upper right")


def capsule_figure(case, result, path: Path) -> Path:
    """Draw ``case``'s run ``result`` (a rigid capsule: see the module text) and save
    it to ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(result["time"])
    fig, axes = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    _panel(axes[0], t, result, ["capsule.phi", "capsule.theta", "capsule.psi"],
           ["roll φ", "pitch θ", "yaw ψ"], "attitude, 3-2-1 Euler angles")
    _panel(axes[1], t, result, ["capsule.tilt", "capsule.alpha_total"],
           ["hang angle (body −z from the vertical)", "total angle of attack α_T"],
           "hang angle and α_T")
    loads = _line_loads(case)
    kind = "harness leg" if case.params.harness.legs else "riser"
    _panel(axes[2], t, result, loads, [f"{kind} {k}" for k in range(1, len(loads) + 1)],
           f"{kind} tension")
    _panel(axes[3], t, result, ["capsule.drag"], ["capsule drag"], "capsule drag")
    axes[3].set_xlabel("time [s]")
    gust = _gust_time(case)
    for ax in axes:
        ax.grid(alpha=0.3)
        if gust is not None:
            ax.axvline(gust, color="0.5", lw=0.8, ls=":")
    if gust is not None:
        axes[0].annotate("wind step", (gust, 1.0), xycoords=("data", "axes fraction"),
                         fontsize=7, va="top", ha="right", rotation=90)
    fig.suptitle(f"{case.id} — {case.title}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
