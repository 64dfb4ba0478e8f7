"""System co-simulation: the YawDamper FMU stops the capsule FMU's yaw spin in libcosim
and from an OSP system structure (:mod:`parafmu.app.yaw_control`).

A free, axisymmetric rigid capsule (0 parachutes) spins about its axis, body z; the
damper closes M_z = -K r. The co-simulation

* equals the closed form of the loop through libcosim's one-step-lagged zero-order
  hold to rounding, and the capsule holds the moment that hold predicts;
* equals the same loop closed in one process, the capsule's model with the damper's
  law exchanging as libcosim does, to rounding;
* converges to the loop closed continuously, r0 exp(-K t / I_zz), at first order: the
  error at T = 4 s halves with the step (h = 0.1, 0.05, 0.025 s), with the leading
  constant -(3/2) (K / I_zz)² T of the closed form's expansion;
* runs the same from the OSP file as built in libcosim; a saturating damper follows the
  lagged recurrence with the clip; a gain the damper would refuse is refused before
  libcosim sees it (it would abort the process).
"""

import math
import re
from dataclasses import replace
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from parafmu.app.masters import MasterError
from parafmu.app.ospsystem import NAMESPACE
from parafmu.app.yaw_control import (STEPS, Spin, continuous_r, convergence, lagged_moment,
                                     lagged_zoh_r, main, run_yaw_in_process,
                                     run_yaw_libcosim, run_yaw_osp_system,
                                     write_yaw_osp_system)

pytestmark = [pytest.mark.fmu, pytest.mark.masters]

SPIN = Spin()   # r0 = 1 rad/s, K / I_zz = 0.5 1/s, T = 4 s
#: |co-simulation - lagged-hold closed form| allowed [rad/s]: rounding (r0 = 1 rad/s)
ROUNDING = 1e-12


@pytest.fixture(scope="module")
def capsule(fmu_factory):
    """The capsule FMU for 0 parachutes (a free rigid capsule)."""
    return fmu_factory(0)


@pytest.fixture(scope="module")
def rows(capsule, yaw_damper_fmu):
    return convergence(SPIN, capsule, yaw_damper_fmu, STEPS)


def test_cosimulation_equals_the_lagged_hold_closed_form(rows):
    for row in rows:
        assert row.discrete_difference <= ROUNDING, row
        assert abs(row.r_cosim - row.r_discrete) <= ROUNDING, row


@pytest.mark.parametrize("h", STEPS)
def test_cosimulation_equals_the_loop_closed_in_one_process(capsule, yaw_damper_fmu, h):
    """The capsule's model itself (the Simulator the FMU runs) with the damper's law,
    exchanging as libcosim does: the same history to rounding (libcosim's time is in
    integer nanoseconds, the FMU's step compiled)."""
    cosim = run_yaw_libcosim(SPIN, h, capsule, yaw_damper_fmu)
    alone = run_yaw_in_process(SPIN, h)
    assert cosim.dtype.names == alone.dtype.names and len(cosim) == len(alone)
    assert np.allclose(cosim["time"], alone["time"], rtol=0, atol=1e-12)
    for name in ("capsule.r", "capsule.p", "capsule.q"):
        assert np.max(np.abs(cosim[name] - alone[name])) <= ROUNDING, name
    assert np.allclose(cosim["capsule.moment_ext_z"], alone["capsule.moment_ext_z"],
                       rtol=0, atol=SPIN.gain * ROUNDING)


def test_error_against_the_continuous_loop_is_first_order(rows):
    exact = float(continuous_r(SPIN, SPIN.stop_time))
    assert [row.step for row in rows] == [0.1, 0.05, 0.025]
    for row in rows:
        print(f"h = {row.step:g} s: r(T) = {row.r_cosim:.10f} rad/s, error "
              f"{row.error:.4e} rad/s, ratio {row.ratio:.4f}")
        assert row.r_continuous == exact
        # the leading term: relative error -(3/2) (K / I_zz)^2 T h
        leading = -1.5 * SPIN.rate**2 * SPIN.stop_time * row.step
        assert row.error / exact == pytest.approx(leading, rel=0.05), row
    ratios = [row.ratio for row in rows[1:]]
    assert math.isnan(rows[0].ratio)
    assert all(1.95 < ratio < 2.05 for ratio in ratios), ratios
    # and they are the closed form's own ratios
    closed = [lagged_zoh_r(SPIN, h, round(SPIN.stop_time / h))[-1] - exact for h in STEPS]
    assert ratios == pytest.approx([closed[0] / closed[1], closed[1] / closed[2]], rel=1e-9)


def test_capsule_holds_the_lagged_moment_and_spins_about_z_only(capsule, yaw_damper_fmu):
    result = run_yaw_libcosim(SPIN, 0.1, capsule, yaw_damper_fmu)
    assert len(result) == 41 and result["time"][-1] == pytest.approx(4.0, rel=1e-12)
    expected = lagged_moment(SPIN, result["capsule.r"])
    assert np.allclose(result["capsule.moment_ext_z"][1:], expected, rtol=1e-12, atol=1e-9)
    assert np.max(np.abs(result["capsule.p"])) <= 1e-12
    assert np.max(np.abs(result["capsule.q"])) <= 1e-12
    assert result["capsule.r"][0] == SPIN.r0


def test_osp_system_structure_runs_the_same_loop(capsule, yaw_damper_fmu, tmp_path):
    path = write_yaw_osp_system(tmp_path / "osp", SPIN, 0.05, capsule, yaw_damper_fmu)
    root = ET.parse(path).getroot()
    ns = {"osp": NAMESPACE}
    assert float(root.find("osp:BaseStepSize", ns).text) == 0.05
    assert float(root.find("osp:EndTime", ns).text) == SPIN.stop_time
    simulators = {s.get("name"): s for s in root.iterfind("osp:Simulators/osp:Simulator", ns)}
    assert set(simulators) == {"capsule", "damper"}
    damper_values = {v.get("variable"): float(list(v)[0].get("value")) for v in
                     simulators["damper"].iterfind("osp:InitialValues/osp:InitialValue", ns)}
    assert damper_values == {"gain": SPIN.gain, "moment_limit": SPIN.moment_limit}
    pairs = [[(v.get("simulator"), v.get("name")) for v in conn.iterfind("osp:Variable", ns)]
             for conn in root.iterfind("osp:Connections/osp:VariableConnection", ns)]
    assert pairs == [[("capsule", "capsule.r"), ("damper", "r")],
                     [("damper", "moment_z"), ("capsule", "capsule.moment_ext_z")]]
    from_file = run_yaw_osp_system(path, SPIN, 0.05, capsule, yaw_damper_fmu)
    built = run_yaw_libcosim(SPIN, 0.05, capsule, yaw_damper_fmu)
    for name in built.dtype.names:
        assert np.array_equal(from_file[name], built[name]), name


def test_saturated_damper_follows_the_lagged_recurrence_with_the_clip(capsule, yaw_damper_fmu):
    spin = replace(SPIN, moment_limit=2000.0)     # K r0 = 5000 N m: clipped at first
    h = 0.1
    with pytest.raises(ValueError, match="exceeds moment_limit"):
        lagged_zoh_r(spin, h, 10)
    result = run_yaw_libcosim(spin, h, capsule, yaw_damper_fmu)
    r = [spin.r0]
    for k in range(len(result) - 1):          # r_{k+1} = r_k + h M_k / I_zz
        held = lagged_moment(spin, np.array(r + [0.0]))[-1]
        r.append(r[-1] + h * held / spin.inertia_zz)
    assert np.allclose(result["capsule.r"], r, rtol=0, atol=ROUNDING)
    assert np.min(result["capsule.moment_ext_z"][1:]) == -2000.0


@pytest.mark.parametrize("changes, said", [
    ({"gain": -1.0}, "gain = -1.0: accepted a finite number > 0 [N.m.s/rad]"),
    ({"moment_limit": 0.0}, "moment_limit = 0.0: accepted a finite number > 0 [N.m]"),
])
def test_refused_damper_is_reported_before_libcosim(capsule, yaw_damper_fmu, changes, said):
    with pytest.raises(MasterError, match=re.escape(
            f"yaw-spin: the damper FMU would fail its initialisation: {said}")):
        run_yaw_libcosim(replace(SPIN, **changes), 0.1, capsule, yaw_damper_fmu)


def test_step_off_the_stop_time_grid_is_refused(capsule, yaw_damper_fmu):
    with pytest.raises(ValueError, match="not a multiple of the communication step 0.3 s"):
        run_yaw_libcosim(SPIN, 0.3, capsule, yaw_damper_fmu)
    with pytest.raises(ValueError, match="step = 0.0: accepted a finite communication step"):
        run_yaw_libcosim(SPIN, 0.0, capsule, yaw_damper_fmu)


def test_command_line_prints_the_table_and_writes_the_osp_file(capsule, yaw_damper_fmu,
                                                              tmp_path, capsys):
    assert main(["--capsule", str(capsule), "--damper", str(yaw_damper_fmu), "--steps",
                 "0.1,0.05", "--osp", str(tmp_path / "osp")]) == 0
    out = capsys.readouterr().out
    assert str(tmp_path / "osp" / "OspSystemStructure.xml") in out
    assert "| 0.1 |" in out and "| 0.05 |" in out and "| 2.0206 |" in out
    with pytest.raises(SystemExit) as exit_:
        main(["--capsule", str(tmp_path / "missing.fmu"), "--damper", str(yaw_damper_fmu)])
    assert exit_.value.code == 2
    assert f"--capsule {tmp_path / 'missing.fmu'}: no such file" in capsys.readouterr().err
