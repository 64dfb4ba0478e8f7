"""Bad input and host isolation through the built FMU (fmpy as host)."""

import math
import os
import subprocess
import sys
import textwrap

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from conftest import case


def simulate(fmu, start_values, stop_time=1.0, step=0.1):
    """Run like fmpy's simulate_fmu (a refused step ends the history early), through an
    instance whose log callbacks outlive it: (history or None, messages, error)."""
    from fmpy import extract, read_model_description
    from parafmu.app.runner import Instance
    messages = []
    description = read_model_description(str(fmu))
    try:
        inst = Instance(description, extract(str(fmu)), start_values, "robust",
                        logger=lambda status, message: messages.append(message))
    except FMICallException as exc:
        return None, messages, exc
    h = inst.vrs["h"].valueReference
    times, heights = [0.0], [inst.slave.getReal([h])[0]]
    try:
        for k in range(int(round(stop_time / step))):
            inst.slave.doStep(k * step, step)
            times.append((k + 1) * step)
            heights.append(inst.slave.getReal([h])[0])
    except FMICallException:
        pass
    finally:
        inst.close()
    return {"time": np.array(times), "h": np.array(heights)}, messages, None


@pytest.mark.parametrize("start_values, name, accepted", [
    ({"capsule.mass": -1.0}, "capsule.mass", "> 0 [kg]"),
    ({"chute[1].mass": -3.0}, "chute[1].mass", "> 0 [kg]"),
    ({"chute[2].area": 0.0}, "chute[2].area", "> 0 [m2]"),
    ({"chute[1].CA": math.nan}, "chute[1].CA", "a finite number"),
    ({"chute[1].riser_length": 0.0}, "chute[1].riser_length", "> 0 [m]"),
    ({"atmosphere.model": 5}, "atmosphere.model", "one of 0 (constant), 1 (exponential), 2 (us1976)"),
    ({"riser.model": 3}, "riser.model", "one of 0 (rigid)"),
    ({"init.h": 0.0}, "init.h", "> 0 [m]"),
    ({"solver.max_step": -0.01}, "solver.max_step", "> 0"),
    ({"capsule.mass": math.inf}, "capsule.mass", "a finite number > 0 [kg]"),
    ({"chute[2].riser_stiffness": math.inf}, "chute[2].riser_stiffness", "> 0 [N/m]"),
    ({"chute[1].riser_damping": -1.0}, "chute[1].riser_damping", ">= 0 [N.s/m]"),
    ({"init.v_d": math.nan}, "init.v_d", "a finite number [m/s]"),
    ({"aero.angle": 7}, "aero.angle", "one of 0 (wind), 1 (geometric), 2 (small_angle)"),
    ({"chute[1].alpha_trim": 4.0}, "chute[1].alpha_trim", "<= 3.14159"),
    ({"windfield.profile_points": 99}, "windfield.profile_points", "an integer 0..8"),
    ({"aero.table_points": 2}, "aero.table[2]", "first column strictly increasing"),
    ({"init.equilibrium": True, "chute[1].init_flyout": 1.6}, "chute[1].init_flyout",
     "below 90 deg when init.equilibrium is true"),
])
def test_bad_parameters_are_refused_with_a_message(fmu, start_values, name, accepted):
    """fmi2ExitInitializationMode returns fmi2Error with a message naming the variable
    and its accepted range; the instance is then freed (as FMI allows after an error)."""
    result, messages, error = simulate(fmu, start_values)
    assert isinstance(error, FMICallException) and error.status == 3, error
    assert "fmi2ExitInitializationMode" in str(error)
    named = [m for m in messages if name in m and "initialisation failed" in m]
    assert named and accepted in named[0], messages


def test_simulate_fmu_raises_on_a_bad_parameter(fmu):
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode failed with status 3"):
        fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.1,
                          start_values={"capsule.mass": -1.0})


def test_host_survives_and_a_new_instance_runs(fmu):
    assert simulate(fmu, {"capsule.mass": -1.0})[2] is not None
    result, messages, error = simulate(fmu, {})
    assert error is None and result["time"][-1] == pytest.approx(1.0)
    assert all(math.isfinite(v) for v in result["h"])


def test_ground_contact_discards_the_step_with_a_message(fmu):
    result, messages, error = simulate(fmu, {"init.h": 100.0, "init.v_d": 10.42,
                                             "init.equilibrium": True}, stop_time=30.0, step=0.5)
    assert error is None
    # the last step that would go below ground is refused: the run ends above ground
    assert 9.0 < result["time"][-1] < 10.0 and result["h"][-1] > 0.0
    assert any("reach the ground" in m for m in messages)


HOST = textwrap.dedent("""
    import sys, fmpy
    host = len(sys.argv) > 2
    if host:
        sys.path.insert(0, sys.argv[2])
        import model, linearize       # the host's own modules of these names
        assert model.OWNER == "host" and linearize.OWNER == "host"
    r = fmpy.simulate_fmu(sys.argv[1], stop_time=5.0, output_interval=0.5,
                          start_values={"init.v_d": 10.4219, "riser.model": 0,
                                        "init.equilibrium": True})
    if host:
        assert model.OWNER == "host" and sys.modules["model"] is model
    else:
        assert "model" not in sys.modules and "linearize" not in sys.modules
    print(repr(float(r["h"][-1])), repr(float(r["chute[1].tension"][-1])))
""")


def test_host_modules_called_model_and_linearize_do_not_interfere(fmu, tmp_path):
    for name in ("model", "linearize"):
        (tmp_path / f"{name}.py").write_text("OWNER = 'host'\ndef f(*a):\n    raise RuntimeError\n")
    (tmp_path / "host.py").write_text(HOST)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONMALLOC", "LD_PRELOAD")}
    run = lambda *extra: subprocess.run([sys.executable, str(tmp_path / "host.py"), str(fmu),
                                         *extra], capture_output=True, text=True, timeout=600,
                                        env=env)
    with_host = run(str(tmp_path))
    assert with_host.returncode == 0, with_host.stderr
    plain = run()
    assert plain.returncode == 0, plain.stderr
    assert with_host.stdout == plain.stdout
    h, tension = map(float, with_host.stdout.split())
    assert h == pytest.approx(1524.0 - 5.0 * 10.4219, rel=1e-6) and tension > 0


def test_a_state_that_would_become_non_finite_is_discarded(fmu):
    """A finite but absurd wind (1e200 m/s) overflows the dynamic pressure: refused."""
    from fmpy import extract, read_model_description
    from parafmu.app.runner import Instance
    messages = []
    inst = Instance(read_model_description(str(fmu)), extract(str(fmu)), {}, "overflow",
                    logger=lambda status, message: messages.append(message))
    inst.slave.setReal([inst.vrs["wind.d"].valueReference], [1e200])
    with pytest.raises(FMICallException, match="status 2"):
        inst.slave.doStep(0.0, 0.01)
    assert any("non-finite" in m for m in messages), messages
    assert all(math.isfinite(v) for v in inst.slave.getReal(inst.outputs()))
    inst.close()
