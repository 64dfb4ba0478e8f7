"""The FMU built here runs in another installed Python, and says what it lacks."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

OTHER = Path("/root/.pyenv/versions/3.12.1/bin/python3")

HOST = textwrap.dedent("""
    import json, sys, fmpy
    messages = []
    try:
        r = fmpy.simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=0.1,
                              start_values={"init.v_d": 10.4219, "riser.model": 0},
                              debug_logging=True,
                              logger=lambda *a: messages.append(a[-1].decode()))
        print(json.dumps({"h": list(map(float, r["h"])), "version": sys.version}))
    except Exception as exc:
        print(json.dumps({"error": str(exc), "messages": messages, "version": sys.version}))
""")


def other_python_candidates():
    found = sorted(Path("/root/.pyenv/versions").glob("3.1[0-9]*/bin/python3"))
    return [p for p in found if not str(p).startswith(str(Path(sys.base_prefix)))]


@pytest.fixture(scope="module")
def other_venv(tmp_path_factory):
    candidates = other_python_candidates()
    assert candidates, "this machine keeps other Pythons under pyenv"
    python = OTHER if OTHER in candidates else candidates[-1]
    venv = tmp_path_factory.mktemp("otherpy") / "venv"
    subprocess.run([str(python), "-m", "venv", str(venv)], check=True, timeout=300)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run(pip + ["fmpy"], check=True, timeout=900, capture_output=True)
    return venv / "bin" / "python"


def host(python, fmu, tmp_path):
    script = tmp_path / "host.py"
    script.write_text(HOST)
    # PYTHONMALLOC=malloc: pythonfmu 0.7 can crash a host at interpreter exit (after its
    # work is done) under pymalloc; the README documents the same setting for users
    env = {**os.environ, "PYTHONMALLOC": "malloc"}
    run = subprocess.run([str(python), str(script), str(fmu)], capture_output=True, text=True,
                         timeout=900, env=env)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_fmu_runs_in_another_python_and_names_what_is_missing(fmu, other_venv, tmp_path):
    # fmpy brings numpy, but not scipy: the FMU says so instead of failing obscurely
    missing = host(other_venv, fmu, tmp_path)
    assert "error" in missing and not missing["version"].startswith(sys.version.split()[0])
    assert any("needs scipy" in m and "has no scipy" in m for m in missing["messages"]), missing
    # with scipy (and no numba: the kernels run as plain Python) it gives our results
    subprocess.run([str(other_venv), "-m", "pip", "install", "-q", "scipy"], check=True,
                   timeout=900, capture_output=True)
    there = host(other_venv, fmu, tmp_path)
    here = host(sys.executable, fmu, tmp_path)
    assert "h" in there, there
    assert there["h"] == pytest.approx(here["h"], rel=1e-12)
    assert there["h"][-1] == pytest.approx(1524.0 - 10.4219, rel=1e-6)
