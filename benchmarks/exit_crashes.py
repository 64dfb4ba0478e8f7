"""Count abnormal exits of processes that load the FMU: the crash-count bar.

FMUs built by pythonfmu 0.7 crashed their host at process exit in about one run in 15
(heap corruption, after all work was done). This script runs many short one-run
processes that load ``CapsuleParachutes.fmu`` and counts those that end abnormally: a
signal (negative return code), an abort (134) or any exit status other than the one
expected, or a hang (timeout).

* ``--runs N`` fmpy processes (default 200): each ``fmpy.simulate_fmu(fmu, stop_time=5,
  output_interval=0.01, ...)`` and a normal interpreter exit, spread evenly over three
  allocators (Python's default, ``PYTHONMALLOC=malloc``, ``PYTHONMALLOC=debug``) and
  three kinds of run: a normal one; one that ends at ground contact (``init.h = 5``,
  ``init.v_d = 10.42``, ``init.equilibrium``, stop 10 s: fmpy returns early on
  fmi2Discard); one refused at initialisation (``capsule.mass = -1``: fmpy raises
  ``FMICallException``, which the process catches before exiting with 0);
* ``--c-runs M`` processes of the project's C host ``fmi2_host``
  (:mod:`parafmu.fmu_src.chost`, default 100): four in five the default run of 10,000
  steps (100 s at 0.01 s, expected exit status 0), one in five refused
  (``capsule.mass = -1``, expected exit status 2).

Every process gets this process's environment without ``LD_PRELOAD``, ``PYTHONPATH``,
``PYTHONMALLOC`` and ``PYTHONHOME``; only the allocator groups set ``PYTHONMALLOC``.
One warm-up fmpy process runs first (it compiles the kernels into the cache when they
are not there yet, about 1.5 min); then two processes run at a time (``--jobs``).

Prints a progress line every ten processes (and every abnormal one at once, with the
end of its output), then one table row per group and the total. Exits 1 when any
process ended abnormally.

    python benchmarks/exit_crashes.py [--runs N] [--c-runs M] [--fmu PATH] [--jobs J]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from parafmu.fmu_src.chost import clean_env  # the environment without Python variables

ALLOCATORS = ("default", "malloc", "debug")
FMPY_KINDS = ("normal", "ground", "refused")
C_KINDS = ("run100s", "refused")
GROUND = {"init.h": 5.0, "init.v_d": 10.42, "init.equilibrium": True}
REFUSED = {"capsule.mass": -1.0}
#: seconds before a process counts as hung and is killed (each takes 1-3 s once the
#: kernels are cached; a host that retries a refused step for ever grows by ~30 MB/s)
TIMEOUT_S = 120
#: the same for the warm-up process, which may compile the kernels
WARMUP_TIMEOUT_S = 900

#: the fmpy process: argv[1] kind, argv[2] the FMU; exits 0 when the run went as expected
#: (10 + k when not), by returning from the script: the interpreter's exit is the point
FMPY_CHILD = """
import sys
import fmpy
from fmpy.fmi1 import FMICallException
kind, fmu = sys.argv[1], sys.argv[2]
status = 0
if kind == "normal":
    r = fmpy.simulate_fmu(fmu, stop_time=5.0, output_interval=0.01)
    if len(r) != 501 or abs(r["time"][-1] - 5.0) > 1e-9:
        print(f"normal run ended at t = {r['time'][-1]} with {len(r)} rows")
        status = 10
elif kind == "ground":
    r = fmpy.simulate_fmu(fmu, stop_time=10.0, output_interval=0.01,
                          start_values={"init.h": 5.0, "init.v_d": 10.42,
                                        "init.equilibrium": True})
    if not r["time"][-1] < 1.0:
        print(f"ground contact not reported: the run reached t = {r['time'][-1]}")
        status = 11
elif kind == "refused":
    try:
        fmpy.simulate_fmu(fmu, stop_time=5.0, output_interval=0.01,
                          start_values={"capsule.mass": -1.0})
        print("capsule.mass = -1 was accepted")
        status = 12
    except FMICallException as exc:
        print(f"refused as expected: {exc}")
else:
    status = 13
sys.exit(status)
"""


@dataclass(frozen=True)
class Job:
    """One process to run: ``host`` "fmpy" or "c"; `allocator` one of ALLOCATORS."""
    host: str
    kind: str
    allocator: str = "default"

    @property
    def group(self) -> str:
        if self.host == "fmpy":
            return f"fmpy {self.allocator:<7} {self.kind}"
        return f"C host  {'default':<7} {self.kind}"

    @property
    def expected(self) -> int:
        return 2 if (self.host, self.kind) == ("c", "refused") else 0


@dataclass
class Outcome:
    job: Job
    returncode: int | None  # None: killed after TIMEOUT_S
    wall_s: float
    tail: str = ""

    @property
    def abnormal(self) -> bool:
        return self.returncode != self.job.expected

    @property
    def code(self) -> str:
        return "timeout" if self.returncode is None else str(self.returncode)


@dataclass
class Context:
    """What the processes need: the FMU, its extracted folder, the C host."""
    fmu: Path
    unzipped: Path
    host: Path
    python: str = field(default=sys.executable)


def plan(runs: int, c_runs: int) -> list[Job]:
    """`runs` fmpy jobs cycling through allocator x kind (so every group gets
    ``runs // 9`` or one more), then `c_runs` C-host jobs, every fifth one refused."""
    jobs = []
    groups = [(a, k) for k in FMPY_KINDS for a in ALLOCATORS]
    for i in range(runs):
        allocator, kind = groups[i % len(groups)]
        jobs.append(Job("fmpy", kind, allocator))
    for i in range(c_runs):
        jobs.append(Job("c", "refused" if i % 5 == 4 else "run100s"))
    return jobs


def prepare(fmu: str | os.PathLike | None, workdir: Path, progress=print) -> Context:
    """Build the FMU (unless given) and the C host, extract the FMU once for the host."""
    import fmpy
    from parafmu.fmu_src.build import build_fmu
    from parafmu.fmu_src.chost import build_host

    if fmu is None:
        progress("building CapsuleParachutes.fmu (2 parachutes)")
        fmu = build_fmu(workdir / "fmu", chutes=2, progress=lambda _: None)
    fmu = Path(fmu).resolve()
    if not fmu.is_file():
        raise SystemExit(f"exit_crashes: {fmu}: no such FMU")
    unzipped = Path(fmpy.extract(str(fmu), unzipdir=str(workdir / "unzipped")))
    return Context(fmu=fmu, unzipped=unzipped, host=build_host())


def _tail(text: str, lines: int = 12) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def run_job(job: Job, ctx: Context, timeout: float = TIMEOUT_S) -> Outcome:
    """Run one process and return how it ended."""
    start = time.perf_counter()
    if job.host == "fmpy":
        extra = {} if job.allocator == "default" else {"PYTHONMALLOC": job.allocator}
        command = [ctx.python, "-c", FMPY_CHILD, job.kind, str(ctx.fmu)]
        try:
            done = subprocess.run(command, capture_output=True, text=True,
                                  timeout=timeout, env=clean_env(**extra))
        except subprocess.TimeoutExpired as exc:
            return Outcome(job, None, time.perf_counter() - start,
                           _tail(str(exc.stderr or "")))
        return Outcome(job, done.returncode, time.perf_counter() - start,
                       _tail(done.stdout + done.stderr))
    from parafmu.fmu_src.chost import run_host

    values = REFUSED if job.kind == "refused" else {}
    stop = 1.0 if job.kind == "refused" else 100.0
    try:
        run = run_host(ctx.unzipped, stop=stop, step=0.01, start_values=values,
                       outputs=["h"], host=ctx.host, env=clean_env(), timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        return Outcome(job, None, time.perf_counter() - start, _tail(str(exc.stderr or "")))
    tail = _tail(run.stdout + run.stderr)
    if job.kind == "run100s" and run.returncode == 0 and run.steps != 10_000:
        return Outcome(job, 20, time.perf_counter() - start,  # exit 0 without the work
                       f"only {run.steps} steps\n{tail}")
    return Outcome(job, run.returncode, time.perf_counter() - start, tail)


def run_all(jobs: list[Job], ctx: Context, parallel: int = 2, progress=print,
            every: int = 10) -> list[Outcome]:
    """Run `jobs`, `parallel` at a time; report progress and abnormal ends at once."""
    outcomes = []
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=parallel) as pool:
        futures = [pool.submit(run_job, job, ctx) for job in jobs]
        for future in as_completed(futures):
            outcome = future.result()
            outcomes.append(outcome)
            done = len(outcomes)
            bad = sum(o.abnormal for o in outcomes)
            if outcome.abnormal:
                progress(f"ABNORMAL: {outcome.job.group}: exit {outcome.code} (expected "
                         f"{outcome.job.expected})\n    "
                         + outcome.tail.replace("\n", "\n    "))
            if done % every == 0 or done == len(jobs):
                progress(f"[{done}/{len(jobs)}] {bad} abnormal, "
                         f"{time.perf_counter() - start:.0f} s")
    order = {job: i for i, job in enumerate(dict.fromkeys(jobs))}
    outcomes.sort(key=lambda o: order[o.job])
    return outcomes


def table(outcomes: list[Outcome]) -> str:
    """One row per group: runs, abnormal exits, the exit statuses seen, mean wall time."""
    groups: dict[str, list[Outcome]] = {}
    for outcome in outcomes:
        groups.setdefault(outcome.job.group, []).append(outcome)
    header = f"{'group':<30} {'expect':>6} {'runs':>5} {'abnormal':>8}  {'mean s':>6}  exit statuses"
    rows = [header, "-" * len(header)]
    for group, items in groups.items():
        codes: dict[str, int] = {}
        for o in items:
            codes[o.code] = codes.get(o.code, 0) + 1
        seen = ", ".join(f"{code}: {n}" for code, n in sorted(codes.items()))
        rows.append(f"{group:<30} {items[0].job.expected:>6} {len(items):>5} "
                    f"{sum(o.abnormal for o in items):>8}  "
                    f"{sum(o.wall_s for o in items) / len(items):>6.2f}  {seen}")
    total = sum(o.abnormal for o in outcomes)
    rows += ["-" * len(header),
             f"{'total':<30} {'':>6} {len(outcomes):>5} {total:>8}"]
    return "\n".join(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=200, help="fmpy processes (200)")
    parser.add_argument("--c-runs", type=int, default=100, help="C-host processes (100)")
    parser.add_argument("--fmu", help="an existing CapsuleParachutes.fmu (default: build)")
    parser.add_argument("--jobs", type=int, default=2, help="processes at a time (2)")
    args = parser.parse_args(argv)
    if args.runs < 0 or args.c_runs < 0 or args.jobs < 1:
        parser.error("--runs and --c-runs must be >= 0, --jobs >= 1")

    def progress(message):
        print(message, file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory(prefix="parafmu-exit-crashes-") as tmp:
        ctx = prepare(args.fmu, Path(tmp), progress)
        progress(f"FMU {ctx.fmu}; warm-up run (compiles the kernels if not cached)")
        warm = run_job(Job("fmpy", "normal"), ctx, timeout=WARMUP_TIMEOUT_S)
        progress(f"warm-up: exit {warm.code} in {warm.wall_s:.1f} s")
        jobs = plan(args.runs, args.c_runs)
        progress(f"{args.runs} fmpy and {args.c_runs} C-host processes, {args.jobs} at a time")
        outcomes = run_all(jobs, ctx, parallel=args.jobs, progress=progress)
    print(table(outcomes))
    abnormal = sum(o.abnormal for o in outcomes) + warm.abnormal
    if warm.abnormal:
        print(f"warm-up process: exit {warm.code}\n{warm.tail}")
    print(f"abnormal exits: {abnormal} of {len(outcomes) + 1} processes (warm-up included)")
    return 1 if abnormal else 0


if __name__ == "__main__":
    sys.exit(main())
