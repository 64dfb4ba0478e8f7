"""Bad input and host isolation through the built FMU (fmpy as host)."""

import math
import subprocess
import sys
import textwrap

import fmpy
import pytest
from fmpy.fmi1 import FMICallException

from conftest import case


def simulate(fmu, start_values, stop_time=1.0, step=0.1):
    messages = []
    try:
        result = fmpy.simulate_fmu(str(fmu), stop_time=stop_time, output_interval=step,
                                   start_values=start_values, debug_logging=True,
                                   logger=lambda *args: messages.append(args[-1].decode()))
    except FMICallException as exc:
        return None, messages, exc
    return result, messages, None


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
])
def test_bad_parameters_fail_initialisation_with_a_message(fmu, start_values, name, accepted):
    result, messages, error = simulate(fmu, start_values)
    assert result is None and "fmi2ExitInitializationMode" in str(error)
    named = [m for m in messages if name in m]
    assert named and accepted in named[0], messages


def test_host_survives_and_a_new_instance_runs(fmu):
    simulate(fmu, {"capsule.mass": -1.0})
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
    run = lambda *extra: subprocess.run([sys.executable, str(tmp_path / "host.py"), str(fmu),
                                         *extra], capture_output=True, text=True, timeout=600)
    with_host = run(str(tmp_path))
    assert with_host.returncode == 0, with_host.stderr
    plain = run()
    assert plain.returncode == 0, plain.stderr
    assert with_host.stdout == plain.stdout
    h, tension = map(float, with_host.stdout.split())
    assert h == pytest.approx(1524.0 - 5.0 * 10.4219, rel=1e-6) and tension > 0
