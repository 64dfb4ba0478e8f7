"""Reefed stages against closed forms, through the FMU.

The system (written here, independently of the model): gravity 0, locked risers, so the
capsule and its two canopies move as one body of mass M = m0 + 2 m_c at speed v, and
both canopies follow one drag-area schedule c(t) = (C_A S)(t) [m2]::

    M dv/dt = -rho v^2 (2 c(t)) / 2   =>   1/v(t) - 1/v0 = rho/(2M) * 2 * I(t),
    I(t) = integral_0^t c(tau) dtau

The schedule: 0 until line stretch t_s, then growth phases (C_A S)_a -> (C_A S)_b as
((t - t_0)/t_fill)^n, each followed by a hold; a growth phase contributes
c_a*dt + (c_b - c_a)*dt^(n+1)/((n+1) t_fill^n) to I over its first dt <= t_fill, a
hold c*dt. The riser tension of the locked system is the axial part of a canopy's
constraint force: with the drag D_i = q c(t) along the riser axis e and the common
deceleration a = (D_1 + D_2)/M, T_i = D_i - m_c a = q c(t) (1 - 2 m_c/M) = (m0/M) q c(t).

The drag areas are chosen dyadic (S0 = 64 m2, C_A = 1, ratios 1/4, 1/2, reefed C_A 1/2,
3/4) and the times multiples of the step 1/1024 s: the drag areas of the holds are
exact binary products, and every instant of the schedule is a point of the time grid
(so RK4 never steps across one of its kinks: see ``model/integrator.py``).
"""

import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from scipy.optimize import minimize_scalar

from parafmu.app.runner import Instance
from parafmu.model.cases import CaseError, load_case
from parafmu.model.choices import DisreefTrigger
from parafmu.model.interface import fmu_values
from parafmu.model.parameters import ParameterError, Parameters
from parafmu.model.simulation import Simulator

from conftest import CASES

pytestmark = pytest.mark.fmu

RHO, V0, S0 = 1.225, 100.0, 64.0
STEP = 1.0 / 1024.0
#: The schedule of each canopy, by its parameters (times in s).
SCHEDULE = {
    "area": S0, "CA": 1.0,
    "fill_start": 0.25, "fill_time": 0.5, "fill_exponent": 2.0,
    "reef_stages": 2,
    "reef1_ratio": 0.25, "reef1_CA": 0.5, "reef1_trigger": "line_stretch",
    "reef1_disreef": 1.0, "reef1_fill_time": 0.5, "reef1_fill_exponent": 1.0,
    "reef2_ratio": 0.5, "reef2_CA": 0.75, "reef2_trigger": "time",
    "reef2_disreef": 2.5, "reef2_fill_time": 0.75, "reef2_fill_exponent": 3.0,
}
#: The same schedule as phases, written out: (t_0, t_fill, n, (C_A S)_a, (C_A S)_b, the
#: stage from t_0 on); t_0 of stage 2 is line stretch + 1 s, of stage 3 the absolute 2.5 s.
PHASES = (
    (0.25, 0.5, 2.0, 0.0, 0.25 * 0.5 * S0, 1),
    (1.25, 0.5, 1.0, 0.25 * 0.5 * S0, 0.5 * 0.75 * S0, 2),
    (2.5, 0.75, 3.0, 0.5 * 0.75 * S0, 1.0 * S0, 3),
)
STOP = 4.0
#: The masses [kg]: stage 1's opening load is largest at the end of its fill, stage 2's
#: inside its fill, and larger; stage 3's, at 20 m/s, is smaller than stage 2's.
M0, M_CANOPY = 2000.0, 20.0


def drag_area(t):
    """c(t) of the schedule [m2] (Python floats: the same pow as the model's)."""
    c = 0.0
    for t0, t_fill, n, low, high, _ in PHASES:
        if t > t0:
            c = high if t >= t0 + t_fill else low + (high - low) * ((t - t0) / t_fill) ** n
    return c


def stage(t):
    """The stage: 0 before line stretch, then the stage each phase leads to."""
    return max([0] + [k for t0, _, _, _, _, k in PHASES if t > t0])


def drag_area_integral(t):
    """I(t) = integral of c from 0 to t [m2 s], each phase in closed form."""
    total, held, held_from = 0.0, 0.0, 0.0
    for t0, t_fill, n, low, high, _ in PHASES:
        if t <= t0:
            break
        total += held * (t0 - held_from)           # the hold before this phase
        dt = min(t - t0, t_fill)
        total += low * dt + (high - low) * dt ** (n + 1) / ((n + 1) * t_fill ** n)
        held, held_from = high, t0 + t_fill
    if t > held_from:
        total += held * (t - held_from)
    return total


def speed(t, m):
    return 1.0 / (1.0 / V0 + RHO / (2.0 * m) * 2.0 * drag_area_integral(t))


def tension(t, m, m0):
    return m0 / m * 0.5 * RHO * speed(t, m) ** 2 * drag_area(t)


def base_parameters(schedule=SCHEDULE):
    values = {"environment.gravity": 0.0, "riser.model": "locked", "capsule.mass": M0,
              "chute[1].mass": M_CANOPY, "chute[2].mass": M_CANOPY,
              "atmosphere.model": "constant", "atmosphere.rho0": RHO, "init.h": 20000.0,
              "init.v_d": V0, "solver.max_step": STEP}
    values |= {f"chute[{i}].{key}": value for i in (1, 2) for key, value in schedule.items()}
    return Parameters().with_values(values)


@pytest.fixture(scope="module")
def history(fmu):
    params = base_parameters()
    names = ["capsule.v_d"] + [f"chute[{i}].{name}" for i in (1, 2)
                               for name in ("drag_area", "stage", "tension", "peak_tension")]
    result = fmpy.simulate_fmu(str(fmu), stop_time=STOP, output_interval=STEP,
                               start_values=fmu_values(params), output=names)
    return params, result


def test_speed_drag_area_and_stage_follow_the_closed_form(history):
    params, result = history
    m = params.total_mass
    t = result["time"]
    assert len(t) == round(STOP / STEP) + 1 and np.array_equal(t, np.arange(len(t)) * STEP)
    v = np.array([speed(x, m) for x in t])
    # RK4 at h = 1/1024 s on a speed scale 2M/(rho c V0) of 0.2 to 3 s: measured 5e-15
    assert np.max(np.abs(result["capsule.v_d"] / v - 1.0)) <= 1e-9
    expected_area = np.array([drag_area(x) for x in t])
    expected_stage = np.array([stage(x) for x in t], dtype=float)
    for i in (1, 2):
        assert np.array_equal(result[f"chute[{i}].drag_area"], expected_area)
        assert np.array_equal(result[f"chute[{i}].stage"], expected_stage)
    # every stage is seen, and each hold's drag area is its product of parameters
    assert set(expected_stage) == {0.0, 1.0, 2.0, 3.0}
    assert {8.0, 24.0, 64.0} <= set(expected_area)


def test_riser_tension_and_its_peak_follow_the_closed_form(history):
    params, result = history
    m, m0 = params.total_mass, params.capsule.mass
    t = result["time"]
    force = np.array([tension(x, m, m0) for x in t])
    scale = force.max()
    for i in (1, 2):
        assert np.max(np.abs(result[f"chute[{i}].tension"] - force)) <= 1e-9 * scale
        # the peak so far: the running maximum over the points stepped (here every
        # substep is a communication point)
        assert np.max(np.abs(result[f"chute[{i}].peak_tension"]
                             - np.maximum.accumulate(force))) <= 1e-9 * scale
    # each stage's peak against the maximum of the closed-form force over its growth
    # (its hold only lowers the force: the speed falls at a constant drag area)
    peaks, where = [], []
    for t0, t_fill, *_ in PHASES:
        inside = minimize_scalar(lambda x: -tension(x, m, m0), bounds=(t0, t0 + t_fill),
                                 method="bounded", options={"xatol": 1e-12})
        end = tension(t0 + t_fill, m, m0)
        peaks.append(max(-inside.fun, end))
        where.append("end" if end >= -inside.fun else "inside")
        row = np.flatnonzero(t <= t0 + t_fill)[-1]      # the end of this growth
        # the grid samples a maximum inside a fill within (h/2)^2 |T''|/2: measured 1.4e-8
        assert result["chute[1].peak_tension"][row] == pytest.approx(max(peaks), rel=1e-7)
    assert where[:2] == ["end", "inside"] and peaks[0] < peaks[1] and peaks[2] < peaks[1]


def test_the_peak_is_over_every_substep_not_only_the_communication_points():
    """Communication steps of 16 substeps: the peak is the running maximum of the
    tension at every substep's point (a run stepping each substep gives those)."""
    params = base_parameters()
    fine = Simulator(params).run(STOP, STEP)
    coarse = Simulator(params).run(STOP, 16 * STEP)
    for i in (1, 2):
        assert np.array_equal(coarse[f"chute[{i}].tension"], fine[f"chute[{i}].tension"][::16])
        every = np.maximum.accumulate(fine[f"chute[{i}].tension"])[::16]
        assert np.array_equal(coarse[f"chute[{i}].peak_tension"], every)
        # the maximum falls between communication points: their own maximum is lower
        sampled = np.maximum.accumulate(coarse[f"chute[{i}].tension"])
        assert sampled[-1] < every[-1]


def test_time_after_line_stretch_is_the_absolute_time_shifted_by_it():
    """The trigger: a disreef 1 s after line stretch at 0.25 s is the one at 1.25 s."""
    relative = base_parameters()
    absolute = base_parameters(SCHEDULE | {"reef1_trigger": "time", "reef1_disreef": 1.25})
    shifted = base_parameters(SCHEDULE | {"reef2_trigger": "line_stretch", "reef2_disreef": 2.25})
    runs = [Simulator(p).run(STOP, 16 * STEP) for p in (relative, absolute, shifted)]
    for name in runs[0].dtype.names:
        assert np.array_equal(runs[0][name], runs[1][name]), name
        assert np.array_equal(runs[0][name], runs[2][name]), name
    # a canopy open from the start: line stretch is t = 0
    open_relative = base_parameters(SCHEDULE | {"fill_start": -1.0})
    open_absolute = base_parameters(SCHEDULE | {"fill_start": -1.0, "reef1_trigger": "time"})
    a, b = (Simulator(p).run(STOP, 16 * STEP) for p in (open_relative, open_absolute))
    assert all(np.array_equal(a[n], b[n]) for n in a.dtype.names)
    assert a["chute[1].stage"][0] == 1.0 and a["chute[1].drag_area"][0] == 8.0


# -- refused schedules: the parameter, the accepted range ------------------------------

BAD = [
    ({"reef_stages": 4}, "chute[1].reef_stages", "one of 0 (none), 1 (one), 2 (two), 3 (three)",
     "[chute] reef_stages = 4: must be one of none, one, two, three (or their codes 0..3)"),
    ({"reef_stages": 1, "reef1_ratio": 1.5}, "chute[1].reef1_ratio", "> 0 and <= 1",
     "[chute] reef1_ratio = 1.5: must be <= 1"),
    ({"reef_stages": 1, "reef1_ratio": 0.0}, "chute[1].reef1_ratio", "> 0 and <= 1",
     "[chute] reef1_ratio = 0.0: must be > 0"),
    # stage 2 disreefs before stage 1's disreef (4 s after line stretch) has filled (1 s)
    ({"reef_stages": 2, "reef2_disreef": 4.5}, "chute[1].reef2_disreef",
     ">= 5 [s] after line stretch at t = 0 s: the stages disreef in order",
     "[chute] reef2_disreef = 4.5 s: not accepted: >= 5 [s] after line stretch at t = 0 s"),
    # stage 1 disreefs (absolute time) before the initial inflation, 2 s + 1 s, ends
    ({"reef_stages": 1, "fill_start": 2.0, "reef1_trigger": "time", "reef1_disreef": 2.5},
     "chute[1].reef1_disreef", ">= 3 [s] (an absolute time)",
     "[chute] reef1_disreef = 2.5 s: not accepted: >= 3 [s] (an absolute time): the stages "
     "disreef in order, each once the transition into it has ended (the initial inflation "
     "ends at t = 3 s)"),
    # stage 2 reefed tighter than stage 1: the "disreef" would shrink the drag area
    ({"reef_stages": 2, "reef1_ratio": 0.3, "reef2_ratio": 0.1}, "chute[1].reef2_ratio",
     ">= 0.3 with chute[1].reef1_ratio = 0.3, chute[1].reef1_CA = 0.85 and "
     "chute[1].reef2_CA = 0.85: a disreef opens the canopy",
     "[chute] reef2_ratio = 0.1: not accepted: >= 0.3 with reef1_ratio = 0.3"),
    # the reefed drag areas are shares of the full one: it must not be 0
    ({"reef_stages": 1, "CA": 0.0}, "chute[1].CA", "> 0 with chute[1].reef_stages = 1",
     "[chute] CA = 0.0: not accepted: > 0 with reef_stages = 1"),
]
#: The keys of BAD given in seconds (the case file writes them with their unit).
SECONDS = {"fill_start", "reef1_disreef", "reef2_disreef"}


def _case_text(values) -> str:
    """cases/case01 with ``values`` set in its [chute] table."""
    text = (CASES / "case01_constant_density.toml").read_text()
    written = {k: f'"{v} s"' if k in SECONDS else f'"{v}"' if isinstance(v, str) else repr(v)
               for k, v in values.items()}
    lines = [line for line in text.splitlines(keepends=True)
             if line.split("=")[0].strip() not in written]   # the case's own CA, if any
    text = "".join(lines)
    return text.replace("[chute]\n", "[chute]\n" + "".join(
        f"{k} = {v}\n" for k, v in written.items()), 1)


@pytest.mark.parametrize("values, name, accepted, case_message", BAD)
def test_bad_schedules_are_refused_naming_the_parameter(tmp_path, values, name, accepted,
                                                        case_message):
    with pytest.raises(ParameterError) as info:
        Parameters().with_values({f"chute[1].{k}": v for k, v in values.items()})
    assert info.value.name == name and accepted in info.value.accepted
    path = tmp_path / "case.toml"
    path.write_text(_case_text(values))
    with pytest.raises(CaseError) as info:
        load_case(path)
    assert case_message in str(info.value) and "case.toml" in str(info.value)


@pytest.mark.parametrize("values, name, accepted, case_message", BAD)
def test_the_fmu_refuses_bad_schedules_at_initialisation(fmu, values, name, accepted,
                                                         case_message):
    from fmpy import extract, read_model_description
    messages = []
    start = {f"chute[1].{k}": int(DisreefTrigger[v.upper()]) if isinstance(v, str) else v
             for k, v in values.items()}
    with pytest.raises(FMICallException) as info:
        Instance(read_model_description(str(fmu)), extract(str(fmu)), start, "bad",
                 logger=lambda status, message: messages.append(message))
    assert info.value.status == 3 and "fmi2ExitInitializationMode" in str(info.value)
    named = [m for m in messages if name in m and "initialisation failed" in m]
    assert named and accepted in named[0], messages


# -- the peak is memory: FMU state, discarded steps ------------------------------------

def _instance(fmu, params, name):
    from fmpy import extract, read_model_description
    inst = Instance(read_model_description(str(fmu)), extract(str(fmu)), fmu_values(params),
                    name)
    peaks = [inst.vrs[f"chute[{i}].peak_tension"].valueReference for i in (1, 2)]
    return inst, peaks


def _steps(inst, outputs, t0, count, dt):
    rows = []
    for k in range(count):
        inst.slave.doStep(t0 + k * dt, dt)
        rows.append(inst.slave.getReal(outputs))
    return np.array(rows)


def test_the_peak_tension_survives_fmu_state_and_serialisation(fmu):
    params = base_parameters()
    inst, peaks = _instance(fmu, params, "state")
    outputs = inst.outputs()
    dt = 16 * STEP
    _steps(inst, outputs, 0.0, 32, dt)                 # to 0.5 s: stage 1 filling
    state = inst.slave.getFMUstate()
    blob = inst.slave.serializeFMUstate(state)
    before = inst.slave.getReal(peaks)
    first = _steps(inst, outputs, 0.5, 64, dt)         # through the opening load
    assert np.all(first[-1, [outputs.index(p) for p in peaks]] > before)
    inst.slave.setFMUstate(state)
    assert inst.slave.getReal(peaks) == before         # the peak of 0.5 s, not of 1.5 s
    again = _steps(inst, outputs, 0.5, 64, dt)
    assert np.array_equal(first, again)
    inst.slave.freeFMUstate(state)
    inst.close()
    fresh, _ = _instance(fmu, Parameters(), "fresh")   # defaults, then the state
    fresh.slave.setFMUstate(fresh.slave.deSerializeFMUstate(blob))
    assert fresh.slave.getReal(peaks) == before
    assert np.array_equal(first, _steps(fresh, outputs, 0.5, 64, dt))
    fresh.close()


def test_a_discarded_step_leaves_the_peak_tension_as_it_was(fmu):
    """A step that would reach the ground, across the opening load, is discarded: the
    peak it saw on its way is dropped (the model's whole state, peaks included, is that
    of the start of the step), and the run goes on as if it had not been tried (from
    the FMU state before it: FMI 2.0 allows no step after a discard)."""
    params = base_parameters().with_values({"init.h": 60.0})
    dt = 16 * STEP
    reference, peaks = _instance(fmu, params, "reference")
    outputs = reference.outputs()
    expected = _steps(reference, outputs, 0.0, 24, dt)
    reference.close()
    column = [outputs.index(p) for p in peaks]
    assert np.all(expected[-1, column] > expected[7, column])   # rising after 0.125 s
    inst, _ = _instance(fmu, params, "discard")
    before = _steps(inst, outputs, 0.0, 8, dt)
    state = inst.slave.getFMUstate()
    with pytest.raises(FMICallException) as info:      # fmi2Discard: the ground at 60 m
        inst.slave.doStep(8 * dt, 1.0)
    assert info.value.status == 2
    assert np.array_equal(np.array(inst.slave.getReal(outputs)), before[-1])
    failed = inst.slave.getFMUstate()                  # allowed in stepFailed
    header = 24        # the binary's frame (magic, machine state, size), then the model's
    assert (inst.slave.serializeFMUstate(failed)[header:]
            == inst.slave.serializeFMUstate(state)[header:])
    inst.slave.setFMUstate(state)
    after = _steps(inst, outputs, 8 * dt, 16, dt)
    assert np.array_equal(np.vstack([before, after]), expected)
    for s in (state, failed):
        inst.slave.freeFMUstate(s)
    inst.close()


def test_the_peak_tension_starts_again_at_initialisation(fmu):
    """fmi2Reset and a new initialisation: the peak is the new start's tension (0: the
    canopies have no drag area before line stretch), not the last run's."""
    params = base_parameters()
    inst, peaks = _instance(fmu, params, "reset")
    _steps(inst, inst.outputs(), 0.0, 64, 16 * STEP)
    assert min(inst.slave.getReal(peaks)) > 1e4
    inst.slave.reset()
    inst.initialise(fmu_values(params))
    assert inst.slave.getReal(peaks) == [0.0, 0.0]
    inst.close()
