"""The README's code blocks run as written.

Every ```bash and ```python block of README.md runs, in the README's order, in one
temporary folder holding the repository's ``cases/``, ``benchmarks/`` and ``identify/`` (the paths
the README uses, relative to the repository's root): python blocks with this venv's
Python, bash blocks with ``bash -e`` and the ``.venv/bin/`` commands resolved to this
venv's. A block whose fence is preceded by a line ``<!-- readme-test: not run (why) -->``
is left out: the two fresh-clone commands (they make a venv and need root) and the
minutes-long benchmarks. Each block must exit 0; what a block writes later blocks use
(``dist/CapsuleParachutes.fmu``), and the first block that fails stops the test with
its output.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
NOT_RUN = re.compile(r"<!--\s*readme-test:\s*not run\b.*-->")
FENCE = re.compile(r"^```(\w*)\s*$")


def code_blocks(text: str) -> list[tuple[int, str, str, bool]]:
    """``(line, language, code, run)`` for every fenced block of ``text``."""
    blocks, lines, k = [], text.splitlines(), 0
    while k < len(lines):
        opening = FENCE.match(lines[k])
        if not opening:
            k += 1
            continue
        end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
        previous = next((lines[j] for j in range(k - 1, -1, -1) if lines[j].strip()), "")
        blocks.append((k + 1, opening.group(1), "\n".join(lines[k + 1:end]) + "\n",
                       not NOT_RUN.search(previous)))
        k = end + 1
    return blocks


def test_code_blocks_are_found():
    """The extraction itself: the README's blocks, and which are left out."""
    blocks = code_blocks(README.read_text())
    languages = [language for _, language, _, _ in blocks]
    assert languages.count("python") >= 2 and languages.count("bash") >= 4
    left_out = [code for _, _, code, run in blocks if not run]
    assert any("scripts/setup.sh && .venv/bin/python -m pytest -q" in code
               for code in left_out), "the fresh-clone commands are left out"
    assert all(run for _, language, _, run in blocks if language == "python")


def quick_start() -> list[str]:
    """The Quick start's commands: the lines of the first block under its heading."""
    text = README.read_text()
    section = text[text.index("## Quick start"):]
    (_, _, code, _), *_ = code_blocks(section)
    return [line for line in code.splitlines() if line.strip()]


def test_quick_start():
    """Two commands, each readable on one line, both setting up through the script, and
    the test command is the one CI runs, verbatim."""
    commands = quick_start()
    assert len(commands) == 2
    for command in commands:
        assert len(command) <= 120, command
        assert command.startswith("scripts/setup.sh && "), command
    (test_command,) = [c for c in commands if "pytest" in c]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_command in ci, ".ci/run runs the README's test command"
    assert 'cd "$(dirname "$0")/.."' in ci
    setup = ROOT / "scripts" / "setup.sh"
    assert os.access(setup, os.X_OK) and "set -euo pipefail" in setup.read_text()


@pytest.mark.slow
@pytest.mark.fmu
@pytest.mark.masters
def test_readme_blocks_run(tmp_path):
    bindir = Path(sys.executable).parent
    for name in ("cases", "benchmarks", "identify"):
        (tmp_path / name).symlink_to(ROOT / name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    ran = 0
    for line, language, code, run in code_blocks(README.read_text()):
        if not run or language not in ("bash", "python"):
            continue
        if language == "bash":
            code = code.replace(".venv/bin/", f"{bindir}/")
            command = ["bash", "-e", "-c", code]
        else:
            command = [sys.executable, "-c", code]
        done = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=900)
        assert done.returncode == 0, (
            f"README.md line {line} ({language}) exited {done.returncode}:\n{code}\n"
            f"--- stdout\n{done.stdout[-3000:]}\n--- stderr\n{done.stderr[-3000:]}")
        ran += 1
    assert ran >= 6
