"""Benchmark: how long loading a wrong case file takes (the bar: 1 s each).

The files of the tests, each loaded ``--repeat`` times (best kept): the seeded
mutations of ``tests/test_case_loader_fuzz.py`` (30 of each shipped case file: byte
flips, truncations, renamed keys, values of other types, units of other sizes, deep
nesting) and the issues' reproductions of ``tests/test_case_loader.py``
(``REPRODUCTIONS``: huge numbers, odd units, nesting 3000 deep), against the shipped
files themselves loaded in the same process as the baseline. Prints, for each group,
the count, the median and the slowest (its file and outcome) with their ratios to the
median load of a shipped file; then the bar: every one loads or is refused in under
1 s (the tests only guard against hangs, with a 30 s watchdog).

    .venv/bin/python benchmarks/case_loader_bench.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import importlib.util
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

from parafmu.model.cases import CaseError, case_files, load_case

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"
#: the slowest load of a mutated file may take [s]
BAR_S = 1.0


def _test_module(name: str):
    """``tests/<name>.py`` (it imports conftest from tests/)."""
    if str(ROOT / "tests") not in sys.path:
        sys.path.insert(0, str(ROOT / "tests"))
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "tests" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def best_load(path: Path, repeat: int) -> tuple[float, str]:
    """The best of ``repeat`` loads of ``path`` [s], and its outcome."""
    best, outcome = float("inf"), ""
    for _ in range(repeat):
        begin = time.perf_counter()
        try:
            load_case(path)
            outcome = "loaded"
        except CaseError:
            outcome = "refused"
        best = min(best, time.perf_counter() - begin)
    return best, outcome


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="loads of each file (best kept)")
    args = parser.parse_args(argv)
    fuzz, loader = _test_module("test_case_loader_fuzz"), _test_module("test_case_loader")
    shipped = [best_load(path, args.repeat)[0] for path in case_files(CASES)]
    baseline = statistics.median(shipped)
    print(f"shipped case files: {len(shipped)}, median load {1e3 * baseline:.2f} ms "
          f"(the baseline)")
    slowest = 0.0
    with tempfile.TemporaryDirectory(prefix="parafmu-case-bench-") as tmp:
        groups = {"mutated files": [], "issue reproductions": []}
        for source, n, data in fuzz.mutations(random.Random(20240610), CASES):
            path = Path(tmp) / f"{source.stem}_{n}.toml"
            path.write_bytes(data)
            groups["mutated files"].append((*best_load(path, args.repeat), path.name))
        for k, (text, _) in enumerate(loader.REPRODUCTIONS):
            folder = Path(tmp) / f"reproduction_{k + 1}"
            folder.mkdir()
            path = loader.write(folder, text)
            groups["issue reproductions"].append((*best_load(path, args.repeat),
                                                  f"reproduction {k + 1}"))
        for group, times in groups.items():
            worst, outcome, name = max(times)
            median = statistics.median(t for t, _, _ in times)
            print(f"{group}: {len(times)}, median {1e3 * median:.2f} ms "
                  f"({median / baseline:.2f} x the baseline); slowest {name} ({outcome}) "
                  f"{1e3 * worst:.2f} ms ({worst / baseline:.1f} x the baseline)")
            slowest = max(slowest, worst)
    met = slowest < BAR_S
    print(f"bar: every load under {BAR_S:g} s -> {'met' if met else 'NOT met'} "
          f"(slowest / bar {slowest / BAR_S:.3f})")
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
