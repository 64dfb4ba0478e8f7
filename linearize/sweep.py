"""Damping from C_Nα̇: sweeps of the modes and the neutral value of C_Nα̇.

:func:`sweep` re-trims and re-linearises for each value of C_Nα̇ (set on every canopy)
and tabulates ω_n and ζ of every mode; :func:`neutral_cn_alphadot` finds by root
finding (Brent) the C_Nα̇ at which the least-damped swing mode has ζ = 0.

With the prescribed (geometric) aerodynamics the only damping of the swing is the
C_Nα̇ term (2ζω_n = Q·C_Nα̇·D0/(2V∞·m_B·L)), so the neutral value is 0. With the
wind-angle (physical) aerodynamics the canopy's own swing relative to the flow (the
weathercock mode at ω ≈ √(Q·C_Nα/(m_B·L)), the geometric model's pendulum) also
changes its angle of attack through its own velocity (α ≈ θ + L·θ̇/V), which damps
through C_Nα with 2ζω ∝ C_Nα·L/V; the C_Nα̇ term adds C_Nα̇·D0/(2V). The neutral value
is therefore negative, near −2·C_Nα·L/D0 (−2.13 for the report's system with rigid
150 ft risers, against −2·0.85·150/116 = −2.20 from that estimate, which leaves out
the capsule's motion). The system pendulum (ω → √(g/L)) draws its damping from drag,
not from C_Nα̇, and stays damped.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from .modes import modes
from .trim import trim

SWING = ("pendulum", "scissors", "yaw")


def _with_cn_alphadot(params, value):
    return params.with_values({f"chute[{i}].CN_alphadot": float(value)
                               for i in range(1, params.n_chutes + 1)})


def least_damped_swing(params, kind="descent"):
    """The least-damped swing mode (pendulum, scissors or yaw; a real pole counts
    with ζ = ±1)."""
    found = [m for m in modes(trim(params, kind)) if m.name.startswith(SWING)]
    if not found:
        raise ValueError("no swing mode at this trim")
    return min(found, key=lambda m: m.zeta)


def sweep(params, values, kind="descent"):
    """Modes for each C_Nα̇ in ``values``: a DataFrame with one row per mode."""
    import pandas as pd
    rows = []
    for value in values:
        for m in modes(trim(_with_cn_alphadot(params, value), kind)):
            rows.append({"CN_alphadot": float(value), "mode": m.name,
                         "eigenvalue": m.eigenvalue, "omega_n [rad/s]": m.omega_n,
                         "zeta": m.zeta})
    return pd.DataFrame(rows)


def neutral_cn_alphadot(params, kind="descent", limit=5.0, step=0.25, xtol=1e-12):
    """C_Nα̇ nearest 0 at which the least-damped swing mode is neutral (ζ = 0).

    The values 0, ±step, ±2·step … up to ±limit are scanned for a change of sign of ζ,
    which Brent's method then refines.

    Raises
    ------
    ValueError
        ζ does not change sign within ±limit.
    """
    def zeta(value):
        return least_damped_swing(_with_cn_alphadot(params, value), kind).zeta

    z0 = zeta(0.0)
    if z0 == 0.0:
        return 0.0
    for k in range(1, int(round(limit / step)) + 1):
        for a, b in ((-(k - 1) * step, -k * step), ((k - 1) * step, k * step)):
            za, zb = zeta(a), zeta(b)
            if za == 0.0:
                return a
            if za * zb < 0.0:
                return brentq(zeta, min(a, b), max(a, b), xtol=xtol)
    raise ValueError(f"zeta of the least-damped swing mode keeps its sign ({z0:.3g} at 0) "
                     f"for C_N_alphadot within ±{limit:g}")


def sweep_figure(table, path):
    """ζ of each mode against C_Nα̇, and the root locus, to ``path`` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, group in table.groupby("mode"):
        ax1.plot(group["CN_alphadot"], group["zeta"], "o-", ms=3, label=name)
        lam = np.asarray(group["eigenvalue"].tolist())
        ax2.plot(lam.real, lam.imag, "o-", ms=3, label=name)
    ax1.axhline(0.0, color="k", lw=0.8)
    ax1.set_xlabel("C_N_alphadot")
    ax1.set_ylabel("damping ratio zeta")
    ax1.set_title("damping of each mode")
    ax2.axvline(0.0, color="k", lw=0.8)
    ax2.set_xlabel("Re(lambda) [1/s]")
    ax2.set_ylabel("Im(lambda) [rad/s]")
    ax2.set_title("root locus as C_N_alphadot varies")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
