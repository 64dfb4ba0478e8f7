"""The figures of a study (matplotlib, Agg): distributions, footprint, load vs input.

The footprint's 3σ ellipse is the set of points x with (x − m)ᵀ Σ⁻¹ (x − m) = 9, m and
Σ the sample mean and covariance of the landing points (North, East): its semi-axes
are 3√λ along the eigenvectors of Σ. For normal landing points it holds 1 − e^(−9/2) =
98.9 % of them.
"""

from __future__ import annotations

import numpy as np

from .descent import OK

#: The metrics drawn in ``distributions.png`` (the largest peak tension is over risers).
KEY_METRICS = ("touchdown_speed", "touchdown_time", "peak_tension", "max_swing")


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def peak_load(table) -> np.ndarray:
    """The largest peak riser tension of each run [N]."""
    cols = [c for c in table.columns if c.startswith("peak_tension[") and c.endswith("]")]
    return table[cols].max(axis=1, skipna=False).to_numpy()


def distributions(table, units: dict, path) -> None:
    """Histogram and empirical CDF of each of :data:`KEY_METRICS` over the landed runs."""
    plt = _plt()
    landed = table[table["status"] == OK]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for ax, name in zip(axes.flat, KEY_METRICS):
        if name == "peak_tension":
            x, label = peak_load(landed), "largest peak riser tension [N]"
        else:
            x, label = landed[name].to_numpy(), f"{name} [{units.get(name, '')}]"
        x = np.sort(x[np.isfinite(x)])
        ax.set_xlabel(label)
        if x.size == 0:
            ax.text(0.5, 0.5, "no landed run", ha="center", transform=ax.transAxes)
            continue
        ax.hist(x, bins=max(5, min(50, int(np.sqrt(x.size)))), color="0.75")
        ax.set_ylabel("runs")
        cdf = ax.twinx()
        cdf.step(x, np.arange(1, x.size + 1) / x.size, where="post", color="C0")
        cdf.set_ylim(0, 1)
        cdf.set_ylabel("CDF", color="C0")
    fig.suptitle(f"{table.attrs.get('case', '')}: {len(landed)} landed runs")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def ellipse(points: np.ndarray, k: float = 3.0, samples: int = 181) -> np.ndarray:
    """The k-σ ellipse of 2-D ``points`` (rows), as (samples, 2) points."""
    mean = points.mean(axis=0)
    values, vectors = np.linalg.eigh(np.cov(points, rowvar=False))
    angle = np.linspace(0.0, 2 * np.pi, samples)
    circle = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return mean + k * (circle * np.sqrt(np.maximum(values, 0.0))) @ vectors.T


def footprint(table, path) -> None:
    """Landing points (East, North) [m] of the landed runs and their 3σ ellipse."""
    plt = _plt()
    landed = table[table["status"] == OK]
    fig, ax = plt.subplots(figsize=(6.5, 6))
    pts = landed[["landing_n", "landing_e"]].to_numpy()
    if len(pts):
        ax.scatter(pts[:, 1], pts[:, 0], s=6, color="C0", label="landing points")
        if len(pts) > 2:
            ring = ellipse(pts)
            ax.plot(ring[:, 1], ring[:, 0], color="C3", label="3σ ellipse")
        ax.plot(pts[:, 1].mean(), pts[:, 0].mean(), "k+", ms=12, label="mean")
        ax.legend(loc="best")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{table.attrs.get('case', '')}: landing footprint ({len(pts)} runs)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def most_correlated(table, inputs: list[str]) -> tuple[str | None, float]:
    """The input whose Pearson correlation with the largest peak tension is largest
    in magnitude over the landed runs, and that correlation (None, nan if none varies)."""
    landed = table[table["status"] == OK]
    load = peak_load(landed)
    best, r_best = None, np.nan
    for name in inputs:
        x = landed[name].to_numpy(dtype=float)
        keep = np.isfinite(x) & np.isfinite(load)
        if keep.sum() < 3 or np.std(x[keep]) == 0 or np.std(load[keep]) == 0:
            continue
        r = float(np.corrcoef(x[keep], load[keep])[0, 1])
        if best is None or abs(r) > abs(r_best):
            best, r_best = name, r
    return best, r_best


def load_vs_input(table, inputs: list[str], units: dict, path) -> None:
    """The largest peak riser tension against the input most correlated with it."""
    plt = _plt()
    landed = table[table["status"] == OK]
    name, r = most_correlated(table, inputs)
    fig, ax = plt.subplots(figsize=(7, 5))
    if name is None:
        ax.text(0.5, 0.5, "no input varies with the load", ha="center", transform=ax.transAxes)
    else:
        ax.scatter(landed[name], peak_load(landed), s=6)
        ax.set_xlabel(f"{name} [{units.get(name, '')}]")
        ax.set_title(f"largest peak riser tension vs {name} (Pearson r = {r:.3f})")
    ax.set_ylabel("largest peak riser tension [N]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
