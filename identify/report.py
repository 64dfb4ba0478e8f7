"""The identification report: figures and a Markdown summary in one folder.

* ``histories.png``: each measured signal with the identified model's;
* ``residuals.png``: each signal's residuals against time, and their amplitude
  spectra (white noise is flat; a coloured residual shows where the model misses);
* ``convergence.png``: the cost and each parameter's value, relative to its final
  value in units of its bound, per iteration;
* ``correlation.png``: the parameter correlation matrix;
* ``summary.md``: the table of estimates, bounds, correlations and residuals, and the
  model's definitions the coefficients belong to: the angle of attack
  (``aero.angle``) and what C_Nα̇ multiplies (``aero.alphadot``, :func:`alphadot_text`).

The folder is written whole or not at all (a temporary folder, renamed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.choices import AeroAngle, AlphaDot
from ..model.files import atomic_folder
from .data import TestData


def alphadot_text(params) -> str:
    """What the model's C_Nα̇ multiplies, in words: the definition an estimate of
    ``chute.CN_alphadot`` belongs to (``aero.angle`` and ``aero.alphadot`` of
    ``params``; see :mod:`parafmu.model.aerodynamics`)."""
    angle = AeroAngle(params.aero.angle).name.lower()
    option = AlphaDot(params.aero.alphadot).name.lower()
    where = f'aero.angle = "{angle}", aero.alphadot = "{option}"'
    if params.aero.angle == AeroAngle.GEOMETRIC:
        return (f"{where}: C_N_alphadot multiplies the rate of the riser's angle from the "
                "vertical (the geometric angle's flow direction does not turn: both "
                "aero.alphadot values are this one)")
    if params.aero.alphadot == AlphaDot.AXIS_RATE:
        return (f"{where}: C_N_alphadot multiplies the riser axis's rate, the flow "
                "direction held fixed (in a swing θ̇, not the angle of attack's rate "
                "θ̇ + ẍ/V); it is not a value for aero.alphadot = \"angle_rate\"")
    return (f"{where}: C_N_alphadot multiplies the angle of attack's rate, the riser "
            "axis's rate relative to the flow direction's (in a swing θ̇ + ẍ/V); "
            "it is not a value for aero.alphadot = \"axis_rate\"")


def write_report(est, test: TestData, folder, *, title: str, params, method: str = "oe",
                 seconds: float = 0.0) -> Path:
    """Write the report of ``est`` on ``test`` into ``folder`` (replaced if there).

    Parameters
    ----------
    est : Estimate
    test : TestData
    folder : path
    title : str
        Heading of the summary.
    params : Parameters
        The model identified (the case's): the summary names the definitions its
        coefficients belong to.
    method : str
        ``oe`` or ``ee`` (named in the summary).
    seconds : float
        Wall time of the identification (named in the summary).

    Returns
    -------
    Path
        The folder.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    with atomic_folder(folder) as tmp:
        names = test.names
        rows = len(names)
        fig, axes = plt.subplots(rows, 1, figsize=(9, 1.9 * rows), sharex=True, squeeze=False)
        for ax, n in zip(axes[:, 0], names):
            t, z = test.samples(n)
            ax.plot(t, z, ".", ms=1.5, color="0.5", label="measured")
            ax.plot(t, est.predicted[n], lw=1.0, color="C0", label="identified model")
            ax.set_ylabel(n, fontsize=7)
        axes[0, 0].legend(loc="upper right", fontsize=7)
        axes[-1, 0].set_xlabel("time [s]")
        fig.suptitle(f"{title}: measured and identified (SI)", fontsize=9)
        fig.tight_layout(rect=(0, 0, 1, 0.98))
        fig.savefig(tmp / "histories.png", dpi=110)
        plt.close(fig)

        fig, axes = plt.subplots(rows, 2, figsize=(10, 1.9 * rows), squeeze=False)
        for (ax, ax_f), n in zip(axes, names):
            t, z = test.samples(n)
            v = z - est.predicted[n]
            ax.plot(t, v, lw=0.5, rasterized=True)
            ax.set_ylabel(n, fontsize=7)
            dt = float(np.median(np.diff(t)))
            f = np.fft.rfftfreq(len(v), dt)
            amp = np.abs(np.fft.rfft(v - v.mean())) * 2.0 / len(v)
            ax_f.loglog(f[1:], amp[1:], lw=0.5, rasterized=True)
        axes[-1, 0].set_xlabel("time [s]")
        axes[-1, 1].set_xlabel("frequency [Hz]")
        axes[0, 0].set_title("residuals (SI)", fontsize=8)
        axes[0, 1].set_title("residual amplitude spectra", fontsize=8)
        fig.tight_layout()
        fig.savefig(tmp / "residuals.png", dpi=110)
        plt.close(fig)

        fig, (ax_c, ax_p) = plt.subplots(1, 2, figsize=(10, 3.5))
        costs = [h["cost"] for h in est.history]
        ax_c.plot(range(len(costs)), costs, "o-")
        ax_c.set_xlabel("iteration")
        ax_c.set_ylabel("cost J = ½ Σ N_s ln R_s")
        # (iterations, parameters); none for equation error (one linear solve)
        values = np.array([h["values"] for h in est.history], dtype=float).reshape(
            len(est.history), len(est.names))
        scale = np.where(est.std > 0, est.std, 1.0)
        for j, n in enumerate(est.names):
            ax_p.plot(range(len(values)), (values[:, j] - est.values[j]) / scale[j], "o-",
                      label=n)
        ax_p.set_yscale("symlog", linthresh=1.0)
        ax_p.set_xlabel("iteration")
        ax_p.set_ylabel("(value − estimate) / std")
        ax_p.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(tmp / "convergence.png", dpi=110)
        plt.close(fig)

        p = len(est.names)
        fig, ax = plt.subplots(figsize=(2.0 + 0.9 * p, 1.5 + 0.8 * p))
        image = ax.imshow(est.correlation, vmin=-1, vmax=1, cmap="RdBu_r")
        ax.set_xticks(range(p), est.names, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(p), est.names, fontsize=7)
        for j in range(p):
            for k in range(p):
                ax.text(k, j, f"{est.correlation[j, k]:+.2f}", ha="center", va="center",
                        fontsize=7)
        fig.colorbar(image, ax=ax)
        ax.set_title("parameter correlation", fontsize=8)
        fig.tight_layout()
        fig.savefig(tmp / "correlation.png", dpi=110)
        plt.close(fig)

        (tmp / "summary.md").write_text(summary_markdown(est, title, method, seconds, params),
                                        encoding="utf-8")
    return folder


def summary_markdown(est, title: str, method: str, seconds: float, params) -> str:
    """The Markdown summary of an estimate of the model ``params``."""
    how = "output-error maximum likelihood" if method == "oe" else "equation-error least squares"
    state = (f"converged in {est.iterations} iterations" if est.converged
             else f"**not converged**: {est.reason}")
    lines = [f"# {title}", "", f"{how}, {state}; {est.runs} model runs, {seconds:.2f} s.", "",
             "| parameter | estimate | std (corrected) | std % | CRB (white) | unit |",
             "|---|---:|---:|---:|---:|---|"]
    for n, v, s, c, u in zip(est.names, est.values, est.std, est.crb, est.units):
        rel = f"{100 * s / abs(v):.3f}" if v else "–"
        lines.append(f"| `{n}` | {v:.6g} | {s:.3g} | {rel} | {c:.3g} | {u} |")
    lines += ["", f"std: {est.bounds} (Morelli & Klein); CRB (white): the uncorrected "
              "bound.", "", "## Model", "",
              "The coefficients belong to the model's definitions. C_Nα̇: "
              f"{alphadot_text(params)}.",
              "", "## Correlation", "",
              "| | " + " | ".join(f"`{n}`" for n in est.names) + " |",
              "|---|" + "---:|" * len(est.names)]
    for n, row in zip(est.names, est.correlation):
        lines.append(f"| `{n}` | " + " | ".join(f"{x:+.3f}" for x in row) + " |")
    lines += ["", "## Residuals", "", "| signal | RMS (SI) | noise σ estimated |",
              "|---|---:|---:|"]
    for n, r in est.residual_rms.items():
        lines.append(f"| `{n}` | {r:.4g} | {est.noise_std.get(n, float('nan')):.4g} |")
    if est.warnings:
        lines += ["", "## Warnings", ""] + [f"- {w}" for w in est.warnings]
    lines += ["", "## Figures", "", "![measured and identified](histories.png)", "",
              "![residuals and spectra](residuals.png)", "",
              "![convergence](convergence.png)", "", "![correlation](correlation.png)", ""]
    return "\n".join(lines)
