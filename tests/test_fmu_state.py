"""FMU state: get/set and serialise/deserialise restore the whole internal state."""

import numpy as np
import pytest
from fmpy import extract, read_model_description
from parafmu.app.runner import Instance, start_values

from conftest import case


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


def instance(unpacked, values, name="a"):
    inst = Instance(*unpacked, values, name)
    return inst.slave, inst.outputs(), [inst.vrs[f"wind.{a}"].valueReference for a in "ned"]


def run(slave, outputs, wind, t0, steps, dt=0.01, gust_at=None):
    rows = []
    for k in range(steps):
        t = t0 + k * dt
        if gust_at is not None and k == gust_at:
            slave.setReal(wind, [2.0, -1.0, 0.5])
        slave.doStep(t, dt)
        rows.append(slave.getReal(outputs))
    return np.array(rows)


@pytest.mark.parametrize("name", ["case03", "case07"])
def test_rollback_reproduces_the_run_bit_for_bit(unpacked, name):
    c = case(name)
    slave, outputs, wind = instance(unpacked, start_values(c.params))
    run(slave, outputs, wind, 0.0, 50)
    state = slave.getFMUstate()
    first = run(slave, outputs, wind, 0.5, 100, gust_at=30)
    slave.setFMUstate(state)
    again = run(slave, outputs, wind, 0.5, 100, gust_at=30)
    assert np.array_equal(first, again)
    slave.freeFMUstate(state)
    slave.terminate()
    slave.freeInstance()


def test_serialised_state_restores_in_a_fresh_instance(unpacked):
    c = case("case07")
    values = start_values(c.params)
    slave, outputs, wind = instance(unpacked, values, "first")
    run(slave, outputs, wind, 0.0, 40, gust_at=10)     # the gust is part of the state
    blob = slave.serializeFMUstate(slave.getFMUstate())
    reference = run(slave, outputs, wind, 0.4, 120)
    slave.terminate()
    slave.freeInstance()
    fresh, outputs2, wind2 = instance(unpacked, {}, "second")   # defaults, then restore
    fresh.setFMUstate(fresh.deSerializeFMUstate(blob))
    restored = run(fresh, outputs2, wind2, 0.4, 120)
    assert np.array_equal(reference, restored)
    fresh.terminate()
    fresh.freeInstance()


def test_capabilities_declared(unpacked):
    md, _ = unpacked
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
