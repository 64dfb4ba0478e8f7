"""The documentation's code blocks run as written, and its links lead somewhere.

Every ```bash and ```python block of README.md and of each page in docs/ runs, in the
page's order, in a temporary folder of the page's own holding the repository's
``cases/``, ``benchmarks/`` and ``identify/`` (the paths the pages use, relative to the
repository's root): python blocks with this venv's Python, bash blocks with ``bash -e``
and the ``.venv/bin/`` commands resolved to this venv's. A block whose fence is
preceded by a line ``<!-- readme-test: not run (why) -->`` is left out: the two
fresh-clone commands (they make a venv and need root), the minutes-long benchmarks,
the tests themselves, a cluster's scheduler and workers. Each block must exit 0; what
a block writes later blocks of its page use (``dist/CapsuleParachutes.fmu``), and the
first block that fails stops the page's test with its output.

The Quick start's commands are each one line of at most 120 characters, and the test
command is the one ``.ci/run`` runs. Every relative link and image of the pages names
a file of the repository, and every ``#anchor`` a heading of its page.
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
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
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
    assert languages.count("python") >= 1 and languages.count("bash") >= 5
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


def _name(page: Path) -> str:
    return str(page.relative_to(ROOT))


def runnable(page: Path) -> list[tuple[int, str, str]]:
    """``(line, language, code)`` of the blocks of ``page`` that run."""
    return [(line, language, code) for line, language, code, run in code_blocks(page.read_text())
            if run and language in ("bash", "python")]


def test_the_pages_have_blocks_that_run():
    """The README's tour and the topic pages' examples run (the extraction itself)."""
    counts = {_name(page): len(runnable(page)) for page in PAGES}
    assert counts["README.md"] >= 6
    for name in ("docs/fmu.md", "docs/analysis.md", "docs/identification.md",
                 "docs/montecarlo.md", "docs/design.md"):
        assert counts[name] >= 1, name


def run_page(page: Path, folder: Path) -> str | None:
    """Run ``page``'s blocks in order in ``folder``; None, or what the first failing
    block printed."""
    bindir = Path(sys.executable).parent
    for name in ("cases", "benchmarks", "identify"):
        (folder / name).symlink_to(ROOT / name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    for line, language, code in runnable(page):
        if language == "bash":
            code = code.replace(".venv/bin/", f"{bindir}/")
            command = ["bash", "-e", "-c", code]
        else:
            command = [sys.executable, "-c", code]
        done = subprocess.run(command, cwd=folder, env=env, capture_output=True, text=True,
                              timeout=900)
        if done.returncode != 0:
            return (f"{_name(page)} line {line} ({language}) exited {done.returncode}:\n"
                    f"{code}\n--- stdout\n{done.stdout[-3000:]}\n--- stderr\n"
                    f"{done.stderr[-3000:]}")
    return None


@pytest.fixture(scope="module")
def page_runs(request, tmp_path_factory) -> dict:
    """Every page this session tests, run two at a time (a page's blocks in order, in a
    folder of its own): the blocks mostly wait on child processes, and the tests run
    one at a time on a 2-core machine."""
    from concurrent.futures import ThreadPoolExecutor

    pages = {item.callspec.params["page"] for item in request.session.items
             if getattr(item, "originalname", None) == "test_blocks_run"}
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {page: pool.submit(run_page, page,
                                     tmp_path_factory.mktemp(_name(page).replace("/", "-")))
                   for page in sorted(pages)}
        return {page: future.result() for page, future in futures.items()}


@pytest.mark.slow
@pytest.mark.fmu
@pytest.mark.masters
@pytest.mark.parametrize("page", [p for p in PAGES if runnable(p)], ids=_name)
def test_blocks_run(page, page_runs):
    failure = page_runs[page]
    assert failure is None, failure


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _prose(text: str) -> list[str]:
    """The lines of ``text`` outside fenced blocks."""
    lines, inside = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            inside = not inside
        elif not inside:
            lines.append(line)
    return lines


def anchors(page: Path) -> set[str]:
    """The anchors of ``page``'s headings, as GitHub makes them."""
    return {re.sub(r"[^\w\- ]", "", line.lstrip("#").strip().lower()).replace(" ", "-")
            for line in _prose(page.read_text()) if re.match(r"#{1,6} ", line)}


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_links_lead_somewhere(page):
    for line in _prose(page.read_text()):
        for target in LINK.findall(line):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            linked = (page.parent / path).resolve() if path else page
            assert linked.exists(), f"{_name(page)}: {target}: no such file"
            if anchor:
                assert anchor in anchors(linked), f"{_name(page)}: {target}: no such heading"
