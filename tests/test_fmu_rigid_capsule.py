"""The rigid capsule through the FMU: the same numbers as the direct simulation bit for
bit (with the external load inputs changing), FMU states that hold its attitude and a
harness's confluence, a free capsule's FMU (no parachutes), and a refused load input."""

import dataclasses
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.validation import validate_fmu

from parafmu.app.runner import Instance, start_values
from parafmu.model.interface import ALL_INPUT_NAMES
from parafmu.model.parameters import (CapsuleParameters, ChuteParameters, HarnessParameters,
                                      InitParameters, Parameters)
from parafmu.model.simulation import Simulator

pytestmark = pytest.mark.fmu

POINTS = ((1.0, 0.0, -1.2), (-0.5, 0.866, -1.2), (-0.5, -0.866, -1.2))


def rigid_system(harness: bool) -> Parameters:
    capsule = dataclasses.replace(CapsuleParameters(), model=1, attach=POINTS,
                                  aero_ref_area=19.6, aero_ref_length=5.0, aero_Cmq=-0.2,
                                  aero_table=((0.0, 1.3, 0.0, 0.0), (0.5, 1.2, 0.2, -0.1),
                                              (math.pi, 0.9, 0.0, 0.0)))
    chutes = tuple(dataclasses.replace(ChuteParameters(), init_flyout=0.2, init_azimuth=2.0 * k,
                                       attach=0 if harness else k + 1) for k in range(2))
    init = dataclasses.replace(InitParameters(), v_d=40.0, theta=0.1, q=0.05, r=0.2)
    legs = HarnessParameters(legs=3, leg_length=2.0) if harness else HarnessParameters()
    return Parameters(chutes=chutes, capsule=capsule, init=init, harness=legs)


def inputs_at(k: int) -> list[float]:
    """The inputs held over step k: a wind, then a force and a moment from step 20."""
    loads = [300.0, -200.0, 100.0, 50.0, -80.0, 400.0] if k >= 20 else [0.0] * 6
    return [1.0, -0.5, 0.0] + loads


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


def fmu_run(unpacked, params, steps, dt=0.05, state_at=None):
    inst = Instance(*unpacked, start_values(params), "rigid")
    slave, outputs = inst.slave, inst.outputs()
    inputs = [inst.vrs[name].valueReference for name in ALL_INPUT_NAMES]
    rows, state = [], None
    for k in range(steps):
        if state_at == k:
            state = slave.serializeFMUstate(slave.getFMUstate())
        slave.setReal(inputs, inputs_at(k))
        # to the communication points t_k = k dt, as Simulator.run_inputs steps
        slave.doStep(k * dt, (k + 1) * dt - k * dt)
        rows.append(slave.getReal(outputs))
    inst.close()
    return np.array(rows), state


@pytest.mark.parametrize("harness", [False, True])
def test_the_fmu_runs_the_rigid_capsule_as_the_direct_simulation_bit_for_bit(unpacked, harness):
    params = rigid_system(harness)
    steps = 60
    through_fmu, _ = fmu_run(unpacked, params, steps)
    direct = Simulator(params).run_inputs(   # from the inputs' start values, 0
        np.array([inputs_at(k) for k in range(steps)]), 0.05)
    names = [v.name for v in unpacked[0].modelVariables if v.causality == "output"]
    for k, name in enumerate(names):
        assert np.array_equal(through_fmu[:, k], direct[name][1:]), name
    assert np.max(np.abs(direct["capsule.r"])) > 0.1   # the moment input turned it


def test_a_serialised_state_holds_the_attitude_and_the_confluence(unpacked):
    params = rigid_system(True)
    reference, blob = fmu_run(unpacked, params, 50, state_at=30)
    inst = Instance(*unpacked, {}, "fresh")
    slave, outputs = inst.slave, inst.outputs()
    inputs = [inst.vrs[name].valueReference for name in ALL_INPUT_NAMES]
    slave.setFMUstate(slave.deSerializeFMUstate(blob))
    rows = []
    for k in range(30, 50):
        slave.setReal(inputs, inputs_at(k))
        slave.doStep(k * 0.05, (k + 1) * 0.05 - k * 0.05)
        rows.append(slave.getReal(outputs))
    inst.close()
    assert np.array_equal(np.array(rows), reference[30:])


def test_a_non_finite_load_input_is_discarded_naming_it(unpacked):
    from fmpy.fmi1 import FMICallException
    messages = []
    inst = Instance(*unpacked, start_values(rigid_system(False)), "bad",
                    logger=lambda status, text: messages.append(text))
    slave = inst.slave
    slave.setReal([inst.vrs["capsule.moment_ext_z"].valueReference], [math.inf])
    with pytest.raises(FMICallException) as refused:
        slave.doStep(0.0, 0.05)
    assert refused.value.status == 2   # fmi2Discard
    inst.close()
    assert any("the load input capsule.moment_ext_z = inf is not finite" in m and "[N.m]" in m
               for m in messages), messages


def test_a_free_capsule_fmu_validates_and_falls_with_its_own_drag(fmu_factory):
    path = fmu_factory(0)
    assert validate_fmu(str(path)) == []
    description = read_model_description(str(path))
    assert not any(v.name.startswith("chute[") for v in description.modelVariables)
    capsule = dataclasses.replace(CapsuleParameters(), model=1, aero_ref_area=19.6,
                                  aero_ref_length=5.0, aero_table=((0.0, 1.3, 0.0, 0.0),
                                                                   (math.pi, 1.3, 0.0, 0.0)))
    params = Parameters(chutes=(), capsule=capsule,
                        init=dataclasses.replace(InitParameters(), h=10000.0, v_d=80.0))
    inst = Instance(description, extract(str(path)), start_values(params), "free")
    slave, outputs = inst.slave, inst.outputs()
    names = [v.name for v in description.modelVariables if v.causality == "output"]
    for k in range(1200):   # 60 s: within 1e-7 of the terminal speed from 80 m/s
        slave.doStep(k * 0.05, 0.05)
    y = dict(zip(names, slave.getReal(outputs)))
    inst.close()
    rho = params.atmosphere.rho0
    terminal = math.sqrt(2.0 * capsule.mass * 9.80665 / (rho * 19.6 * 1.3))
    assert y["capsule.v_d"] == pytest.approx(terminal, rel=1e-6)
    assert y["capsule.drag"] == pytest.approx(capsule.mass * 9.80665, rel=1e-6)
