"""Modes, sweeps, the neutral C_N_alphadot and margins of clusters of N = 1..6 canopies.

The system is test_trim_systems' Orion-like one. The references are written here:
the cluster's symmetry operators (turning by 2 pi / N, the mirror through canopy 1's
plane) applied to the modes' eigenvectors, the linear model as central differences
of the model's right-hand side at the force-balance state (C_N_alphadot does not
enter the equilibrium), and a free decay of the nonlinear FMU fitted by least squares.
"""

import math

import fmpy
import numpy as np
import pytest
from scipy.optimize import curve_fit, linear_sum_assignment

from parafmu.model.interface import fmu_values as start_values
from parafmu.linearize.margins import margins
from parafmu.linearize.modes import modes, modes_table
from parafmu.linearize.sweep import find_neutral, sweep, sweep_figure
from parafmu.linearize.trim import trim
from parafmu.model.dynamics import f

from test_trim_systems import (CN_ALPHA, D0, LENGTH, kind_for, orion, reference_state)


def rotation(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def act(v, matrix, target, n):
    """The perturbation v with every body's vectors multiplied by ``matrix`` and canopy
    k (0-based) moved to ``target(k)``."""
    w = np.empty_like(v)
    w[0:6] = np.concatenate([matrix @ v[0:3], matrix @ v[3:6]])
    for k in range(n):
        t = target(k)
        w[6 * (t + 1):6 * (t + 2)] = np.concatenate(
            [matrix @ v[6 * (k + 1):6 * (k + 1) + 3], matrix @ v[6 * (k + 1) + 3:6 * (k + 2)]])
    return w


def turn(v, n):
    """The cluster turned by 2 pi / N (orion's canopy k sits at azimuth 2 pi k / N)."""
    return act(v, rotation(2 * math.pi / n), lambda k: (k + 1) % n, n)


def mirror(v, n):
    """Reflected through the North-Down plane, canopy 1's: azimuth chi -> -chi."""
    return act(v, np.diag([1.0, -1.0, 1.0]), lambda k: (-k) % n, n)


def close(a, b, scale, tol=1e-6):
    return np.linalg.norm(a - b) <= tol * np.linalg.norm(scale)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_modes_are_named_by_the_clusters_symmetry(n):
    found = modes(trim(orion(n), kind_for(n)))
    names = {m.name for m in found}
    if n == 1:
        assert {"pendulum (North-Down)", "pendulum (East-Down)", "heave",
                "riser stretch"} <= names
    else:
        expected = {"yaw", "pendulum (North-Down)", "pendulum (East-Down)", "heave",
                    "riser stretch", "scissors" if n == 2 else "breathing"}
        for m in range(2, n // 2 + 1):
            pair = [" (a)", " (b)"] if m < n / 2 else [""]
            expected |= {f"scissors m={m}{tag}" for tag in pair}
            expected |= {f"breathing m={m}{tag}" for tag in pair}
        assert expected <= names, expected - names
    if n >= 3:   # the two-canopy vocabulary is gone
        assert not names & {"scissors", "scissors #2"}
    for m in found:
        v = m.vector
        if m.oscillatory:
            assert m.damped_period < 1e3     # no 1e9 s periods of real roots
        else:
            assert m.eigenvalue.imag == 0.0 and m.damped_period == math.inf
        if n == 1 or m.family in ("heave", "drift"):
            continue
        # the harmonic m: turning the pattern satisfies T^2 v - 2 cos(2 pi m/N) T v + v = 0
        k = m.harmonic
        assert close(turn(turn(v, n), n) + v, 2 * math.cos(2 * math.pi * k / n) * turn(v, n),
                     v), m.name
        if m.name.startswith(("yaw", "breathing", "scissors")) and k == 0:
            # about canopy 1's plane: in and out of the cone symmetric, turning antisymmetric
            assert close(mirror(v, n), -v if m.name == "yaw" else v, v), m.name
        if m.pair:
            assert close(mirror(v, n), v if m.pair == "a" else -v, v), m.name
            partner = [o for o in found if o.name == m.name.replace(f"({m.pair})",
                                                                    "(b)" if m.pair == "a" else "(a)")]
            assert len(partner) == 1 and partner[0].eigenvalue == pytest.approx(
                m.eigenvalue, rel=1e-6, abs=1e-9)
        if m.name.startswith("pendulum (North-Down)") and n >= 3:
            # the member swinging North-Down: the canopies' mean displacement is North
            mean = sum(v[6 * i + 3:6 * i + 6] - v[3:6] for i in range(1, n + 1))
            assert abs(mean[1]) <= 1e-6 * abs(mean[0])
    table = modes_table(found)
    real = table[[z.imag == 0 for z in table["eigenvalue"]]]
    assert real["damped period [s]"].isna().all()


def state_matrix(p, x):
    """A of the model at x: central differences of its right-hand side, written here."""
    size = len(x)
    A = np.empty((size, size))
    for j in range(size):
        h = 1e-5 * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        A[:, j] = (f(0.0, up, np.zeros(3), p) - f(0.0, down, np.zeros(3), p)) / (2 * h)
    return A


def with_cnad(p, value):
    return p.with_values({f"chute[{i}].CN_alphadot": value for i in range(1, p.n_chutes + 1)})


def physical(values):
    """Eigenvalues slower than 1e-3 rad/s are the symmetry's zeros and the density drift."""
    return values[np.abs(values) >= 1e-3]


def test_sweep_follows_each_mode_by_continuity():
    """Every oscillatory track of the sweep lies on one eigenvalue path of a reference
    followed at steps of 0.005 (nearest eigenvalue; a path ends where its pair turns
    real, and one starts where a pair appears)."""
    p = orion(3)
    x = reference_state(p)
    values = np.linspace(-0.2, 0.6, 9)
    fine = np.linspace(-0.2, 0.6, 161)
    paths, open_ = [], []           # paths: {fine index: eigenvalue}; open_: path numbers
    for k, c in enumerate(fine):
        lam = physical(np.linalg.eigvals(state_matrix(with_cnad(p, c), x)))
        lam = lam[lam.imag > 1e-6]
        now = [None] * len(lam)
        if open_:
            last = np.array([paths[q][k - 1] for q in open_])
            cost = np.abs(last[:, None] - lam[None, :])
            for i, j in zip(*linear_sum_assignment(cost)):
                if cost[i, j] < 0.1:    # the pendulum moves 0.022 per step
                    now[j] = open_[i]
        for j in range(len(lam)):
            if now[j] is None:
                paths.append({})
                now[j] = len(paths) - 1
            paths[now[j]][k] = lam[j]
        open_ = now
    at = {v: int(np.argmin(np.abs(fine - v))) for v in values}
    table = sweep(p, values, "flyout")
    followed = 0
    for _, track in table.groupby("track"):
        track = track[[z.imag > 1e-6 for z in track["eigenvalue"]]]   # while oscillatory
        if len(track) < 2:
            continue
        lam = np.array(track["eigenvalue"].tolist())
        index = [at[v] for v in track["CN_alphadot"]]
        on = [path for path in paths if all(i in path for i in index)
              and np.allclose([path[i] for i in index], lam, rtol=1e-6, atol=1e-8)]
        assert len(on) >= 1, track
        # and the track does not end (or start) while its path goes on
        assert sorted(index) == sorted(i for i in at.values() if i in on[0]), track
        followed += 1
    assert followed >= 4           # the pendulum pair (both members) and the heave


@pytest.fixture(scope="module")
def orion_neutral():
    """find_neutral of the Orion-like three-canopy cluster in its cone (once: 6 s)."""
    return find_neutral(orion(3), "flyout")


@pytest.mark.slow   # with its fixture: find_neutral of the cluster, 6 s
def test_neutral_cn_alphadot_is_the_first_crossing_and_names_the_mode(orion_neutral):
    """Orion-like, three canopies in their 12 deg cone: the pendulum pair crosses first,
    near -0.05; between there and 0 every mode is stable, just beyond it is not."""
    p = orion(3)
    x = reference_state(p)
    neutral = orion_neutral
    assert neutral.mode.startswith("pendulum") and neutral.unstable_side == "below"
    assert neutral.value == pytest.approx(-0.0514, abs=1e-3)
    for c in np.linspace(neutral.value + 1e-6, 0.0, 12):
        assert np.max(physical(np.linalg.eigvals(state_matrix(with_cnad(p, c), x))).real) < 0
    beyond = physical(np.linalg.eigvals(state_matrix(with_cnad(p, neutral.value - 1e-4), x)))
    unstable = beyond[(beyond.real > 0) & (beyond.imag > 0)]
    assert len(unstable) == 2 and np.allclose(unstable.imag, abs(neutral.eigenvalue.imag),
                                              rtol=1e-3)   # the degenerate pendulum pair
    assert abs(neutral.eigenvalue.real) <= 1e-9


@pytest.mark.slow   # two find_neutral, 4 s and the fixture's 6 s
def test_rule_of_thumb_holds_at_zero_trim_angle_only(orion_neutral):
    """-2 C_N_alpha L / D0 (= -1.29 here) is the neutral value of a canopy swinging about
    the flow; in the 12 deg cone the first mode to go is far nearer zero."""
    rule = -2 * CN_ALPHA * LENGTH / D0
    level = orion(3, **{f"chute[{i}].alpha_trim": 0.0 for i in (1, 2, 3)})
    at_zero = find_neutral(level, "descent").value
    assert at_zero == pytest.approx(rule, rel=0.07)
    assert abs(orion_neutral.value) < 0.05 * abs(rule)


def test_three_canopy_pendulum_frequency_matches_a_free_decay_of_the_fmu(fmu_factory):
    """The FMU started on the pendulum's (North-Down) eigenvector, 0.3 m of canopy
    displacement, the air moving up through it at the trim's speed; a damped sinusoid
    (and a slow exponential) fitted to the canopies' mean North offset over 3..80 s."""
    p, n = orion(3), 3
    t = trim(p, "flyout")
    (pendulum,) = [m for m in modes(t) if m.name == "pendulum (North-Down)"]
    v = pendulum.vector
    rel = np.array([v[6 * i:6 * i + 3] - v[0:3] for i in range(1, n + 1)])
    x = t.state + (v * 0.3 / np.max(np.abs(rel))).real
    trimmed = t.state[3:6]
    masses = np.array([p.capsule.mass] + [c.mass for c in p.chutes])
    v_cm = sum(m * x[6 * b + 3:6 * b + 6] for b, m in enumerate(masses)) / masses.sum()
    values = {"init.h": -x[2], "init.equilibrium": False,
              **{f"init.v_{a}": v_cm[k] - trimmed[k] for k, a in enumerate("ned")},
              **{f"windfield.{a}": -trimmed[k] for k, a in enumerate("ned")}}
    for i in range(1, n + 1):
        d, w = x[6 * i:6 * i + 3] - x[0:3], x[6 * i + 3:6 * i + 6] - x[3:6]
        phi, chi = math.atan2(math.hypot(d[0], d[1]), -d[2]), math.atan2(d[1], d[0])
        de_dphi = np.array([math.cos(phi) * math.cos(chi), math.cos(phi) * math.sin(chi),
                            math.sin(phi)])
        de_dchi = np.array([-math.sin(phi) * math.sin(chi), math.sin(phi) * math.cos(chi), 0.0])
        values.update({f"chute[{i}].init_flyout": phi, f"chute[{i}].init_azimuth": chi,
                       f"chute[{i}].init_flyout_rate": w @ de_dphi / LENGTH,
                       f"chute[{i}].init_azimuth_rate": w @ de_dchi / (LENGTH * math.sin(phi)**2)})
    names = ["capsule.r_n"] + [f"chute[{i}].r_n" for i in range(1, n + 1)]
    r = fmpy.simulate_fmu(str(fmu_factory(n)), stop_time=80.0, output_interval=0.05,
                          start_values=start_values(p.with_values(values)), output=names)
    time = r["time"]
    offset = np.mean([r[f"chute[{i}].r_n"] - r["capsule.r_n"] for i in range(1, n + 1)], axis=0)
    keep = time >= 3.0
    ts, ys = time[keep], offset[keep]

    def decay(t, amplitude, sigma, omega, phase, slow, rate, level):
        return (amplitude * np.exp(-sigma * t) * np.cos(omega * t + phase)
                + slow * np.exp(-rate * t) + level)

    centred = ys - ys.mean()
    crossings = ts[1:][np.diff(np.sign(centred)) != 0]
    omega0 = math.pi / np.mean(np.diff(crossings[:6]))     # from the zero crossings
    fit, _ = curve_fit(decay, ts, ys, p0=[np.max(np.abs(centred)), 0.05, omega0, 0.0, 0.0,
                                          0.03, ys[-1]], maxfev=20000)
    amplitude, sigma, omega, *_ = fit
    assert np.std(ys - decay(ts, *fit)) < 0.01 * np.std(ys)    # it is a free decay
    assert math.hypot(omega, sigma) == pytest.approx(pendulum.omega_n, rel=0.01)
    assert sigma / math.hypot(omega, sigma) == pytest.approx(pendulum.zeta, rel=0.02)


@pytest.mark.slow
def test_margins_keep_what_they_computed_when_a_search_fails():
    """Orion-like cluster: the loop's margins are computed; the C_N_alpha search, down
    from 0.5 with trims that exist, is stable to 0.05 and meets no equilibrium of the
    cone at 0.025: it fails and says so, naming that value; the C_N_alphadot limit (the
    pendulum at -0.051) is still found."""
    m = margins(orion(3), "flyout")
    assert m.phase_margin > 0 and m.crossover > 0 and m.delay_margin > 0
    assert math.isnan(m.cn_alpha_limit)
    assert "cn_alpha_limit" in m.failures and "trim not found" in m.failures["cn_alpha_limit"]
    assert "stable at every trimmed value (C_N_alpha 0.5 to 0.05); no trim at C_N_alpha = " \
        "0.025 (TrimError" in m.failures["cn_alpha_limit"]
    assert m.cn_alphadot_limit == pytest.approx(-0.0514, abs=1e-3)
    assert m.cn_alphadot_mode.startswith("pendulum") and "cn_alphadot_limit" not in m.failures


def test_sweep_figure_draws_one_line_per_track(tmp_path):
    table = sweep(orion(2), [0.0, 0.3, 0.6], "flyout")
    assert table["track"].nunique() == len(table) // 3
    assert sweep_figure(table, tmp_path / "sweep.png").stat().st_size > 10_000
