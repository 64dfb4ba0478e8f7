"""No process that loads the FMU ends abnormally: ``benchmarks/exit_crashes.py`` small.

FMUs built by pythonfmu crashed about one host process in 15 at exit. Here 18 one-run
fmpy processes (two per allocator — Python's default, ``PYTHONMALLOC=malloc``,
``PYTHONMALLOC=debug`` — and kind: a normal run, a run ended by ground contact, a run
refused at initialisation) and 5 runs of the C host (four of 10,000 steps, one refused)
must all exit with the status expected; the full count is the script itself.
"""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="fmi2_host loads binaries/linux64")


def _load_script():
    path = ROOT / "benchmarks" / "exit_crashes.py"
    spec = importlib.util.spec_from_file_location("parafmu_exit_crashes", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


exit_crashes = _load_script()


def test_plan_covers_every_group():
    jobs = exit_crashes.plan(18, 5)
    groups = {}
    for job in jobs:
        groups[job.group] = groups.get(job.group, 0) + 1
    assert len(groups) == 3 * 3 + 2
    assert all(n == 2 for g, n in groups.items() if g.startswith("fmpy"))
    assert [job.expected for job in jobs if job.host == "c"] == [0, 0, 0, 0, 2]
    env = exit_crashes.clean_env(PYTHONMALLOC="debug")
    assert env["PYTHONMALLOC"] == "debug" and "LD_PRELOAD" not in env


@pytest.mark.slow
def test_no_abnormal_exit(fmu, tmp_path):
    ctx = exit_crashes.prepare(fmu, tmp_path, progress=lambda _: None)
    # one process first: it compiles the kernels when they are not cached yet
    warm = exit_crashes.run_job(exit_crashes.Job("fmpy", "normal"), ctx,
                                timeout=exit_crashes.WARMUP_TIMEOUT_S)
    assert not warm.abnormal, f"warm-up exit {warm.code}:\n{warm.tail}"
    messages = []
    outcomes = exit_crashes.run_all(exit_crashes.plan(18, 5), ctx, parallel=2,
                                    progress=messages.append)
    report = exit_crashes.table(outcomes)
    print(report)
    assert len(outcomes) == 23
    bad = [o for o in outcomes if o.abnormal]
    assert not bad, report + "\n" + "\n".join(messages)
    assert all("refused as expected" in o.tail for o in outcomes
               if o.job.host == "fmpy" and o.job.kind == "refused")
