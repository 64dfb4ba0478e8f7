"""System co-simulation example: the ``YawDamper`` FMU stops the capsule FMU's yaw spin.

The system, in libcosim (:func:`run_yaw_libcosim`) or as an OSP system structure
(:func:`write_yaw_osp_system`, :func:`run_yaw_osp_system`):

==========================  =====  ===============================  ======
output                      unit   input                            unit
==========================  =====  ===============================  ======
``capsule.capsule.r``       rad/s  ``damper.r``                     rad/s
``damper.moment_z``         N.m    ``capsule.capsule.moment_ext_z`` N.m
==========================  =====  ===============================  ======

The capsule (:class:`Spin`) is a free rigid body (``chutes = 0``, ``capsule.model`` 1),
axisymmetric (``inertia_xx = inertia_yy``), spinning about its symmetry axis, body z,
at ``r0`` with no other rate: Euler's equations leave ``I_zz ṙ = M_z`` (the capsule's
own aerodynamics off, ``capsule.aero_ref_area`` 0; gravity acts at the CG), and the
damper closes
``M_z = -K r``. Closed in one process, continuously:

    r(t) = r0 exp(-K t / I_zz)                          (:func:`continuous_r`)

Co-simulated with the communication step h, libcosim's fixed-step algorithm steps
both FMUs from the values exchanged at the last communication point, so the damper
reads r(t_j) during step j and the capsule receives its answer for step j + 1: a
zero-order hold lagged by one step, M_z = -K r_{j-1} on [t_j, t_{j+1}] (j >= 1, and
-K r_0 on the first step, from the initialisation's exchange). With a = h K / I_zz
and the hold integrated exactly by the capsule's RK4 (ṙ is constant over a step):

    r_{j+1} = r_j - a r_{j-1},   r_1 = (1 - a) r0        (:func:`lagged_zoh_r`)

whose closed form the co-simulation equals to rounding, as it equals the same loop
closed in one process with the capsule's model (:func:`run_yaw_in_process`). Its
error against r(t) at a fixed time T is first order in h: relative error
≈ -(3/2) (K / I_zz)² T h, so it halves with the step (:func:`convergence`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fmu_src.yaw_damper_slave import moment, refused
from .masters import (CAPSULE, MasterError, System, _libcosim_build, _model,
                      communication_steps, preflight, run_libcosim_execution)
from .runner import IncompleteRun, start_values

#: Instance name of the damper in libcosim and in the OSP file.
DAMPER = "damper"
#: (source instance, output, sink instance, input) of the loop.
YAW_CONNECTIONS = ((CAPSULE, "capsule.r", DAMPER, "r"),
                   (DAMPER, "moment_z", CAPSULE, "capsule.moment_ext_z"))
#: Capsule variables recorded: the spin and the moment the capsule received.
RECORDED = ("capsule.r", "capsule.p", "capsule.q", "capsule.moment_ext_z")
#: Communication steps of the convergence study [s].
STEPS = (0.1, 0.05, 0.025)


@dataclass(frozen=True)
class Spin:
    """The free capsule spinning about its symmetry axis, and the damper that stops it.

    Attributes
    ----------
    r0 : float
        Initial yaw rate, about body z [rad/s].
    inertia_xx : float
        Transverse principal moment of inertia, I_xx = I_yy [kg m2].
    inertia_zz : float
        Axial principal moment of inertia, about body z [kg m2].
    gain : float
        The damper's gain K [N m s/rad].
    moment_limit : float
        The damper's limit [N m]; the closed forms hold while |K r| stays below it.
    stop_time : float
        End of the run [s]: a multiple of every communication step used.
    """

    r0: float = 1.0
    inertia_xx: float = 8000.0
    inertia_zz: float = 10000.0
    gain: float = 5000.0
    moment_limit: float = 1e9
    stop_time: float = 4.0

    @property
    def rate(self) -> float:
        """K / I_zz [1/s], the continuous loop's decay rate."""
        return self.gain / self.inertia_zz

    def capsule_values(self) -> dict:
        """The capsule's parameters by FMU name (rigid, free, level, spinning about z)."""
        return {"capsule.model": 1, "capsule.inertia_xx": self.inertia_xx,
                "capsule.inertia_yy": self.inertia_xx, "capsule.inertia_zz": self.inertia_zz,
                "init.phi": 0.0, "init.theta": 0.0, "init.psi": 0.0,
                "init.p": 0.0, "init.q": 0.0, "init.r": self.r0}

    def damper_values(self) -> dict:
        """The damper's start values."""
        return {"gain": self.gain, "moment_limit": self.moment_limit}


def spin_case(spin: Spin, step: float):
    """The capsule of ``spin`` as a case run with the communication step ``step`` [s]
    (a :class:`parafmu.model.cases.Case` built here, with no file)."""
    from ..model.cases import Case
    from ..model.parameters import Parameters

    if not (math.isfinite(step) and step > 0.0):
        raise ValueError(f"step = {step!r}: accepted a finite communication step > 0 [s]")
    params = Parameters(chutes=()).with_values(spin.capsule_values())
    return Case(path=Path("yaw-spin"), meta={"id": "yaw-spin", "title": (
        "free capsule spinning about its axis, stopped by the YawDamper FMU")},
        params=params, stop_time=float(spin.stop_time), step=float(step))


def build_yaw_system(spin: Spin, step: float, capsule_fmu, damper_fmu) -> System:
    """The two models with their start values and the loop's connections."""
    case = spin_case(spin, step)
    models = [_model(CAPSULE, capsule_fmu, start_values(case.params)),
              _model(DAMPER, damper_fmu, spin.damper_values())]
    return System(case, models, [tuple(c) for c in YAW_CONNECTIONS], [0.0, 0.0, 0.0],
                  case.params, communication_steps(case))


def yaw_preflight(system: System) -> None:
    """The damper's and the capsule's initialisation, run first (libcosim aborts the
    process on a model that fails it): :class:`MasterError` naming the parameter."""
    damper = next(m for m in system.models if m.name == DAMPER)
    why = refused(damper.values)
    if why:
        raise MasterError(f"{system.case.id}: the {DAMPER} FMU would fail its "
                          f"initialisation: {why}")
    preflight(system)


def run_yaw_libcosim(spin: Spin, step: float, capsule_fmu, damper_fmu) -> np.ndarray:
    """Run the loop in libcosim with the communication step ``step`` [s].

    Parameters
    ----------
    spin : Spin
    step : float
        Communication step h [s]; ``spin.stop_time`` must be a multiple of it.
    capsule_fmu, damper_fmu : path
        ``CapsuleParachutes.fmu`` built for 0 parachutes (``parafmu build --chutes 0``)
        and ``YawDamper.fmu`` (``python -m parafmu.fmu_src.build_yaw_damper``).

    Returns
    -------
    numpy.ndarray
        Fields ``time`` [s] and :data:`RECORDED` (``capsule.r``, ``capsule.p``,
        ``capsule.q`` [rad/s], ``capsule.moment_ext_z`` [N m], the moment the capsule
        held over the step ending at that time) at 0, h, …, stop_time.

    Raises
    ------
    MasterError, parafmu.app.runner.IncompleteRun
    """
    system = build_yaw_system(spin, step, capsule_fmu, damper_fmu)
    yaw_preflight(system)
    execution, slaves = _libcosim_build(system)
    try:
        return run_libcosim_execution(execution, system, list(RECORDED), list(RECORDED),
                                      system.models)
    finally:
        del execution, slaves


def write_yaw_osp_system(path, spin: Spin, step: float, capsule_fmu, damper_fmu) -> Path:
    """Write the loop as an ``OspSystemStructure.xml`` (``path``: the file, or a folder
    for it), FMU sources relative to it; returns the file written."""
    from .ospsystem import write_system

    return write_system(path, build_yaw_system(spin, step, capsule_fmu, damper_fmu))


def run_yaw_osp_system(osp_path, spin: Spin, step: float, capsule_fmu,
                       damper_fmu) -> np.ndarray:
    """Load ``osp_path`` with libcosim and run it; the same result as
    :func:`run_yaw_libcosim` (the arguments say what the file is expected to hold:
    the start values libcosim applied are compared with them after the run)."""
    from .ospsystem import run_system_file

    system = build_yaw_system(spin, step, capsule_fmu, damper_fmu)
    yaw_preflight(system)
    return run_system_file(osp_path, system, list(RECORDED), list(RECORDED))


# -- the loop closed in one process ----------------------------------------------------

def continuous_r(spin: Spin, t) -> np.ndarray:
    """r(t) = r0 exp(-K t / I_zz) [rad/s]: the loop closed continuously."""
    return spin.r0 * np.exp(-spin.rate * np.asarray(t, dtype=float))


def lagged_zoh_r(spin: Spin, step: float, n: int) -> np.ndarray:
    """r_0 … r_n [rad/s] of the loop closed through a one-step-lagged zero-order hold
    (libcosim's exchange, see the module text), in closed form.

    r_j = c₊ μ₊^j + c₋ μ₋^j, μ± = (1 ± √(1 - 4a)) / 2 the roots of μ² = μ - a,
    a = h K / I_zz, the coefficients from r_0 = r0 and r_1 = (1 - a) r0 (complex
    roots for a > 1/4, a double root at a = 1/4). The moment stays below the limit
    for |K r0| <= moment_limit (|r_j| <= r0 for a <= 1/4)."""
    a = step * spin.rate
    if abs(spin.gain * spin.r0) > spin.moment_limit:
        raise ValueError(f"K r0 = {spin.gain * spin.r0:g} N m exceeds moment_limit = "
                         f"{spin.moment_limit:g} N m: the closed form is of the linear loop")
    j = np.arange(n + 1)
    r0, r1 = spin.r0, (1.0 - a) * spin.r0
    disc = complex(1.0 - 4.0 * a)
    if abs(disc) < 1e-12:                      # double root 1/2: (c0 + c1 j) / 2^j
        return (r0 + (2.0 * r1 - r0) * j) * 0.5 ** j
    root = np.sqrt(disc)
    up, down = (1.0 + root) / 2.0, (1.0 - root) / 2.0
    c_up, c_down = (r1 - down * r0) / (up - down), (up * r0 - r1) / (up - down)
    return np.real(c_up * up ** j + c_down * down ** j)


def run_yaw_in_process(spin: Spin, step: float) -> np.ndarray:
    """The same loop closed in one process: the capsule's model (the
    :class:`parafmu.model.simulation.Simulator` the FMU runs) and the damper's law,
    exchanging as libcosim does (the moment of step j from r_{j-1}, of the first step
    from r0); the same result as :func:`run_yaw_libcosim`, without FMUs or a master."""
    from ..model.simulation import Simulator

    case = spin_case(spin, step)
    why = refused(spin.damper_values())
    if why:
        raise ValueError(f"{case.id}: the damper refuses {why}")
    n = communication_steps(case)
    sim = Simulator(case.params)
    columns = [sim.names.index(name) for name in RECORDED[:-1]]
    rows = np.empty((n + 1, len(RECORDED)))
    law = lambda r: moment(spin.gain, spin.moment_limit, float(r))  # noqa: E731
    held = law(sim.y[columns[0]])              # the initialisation's exchange
    rows[0] = [*sim.y[columns], held]
    for k in range(n):
        sim.set_loads(moment=(0.0, 0.0, held))
        answer = law(sim.y[columns[0]])        # the damper reads r_k during step k
        sim.step(step)
        rows[k + 1] = [*sim.y[columns], held]
        held = answer
    result = np.empty(n + 1, dtype=[("time", float)] + [(name, float) for name in RECORDED])
    result["time"] = step * np.arange(n + 1)
    for j, name in enumerate(RECORDED):
        result[name] = rows[:, j]
    return result


def lagged_moment(spin: Spin, r: np.ndarray) -> np.ndarray:
    """The moment [N m] the capsule holds over the step ending at t_k, k = 1 … n, for
    the rates r_0 … r_n at the communication points: the damper's law of r_{k-2}
    (r_{-1} = r_0: the first two steps hold -K r_0)."""
    held = np.concatenate(([r[0]], r[:-2]))
    return np.array([moment(spin.gain, spin.moment_limit, x) for x in held])


@dataclass(frozen=True)
class Convergence:
    """One communication step of :func:`convergence` (rates at ``spin.stop_time``)."""

    step: float               # communication step h [s]
    r_cosim: float            # co-simulated r(T) [rad/s]
    r_continuous: float       # continuous loop's r(T) [rad/s]
    r_discrete: float         # lagged-hold closed form's r(T) [rad/s]
    error: float              # r_cosim - r_continuous [rad/s]
    discrete_difference: float  # max_k |r_cosim - r_discrete| over the run [rad/s]
    ratio: float              # error of the previous (twice larger) step / this error


def convergence(spin: Spin, capsule_fmu, damper_fmu, steps=STEPS,
                run=run_yaw_libcosim) -> list[Convergence]:
    """Co-simulate the loop with each communication step and compare with the closed
    forms at ``spin.stop_time``; ``ratio`` is NaN for the first step."""
    rows, previous = [], None
    exact = float(continuous_r(spin, spin.stop_time))
    for h in steps:
        result = run(spin, h, capsule_fmu, damper_fmu)
        discrete = lagged_zoh_r(spin, h, len(result) - 1)
        error = float(result["capsule.r"][-1]) - exact
        rows.append(Convergence(
            float(h), float(result["capsule.r"][-1]), exact, float(discrete[-1]), error,
            float(np.max(np.abs(result["capsule.r"] - discrete))),
            math.nan if previous is None else previous / error))
        previous = error
    return rows


def convergence_table(spin: Spin, rows) -> str:
    """The rows as a Markdown table."""
    lines = [f"r(T) at T = {spin.stop_time:g} s, r0 = {spin.r0:g} rad/s, K / I_zz = "
             f"{spin.rate:g} 1/s: continuous {rows[0].r_continuous:.10f} rad/s", "",
             "| h [s] | r(T) co-sim [rad/s] | error [rad/s] | relative | ratio | "
             "max abs(co-sim - lagged-hold closed form) [rad/s] |",
             "|---|---|---|---|---|---|"]
    for row in rows:
        ratio = "" if math.isnan(row.ratio) else f"{row.ratio:.4f}"
        lines.append(f"| {row.step:g} | {row.r_cosim:.10f} | {row.error:.4e} | "
                     f"{row.error / row.r_continuous:.4e} | {ratio} | "
                     f"{row.discrete_difference:.1e} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m parafmu.app.yaw_control [--capsule FMU] [--damper FMU] [--steps H,...]
    [--osp DIR]``: the convergence table; with ``--osp`` the OSP file of the loop at
    the first step as well."""
    import argparse
    import sys

    parser = argparse.ArgumentParser(
        prog="python -m parafmu.app.yaw_control",
        description="Co-simulate the capsule's yaw spin stopped by the YawDamper FMU in "
                    "libcosim and compare with the loop's closed forms.")
    parser.add_argument("--capsule", default="dist/chutes0/CapsuleParachutes.fmu",
                        help="capsule FMU built for 0 parachutes (parafmu build --chutes 0 "
                             "--out dist/chutes0)")
    parser.add_argument("--damper", default="dist/YawDamper.fmu", help="YawDamper FMU")
    parser.add_argument("--steps", default=",".join(map(str, STEPS)), metavar="H,...",
                        help="communication steps [s] (default %(default)s)")
    parser.add_argument("--osp", metavar="DIR", help="also write the OSP system structure "
                                                     "of the loop at the first step there")
    args = parser.parse_args(argv)
    try:
        steps = [float(h) for h in args.steps.split(",")]
    except ValueError:
        parser.error(f"--steps {args.steps!r}: accepted numbers [s] separated by commas")
    spin = Spin()
    for name in ("capsule", "damper"):
        if not Path(getattr(args, name)).is_file():
            parser.error(f"--{name} {getattr(args, name)}: no such file")
    try:
        rows = convergence(spin, args.capsule, args.damper, steps)
        if args.osp:
            print(write_yaw_osp_system(args.osp, spin, steps[0], args.capsule, args.damper))
    except (ValueError, MasterError) as exc:
        parser.error(str(exc))
    except IncompleteRun as exc:      # a run the capsule FMU stopped early
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 1
    print(convergence_table(spin, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

