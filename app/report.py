"""Report figures and tables in the report's units (ft, ft/s, psf, deg, lbf)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.units import convert
from .figures import history

#: SI unit → the report's display unit
DISPLAY = {"m": "ft", "m/s": "ft/s", "m/s2": "ft/s**2", "Pa": "psf", "rad": "deg",
           "N": "lbf", "kg/m3": "slug/ft**3", "1/s": "1/s", "1": "1"}


def to_report(values, unit: str):
    """Values in SI ``unit`` converted to the report's display unit, and that unit."""
    target = DISPLAY.get(unit, unit)
    factor = convert(1.0, unit, target) if target != unit else 1.0
    return np.asarray(values) * factor, target


def case_figure(case, result, reference: dict, errors: dict, units: dict, path: Path) -> Path:
    """Co-plot the FMU history and the reference for each compared output."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(case.reference["compare"])
    extra = case.reference["kind"] == "updraft_descent"
    panels = len(names) + (1 if extra else 0)
    cols = 2 if panels > 1 else 1
    rows = (panels + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 3.2 * rows), squeeze=False)
    t = result["time"]
    for ax, name in zip(axes.flat, names):
        fmu, unit = to_report(history(result, name), units.get(name, "rad"))
        ref, _ = to_report(reference[name], units.get(name, "rad"))
        ax.plot(t, fmu, "-", lw=2.2, color="tab:blue", label="parafmu FMU")
        ax.plot(t, ref, "--", lw=1.4, color="tab:red", label="analytic reference")
        if name == "h" and "h_stepped" in reference:
            ax.plot(t, to_report(reference["h_stepped"], "m")[0], ":", color="tab:green",
                    label="appendix 5 s stepping")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{name} [{unit.replace('**', '^')}]")
        ax.set_title(f"{name}: max rel. error {errors[name]:.1e}", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if extra:  # Figure C-2: deceleration versus velocity
        ax = axes.flat[len(names)]
        v, _ = to_report(result["capsule.vrel_d"], "m/s")
        a, _ = to_report(-result["capsule.a_d"], "m/s2")
        vr, _ = to_report(reference["capsule.vrel_d"], "m/s")
        ar, _ = to_report(-reference["capsule.a_d"], "m/s2")
        ax.plot(v, a, "-", lw=2.2, color="tab:blue", label="parafmu FMU")
        ax.plot(vr, ar, "--", lw=1.4, color="tab:red", label="analytic reference")
        ax.set_xlabel("air-relative velocity down [ft/s]")
        ax.set_ylabel("deceleration [ft/s^2]")
        ax.set_title("deceleration versus velocity (Fig. C-2)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[panels:]:
        ax.set_visible(False)
    fig.suptitle(f"{case.id} — {case.title} (Appendix {case.meta.get('appendix', '?')})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
