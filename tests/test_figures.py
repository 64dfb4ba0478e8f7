"""The report's figures and summary, built from synthetic histories (no FMU).

Checks what a reviewer needs from a figure: plain labels with units, no offset or
multiplier on any axis, an error panel (FMU − reference in the same unit, with the
accepted band) under every value panel, constant histories drawn constant, legends
off the data, long oscillations windowed; and that summary.md states units.
"""

import re
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from parafmu.app.labels import describe  # noqa: E402
from parafmu.app.panels import running_range, value_limits  # noqa: E402
from parafmu.app.report import comparison_figure, comparisons  # noqa: E402
from parafmu.app.summary import check_quotes, quote_figures, write_summary  # noqa: E402
from parafmu.model.cases import case_files, load_case  # noqa: E402

FT = 0.3048          # m per ft
DEG = np.pi / 180.0  # rad per deg
NAMES = ["capsule.v_d", "h", "chute[1].flyout"]


def _history(t, columns: dict):
    out = np.zeros(len(t), dtype=[("time", float)] + [(k, float) for k in columns])
    out["time"] = t
    for k, v in columns.items():
        out[k] = v
    return out


def _case(names, tolerance=1e-2, kind="terminal_descent"):
    reference = {"kind": kind, "compare": list(names), "metric": "magnitude"}
    if tolerance is not None:
        reference["tolerance"] = tolerance
    return SimpleNamespace(id="caseX", title="synthetic", meta={"appendix": "Z"},
                           reference=reference)


@pytest.fixture(scope="module")
def steady():
    """Constant descent rate 10.4 m/s with 1e-9 noise, FMU 0.1 ft/s above the
    reference; altitude falling; flyout constant 15 deg."""
    t = np.linspace(0.0, 100.0, 1001)
    noise = 1e-9 * np.sin(7.0 * t)
    reference = {"capsule.v_d": np.full_like(t, 10.4) + noise, "h": 1500.0 - 10.4 * t,
                 "chute[1].flyout": np.full_like(t, 15 * DEG)}
    result = _history(t, {"capsule.v_d": reference["capsule.v_d"] + 0.1 * FT,
                          "h": reference["h"] + 2e-9 * t,
                          "chute[1].flyout": reference["chute[1].flyout"] + 1e-10 * np.cos(t)})
    case = _case(NAMES)
    fig = comparison_figure("synthetic steady descent", t, comparisons(case, result, reference))
    fig.canvas.draw()
    yield fig
    plt.close(fig)


@pytest.fixture(scope="module")
def swinging():
    """A 2 s swing of 0.1 rad for 60 s (30 periods): no tolerance stated."""
    t = np.linspace(0.0, 60.0, 6001)
    swing = 0.1 * np.sin(np.pi * t)
    result = _history(t, {"swing_e": swing + 1e-7 * t, "chute[1].v_e": 3.0 + 0.0 * t})
    reference = {"swing_e": swing, "chute[1].v_e": 3.0 + 0.0 * t}
    case = _case(["swing_e", "chute[1].v_e"], tolerance=None)
    fig = comparison_figure("synthetic swing", t, comparisons(case, result, reference))
    fig.canvas.draw()
    yield fig
    plt.close(fig)


def _axes(fig):
    return [ax for sub in fig.subfigs for ax in sub.axes]


def _error_axes(fig):
    return [ax for ax in _axes(fig) if ax.get_ylabel().startswith("FMU − ref.")]


def _value_axes(fig):
    return [ax for ax in _axes(fig) if not ax.get_ylabel().startswith("FMU − ref.")]


def _texts(fig):
    """Every title, axis label and legend text of the figure."""
    texts = [fig.get_suptitle()] + [sub.get_suptitle() for sub in fig.subfigs]
    for ax in _axes(fig):
        texts += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
    texts += [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    return texts


@pytest.mark.parametrize("name", ["steady", "swinging"])
def test_no_axis_uses_an_offset_or_multiplier(name, request):
    fig = request.getfixturevalue(name)
    for ax in _axes(fig):
        assert ax.yaxis.get_major_formatter().get_offset() == ""
        assert ax.xaxis.get_major_formatter().get_offset() == ""
        assert not ax.yaxis.get_offset_text().get_text()


@pytest.mark.parametrize("name", ["steady", "swinging"])
def test_every_value_panel_has_an_error_panel_under_it(name, request):
    fig = request.getfixturevalue(name)
    values, errors = _value_axes(fig), _error_axes(fig)
    assert len(values) == len(errors) > 0
    for ax in values:   # window extents: pixels of the whole figure
        box = ax.get_window_extent()
        under = [e for e in errors if abs(e.get_window_extent().x0 - box.x0) < 0.5
                 and abs(e.get_window_extent().x1 - box.x1) < 0.5
                 and e.get_window_extent().y1 <= box.y0 + 0.5]
        assert under, ax.get_ylabel()
        below = max(under, key=lambda e: e.get_window_extent().y1)   # the nearest one
        assert box.y0 - below.get_window_extent().y1 < 0.2 * box.height   # directly under
        assert below.get_shared_x_axes().joined(ax, below)
        assert ax.get_ylabel().endswith("]") and below.get_ylabel().endswith(ax.get_ylabel()[ax.get_ylabel().rindex("["):])


def test_error_panel_is_fmu_minus_reference_in_report_units(steady):
    """The FMU runs 0.1 ft/s (0.03048 m/s) fast: the error line is 0.1 in ft/s."""
    sub = next(s for s in steady.subfigs if s.get_suptitle().startswith("capsule descent rate"))
    error_ax = next(ax for ax in sub.axes if ax.get_ylabel().startswith("FMU − ref."))
    assert "[ft/s]" in error_ax.get_ylabel()
    line = next(l for l in error_ax.get_lines() if l.get_label() == "FMU − reference")
    assert np.allclose(line.get_ydata(), 0.1, rtol=0, atol=1e-7)


def test_tolerance_band_is_tolerance_times_scale(steady):
    """Tolerance 1e-2 of the largest magnitude, 10.4 m/s: ±0.104 m/s = ±0.341207 ft/s."""
    sub = next(s for s in steady.subfigs if s.get_suptitle().startswith("capsule descent rate"))
    error_ax = next(ax for ax in sub.axes if ax.get_ylabel().startswith("FMU − ref."))
    spans = [p for p in error_ax.patches if p.get_label().startswith("accepted error")]
    assert len(spans) == 1
    lo, hi = _span_y(spans[0], error_ax)
    assert lo == pytest.approx(-0.104 / FT, rel=1e-9) and hi == pytest.approx(0.104 / FT, rel=1e-9)
    # the error (0.1 ft/s) reaches 5 % of the band: the whole band is in view
    assert error_ax.get_ylim()[1] >= 0.104 / FT


def _span_y(patch, ax):
    """Data y-range of an axhspan patch."""
    vertices = patch.get_transform().transform(patch.get_path().vertices)
    data = ax.transData.inverted().transform(vertices)
    return float(data[:, 1].min()), float(data[:, 1].max())


def test_no_band_without_a_stated_tolerance(swinging):
    for ax in _error_axes(swinging):
        assert not [p for p in ax.patches if p.get_label().startswith("accepted error")]


def test_constant_history_with_noise_looks_constant(steady):
    """10.4 m/s = 34.120735 ft/s with 1e-9 noise: the axis spans at least 0.1 % of it,
    and 15 deg constant spans at least 0.015 deg."""
    spans = {}
    for sub in [s for s in steady.subfigs if s.axes]:
        ax = next(a for a in sub.axes if not a.get_ylabel().startswith("FMU − ref."))
        lo, hi = ax.get_ylim()
        spans[sub.get_suptitle().split(" —")[0]] = (lo, hi)
    lo, hi = spans["capsule descent rate"]
    assert hi - lo >= 1e-3 * 10.4 / FT
    assert lo < 10.4 / FT < hi
    lo, hi = spans["canopy 1 flyout angle"]
    assert hi - lo >= 1e-3 * 15.0 and lo < 15.0 < hi


def test_titles_and_labels_use_plain_names_with_units(steady):
    texts = _texts(steady)
    for text in texts:
        for raw in NAMES + ["capsule.", "chute["]:
            found = re.search(rf"\b{re.escape(raw)}\b", text) if raw.isalpha() else raw in text
            assert not found, text
        assert not re.search(r"[a-z]\.[a-z]|\[\d", text), text   # no dotted name, no chute[1]
    titles = [sub.get_suptitle() for sub in steady.subfigs if sub.axes]
    assert {t.split(" —")[0] for t in titles} == {"capsule descent rate", "capsule altitude",
                                                    "canopy 1 flyout angle"}
    labels = {ax.get_ylabel().replace("\n", " ") for ax in _value_axes(steady)}
    assert labels == {"capsule descent rate [ft/s]", "capsule altitude [ft]",
                      "canopy 1 flyout angle [deg]"}
    for ax in _error_axes(steady):
        assert ax.get_xlabel() == "time [s]"


@pytest.mark.parametrize("name", ["steady", "swinging"])
def test_legend_is_outside_the_panels(name, request):
    fig = request.getfixturevalue(name)
    assert all(ax.get_legend() is None for ax in _axes(fig))
    assert len(fig.legends) == 1
    fig.canvas.draw()
    box = fig.legends[0].get_window_extent()
    for ax in _axes(fig):
        assert not box.overlaps(ax.get_window_extent()), ax.get_ylabel()


def test_long_oscillation_gets_whole_run_and_first_last_windows(swinging):
    """30 periods of 2 s: whole run (0–60 s), first 3 periods (0–6 s), last (54–60 s);
    the constant velocity keeps one panel over the whole run."""
    sub = next(s for s in swinging.subfigs if s.get_suptitle().startswith("canopy 1 swing angle"))
    values = [ax for ax in sub.axes if not ax.get_ylabel().startswith("FMU − ref.")]
    windows = {ax.get_title(): ax.get_xlim() for ax in values}
    assert set(windows) == {"whole run: range over one period", "first 3 periods", "last 3 periods"}
    assert windows["whole run: range over one period"] == pytest.approx((0.0, 60.0))
    assert windows["first 3 periods"] == pytest.approx((0.0, 6.0), abs=0.02)
    assert windows["last 3 periods"] == pytest.approx((54.0, 60.0), abs=0.02)
    other = next(s for s in swinging.subfigs if s.get_suptitle().startswith("canopy 1 East velocity"))
    assert len(other.axes) == 2
    assert other.axes[0].get_xlim() == pytest.approx((0.0, 60.0))


def test_running_range_of_a_sine():
    """sin(pi t) sampled at 0.01 s over one-period windows: range ±1, at the ends too."""
    t = np.arange(0.0, 20.0, 0.01)
    lo, hi = running_range(np.sin(np.pi * t), 200)
    assert np.allclose(lo, -1.0, atol=1e-3) and np.allclose(hi, 1.0, atol=1e-3)


def test_value_limits():
    assert value_limits(np.array([1.0, 2.0])) == pytest.approx((0.95, 2.05))
    lo, hi = value_limits(np.array([200.0, 200.0 + 1e-7]))
    assert (lo, hi) == pytest.approx((199.9, 200.1), abs=1e-6)   # 0.1 % of 200 about its middle


def test_label_table_covers_every_compared_output():
    for path in case_files():
        case = load_case(path)
        for name in case.reference.get("compare", []):
            q = describe(name)
            assert q.label and "." not in q.label and "[" not in q.label, name
    assert describe("capsule.v_d") == ("capsule descent rate", "m/s", "ft/s")
    assert describe("chute[2].tension") == ("riser 2 tension", "N", "lbf")
    assert describe("swing_n") == ("canopy 1 swing angle, North-Down plane", "rad", "deg")
    with pytest.raises(KeyError, match="capsule.v_x"):
        describe("capsule.v_x")


def test_shipped_notes_quote_known_figures():
    for path in case_files():
        check_quotes(load_case(path))


def test_quote_is_the_run_figure_and_a_bad_quote_is_named(tmp_path):
    """An orbit at 0.1 rad/s = 5.72958 deg/s."""
    t = np.linspace(0.0, 10.0, 101)
    result = _history(t, {"chute[1].azimuth": 0.1 * t})
    assert quote_figures("orbit {azimuth_rate:.3f deg/s}.", result, None) == "orbit 5.730 deg/s."
    case = SimpleNamespace(path=tmp_path / "c.toml", meta={"assumptions": ["{orbit_speed:.1f m/s}"]},
                           expected=())
    with pytest.raises(ValueError, match=r"c.toml: \[meta\] assumptions\[1\].*unknown figure 'orbit_speed'"):
        check_quotes(case)
    case = SimpleNamespace(path=tmp_path / "c.toml", meta={"assumptions": ["{azimuth_rate:.1f ft}"]},
                           expected=())
    with pytest.raises(ValueError, match="cannot show azimuth_rate"):
        check_quotes(case)


def test_summary_states_units(tmp_path):
    """case01 with an FMU 1 ft high throughout: error 1.00 ft, relative 1 ft / 5000 ft."""
    case = load_case(next(p for p in case_files() if p.name.startswith("case01")))
    t = np.linspace(0.0, 10.0, 11)
    reference = {"h": 5000 * FT - 10.0 * t, "capsule.v_d": np.full_like(t, 10.4),
                 "q": np.full_like(t, 57.4)}
    result = _history(t, {"h": reference["h"] + FT, "capsule.v_d": reference["capsule.v_d"],
                          "q": reference["q"]})
    row = {"case": case, "result": result, "reference": reference, "tolerance": 1e-4,
           "errors": {"h": FT / (5000 * FT), "capsule.v_d": 0.0, "q": 0.0}, "ok": True,
           "figures": [{"name": "q", "description": "terminal dynamic pressure",
                        "stated": "1.198 psf", "appendix": "", "note": "", "computed": 1.19837,
                        "unit": "psf", "tolerance": 0.0005, "ok": True}]}
    write_summary([row], tmp_path)
    text = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert ("| case01 | A | capsule altitude (`h`) | ft | 1.00e+00 | 5000 (largest magnitude) | "
            "2.00e-04 | 1e-04 | **FAIL** |") in text
    assert "| case01 | terminal dynamic pressure | psf | 1.198 | 1.19837 | ±0.0005 | ok | (same) |" in text
    assert "max rel. error [–]" in text and "tolerance [–]" in text


def test_error_basis_falls_back_to_the_magnitude_for_a_still_history():
    from parafmu.app.figures import error_basis
    assert error_basis(np.array([-1.0, 3.0, 1.0]), "amplitude") == (2.0, "half amplitude")
    assert error_basis(np.array([-1.0, 3.0, 1.0])) == (3.0, "largest magnitude")
    assert error_basis(np.full(5, 15.0), "amplitude") == (15.0, "largest magnitude")
