"""The elastic riser's opening-load overshoot against the dynamic load factor.

Closed form (written here): a spring-mass, mass mu and stiffness k, under a load ramped
from 0 to P over t_r and then held, has the largest spring force over P

    DLF = 1 + |sin(pi t_r/T)| / (pi t_r/T),   T = 2 pi sqrt(mu/k).

The model's set-up (``app/opening_overshoot.py``): gravity 0, a prescribed drag (q fixed,
the geometric angle definition: along the riser whatever the motion) ramped by the
inflation law with n = 1, an undamped riser between a capsule m0 and a canopy m_c, which
is that spring-mass with mu = m0 m_c/(m0 + m_c) and P = (m0/M) D_f, the locked system's
tension. The reference itself is checked against an integration of mu s'' + k s = P(t)
(scipy, rtol 1e-12).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from parafmu.app import opening_overshoot as study


def load_factor(ratio):
    x = math.pi * ratio
    return 1.0 + abs(math.sin(x)) / x


def test_the_closed_form_is_the_spring_mass_response():
    """The DLF against mu s'' + k s = P min(t/t_r, 1) integrated (mu = k = P = 1)."""
    for ratio in (0.2, 0.7, 1.3, 2.5):
        period = 2 * math.pi
        t_r = ratio * period
        solution = solve_ivp(lambda t, y: [y[1], min(t / t_r, 1.0) - y[0]],
                             (0.0, t_r + 1.5 * period), [0.0, 0.0], rtol=1e-12, atol=1e-14,
                             max_step=period / 200, dense_output=True)
        t = np.linspace(0.0, t_r + 1.5 * period, 200001)
        assert solution.sol(t)[0].max() == pytest.approx(load_factor(ratio), rel=1e-6)


@pytest.mark.parametrize("ratio", [0.1, 0.5, 1.0, 1.3, 2.5])
def test_overshoot_with_a_prescribed_ramp_is_the_dynamic_load_factor(ratio):
    # the peak is sampled at the substeps, h = min(t_f, T)/STEPS: within (2 pi h/T)^2/8
    # of the continuous maximum (measured below 1e-10)
    sampling = (2 * math.pi * min(1.0, ratio) / study.STEPS) ** 2 / 8
    assert study.overshoot(ratio, 0.0) == pytest.approx(load_factor(ratio),
                                                        rel=sampling + 1e-9)


def test_the_study_writes_its_table_and_figure(tmp_path):
    ratios, ballistics = (0.5, 2.0), (0.0, 1.0)
    table = study.study(ratios, ballistics, progress=lambda _: None)
    paths = study.write(tmp_path, ratios, ballistics, table)
    assert [p.name for p in paths] == ["overshoot.csv", "overshoot.md", "overshoot.png"]
    rows = np.loadtxt(paths[0], delimiter=",", skiprows=1)
    assert rows.shape == (2, 4) and np.allclose(rows[:, 0], ratios)
    assert np.allclose(rows[:, 1], [load_factor(r) for r in ratios], rtol=1e-6)
    assert np.allclose(rows[:, 3], rows[:, 1], rtol=1e-6)            # the DLF column
    # with the real dynamic pressure the slowing canopy lowers the soft riser's peak
    assert rows[0, 2] < rows[0, 1] and paths[2].stat().st_size > 10000
    assert "| t_f/T | A = 0 | A = 1 | DLF |" in paths[1].read_text()
