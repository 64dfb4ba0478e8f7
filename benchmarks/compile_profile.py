#!/usr/bin/env python3
"""Where the numerical core's cold compile goes: each dispatcher's compile time.

Compiles the whole core (:func:`parafmu.model.jit.compile_core`, what the first run of
any command does) in this process on an empty kernel cache (a new temporary
``$PARAFMU_CACHE_DIR``), with numba's compile events recorded, and prints per kernel:
the signatures compiled, the time of its compiles with the kernels they compiled
inside them (inclusive) and without (exclusive), and the process's CPU time. The C
step (:mod:`parafmu.model.cstep`, a ``cfunc``) is not a dispatcher: its time is the
rest of the total.

    .venv/bin/python benchmarks/compile_profile.py [--signatures]   # ~1-4 min of CPU

``--signatures`` also lists the argument types of each kernel compiled more than once.
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def main() -> int:
    os.environ["PARAFMU_CACHE_DIR"] = tempfile.mkdtemp(prefix="parafmu-compile-profile-")
    os.environ.pop("NUMBA_CACHE_DIR", None)
    os.environ.pop("PARAFMU_LAZY_JIT", None)
    start_cpu, start_wall = cpu_seconds(), time.perf_counter()
    from numba.core import event

    from parafmu.model import jit

    imported = cpu_seconds()
    listener = event.RecordingListener()
    with event.install_listener("numba:compile", listener):
        jit.compile_core()
    total_cpu, total_wall = cpu_seconds() - imported, time.perf_counter() - start_wall

    # numba's compile events nest (a kernel's compile compiles the kernels it calls):
    # inclusive time per dispatcher, and exclusive (less its nested compiles)
    inclusive: dict[str, float] = {}
    exclusive: dict[str, float] = {}
    signatures: dict[str, list] = {}
    stack: list[list] = []
    for stamp, ev in listener.buffer:
        name = getattr(ev.data.get("dispatcher"), "py_func", None)
        name = f"{name.__module__.rpartition('.')[2]}.{name.__qualname__}" if name else "?"
        if ev.is_start:
            stack.append([name, stamp, 0.0, ev.data.get("args")])
        else:
            who, began, nested, args = stack.pop()
            spent = stamp - began
            inclusive[who] = inclusive.get(who, 0.0) + spent
            exclusive[who] = exclusive.get(who, 0.0) + spent - nested
            signatures.setdefault(who, []).append(args)
            if stack:
                stack[-1][2] += spent
    print(f"import: {imported - start_cpu:.1f} s CPU; compile_core: {total_cpu:.1f} s CPU, "
          f"{total_wall:.1f} s wall", file=sys.stderr)
    print(f"{'kernel':45s} {'signatures':>10s} {'inclusive [s]':>14s} {'exclusive [s]':>14s}")
    for who in sorted(exclusive, key=exclusive.get, reverse=True):
        print(f"{who:45s} {len(signatures[who]):10d} {inclusive[who]:14.2f} {exclusive[who]:14.2f}")
    several = {who: sigs for who, sigs in signatures.items() if len(sigs) > 1}
    if several and "--signatures" in sys.argv:
        print("\nkernels compiled for several signatures:")
        for who, sigs in several.items():
            print(f"  {who}:")
            for args in sigs:
                print(f"    {args}")
    rest = total_wall - sum(exclusive.values())
    print(f"{'(outside dispatchers: the C step, Python)':45s} {'':10s} {'':14s} {rest:14.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
