"""The report's figure of a case without a closed form: the run's own histories.

A realistic system (reefed canopies, air mass, a standard atmosphere) has no analytic
reference to compare with; its figure shows what a parachute engineer reads off a
drop: altitude and descent rate, every riser's tension with the stage changes
marked, every canopy's drag area, and the cluster's swing (the line from the capsule
to the canopies' centroid, :func:`.figures.cluster_swing`), in the report's units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import cluster_swing
from .labels import describe, to_report


def _canopies(result) -> int:
    return sum(1 for n in result.dtype.names if n.startswith("chute[") and n.endswith(".tension"))


def system_figure(case, result, path: Path) -> Path:
    """Draw ``case``'s run ``result`` (see the module text) and save it to ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(result["time"])
    n = _canopies(result)
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    for ax, name in zip(axes[:2], ("h", "capsule.v_d")):
        q = describe(name)
        values, unit = to_report(np.asarray(result[name]), q.si_unit)
        ax.plot(t, values, color="tab:blue")
        ax.set_ylabel(f"{q.label} [{unit}]")
    for ax, field in ((axes[2], "tension"), (axes[3], "drag_area")):
        for i in range(1, n + 1):
            q = describe(f"chute[{i}].{field}")
            values, unit = to_report(np.asarray(result[f"chute[{i}].{field}"]), q.si_unit)
            ax.plot(t, values, lw=1.2, label=f"canopy {i}")
        ax.set_ylabel(f"{'riser tension' if field == 'tension' else 'drag area'} [{unit}]")
        ax.legend(fontsize=7, ncol=n)
    stage = np.asarray(result["chute[1].stage"])
    for k in np.flatnonzero(np.diff(stage)) + 1:   # canopy 1's stage changes
        for ax in axes:
            ax.axvline(t[k], color="0.6", lw=0.8, ls=":")
        axes[2].annotate(f"stage {stage[k]:.0f}", (t[k], 1.0), xycoords=("data", "axes fraction"),
                         fontsize=7, va="top", ha="left", rotation=90)
    swing, unit = to_report(cluster_swing(result, "n"), "rad")
    axes[4].plot(t, swing, color="tab:green")
    axes[4].set_ylabel(f"cluster swing, North-Down [{unit}]")
    axes[4].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{case.id} — {case.title} (no closed form: the run's histories)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
