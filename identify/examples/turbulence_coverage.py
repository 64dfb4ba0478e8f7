"""Do the bounds cover the truth in turbulent drops? The figure of docs/identification.md's
"Turbulent drops" section, and its numbers.

Thirty drops of the case-6 system with the wind-angle aerodynamics, released from a 13°
swing at rest, 45 s, through Dryden turbulence of σ_w = 0.1 m/s (each seed its own
turbulence and sensor noise: capsule GPS velocity, accelerometers, a canopy track and a
riser load cell), identified twice: with the coloured-residual bounds, and with the
turbulence's intensity given (``turbulence=0.1``, :mod:`parafmu.identify.process_noise`).
The truth is run by the direct model with the turbulence as its wind input (the FMU
agrees to 1e-9: tests/test_identify_turbulence.py). Prints each seed's errors in units
of both bounds and the coverage; writes the figure.

    .venv/bin/python identify/examples/turbulence_coverage.py [--seeds 30] [--out PNG]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from parafmu.identify import identify, read_noise
from parafmu.identify.noise import Sensor
from parafmu.identify.synthetic import add_noise, held_inputs, seed_streams, turbulence_input
from parafmu.model import load_case
from parafmu.model.simulation import Simulator

HERE = Path(__file__).resolve().parent
FREE = ["chute.CN_alpha", "chute.CN_alphadot", "chute.CA"]
LABELS = ["$C_{N\\alpha}$", "$C_{N\\dot\\alpha}$", "$C_A$"]
SIGMA_W = 0.1   # m/s


def wind_drop(stop_time: float | None = None):
    """The example drop with the wind-angle aerodynamics, released from 13° at rest
    (45 s, or ``stop_time`` [s]; the tests' drop too)."""
    case = load_case(HERE / "drop06_pendulum.toml")
    values = {"aero.angle": 0, "aero.q_fixed": 0.0}
    for i in (1, 2):
        values |= {f"chute[{i}].init_flyout_rate": 0.0,
                   f"chute[{i}].init_flyout": math.radians(13.0)}
    case = dataclasses.replace(case, params=case.params.with_values(values))
    return case if stop_time is None else dataclasses.replace(case, stop_time=stop_time)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--out", default=str(HERE.parents[1] / "docs" / "figures"
                                             / "identify-turbulence.png"))
    args = parser.parse_args(argv)
    case = wind_drop()
    chute = case.params.chutes[0]
    truth = np.array([chute.CN_alpha, chute.CN_alphadot, chute.CA])
    sensors = read_noise(HERE / "noise_drop06.toml") + [Sensor("chute[1].tension", 50.0, 50.0)]
    z_coloured, z_turbulence = [], []
    for seed in range(args.seeds):
        noise_rng, turbulence_rng = seed_streams(seed)
        wind = turbulence_input(case, SIGMA_W, turbulence_rng)
        inputs = held_inputs(wind)
        run = Simulator(case.params, wind=inputs[0]).run_inputs(inputs, case.step)
        test = add_noise(run, sensors, case.step, noise_rng)
        coloured = identify(test, case, FREE, start="case")
        turbulent = identify(test, case, FREE, start="case", turbulence=SIGMA_W)
        z_coloured.append((coloured.values - truth) / coloured.std)
        z_turbulence.append((turbulent.values - truth) / turbulent.std)
        print(f"seed {seed:2d}: error / std, coloured-residual bounds "
              + " ".join(f"{z:+8.2f}" for z in z_coloured[-1]) + ";  with the turbulence "
              + " ".join(f"{z:+6.2f}" for z in z_turbulence[-1]), flush=True)
    z_coloured, z_turbulence = np.array(z_coloured), np.array(z_turbulence)
    for label, z in (("coloured-residual bounds", z_coloured),
                     (f"bounds with sigma_w = {SIGMA_W} m/s", z_turbulence)):
        covered = int(np.sum(np.all(np.abs(z) < 3, axis=1)))
        rms = np.sqrt(np.mean(z ** 2, axis=0))
        print(f"{label}: truth within 3 std in {covered} of {len(z)} seeds; RMS error/std "
              + ", ".join(f"{n} {r:.2f}" for n, r in zip(FREE, rms)))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 3.6))
    spread = np.linspace(-0.25, 0.25, len(z_coloured))
    for j, name in enumerate(LABELS):
        ax.plot(j - 0.17 + 0.3 * spread, np.abs(z_coloured[:, j]), "o", ms=3.5, color="C3",
                label="coloured-residual bounds" if j == 0 else None)
        ax.plot(j + 0.17 + 0.3 * spread, np.abs(z_turbulence[:, j]), "o", ms=3.5,
                color="C0", label=f"bounds with the turbulence (σ_w = {SIGMA_W} m/s)"
                if j == 0 else None)
    ax.axhline(3.0, color="0.3", lw=0.8, ls="--")
    ax.text(2.45, 3.3, "3 std", fontsize=8, color="0.3", ha="right")
    ax.set_yscale("log")
    ax.set_xticks(range(3), LABELS)
    ax.set_ylabel("|estimate − truth| / std")
    ax.set_title(f"{len(z_coloured)} turbulent drops (Dryden σ_w = {SIGMA_W} m/s, 45 s, 13° "
                 "release): do the bounds cover the truth?", fontsize=9)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"figure written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
