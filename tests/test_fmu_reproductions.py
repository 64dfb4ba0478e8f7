"""The reproductions of the FMU fuzzing (issue: 753 host processes, 2,945 random FMI
calls), each through the built FMU with fmpy's FMU2Slave: no fmi2Fatal, no crash, and
no non-finite output after an fmi2OK — a parameter set is either refused at
initialisation with fmi2Error naming it, or runs with finite outputs (fmi2Discard
where a step would leave the domain)."""

import math
import os
import shutil
import subprocess
import sys
import textwrap

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2OK

from parafmu.app.runner import Instance


@pytest.fixture(scope="module")
def unpacked(fmu):
    return read_model_description(str(fmu)), extract(str(fmu))


def run(unpacked, values, stop_time=1.0, step=0.02):
    """(status of initialisation, statuses of the steps, messages, outputs finite
    after every OK)."""
    messages = []
    try:
        inst = Instance(*unpacked, values, "fuzz",
                        logger=lambda status, text: messages.append((status, text)))
    except FMICallException as exc:
        return exc.status, [], messages, True
    outputs = inst.outputs()
    finite = all(math.isfinite(v) for v in inst.slave.getReal(outputs))
    statuses = []
    for k in range(int(round(stop_time / step))):
        try:
            inst.slave.doStep(k * step, step)
            statuses.append(fmi2OK)
        except FMICallException as exc:
            statuses.append(exc.status)
            break
        finite = finite and all(math.isfinite(v) for v in inst.slave.getReal(outputs))
    inst.close()
    return fmi2OK, statuses, messages, finite


@pytest.mark.parametrize("values", [
    # numba's default error model raised ZeroDivisionError (fmi2Fatal) at the first step
    {"riser.model": 2, "windfield.d": 16.10538564228429,
     "chute[1].init_flyout_rate": 0.12951808412793048},
    # the exponential density underflows to 0 at the fixed dynamic pressure
    {"aero.q_fixed": 100.0, "atmosphere.model": 1, "atmosphere.B": 1.0},
    {"init.h": 1e300},
    {"chute[1].riser_length": 1e-200},
    # US 1976 beyond its top: rho was NaN at t = 0 with every status OK
    {"atmosphere.model": 2, "init.h": 200000.0},
    # q was inf after an OK step
    {"windfield.d": 1e-200, "chute[2].CA": 262.25, "chute[2].mass": 1.5708},
])
def test_fuzzing_reproduction_is_refused_or_runs_finite(unpacked, values):
    init, statuses, messages, finite = run(unpacked, values)
    assert init in (fmi2OK, fmi2Error)
    assert finite
    if init == fmi2Error:
        refused = [text for status, text in messages if status == fmi2Error]
        assert refused and any(name in refused[0] for name in values), messages
        assert "accepted" in refused[0] or "range" in refused[0] or "at most" in refused[0], refused
    else:
        assert set(statuses) <= {fmi2OK, fmi2Discard}, (statuses, messages)
        if fmi2Discard in statuses:
            assert any(status == fmi2Discard for status, _ in messages), messages


def test_fatal_is_never_returned_and_free_after_error_is_safe(unpacked):
    """Every error is fmi2Error: the instance can be freed and the process goes on."""
    for _ in range(20):
        init, _, _, _ = run(unpacked, {"capsule.mass": -1.0})
        assert init == fmi2Error
    init, statuses, _, finite = run(unpacked, {})
    assert init == fmi2OK and set(statuses) == {fmi2OK} and finite


READ_ONLY_HOME = textwrap.dedent("""
    import sys, fmpy
    r = fmpy.simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=0.1)
    print(float(r["time"][-1]))
""")


def test_read_only_home_with_a_kernel_cache_runs_without_compiling(fmu, tmp_path):
    """A copy of the user's compiled FMU core in a read-only HOME: the FMU runs from it,
    and compiles nothing (no kernel is saved to the temporary fallback)."""
    import json
    import zipfile
    from parafmu.fmu_src.core_cache import cache_root

    # the session's FMU has compiled its core by now (earlier tests ran it)
    run((read_model_description(str(fmu)), extract(str(fmu))), {})
    with zipfile.ZipFile(fmu) as archive:
        digest = json.loads(archive.read("resources/parafmu_fmu/parafmu_build.json"))["core_sha256"]
    from parafmu.model.jit import KERNEL_DIGEST   # the FMU's kernels are the package's
    copy = cache_root() / f"fmu-core-{digest[:16]}"
    compiled = cache_root() / f"kernels-{KERNEL_DIGEST[:16]}"
    assert any(compiled.rglob("*.nbi")), f"no compiled kernels under {compiled}"
    home, tmp = tmp_path / "home", tmp_path / "tmp"
    for folder in (copy, compiled):
        shutil.copytree(folder, home / ".cache" / "parafmu" / folder.name)
    tmp.mkdir()
    for path in [home, *home.rglob("*")]:
        path.chmod(path.stat().st_mode & ~0o222)
    script = tmp_path / "host.py"
    script.write_text(READ_ONLY_HOME)
    env = {k: v for k, v in os.environ.items()
           if k not in ("XDG_CACHE_HOME", "PARAFMU_CACHE_DIR", "NUMBA_CACHE_DIR", "PYTHONMALLOC")}
    env.update(HOME=str(home), TMPDIR=str(tmp))
    command = [sys.executable, str(script), str(fmu)]
    if os.geteuid() == 0:   # root ignores permission bits unless it drops these
        setpriv = shutil.which("setpriv")
        assert setpriv, "setpriv (util-linux) is needed to run a child that read-only stops"
        command = [setpriv, "--bounding-set=-dac_override,-dac_read_search", *command]
        probe = subprocess.run([setpriv, "--bounding-set=-dac_override,-dac_read_search",
                                "touch", str(home / "probe")], capture_output=True)
        assert probe.returncode != 0, "the read-only HOME is writable by the child"
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, env=env)
    assert done.returncode == 0, done.stderr
    assert float(done.stdout.split()[-1]) == pytest.approx(1.0)
    saved = [p for p in tmp.rglob("*") if p.suffix in (".nbi", ".nbc")]
    assert not saved, f"kernels were compiled again: {saved[:3]}"
    for path in [home, *home.rglob("*")]:
        path.chmod(path.stat().st_mode | 0o200)
