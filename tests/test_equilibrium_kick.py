"""``init.equilibrium`` with flyout / azimuth rates: start trimmed, then kick.

The canopies sit where the equilibrium puts them, and the given rates move them
about the capsule at ℓ·(φ̇·∂e/∂φ + χ̇·∂e/∂χ) of the solved direction, the centre of
mass still at ``init.v_*``. The expectations are the geometry, by hand.
"""

import math

import numpy as np
import pytest

from parafmu.model.cases import load_case
from parafmu.model.initial import initial_state

from conftest import CASES

FT, LB = 0.3048, 0.45359237


def with_lines(tmp_path, name, replacements, extra=""):
    text = (CASES / name).read_text()
    for old, new in replacements:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text + extra)
    return load_case(path).params


def test_a_vertical_equilibrium_kicked_toward_the_given_azimuth(tmp_path):
    # case 1: terminal descent on rigid 150 ft risers, both canopies vertical
    params = with_lines(tmp_path, "case01_constant_density.toml", [
        ('CA = 0.85', 'CA = 0.85\n[chute.1]\ninit_flyout_rate = "0.1 rad/s"\n'
                      'init_azimuth = "90 deg"\n[chute.2]\ninit_azimuth_rate = "5 deg/s"')])
    x = initial_state(params)
    length, v_d = 150 * FT, 34.192733 * FT
    m_canopy, total = 328.087 * LB, (20862.9 + 2 * 328.087) * LB
    kick = np.array([0.0, 0.1 * length, 0.0])        # ℓ φ̇ toward East (azimuth 90°)
    capsule_v = np.array([0.0, 0.0, v_d]) - m_canopy * kick / total
    assert x[0:3] == pytest.approx([0.0, 0.0, -5000 * FT], abs=1e-12)
    assert x[3:6] == pytest.approx(capsule_v, abs=1e-9)
    for i, w in ((1, kick), (2, np.zeros(3))):       # at a vertical riser χ̇ moves nothing
        b = 6 * i
        assert x[b:b + 3] - x[0:3] == pytest.approx([0.0, 0.0, -length], abs=1e-9)
        assert x[b + 3:b + 6] - x[3:6] == pytest.approx(w, abs=1e-9)


def test_a_flyout_equilibrium_kicked_along_its_own_flyout(tmp_path):
    # case 7 started in its equilibrium (about 15° of flyout, canopies North and South)
    trimmed = with_lines(tmp_path, "case07_flyout.toml",
                         [('v_d = "34.79 ft/s"', 'v_d = "34.79 ft/s"\nequilibrium = true')])
    kicked = with_lines(tmp_path, "case07_flyout.toml", [
        ('v_d = "34.79 ft/s"', 'v_d = "34.79 ft/s"\nequilibrium = true'),
        ('init_azimuth = "0 deg"', 'init_azimuth = "0 deg"\ninit_flyout_rate = "0.05 rad/s"\n'
                                   'init_azimuth_rate = "2 deg/s"')])
    x0, x = initial_state(trimmed), initial_state(kicked)
    assert x0[9:12] - x0[3:6] == pytest.approx(np.zeros(3), abs=1e-12)   # at rest relative
    positions = np.r_[x[0:3], x[6:9], x[12:15]]
    assert positions == pytest.approx(np.r_[x0[0:3], x0[6:9], x0[12:15]], abs=1e-12)
    d = x[6:9] - x[0:3]                                # canopy 1 from the capsule
    length = np.linalg.norm(d)
    flyout = math.atan2(math.hypot(d[0], d[1]), -d[2])
    azimuth = math.atan2(d[1], d[0])
    assert math.degrees(flyout) == pytest.approx(14.98, abs=0.01)   # the appendix's phi0
    assert abs(azimuth) < 1e-9                                       # North
    rate, spin = 0.05, math.radians(2)
    outward = np.array([math.cos(flyout) * math.cos(azimuth),
                        math.cos(flyout) * math.sin(azimuth), math.sin(flyout)])
    around = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0]) * math.sin(flyout)
    w = x[9:12] - x[3:6]
    assert w == pytest.approx(length * (rate * outward + spin * around), abs=1e-9)
    assert x[15:18] - x[3:6] == pytest.approx(np.zeros(3), abs=1e-12)  # canopy 2 not kicked
    masses = np.array([20862.9, 328.087, 328.087]) * LB
    v_cm = (masses[0] * x[3:6] + masses[1] * x[9:12] + masses[2] * x[15:18]) / masses.sum()
    assert v_cm == pytest.approx([0.0, 0.0, 34.79 * FT], abs=1e-12)
