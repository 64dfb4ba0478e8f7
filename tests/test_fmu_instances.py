"""Several instances of the FMU in one process: each runs its own parameters.

The instances of one FMU share their declarations and the last few validated
parameter sets (``capsule_slave._SHARED``, ``_KEEP_VALIDATED``): these tests make sure
that sharing never hands one instance another's values, a refused set, or a stale one.
The reference is the model called directly with each instance's own parameters; the
FMU agrees with it to the last bit.
"""

import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description

from parafmu.app.runner import Instance, start_values
from parafmu.model.choices import AtmosphereModel
from parafmu.model.outputs import output_names
from parafmu.model.parameters import ChuteParameters, Parameters
from parafmu.model.simulation import Simulator

STEPS, DT = 40, 0.01

#: Parameter sets differing in a real, an enumeration, a flag and a table's cells.
SETS = {
    "default": {},
    "heavier": {"capsule.mass": 3500.0},
    "us1976": {"atmosphere.model": AtmosphereModel.US1976},
    "equilibrium": {"init.equilibrium": True, "init.v_d": 10.0},
    "profile": {"windfield.profile": ((0.0, 0.0, 1.0, 0.0), (2000.0, 4.0, -1.0, 0.5))},
    "profile, other cell": {"windfield.profile": ((0.0, 0.0, 1.0, 0.0), (2000.0, 4.0, -1.0, 0.75))},
}


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


def params_of(changes):
    return Parameters().with_values(changes)


def open_instance(unpacked, params, name):
    return Instance(*unpacked, start_values(params), name)


def run(inst, steps=STEPS):
    """Step to the points k·DT as fmpy's simulate_fmu does (the direct model's grid)."""
    outputs = inst.outputs()
    rows = []
    for k in range(steps):
        inst.slave.doStep(k * DT, (k + 1) * DT - k * DT)
        rows.append(inst.slave.getReal(outputs))
    return np.array(rows)


def direct(params, steps=STEPS):
    table = Simulator(params).run(steps * DT, DT)
    return np.array([table[name][1:] for name, _, _ in output_names(params.n_chutes)]).T


def test_instances_open_at_once_each_run_their_own_parameters(unpacked):
    names = list(SETS)
    instances = {name: open_instance(unpacked, params_of(SETS[name]), name) for name in names}
    try:
        for name in names + names[::-1]:   # each set after every other
            got = run(instances[name], 1)
            instances[name].close()
            instances[name] = open_instance(unpacked, params_of(SETS[name]), name)
            assert np.array_equal(got, direct(params_of(SETS[name]), 1)), name
        results = {name: run(inst) for name, inst in instances.items()}
    finally:
        for inst in instances.values():
            inst.close()
    for name in names:
        assert np.array_equal(results[name], direct(params_of(SETS[name]))), name
    # the sets really differ where they were changed (the test could fail)
    assert not np.array_equal(results["profile"], results["profile, other cell"])
    assert not np.array_equal(results["default"], results["heavier"])


def test_more_sets_than_are_kept_each_still_its_own(unpacked):
    masses = [2000.0 + 100.0 * k for k in range(12)]   # more than _KEEP_VALIDATED (8)
    for mass in masses + masses:
        params = params_of({"capsule.mass": mass})
        inst = open_instance(unpacked, params, "m")
        try:
            assert np.array_equal(run(inst, 3), direct(params, 3)), mass
        finally:
            inst.close()


def test_a_refused_set_is_refused_every_time_and_does_not_stay(unpacked):
    description, folder = unpacked
    refused = start_values(Parameters())
    refused["capsule.mass"] = -1.0
    messages = []
    for _ in range(2):
        with pytest.raises(Exception) as failed:
            Instance(description, folder, refused, "bad",
                     logger=lambda status, message: messages.append(message))
        assert getattr(failed.value, "status", None) == 3   # fmi2Error
    assert sum("capsule.mass" in m for m in messages) >= 2
    params = params_of({})
    inst = open_instance(unpacked, params, "good")
    try:
        assert np.array_equal(run(inst, 3), direct(params, 3))
    finally:
        inst.close()


def test_reset_then_other_values_runs_the_other_values(unpacked):
    first, second = params_of({}), params_of({"capsule.mass": 3500.0})
    inst = open_instance(unpacked, first, "r")
    try:
        run(inst, 5)
        inst.slave.reset()
        inst.initialise(start_values(second))
        assert np.array_equal(run(inst, 3), direct(second, 3))
    finally:
        inst.close()


def test_a_folder_extracted_again_with_another_fmu_runs_that_fmu(fmu, fmu_factory, tmp_path):
    """The build record is read once per extraction folder: a folder that held the
    2-canopy FMU and then holds the 1-canopy one (in the same process) runs the latter."""
    folder = tmp_path / "reused"
    for path, n_chutes in ((fmu, 2), (fmu_factory(1), 1), (fmu, 2)):
        shutil.rmtree(folder, ignore_errors=True)
        extract(str(path), unzipdir=str(folder))
        description = read_model_description(str(folder))
        params = Parameters(chutes=(ChuteParameters(),) * n_chutes)
        inst = Instance(description, str(folder), start_values(params), f"n{n_chutes}")
        try:
            assert len(inst.outputs()) == len(output_names(n_chutes))
            assert np.array_equal(run(inst, 3), direct(params, 3)), n_chutes
        finally:
            inst.close()
