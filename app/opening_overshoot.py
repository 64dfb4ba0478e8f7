"""Dynamic overshoot of the opening load with elastic risers over the locked system.

One canopy of mass m_c on a riser of stiffness k (undamped) to a capsule of mass m0,
gravity 0, constant density, moving along the riser at v0; the canopy inflates from
zero drag area to (C_A S)_f in t_f by Pflanz's law with exponent n. The locked system
(``riser.model`` = locked) carries the quasi-static tension T_s(t) = D(t)·m0/M,
M = m0 + m_c; the elastic riser rings on top of it. The study's figure of merit is

    overshoot = max_t T_elastic / max_t T_locked

against t_f/T, T = 2π√(μ/k) the period of the two bodies on the riser (reduced mass
μ = m0·m_c/M), for Pflanz's ballistic parameter A = ρ (C_A S)_f v0 t_f/(2M).

Closed form (the limit A → 0, modelled exactly with ``aero.q_fixed`` = ½ρv0² and the
``geometric`` angle definition, whose force is prescribed, along the riser, whatever
the bodies' speeds): with
the drag a prescribed ramp D(t) = D_f·min(t/t_f, 1) (n = 1), the stretch s of the riser
obeys, from m_c·r̈_c = D − k s and m0·r̈_0 = k s along the riser,

    μ s̈ + k s = (m0/M)·D(t)

a spring–mass under a ramped load of rise time t_r = t_f, whose largest spring force
over its static value is the classical dynamic load factor

    DLF = 1 + |sin(π t_r/T)| / (π t_r/T)

(e.g. Biggs, *Introduction to Structural Dynamics*, 1964, ch. 2). Assumptions, all
held by the set-up: g = 0; the load independent of the motion (q fixed); an undamped,
linear riser that never goes slack (the ramp's response dips to 1 − (DLF − 1) ≥ 0 of
the static stretch); straight-line motion (the canopy on the riser's axis, no normal
force); an unstretched riser at rest at t = 0 (the drag area is 0 there).

With the dynamic pressure of the canopy's own speed (A > 0) the load is no ramp: the
system slows during the fill, and so does the canopy relative to the capsule while
the riser stretches, the more the softer the riser (the canopy alone has the larger
ballistic parameter ρ (C_A S)_f v0 t_f/(2 m_c) = A·M/m_c). The q-fixed column is
therefore the limit of both going to 0, not of A alone at this mass ratio: at
t_f/T = 0.25 the soft riser's peak is 1.9 times the locked one with q fixed, and 0.76,
0.58, 0.43 of it at A = 0.3, 1, 3 (m0 = 5000 kg, m_c = 500 kg). Stiff risers
(t_f/T ≥ 1) overshoot by 0.6 to 13 % with the real q, and approach the locked peak.

Run ``python -m parafmu.app.opening_overshoot OUT_DIR`` to write ``overshoot.csv``, a
markdown table ``overshoot.md`` and the figure ``overshoot.png``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from ..model.parameters import ChuteParameters, Parameters
from ..model.simulation import Simulator

RHO, V0 = 1.225, 100.0
CAPSULE_MASS, CANOPY_MASS = 5000.0, 500.0
AREA, CA = 50.0, 1.0
#: Substeps per shorter of t_f and T: the sampled peak is within (2π h/T)²/8 of the true.
STEPS = 2000
#: Fill-time ratios t_f/T and ballistic parameters A of the full study (A = 0: q fixed).
RATIOS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0)
BALLISTIC = (0.0, 0.3, 1.0, 3.0)


def dynamic_load_factor(ratio: float) -> float:
    """1 + |sin(π r)|/(π r) of the rise-time ratio r = t_r/T (a spring–mass, ramped load)."""
    x = math.pi * ratio
    return 1.0 + abs(math.sin(x)) / x


def reduced_mass() -> float:
    return CAPSULE_MASS * CANOPY_MASS / (CAPSULE_MASS + CANOPY_MASS)


def fill_time(ballistic: float) -> float:
    """t_f [s] of a ballistic parameter A (1 s for A = 0, the q-fixed limit)."""
    if ballistic == 0.0:
        return 1.0
    return 2.0 * (CAPSULE_MASS + CANOPY_MASS) * ballistic / (RHO * CA * AREA * V0)


def system(ratio: float, ballistic: float, riser: str, exponent: float = 1.0):
    """The parameters of one run, its stop time and substep [s]."""
    t_fill = fill_time(ballistic)
    period = t_fill / ratio
    stiffness = reduced_mass() * (2.0 * math.pi / period) ** 2
    chute = ChuteParameters(mass=CANOPY_MASS, area=AREA, CA=CA, CN_alpha=0.0,
                            riser_length=10.0, riser_stiffness=stiffness, riser_damping=0.0,
                            fill_start=0.0, fill_time=t_fill, fill_exponent=exponent)
    step = min(t_fill, period) / STEPS
    values = {"environment.gravity": 0.0, "riser.model": riser, "capsule.mass": CAPSULE_MASS,
              "atmosphere.model": "constant", "atmosphere.rho0": RHO, "init.h": 50000.0,
              "init.v_d": V0, "solver.max_step": step}
    if ballistic == 0.0:   # a prescribed load: q fixed, along the riser whatever the motion
        values |= {"aero.q_fixed": 0.5 * RHO * V0 ** 2, "aero.angle": "geometric"}
    params = Parameters(chutes=(chute,)).with_values(values)
    # the elastic peak comes within half a period of the end of the fill (the ramp's
    # response rings at constant amplitude from then on)
    return params, t_fill + 1.5 * period, step


def peak_tension(params: Parameters, stop: float, step: float) -> float:
    """The run's ``chute[1].peak_tension`` at ``stop`` [N]."""
    result = Simulator(params).run(stop, 64 * step)   # the peak is over every substep
    return float(result["chute[1].peak_tension"][-1])


def overshoot(ratio: float, ballistic: float, exponent: float = 1.0) -> float:
    """max T_elastic / max T_locked for t_f/T = ``ratio`` and A = ``ballistic``."""
    peaks = [peak_tension(*system(ratio, ballistic, riser, exponent))
             for riser in ("elastic", "locked")]
    return peaks[0] / peaks[1]


def study(ratios=RATIOS, ballistics=BALLISTIC, progress=print) -> np.ndarray:
    """The overshoot table, shape (len(ballistics), len(ratios))."""
    table = np.empty((len(ballistics), len(ratios)))
    for a, ballistic in enumerate(ballistics):
        for r, ratio in enumerate(ratios):
            table[a, r] = overshoot(ratio, ballistic)
            progress(f"A = {ballistic:g}, t_f/T = {ratio:g}: overshoot {table[a, r]:.4f}")
    return table


def write(folder: Path, ratios, ballistics, table) -> list[Path]:
    """``overshoot.csv``, ``overshoot.md`` and ``overshoot.png`` in ``folder``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    csv = folder / "overshoot.csv"
    head = "t_f/T," + ",".join(f"A={a:g}" for a in ballistics) + ",DLF (closed form)"
    rows = [f"{r:g}," + ",".join(f"{table[a, k]:.6f}" for a in range(len(ballistics)))
            + f",{dynamic_load_factor(r):.6f}" for k, r in enumerate(ratios)]
    csv.write_text("\n".join([head] + rows) + "\n")
    md = folder / "overshoot.md"
    lines = ["| t_f/T | " + " | ".join(f"A = {a:g}" for a in ballistics) + " | DLF |",
             "|---" * (len(ballistics) + 2) + "|"]
    lines += [f"| {r:g} | " + " | ".join(f"{table[a, k]:.4f}" for a in range(len(ballistics)))
              + f" | {dynamic_load_factor(r):.4f} |" for k, r in enumerate(ratios)]
    md.write_text("Peak riser tension, elastic over locked (n = 1; A = 0: q fixed)\n\n"
                  + "\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    fine = np.linspace(min(ratios), max(ratios), 400)
    ax.plot(fine, [dynamic_load_factor(r) for r in fine], "k-", lw=1,
            label="DLF = 1 + |sin(π t_f/T)|/(π t_f/T)")
    for a, ballistic in enumerate(ballistics):
        ax.plot(ratios, table[a], "o--", ms=4,
                label=f"model, A = {ballistic:g}" + (" (q fixed)" if ballistic == 0 else ""))
    ax.set_xlabel("fill time over the riser's period, t_f / T [–]")
    ax.set_ylabel("peak tension, elastic / locked [–]")
    ax.set_title("Opening-load overshoot of an elastic riser (n = 1, g = 0)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    png = folder / "overshoot.png"
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return [csv, md, png]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="folder for overshoot.csv, .md and .png")
    args = parser.parse_args(argv)
    table = study()
    for path in write(args.out, RATIOS, BALLISTIC, table):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
