"""The FMU's ``documentation/index.html``: every variable of its model description with
its unit, the fmpy example runs as written, and fmpy's cross-check finds the page."""

import html
import re
import shutil
import subprocess
import sys
import zipfile
from html.parser import HTMLParser
from xml.etree import ElementTree as ET

import pytest

PAGE = "documentation/index.html"


class Rows(HTMLParser):
    """The cells (their text) of every table row with an id, by id; and the text of
    every ``<pre>`` block."""

    def __init__(self):
        super().__init__()
        self.rows, self.pre = {}, []
        self._row = self._cell = self._pre = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "tr" and "id" in attrs:
            self._row = self.rows.setdefault(attrs["id"], [])
        elif tag == "td" and self._row is not None:
            self._cell = []
        elif tag == "pre":
            self._pre = []

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self._row.append("".join(self._cell))
            self._cell = None
        elif tag == "tr":
            self._row = None
        elif tag == "pre":
            self.pre.append("".join(self._pre))
            self._pre = None

    def handle_data(self, data):
        for part in (self._cell, self._pre):
            if part is not None:
                part.append(data)


def read(fmu):
    with zipfile.ZipFile(fmu) as z:
        return z.read(PAGE).decode("utf-8"), ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("which", ["fmu", "wind_fmu"])
def test_the_page_lists_every_variable_with_its_unit(which, request):
    """One row per ScalarVariable, in the model description's order, with its value
    reference, type, causality, variability, unit, start value and description as
    modelDescription.xml has them."""
    page, xml = read(request.getfixturevalue(which))
    parser = Rows()
    parser.feed(page)
    variables = xml.find("ModelVariables")
    assert len(variables) == len(parser.rows) > 0
    assert list(parser.rows) == [f"var-{v.get('name')}" for v in variables]
    for v in variables:
        (typed,) = list(v)
        vr, name, kind, causality, variability, unit, start, description, *_ = \
            parser.rows[f"var-{v.get('name')}"]
        assert (vr, name, kind, causality, variability) == (
            v.get("valueReference"), v.get("name"), typed.tag, v.get("causality"),
            v.get("variability"))
        assert unit == (typed.get("unit") or "")
        assert start == (typed.get("start") or "")
        assert description == v.get("description")
    assert xml.get("guid") in page
    if which == "fmu":
        assert "a finite number > 0 [kg]" in parser.rows["var-capsule.mass"][-1]
        units = {u.get("name") for u in xml.find("UnitDefinitions")}
        assert all(f"<code>{html.escape(u)}</code>" in page for u in units)


def test_the_pages_fmpy_example_runs(fmu, tmp_path):
    """The page's fmpy call, run as written beside the FMU, prints the final value of
    the first output."""
    page, _ = read(fmu)
    parser = Rows()
    parser.feed(page)
    (example,) = [code for code in parser.pre if "fmpy.simulate_fmu" in code]
    shutil.copy2(fmu, tmp_path / fmu.name)
    run = subprocess.run([sys.executable, "-c", example], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert float(run.stdout) > 0     # the capsule's altitude [m] after the default 100 s


def cross_check_doc_cell(fmu, folder) -> str:
    """The "Doc" cell fmpy's cross-check writes for ``fmu`` (laid out as the FMI
    cross-check repository wants it), as HTML."""
    from fmpy.cross_check.cross_check import cross_check
    model = folder / "2.0" / "cs" / "linux64" / "parafmu" / "0.1.0" / "CapsuleParachutes"
    model.mkdir(parents=True)
    shutil.copy2(fmu, model / "CapsuleParachutes.fmu")
    report = folder / "report.html"
    cross_check(fmus_dir=str(folder), report=str(report), result_dir=None,
                simulate=None, tool_name="fmpy", tool_version="test", skip=lambda _: False,
                readme=None)
    cells = re.findall(r'<td class="status">(.*?)</td>', report.read_text())
    (doc,) = [c for c in cells if "documentation/" in c or "available" in c]
    return doc


def test_fmpy_cross_check_finds_the_documentation(fmu, tmp_path):
    """fmpy's cross-check marks the page "available"; the same FMU without it "n/a,
    documentation/index.html is missing" (what it noted before)."""
    doc = cross_check_doc_cell(fmu, tmp_path / "with")
    assert "available" in doc and "missing" not in doc
    bare = tmp_path / "CapsuleParachutes.fmu"
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(bare, "w") as zout:
        for item in zin.infolist():
            if not item.filename.startswith("documentation/"):
                zout.writestr(item, zin.read(item))
    assert "documentation/index.html is missing" in cross_check_doc_cell(bare, tmp_path / "bare")
