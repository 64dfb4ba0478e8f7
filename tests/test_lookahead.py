"""The lookahead table of the FMU's compiled step (``model/lookahead.py``): a host gets,
bit for bit, the steps it would get computed one by one, whatever it does between
them, and a steady host gets them from the table.

The reference is :meth:`Simulator.step`, the integrator's step with no table, asked
for the same (t, h) under the same wind."""

import ctypes

import numpy as np
import pytest
from fmpy import extract, read_model_description

from parafmu.app.runner import Instance, start_values
from parafmu.model import cstep
from parafmu.model.integrator import GROUND
from parafmu.model.lookahead import MAX_ROWS, RUN_PER_ROW, A
from parafmu.model.parameters import Parameters
from parafmu.model.simulation import DomainError, Simulator
from test_kernel_step import SCENARIOS, TIMED

_C_STEP = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_double,
                           ctypes.c_double)
DT = 0.01
GUST = (2.0, -1.0, 0.5)


class Host:
    """The FMU's compiled step on a simulator's buffers, called as the FMU's binary
    calls it, counting the steps it computes (the rows of each table it fills)."""

    def __init__(self, params, stop_time=None):
        self.sim = Simulator(params)
        self.clock = np.array([self.sim.time])
        self.dims, buffers = cstep.simulator_buffers(self.sim, self.clock, stop_time)
        self.keys, self.results, self.steady = buffers[-3:]
        self._buffers = buffers
        self._pointers = (ctypes.c_void_p * len(buffers))(*(b.ctypes.data for b in buffers))
        self._step = _C_STEP(cstep.step_function().address)
        self.computed, self.fills = 0, []

    def step(self, t, h):
        status = self._step(self._pointers, self.dims.ctypes.data, t, h)
        if self.steady[A.next] <= 1.0:   # a table filled (a served step leaves next >= 2)
            rows = int(self.steady[A.rows])
            self.computed += max(rows, 1)
            self.fills.append(rows)
        return status


def schedule(kind, steps, dt=DT):
    """The (t, h) a host asks for: ``grid`` from point to point of t_k = k·dt (fmpy),
    ``fixed`` doStep(k·dt, dt) (fmusim), ``sum`` its clock the sum of the steps."""
    if kind == "grid":
        return [(k * dt, (k + 1) * dt - k * dt) for k in range(steps)]
    if kind == "fixed":
        return [(k * dt, dt) for k in range(steps)]
    times = [0.0]
    for _ in range(steps - 1):
        times.append(times[-1] + dt)
    return [(t, dt) for t in times]


def alone(params, steps, gusts=()):
    """Outputs after each step of ``steps`` through Simulator.step, the gust set before
    the steps in ``gusts`` (and taken away before the next one)."""
    sim = Simulator(params)
    rows = []
    for k, (t, h) in enumerate(steps):
        sim.u[:] = GUST if k in gusts else 0.0
        sim.time = t
        sim.step(h)
        rows.append(sim.y.copy())
    return np.array(rows), sim


def through_host(host, steps, gusts=()):
    rows = []
    for k, (t, h) in enumerate(steps):
        host.sim.u[:] = GUST if k in gusts else 0.0
        assert host.step(t, h) == 0, f"step {k} refused"
        assert host.clock[0] == t + h
        rows.append(host.sim.y.copy())
    return np.array(rows)


@pytest.mark.parametrize("kind", ["grid", "fixed", "sum"])
@pytest.mark.parametrize("name", ["descent", "flyout", "sheared rigid", "inflating",
                                  "shear a rounding after 0.06"])
def test_a_steady_host_gets_bit_for_bit_the_steps_computed_alone(kind, name):
    params = (SCENARIOS | TIMED)[name]()
    steps = schedule(kind, 400)
    stop = 400 * DT
    host = Host(params, stop_time=stop)
    rows = through_host(host, steps)
    reference, sim = alone(params, steps)
    assert np.array_equal(rows, reference)
    assert np.array_equal(host.sim.x, sim.x)
    assert np.array_equal(host.sim.peak_tension, sim.peak_tension)
    # from the table: 400 steps in about 30 calls that compute, none computed in vain
    assert max(host.fills) == MAX_ROWS and len(host.fills) < 40
    assert host.computed == 400


def test_the_table_grows_with_the_run_of_foreseen_steps():
    host = Host(SCENARIOS["descent"](), stop_time=3.0)
    filled_at = []
    for k, (t, h) in enumerate(schedule("grid", 300)):
        fills = len(host.fills)
        assert host.step(t, h) == 0
        if len(host.fills) > fills:
            filled_at.append(k)
    expected = [min(MAX_ROWS, 1 + k // RUN_PER_ROW, 300 - k) for k in filled_at]
    assert host.fills == expected
    assert filled_at[:6] == [0, 1, 2, 3, 4, 6]


def test_a_foreseen_step_is_taken_from_the_table():
    """Told by spoiling the table: the next step's outputs are the spoiled row's; a
    step that was not foreseen (another wind) is computed."""
    params = SCENARIOS["descent"]()
    steps = schedule("grid", 300)
    for changed_wind in (False, True):
        host = Host(params)
        through_host(host, steps[:299])
        row = int(host.steady[A.next])
        assert row < host.steady[A.rows]
        host.results[row, 0] += 1.0
        if changed_wind:
            host.sim.u[:] = GUST
        assert host.step(*steps[299]) == 0
        assert bool(host.sim.y[0] == host.results[row, 0]) == (not changed_wind)


def test_a_host_that_changes_the_wind_gets_the_steps_computed_alone():
    """Wind changes inside tables; the steps computed and not used stay within the
    bound of the module text (s/4 for a run of s foreseen steps)."""
    params = SCENARIOS["flyout"]()
    steps = schedule("grid", 600)
    gusts = {150, 151, 300} | set(range(400, 600, 37))
    host = Host(params, stop_time=600 * DT)
    rows = through_host(host, steps, gusts)
    reference, _ = alone(params, steps, gusts)
    assert np.array_equal(rows, reference)
    changes = sorted(k for k in range(1, 600) if (k in gusts) != (k - 1 in gusts))
    runs = np.diff([0, *changes, 600])
    assert host.computed - 600 <= sum(runs // 4)
    assert host.computed > 600   # some computed in vain: the bound above is tested


def test_a_state_changed_between_steps_is_not_taken_from_the_table():
    """The state changed where the table's next row foresaw the same (t, h) (as an FMU
    state set between steps would): the step is computed from the new state."""
    params = SCENARIOS["flyout"]()
    steps = schedule("grid", 300)
    host = Host(params)
    through_host(host, steps[:299])
    assert host.steady[A.next] < host.steady[A.rows]
    host.sim.x[3] += 1e-3
    start, peaks = host.sim.x.copy(), host.sim.peak_tension
    assert host.step(*steps[299]) == 0
    sim = Simulator(params)
    sim.x[:] = start
    sim.peak_tension = peaks
    sim.time = steps[299][0]
    sim.step(steps[299][1])
    assert np.array_equal(host.sim.y, sim.y) and np.array_equal(host.sim.x, sim.x)


def test_the_ground_inside_a_table_is_refused_at_the_same_step():
    params = Parameters().with_values({"init.h": 15.0, "init.v_d": 10.42,
                                       "init.equilibrium": True})
    steps = schedule("grid", 1000)
    sim = Simulator(params)
    last = None
    for k, (t, h) in enumerate(steps):
        sim.time = t
        try:
            sim.step(h)
        except DomainError as exc:
            assert exc.status == GROUND
            last = k
            break
    assert last is not None and last > 100
    host = Host(params)
    for k, (t, h) in enumerate(steps[:last]):
        assert host.step(t, h) == 0
    assert max(host.fills) > 10   # the ground step was inside a table
    x, y = host.sim.x.copy(), host.sim.y.copy()
    assert host.step(*steps[last]) == GROUND
    assert np.array_equal(host.sim.x, x) and np.array_equal(host.sim.y, y)
    assert np.array_equal(host.sim.x, sim.x)


def test_no_step_is_foreseen_past_the_stop_time():
    host = Host(SCENARIOS["descent"](), stop_time=1.0)
    through_host(host, schedule("grid", 100))
    rows = int(host.steady[A.rows])
    assert host.steady[A.next] == rows   # the last step asked for is the table's last
    assert np.all(host.keys[:rows, 0] + 0.5 * host.keys[:rows, 1] < 1.0)
    assert host.computed == 100


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


def test_the_fmu_through_fmpy_with_a_state_set_inside_a_table(unpacked):
    """fmpy's FMU2Slave on a grid, the wind set before every step, a gust; an FMU state
    taken while a table holds steps not yet asked for, and set back: every output of
    both passes is the step computed alone's."""
    params = SCENARIOS["flyout"]()
    steps, gusts, taken = schedule("grid", 300), {220}, 130
    reference, sim = alone(params, steps, gusts)
    host = Host(params)   # the FMU's rules, as the FMU applies them (no stop time set)
    through_host(host, steps[:taken], gusts)
    assert host.steady[A.next] < host.steady[A.rows]
    inst = Instance(*unpacked, start_values(params), "lookahead")
    slave = inst.slave
    outputs = [v for v in inst.vrs.values() if v.causality == "output"]
    assert [v.name for v in outputs] == sim.names
    vrs = [v.valueReference for v in outputs]
    wind = [inst.vrs[f"wind.{a}"].valueReference for a in "ned"]

    def run(first, last):
        rows = []
        for k in range(first, last):
            slave.setReal(wind, list(GUST) if k in gusts else [0.0, 0.0, 0.0])
            slave.doStep(*steps[k])
            rows.append(slave.getReal(vrs))
        return np.array(rows)

    before = run(0, taken)
    state = slave.getFMUstate()
    after = run(taken, 300)
    slave.setFMUstate(state)
    again = run(taken, 300)
    assert np.array_equal(np.vstack([before, after]), reference)
    assert np.array_equal(again, after)
    slave.freeFMUstate(state)
    inst.close()
