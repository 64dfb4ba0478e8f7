#!/usr/bin/env python3
"""The first run on a machine: CPU of compiling the numerical core, alone and in company.

Two measurements, each on its own empty kernel cache (a new ``$PARAFMU_CACHE_DIR``):

1. **First run.** ``parafmu run cases/case01_constant_density.toml`` in an empty folder:
   it compiles the core, builds the FMU (its C binary with the system's compiler) and
   runs the case through it. Bar: at most 90 s of CPU (user + system, of the process
   and its children).
2. **Three at once.** Three processes started together, each compiling the whole core
   (``jit.compile_core()``, what any first command does): one compiles, the others
   wait on the compile lock and then load its kernels. Bar: their total CPU at most
   1.3 times that of one process compiling alone (measured first, on its own cache),
   and exactly one of them says it compiles.

CPU times come from ``wait4``'s resource usage of each child, so a shared machine's
load changes them far less than wall times (printed too).

    .venv/bin/python benchmarks/cold_start.py          # about 3 min of CPU
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
FIRST_RUN_BAR_S = 90.0
COMPANY_BAR = 1.3
COMPILE = [sys.executable, "-c", "from parafmu.model import jit; jit.compile_core()"]


def start(command, cache: Path, cwd: Path) -> subprocess.Popen:
    env = dict(os.environ, PARAFMU_CACHE_DIR=str(cache))
    env.pop("PARAFMU_LAZY_JIT", None)
    env.pop("NUMBA_CACHE_DIR", None)
    return subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen) -> tuple[float, str]:
    """(CPU seconds of the process and its children, its stderr); raises if it failed."""
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{proc.args} failed ({proc.returncode}):\n{err}")
    return usage.ru_utime + usage.ru_stime, err


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="parafmu-cold-start-") as tmp:
        tmp = Path(tmp)
        work = tmp / "first-run"
        work.mkdir()
        case = ROOT / "cases" / "case01_constant_density.toml"
        print("first run of `parafmu run case01` on an empty cache ...", flush=True)
        wall = time.perf_counter()
        cpu, err = finish(start([str(BIN / "parafmu"), "run", str(case), "--csv", "case01.csv"],
                                tmp / "cache-first-run", work))
        wall = time.perf_counter() - wall
        print(f"  {cpu:6.1f} s CPU, {wall:6.1f} s wall   (bar: <= {FIRST_RUN_BAR_S:.0f} s CPU)"
              f"   {'ok' if cpu <= FIRST_RUN_BAR_S else 'NOT MET'}")

        print("one process compiling the core alone ...", flush=True)
        alone, _ = finish(start(COMPILE, tmp / "cache-alone", tmp))
        print(f"  {alone:6.1f} s CPU")

        print("three processes started together on one empty cache ...", flush=True)
        wall = time.perf_counter()
        procs = [start(COMPILE, tmp / "cache-together", tmp) for _ in range(3)]
        results = [finish(p) for p in procs]
        wall = time.perf_counter() - wall
        total = sum(cpu for cpu, _ in results)
        compiled = sum("parafmu: compiling the numerical core" in err for _, err in results)
        waited = sum("waiting for it" in err for _, err in results)
        ratio = total / alone
        print(f"  each {', '.join(f'{cpu:.1f}' for cpu, _ in results)} s CPU; total "
              f"{total:.1f} s = {ratio:.2f} x one compile (bar: <= {COMPANY_BAR}), "
              f"{wall:.1f} s wall; {compiled} compiled, {waited} waited"
              f"   {'ok' if ratio <= COMPANY_BAR and compiled == 1 else 'NOT MET'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
