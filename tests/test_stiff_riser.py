"""A stiff elastic riser is integrated stably (issue 24 §3): the integrator takes as
many RK4 substeps as the risers' fastest mode needs, and says so.

The bound (:func:`parafmu.model.parameters.riser_rates`): |lambda| <= max(omega_max,
gamma_max), for one canopy omega_max = sqrt(k / mu), gamma_max = c / mu with the reduced
mass mu = m_1 m_0 / (m_1 + m_0); the RK4 step is at most 2 / |lambda|. Checked here
against the closed forms, against the eigenvalues of the model's own Jacobian, and by
the peak riser tension of a cluster's opening, which the inflation sets whatever the
stiffness: before, k = 1e8 N/m at max_step 0.01 s gave 12.4 MN (against 91 kN) with
the risers slack for the first 26 s, and 1e9 N/m stopped non-finite after 3.2 s.
"""

import math

import numpy as np
import pytest

from parafmu.model.cases import load_case
from parafmu.model.dynamics import f
from parafmu.model.parameters import (MIN_RISER_STEP, RISER_STEP_RATE, ChuteParameters,
                                      ParameterError, Parameters, riser_rates)
from parafmu.model.simulation import Simulator, substep_note

from clusters import cluster_file

# The system (tests/clusters.py): an 11 t capsule under four reefed 35 m
# ringsails, communication step 0.05 s; run over the opening only (line stretch at 0,
# the first fill ends at 2 s, disreefs at 8 and 14 s).
@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    return load_case(cluster_file(tmp_path_factory.mktemp("stiff"), 4, stop_time="20 s"))


def stiffness(params, k, **more):
    return params.with_values({**{f"chute[{i}].riser_stiffness": k
                                  for i in range(1, params.n_chutes + 1)}, **more})


def opening(case, params):
    """Each riser's peak tension over the run [N] and its tensions at every point."""
    sim = Simulator(params)
    result = sim.run(case.stop_time, case.step)
    tensions = np.column_stack([result[f"chute[{i}].tension"]
                                for i in range(1, params.n_chutes + 1)])
    return sim.peak_tension, tensions


def test_the_opening_load_does_not_depend_on_the_riser_stiffness(cluster):
    """Peak tensions at 1e6, 1e7 and 1e8 N/m within 5 % of each other, and within 1 %
    of the fixed system's (riser.model = locked: inextensible risers, every body moving
    with the centre of mass), 90.93 kN; the risers taut from the first step on."""
    locked, _ = opening(cluster, cluster.params.with_values({"riser.model": "locked"}))
    assert locked.max() == pytest.approx(90.93e3, rel=1e-3)
    peaks = {}
    for k in (1e6, 1e7, 1e8):
        peak, tensions = opening(cluster, stiffness(cluster.params, k))
        peaks[k] = peak.max()
        assert peak.max() == pytest.approx(locked.max(), rel=0.01), k
        assert (tensions[1:] > 0.0).all(), k    # never slack: no free fall
    assert max(peaks.values()) <= 1.05 * min(peaks.values()), peaks


def test_the_cluster_takes_the_substeps_of_its_fastest_riser_mode(cluster):
    """Four equal canopies on one capsule: the in-phase bounce of the cluster,
    omega^2 = k (1/m + 4/m_0), 932.6 rad/s at 1e8 N/m: 2.145 ms RK4 steps, 24 per 0.05 s
    (solver.max_step = 0.01 s alone gives 5); 2e5 N/m keeps the 5."""
    m, m0 = 120.0, 11000.0
    for k, substeps in ((2e5, 5), (1e6, 5), (1e7, 8), (1e8, 24), (1e9, 74), (1e10, 234)):
        params = stiffness(cluster.params, k)
        omega = math.sqrt(k * (1.0 / m + 4.0 / m0))
        assert riser_rates(params)[0] == pytest.approx(omega, rel=1e-12)
        assert params.internal_step == pytest.approx(min(0.01, 2.0 / omega), rel=1e-12)
        assert math.ceil(0.05 / params.internal_step * (1 - 1e-12)) == substeps
        note = substep_note(params, cluster.step)
        if substeps == 5:
            assert note is None
        else:
            assert note.startswith(f"chute[1].riser_stiffness = {k:g} N/m on a 120 kg canopy")
            assert note.endswith(f": {substeps} RK4 substeps per communication step of "
                                 "0.05 s, where solver.max_step alone gives 5")


def single(k, c, m1=150.0, m0=9000.0, **more):
    """One canopy on a capsule, elastic riser k [N/m], c [N*s/m]."""
    return Parameters(chutes=(ChuteParameters(mass=m1, riser_stiffness=k, riser_damping=c),)
                      ).with_values({"capsule.mass": m0, **more})


def test_one_canopy_steps_by_the_closed_form_of_its_reduced_mass():
    """omega = sqrt(k / mu): the run with the automatic substeps is bit for bit the run
    with solver.max_step set to the closed form's dt / n, n = ceil(dt omega / 2)."""
    m1, m0, k, dt = 150.0, 9000.0, 1e8, 0.05
    mu = m1 * m0 / (m1 + m0)
    omega = math.sqrt(k / mu)                                    # 824.9 rad/s
    params = single(k, 0.0, m1, m0)
    assert params.riser_stable_step == pytest.approx(2.0 / omega, rel=1e-12)
    n = math.ceil(dt * omega / 2.0)
    assert n == 21 and params.internal_step < params.solver.max_step
    auto = Simulator(params).run(1.0, dt)
    explicit = Simulator(params.with_values({"solver.max_step": dt / n})).run(1.0, dt)
    assert auto.tobytes() == explicit.tobytes()
    # and the log's line, from the same figures
    assert substep_note(params, dt) == (
        f"chute[1].riser_stiffness = 1e+08 N/m on a 150 kg canopy (its air left out) and a "
        f"9000 kg capsule: the risers' fastest mode, |lambda| <= {omega:.4g} 1/s, is stable "
        f"with RK4 steps of at most {2.0 / omega:.4g} s (|lambda| h <= 2), less than "
        f"solver.max_step = 0.01 s: {n} RK4 substeps per communication step of 0.05 s, "
        f"where solver.max_step alone gives 5")


def test_a_damping_dominated_riser_steps_by_c_over_mu():
    """c^2 > 4 k mu: the fast real eigenvalue, about -c / mu, sets the step."""
    m1, m0, k, c = 150.0, 9000.0, 1e4, 1e6
    mu = m1 * m0 / (m1 + m0)
    params = single(k, c, m1, m0)
    assert riser_rates(params)[:2] == pytest.approx((math.sqrt(k / mu), c / mu), rel=1e-12)
    assert params.internal_step == pytest.approx(2.0 / (c / mu), rel=1e-12)   # 0.295 ms
    assert substep_note(params).startswith("chute[1].riser_damping = 1e+06 N*s/m")
    assert substep_note(params).endswith(
        f"a communication step of h takes ceil(h / {2.0 / (c / mu):.4g} s) RK4 substeps")


def test_rigid_and_locked_risers_and_soft_ones_keep_max_step():
    for model in ("rigid", "locked"):
        params = single(1e10, 1e8, **{"riser.model": model})
        assert params.riser_stable_step == math.inf and params.internal_step == 0.01
        assert substep_note(params, 0.05) is None
    assert Parameters().internal_step == 0.01 and substep_note(Parameters()) is None
    assert Parameters().packed[0].tolist() == Parameters().with_values(
        {"solver.max_step": 0.01}).packed[0].tolist()


def jacobian_rates(params, x):
    """|lambda| of the model's own Jacobian df/dx at x (central differences)."""
    u = np.zeros(3)
    n = x.size
    jac = np.empty((n, n))
    for j in range(n):
        step = 1e-6 * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += step
        down[j] -= step
        jac[:, j] = (f(0.0, up, u, params) - f(0.0, down, u, params)) / (2 * step)
    return np.abs(np.linalg.eigvals(jac))


def taut(params, flyout, stretch=0.01):
    """A state with every riser stretched by ``stretch`` [m], the bodies at rest."""
    x = np.zeros(6 * (params.n_chutes + 1))
    x[2] = -3000.0
    for i, chute in enumerate(params.chutes):
        e = np.array([math.sin(flyout) * math.cos(chute.init_azimuth),
                      math.sin(flyout) * math.sin(chute.init_azimuth), -math.cos(flyout)])
        x[6 * (i + 1):6 * (i + 1) + 3] = x[:3] + (chute.riser_length + stretch) * e
    return x


@pytest.mark.parametrize("flyout_deg", [0.0, 12.0])
def test_the_bound_covers_the_models_fastest_eigenvalue(cluster, flyout_deg):
    """The cluster without gravity or aerodynamics, risers taut: the largest |lambda| of
    the model's Jacobian is the in-line cluster's bounce sqrt(k (1/m + 4/m0)) (to the
    differences' 1e-5), or below the bound with the canopies spread 12 deg apart;
    with damping too it stays below max(omega_max, gamma_max)."""
    k, c = 1e8, 3000.0
    params = stiffness(cluster.params, k, **{
        "environment.gravity": 0.0,
        **{f"chute[{i}].{key}": value for i in range(1, 5) for key, value in (
            ("reef_stages", 0), ("fill_start", -1.0), ("CA", 0.0), ("CN_alpha", 0.0),
            ("CN_alphadot", 0.0), ("enclosed_volume", 0.0), ("added_volume_axial", 0.0),
            ("added_volume_normal", 0.0), ("riser_damping", 0.0))}})
    x = taut(params, math.radians(flyout_deg))
    omega, gamma, _ = riser_rates(params)
    assert gamma == 0.0 and omega == pytest.approx(math.sqrt(k * (1 / 120 + 4 / 11000)))
    fastest = jacobian_rates(params, x).max()
    if flyout_deg == 0.0:
        assert fastest == pytest.approx(omega, rel=1e-5)
    else:
        assert 0.95 * omega < fastest <= omega
    damped = params.with_values({f"chute[{i}].riser_damping": c for i in range(1, 5)})
    omega_d, gamma_d, _ = riser_rates(damped)
    assert jacobian_rates(damped, x).max() <= max(omega_d, gamma_d) * (1 + 1e-6)
    assert damped.riser_stable_step == pytest.approx(RISER_STEP_RATE / omega_d, rel=1e-12)


def test_the_fmu_takes_the_same_substeps_and_logs_them(fmu):
    """The FMU's compiled step reads the same bound: its run is the Simulator's bit for
    bit, and fmi2ExitInitializationMode logs the step it takes."""
    from fmpy import extract, read_model_description

    from parafmu.app.runner import Instance
    values = {"chute[1].riser_stiffness": 1e8, "chute[2].riser_stiffness": 1e8}
    params = Parameters().with_values(values)
    assert params.internal_step < 0.01
    messages = []
    inst = Instance(read_model_description(str(fmu)), extract(str(fmu)), values, "stiff",
                    logger=lambda status, message: messages.append(message), logging_on=True)
    assert f"solver: {substep_note(params)}" in messages, messages
    names = ["chute[1].tension", "chute[1].peak_tension", "capsule.v_d"]
    refs = [inst.vrs[name].valueReference for name in names]
    run = Simulator(params).run(1.0, 0.05)   # its steps: t_k = k dt to t_(k+1)
    for k in range(20):
        inst.slave.doStep(k * 0.05, (k + 1) * 0.05 - k * 0.05)
        assert inst.slave.getReal(refs) == [run[name][k + 1] for name in names]
    inst.close()


def test_a_step_the_risers_would_split_too_finely_is_refused_naming_them(fmu):
    """A 10 g canopy on the default riser (1000 N*s/m): 2e-5 s RK4 steps, 1.5e7 for a
    300 s step, beyond the 1e7 the FMU takes in one step: fmi2Error, saying why."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException

    from parafmu.app.runner import Instance
    values = {"chute[1].mass": 0.01}
    internal = Parameters().with_values(values).internal_step
    m0 = Parameters().capsule.mass                             # 9463.25 kg
    assert internal == pytest.approx(2.0 / (1e3 / 0.01 + 1e3 * 2 / m0), rel=1e-12)
    messages = []
    inst = Instance(read_model_description(str(fmu)), extract(str(fmu)), values, "fine",
                    logger=lambda status, message: messages.append(message), logging_on=True)
    with pytest.raises(FMICallException):
        inst.slave.doStep(0.0, 300.0)
    assert any(f"needs {300.0 / internal:.3g} integrator steps of {internal:.4g} s, the "
               "elastic risers' stable step (solver.max_step = 0.01 s); accepted at most "
               "1e+07 per step" in m for m in messages), messages
    inst.close()


#: A riser damped at c / m = 1e10 1/s: RK4 steps of 2e-10 s, refused (below 1e-6 s).
OVERDAMPED = {"chute[1].mass": 0.01, "chute[1].riser_damping": 1e8}


def test_a_riser_needing_steps_below_a_microsecond_is_refused_with_the_largest_accepted():
    with pytest.raises(ParameterError) as info:
        Parameters().with_values(OVERDAMPED)
    assert info.value.name == "chute[1].riser_damping" and info.value.value == 1e8
    assert str(info.value).startswith(
        "chute[1].riser_damping = 100000000.0 is not accepted: at most 1.999e+04 [N.s/m] "
        "with the other values as they are: with chute[1].mass = 0.01 kg and capsule.mass "
        "= 9463.25 kg the risers' fastest mode, |lambda| <= 1e+10 1/s, needs RK4 steps of "
        "2e-10 s, below the 1e-06 s")
    # c / m + sqrt(c) (sqrt(c) + sqrt(1000)) / m0 = 2e6 1/s: c = 19,999.97 N*s/m (shown
    # rounded down to 4 figures)
    m0, m = Parameters().capsule.mass, 0.01
    rate = RISER_STEP_RATE / MIN_RISER_STEP
    a, b = 1 / m + 1 / m0, math.sqrt(1e3) / m0
    largest = ((-b + math.sqrt(b * b + 4 * a * rate)) / (2 * a)) ** 2
    assert 19999.9 < largest < 20000.0
    Parameters().with_values({**OVERDAMPED, "chute[1].riser_damping": 1.999e4})
    with pytest.raises(ParameterError):
        Parameters().with_values({**OVERDAMPED, "chute[1].riser_damping": largest * 1.0001})
    # no accepted stiffness asks for such steps: 1e10 N/m on a 10 g canopy, 16 of them
    # on a 100 g capsule, needs 1.25e-6 s
    stiffest = Parameters(chutes=(ChuteParameters(mass=0.01, riser_stiffness=1e10),) * 16
                          ).with_values({"capsule.mass": 0.1})
    assert stiffest.riser_stable_step == pytest.approx(
        2.0 / math.sqrt(1e10 / 0.01 + 16 * 1e10 / 0.1), rel=1e-12)
    assert stiffest.riser_stable_step > MIN_RISER_STEP


def test_the_case_loader_and_the_fmu_refuse_it_too(tmp_path, fmu):
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException

    from parafmu.app.runner import Instance
    from parafmu.model.cases import CaseError
    path = tmp_path / "overdamped.toml"
    path.write_text('[meta]\nid = "overdamped"\n[chute.1]\nmass = "10 g"\n'
                    'riser_damping = "1e8 N*s/m"\n[run]\nstop_time = "1 s"\nstep = "0.01 s"\n')
    with pytest.raises(CaseError, match=r"\[chute\.1\] riser_damping = 1e8 N\*s/m: not "
                                        r"accepted: at most 1\.999e\+04 \[N\.s/m\]"):
        load_case(path)
    messages = []
    with pytest.raises(FMICallException):
        Instance(read_model_description(str(fmu)), extract(str(fmu)), OVERDAMPED, "refused",
                 logger=lambda status, message: messages.append(message))
    assert any("chute[1].riser_damping = 100000000.0 is not accepted: at most 1.999e+04" in m
               for m in messages), messages


def test_parafmu_run_prints_the_substeps(capsys, tmp_path, fmu):
    from parafmu.app.cli import main
    path = tmp_path / "stiff.toml"
    path.write_text('[meta]\nid = "stiff"\n[chute]\nriser_stiffness = "1e8 N/m"\n'
                    '[run]\nstop_time = "0.5 s"\nstep = "0.05 s"\n')
    params = load_case(path).params
    assert main(["run", str(path), "--fmu", str(fmu), "--csv", str(tmp_path / "s.csv")]) == 0
    out = capsys.readouterr().out
    assert f"stiff: {substep_note(params, 0.05)}\n" in out
    assert "RK4 substeps per communication step of 0.05 s, where solver.max_step alone " \
           "gives 5" in out
