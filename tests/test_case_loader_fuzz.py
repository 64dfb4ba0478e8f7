"""Case files that are wrong in any way load or raise CaseError, and never hang.

Seeded random mutations of every shipped case file (byte flips, truncation, key
deletions and renames, values swapped for other types, strings and units, deep
nesting); each load must either return a case or raise :class:`CaseError` naming the
file; a watchdog interrupts a load that runs away (``9**9**9 ft`` evaluated, say).
How fast the loads are is ``benchmarks/case_loader_bench.py``'s (the same mutations).
"""

import random
import re

import pytest

from parafmu.model.cases import CaseError, case_files, load_case

from conftest import CASES, Hung, watchdog

#: Mutations per shipped file.
PER_FILE = 30

VALUES = [
    "true", "false", "0", "-1", "1e400", "-1e400", "nan", "inf", "-0.0", "3.5",
    "123456789012345678901234567890", "1" + "0" * 400, "1979-05-27", "07:32:00",
    "[1, 2]", "[[1, 2], [3]]", "[]", "{a = 1}", "{}", '["1 ft"]', '[["0 ft", "1 ft/s"]]',
    '"9**9**9 ft"', '"9**9**9"', '"√2 ft"', '"328 £"', '"lb"', '"12 deg"', '"1e400 ft"',
    '"1e-400 ft"', '"nan kg"', '"inf ft"', '""', '" "', '"ft"', '"1 ft/s**2"',
    '"1 slug/ft^3"', '"3 lbf"', '"2 ft**99"', '"2 ft^-9"', '"(1 ft"', '"1 ft)"',
    '"1 deg**2"', '"0x10 ft"', '"1 ft ft"', '"1e308 mi"', '"1 degC"', '"5 percent"',
    '"1 ft²"', '"1 m2"', '"-1 s"', '"0 s"', '"1e9 s"', '"1e-9 s"', '"constant"',
    '"us1976"', '"rigid"', '"1 " "ft"', '"1 / / ft"', '"1 ft/"', '"1 *ft"', '"__import__"',
    '"1 ' + "ft*" * 50 + 'ft"', '"' + "9" * 300 + ' ft"', '"' + "x" * 5000 + '"',
    "[" * 2000 + "]" * 2000, "[" * 200 + "1" + "]" * 200, "{a = " * 300 + "1" + "}" * 300,
]
UNITS = ["ft", "lb", "lbf", "slug", "psf", "fps", "deg", "rad", "s", "kg", "m", "ft**2",
         "slug/ft**3", "deg/s", "1/ft", "ft/s", "N", "Pa", "xyz", "°", "1/deg", "kt", ""]
KEYS = ["mass", "area", "D0", "CA", "h", "v_d", "model", "equilibrium", "table", "profile",
        "stop_time", "step", "id", "chutes", "kind", "value", "tolerance", "aera", "1", "x y"]


def _assignment_lines(lines):
    return [k for k, line in enumerate(lines) if re.match(r"\s*[A-Za-z0-9_]+\s*=", line)]


def _random_value(rng):
    choice = rng.random()
    if choice < 0.55:
        return rng.choice(VALUES)
    if choice < 0.8:
        number = rng.choice(["1", "-3.5", "1e5", "0", "2.5e-3", "7", "1e300"])
        return f'"{number} {rng.choice(UNITS)}"'
    text = "".join(rng.choice("abc 0123456789.*/^+-e°²√£\"\\'[]{}=#\n\t") for _ in
                   range(rng.randint(0, 12)))
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def mutate(data: bytes, rng: random.Random) -> bytes:
    """One random mutation of a case file's bytes."""
    kind = rng.choice(["flip", "truncate", "delete", "rename", "swap", "swap", "swap",
                       "header", "nest"])
    if kind == "flip":
        out = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            out[rng.randrange(len(out))] = rng.randrange(256)
        return bytes(out)
    if kind == "truncate":
        return data[:rng.randrange(len(data))]
    lines = data.decode("utf-8").split("\n")
    assignments = _assignment_lines(lines)
    k = rng.choice(assignments)
    key, _, value = lines[k].partition("=")
    if kind == "delete":
        del lines[k]
    elif kind == "rename":
        lines[k] = f"{rng.choice(KEYS)} ={value}"
    elif kind in ("swap", "nest"):
        lines[k] = f"{key}= {_random_value(rng) if kind == 'swap' else '[' * 5000}"
    else:   # a table header renamed, repeated or turned into an array of tables
        headers = [j for j, line in enumerate(lines) if line.startswith("[")]
        j = rng.choice(headers)
        lines[j] = rng.choice([lines[j].replace("[", "[[").replace("]", "]]"), "[chute.7]",
                               "[meta.x]", lines[j] + "\n" + lines[j], "[run]", "[chute.1.2]"])
    return "\n".join(lines).encode("utf-8")


def mutations(rng: random.Random, folder):
    """``(source, n, data)``: ``PER_FILE`` seeded mutations of each case file of
    ``folder``, in order."""
    for source in case_files(folder):
        original = source.read_bytes()
        for n in range(PER_FILE):
            yield source, n, mutate(original, rng)


def test_mutated_case_files_load_or_raise_case_error(tmp_path):
    outcomes = {"loaded": 0, "refused": 0}
    for source, n, data in mutations(random.Random(20240610), CASES):
        path = tmp_path / f"{source.stem}_{n}.toml"
        path.write_bytes(data)
        try:
            with watchdog(f"load_case({path.name})"):
                load_case(path)
            outcomes["loaded"] += 1
        except CaseError as exc:
            assert str(path) in str(exc), exc
            outcomes["refused"] += 1
        except (Exception, Hung) as exc:   # anything else is a loader bug: the input
            pytest.fail(f"{type(exc).__name__}: {exc}\n--- {path.name} ---\n"
                        f"{data[:2000]!r}")
    # the mutations exercise both outcomes, and mostly make the file wrong
    assert outcomes["loaded"] >= 10 and outcomes["refused"] >= outcomes["loaded"], outcomes
    assert sum(outcomes.values()) == PER_FILE * len(case_files(CASES))
