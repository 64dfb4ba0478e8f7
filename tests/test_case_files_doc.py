"""docs/case-files.md: current with the parameter declarations, every key listed, and
its example a case file that loads."""

import math
import re
import runpy
from pathlib import Path

import pytest

from parafmu.model import cases
from parafmu.model.cases import load_case
from parafmu.model.parameters import GROUPS, TABLES, ChuteParameters, canopy_air_volume

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGE = (DOCS / "case-files.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("begin, end, body", [("BEGIN", "END", "markdown"),
                                              ("TYPICAL_BEGIN", "TYPICAL_END", "typical_markdown")])
def test_generated_tables_are_current(begin, end, body):
    generator = runpy.run_path(str(DOCS / "case_keys.py"), run_name="case_keys")
    begin, end = generator[begin], generator[end]
    block = PAGE[PAGE.index(begin) + len(begin):PAGE.index(end)]
    assert block == "\n" + generator[body](), "run: python docs/case_keys.py"


def test_typical_air_volumes():
    """The typical-value table's air volumes: (pi/12) D_p^3 with D_p = 0.65 D0 for a
    116 ft main, about 3,200 m3 (3,178 m3), and the added volumes' factors."""
    section = _section("## Typical values")
    d0 = 116 * 0.3048
    assert canopy_air_volume(d0) == pytest.approx(math.pi / 12 * (0.65 * d0) ** 3, rel=1e-15)
    assert "| `enclosed_volume` | (π/12)·D_p³" in section and "| 3,200 m3 = 110,000 ft3 |" in section
    assert "k_A 0.5 to 1.5" in section and "| 1,600 to 4,800 m3" in section
    assert "k_N 0.2 to 1" in section and "| 640 to 3,200 m3" in section


def _section(title: str) -> str:
    """The page's text from the heading ``title`` to the next heading."""
    start = PAGE.index(title)
    rest = PAGE[start + len(title):]
    following = re.search(r"\n#{2,4} ", rest)
    return rest[:following.start()] if following else rest


@pytest.mark.parametrize("prefix, cls", [("chute", ChuteParameters), *GROUPS.items()])
def test_every_parameter_key_is_listed_in_its_section(prefix, cls):
    title = "#### `[chute], [chute.<i>]`" if prefix == "chute" else f"#### `[{prefix}]`"
    section = _section(title)
    keys = [name for name, _, _ in cls.declared()]
    keys += [t.split(".")[1] for t in TABLES if t.startswith(prefix + ".")]
    for key in keys:
        assert f"| `{key}` |" in section, (prefix, key)


@pytest.mark.parametrize("title, keys", [
    ("### `[meta]` (required)", cases._META_KEYS),
    ("### `[system]`", {"chutes"}),
    ("### `[run]` (required)", cases._RUN_KEYS),
    ("### `[reference]`", cases._REFERENCE_KEYS),
    ("### `[expected.<name>]`", cases._EXPECTED_KEYS),
])
def test_every_other_key_is_listed(title, keys):
    section = _section(title)
    for key in keys:
        assert f"| `{key}` |" in section, (title, key)


def test_the_example_loads(tmp_path):
    (example,) = re.findall(r"## An example\n\n```toml\n(.*?)```", PAGE, re.S)
    path = tmp_path / "example.toml"
    path.write_text(example)
    case = load_case(path)
    ft, lb = 0.3048, 0.45359237
    c1, c2 = case.params.chutes
    assert c1.reference_area == pytest.approx(math.pi * (116 * ft) ** 2 / 4, rel=1e-15)
    assert c1.CN_alpha == 0.85 and c2.init_azimuth == pytest.approx(math.pi, rel=1e-15)
    assert case.params.capsule.mass == pytest.approx(20862.9 * lb, rel=1e-15)
    assert case.params.windfield.shear_n == pytest.approx(10 * ft, rel=1e-15)
    assert (case.stop_time, case.step, case.params.init.equilibrium) == (60.0, 0.05, True)
