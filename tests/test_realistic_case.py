"""The realistic reference system (cases/case12_three_mains_reefed.toml) through the
FMU: no closed form for the whole run, but laws it must obey, and the report's
figures of it from their definitions."""

import math

import numpy as np
import pytest

from parafmu.app.figures import cluster_swing, figure
from parafmu.app.runner import run_case_fmu
from parafmu.model.report_units import LBF

from conftest import case


@pytest.fixture(scope="module")
def run(fmu_factory):
    c = case("case12")
    return c, run_case_fmu(c, fmu_factory(3))


def test_under_the_full_canopies_their_drag_carries_the_weight(run):
    """At the end (steady, the canopies at their trim angle, where C_N = 0) the weight
    equals the drag's vertical part, Σ q_i·C_A·S0·cos φ_i (φ the riser angle), to 0.1 %."""
    c, r = run
    p = c.params
    lift = sum(r[f"chute[{i}].q"][-1] * ch.CA * ch.reference_area * math.cos(r[f"chute[{i}].flyout"][-1])
               for i, ch in enumerate(p.chutes, start=1))
    assert lift == pytest.approx(p.total_mass * p.environment.gravity, rel=1e-3)
    assert all(r[f"chute[{i}].stage"][-1] == 3 for i in (1, 2, 3))


def test_the_stages_follow_the_schedule_and_the_peaks_are_per_stage(run):
    c, r = run
    t, stage = r["time"], r["chute[1].stage"]
    # line stretch at 0, disreefs 10 s and 16 s after it (reef<k>_disreef)
    assert t[np.argmax(stage == 2)] == pytest.approx(10.0 + c.step)
    assert t[np.argmax(stage == 3)] == pytest.approx(16.0 + c.step)
    for k in (1, 2, 3):
        value, unit = figure(f"peak_tension_stage{k}", r, c.params)
        in_stage = [r[f"chute[{i}].tension"][r[f"chute[{i}].stage"] == k].max() for i in (1, 2, 3)]
        assert unit == "N" and value == max(in_stage)
    # the opening shock of the first reefed stage is the largest: more than twice the
    # steady tension, and the running peak output holds it
    steady = r["chute[1].tension"][-1]
    assert figure("peak_tension_stage1", r, c.params)[0] > 2 * steady > 2 * 5000 * LBF
    assert r["chute[1].peak_tension"][-1] >= figure("peak_tension_stage1", r, c.params)[0] / 1.05


def test_the_swing_period_is_the_pendulum_of_the_cluster(run):
    """Under the full canopies the cluster swings with a period near 2π·√(L_eff/g), L_eff
    between the riser length and the capsule-to-centroid distance plus the canopies'
    share (the light-canopy pendulum of the physical aerodynamics)."""
    c, r = run
    period = figure("swing_period_full", r, c.params)[0]
    length = c.params.chutes[0].riser_length
    g = c.params.environment.gravity
    assert 0.8 * 2 * math.pi * math.sqrt(length / g) < period < 1.5 * 2 * math.pi * math.sqrt(length / g)
    assert np.max(np.abs(cluster_swing(r)[r["time"] > 100.0])) < np.max(np.abs(cluster_swing(r)))
