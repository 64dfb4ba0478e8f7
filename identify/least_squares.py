"""Equation-error least squares for the canopy's aerodynamic coefficients (start values).

Each canopy particle i (mass m_i, reference area S_i, riser axis e_i from the load)
obeys m_i a_i = F_aero,i − T_i e_i + m_i g with the riser tension T_i along the riser
and g = (0, 0, g) (NED). Projected on the aerodynamic normal direction n_i (⟂ e_i,
in the plane of the axis and the flow, as :mod:`parafmu.model.aerodynamics` defines
it) the tension drops out:

    C_N,i(t) = m_i (a_i − g)·n_i / (q_i S_i)                                   (1)

and with the normal-force law C_N = C_N0 + C_Nα (α − α_trim) + C_Nα̇ α̇ ℓ/(2V),
(1) is linear in the unknowns. It is regressed as a vector, so that the regressors
stay smooth through α = 0 (where the unsigned α and n are not, and a noisy α near
the vertical, |noise|, would bias the slope): the normal part of the specific force
per q S,

    m_i [(a_i − g) − ((a_i − g)·e_i) e_i] / (q_i S_i)
        = (C_N0 − C_Nα α_trim) n + C_Nα (α n) + C_Nα̇ (ℓ/2V) (−ė),

with α n = (α/sin α)·(sin α n) continuous, and for α̇ n the model's own vector
(``aero.alphadot``; exact for a planar swing): −ė, the riser axis's rate
(``axis_rate``), or −(ė − ω_w × e), the axis's rate relative to the flow's, with
ω_w × e = [(v·e)·a − (e·a)·v]/|v|² from the canopy's velocity v relative to the air
and its acceleration a (``angle_rate``; the wind field held, as below; faded out from
60° to 90° of α as the model fades it), so that the estimate is the C_Nα̇ of the
case's definition: ordinary least squares over the three components of every sample. The n regressor (only when C_N0 or α_trim
is asked for) uses the samples with sin α > 0.02. The whole system's momentum, projected on
the riser axis of alike canopies (one shared e), gives the axial coefficient:

    (m_L a_L + Σ_i m_i a_i − M g)·e = Σ_i q_i S_i C_A                           (2)

(the normal forces are ⟂ e). The kinematics come from the measurements, smoothed and differentiated
with a Savitzky–Golay filter (quintic, 1 s window: on the case-6 drop over 10 seeds
it gave mean errors of +1.4 % in C_Nα and −3.1 % in C_Nα̇, the largest 3.4 % and
7.2 %; cubic filters of 0.4–0.7 s gave −10 % to −19 % in C_Nα̇). With the load's
accelerometers and canopies that swing as one, the riser axis is the direction of
the load's specific force, e = (a_L − g)/|a_L − g| (the load has no aerodynamics
and the risers pull along e), and the canopy's acceleration a_L + L ë (rigid riser
of the case's length): the accelerometers' 0.05 m/s² at 50 Hz give the axis five
times more precisely than a 0.5 m track at 10 Hz, whose double derivative is also
correlated with its own position noise (a biased slope). Otherwise each tracked
canopy's position ``chute[i].r_*`` is differentiated twice; the load's
position is ``capsule.r_*`` or the integral of ``capsule.v_*`` from the case's start
position, its acceleration ``capsule.a_*`` (inertial; or the derivative of
``capsule.v_*``). α, n and α̇ follow the model's definition (``aero.angle``:
geometric, from the riser; wind, from the canopy's velocity relative to the case's
wind field — turbulence unknown to it); q is ``aero.q_fixed`` or
½ρ|v_rel|² with ρ from the case's atmosphere at the canopy. Canopies not tracked are
taken to be where the tracked ones are (exact for the merged canopies of case 6).
Added and enclosed air mass, the capsule's aerodynamics and a rigid capsule's attach
offset and rotation (the canopy taken at a_L + L ë from the CG) are neglected: these
are start values, refined by output error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.signal import savgol_filter

from ..model.aerodynamics import TURNING_FULL
from ..model.atmosphere import density
from ..model.choices import AeroAngle, AlphaDot
from ..model.simulation import Simulator
from .data import TestData

#: Coefficients equation error estimates (shared by all canopies).
SUPPORTED = ("chute.CA", "chute.CN_alpha", "chute.CN_alphadot", "chute.CN0", "chute.alpha_trim")
#: Smoothing window [s] and polynomial order of the differentiating filter.
WINDOW = 1.0
ORDER = 5
#: Samples nearer the axis than this (sin α) do not enter the regressor n of C_N0.
OFFSET_MIN_SIN = 0.02


class EquationErrorUnavailable(ValueError):
    """The data or the free parameters do not allow equation error."""


@dataclass
class EquationErrorResult:
    """Equation-error estimates.

    Attributes
    ----------
    values : dict
        Name → estimate (SI) for the supported names asked for.
    std : dict
        Name → least-squares standard error (residual variance times (XᵀX)⁻¹; the
        regressors' noise is ignored, so these are optimistic).
    fit_rms : dict
        ``normal`` and ``axial``: RMS of the equation residuals.
    normal_r2 : float
        The share of the measured normal-force coefficient's variance the regression
        explains (1 − Σ residual² / Σ (C_N − mean)²): near 1 when the swing's force is
        well above the kinematics' noise, near 0 when the noise swamps it (then the
        estimates are attenuated toward 0, errors in the regressors).
    covariance : dict
        (name, name) → least-squares covariance of the normal-force coefficients (the
        axial regression is separate: no covariance with them).
    """

    values: dict
    std: dict
    fit_rms: dict
    covariance: dict
    normal_r2: float = float("nan")


def _smooth(t, y, deriv):
    dt = float(np.median(np.diff(t)))
    window = max(ORDER + 2, int(round(WINDOW / dt)) | 1)
    if window > len(y):
        raise EquationErrorUnavailable("too few samples to differentiate the tracks")
    return savgol_filter(y, window, ORDER, deriv=deriv, delta=dt)


def _samples(test: TestData, name: str):
    if name not in test.signals:
        return None
    return test.samples(name)


def equation_error(test: TestData, params, names=SUPPORTED) -> EquationErrorResult:
    """Equation-error estimates of the canopy's shared aerodynamic coefficients.

    Parameters
    ----------
    test : TestData
        Needs ``chute[i].r_n|e|d`` of at least one canopy, and ``capsule.r_*`` or
        ``capsule.v_*`` (``capsule.a_*`` for ``chute.CA``).
    params : parafmu.model.Parameters
        The model (masses, areas, riser geometry, atmosphere, wind field, q_fixed).
    names : sequence of str
        Which of ``chute.CA``, ``chute.CN_alpha``, ``chute.CN_alphadot``, ``chute.CN0``,
        ``chute.alpha_trim`` to estimate (others are left to output error).

    Returns
    -------
    EquationErrorResult

    Raises
    ------
    EquationErrorUnavailable
        A canopy track or the load's kinematics are missing.
    """
    names = [n for n in names if n in SUPPORTED]
    g = np.array([0.0, 0.0, params.environment.gravity])
    bodies, load_a = _kinematics(test, params, g)
    rows, targets, axial_lhs, axial_rhs = [], [], None, None
    offset = "chute.CN0" in names or "chute.alpha_trim" in names
    for i, share, t, r, v, a, e, edot in bodies:
        chute = params.chutes[i - 1]
        alpha, p, q, rho = _flow(params, e, v, -r[:, 2])
        sin_a = np.linalg.norm(p, axis=1)
        # α n = (α / sin α) p: continuous through α = 0, where n alone is undefined
        ratio = np.where(sin_a > 1e-12, alpha / np.where(sin_a > 1e-12, sin_a, 1.0), 1.0)
        alpha_n = ratio[:, None] * p
        with np.errstate(invalid="ignore", divide="ignore"):
            n = p / sin_a[:, None]
        speed = np.sqrt(2.0 * q / rho)
        lref = chute.damping_length
        specific = a - g
        normal_force = chute.mass * (specific - np.sum(specific * e, axis=1)[:, None] * e)
        scale = (q * chute.reference_area)[:, None]
        rate = _alphadot(params, e, edot, v, a, p)
        columns = [alpha_n, -rate * (lref / (2 * speed))[:, None]]
        if offset:
            columns.insert(0, np.where(sin_a[:, None] > OFFSET_MIN_SIN, n, np.nan))
        rows.append(np.column_stack([c.reshape(-1) for c in columns]))
        targets.append((normal_force / scale).reshape(-1))
        # (2): each canopy followed stands for ``share`` alike canopies
        lhs = share * chute.mass * np.sum((a - g) * e, axis=1)
        rhs = share * q * chute.reference_area
        axial_lhs = lhs if axial_lhs is None else axial_lhs + lhs
        axial_rhs = rhs if axial_rhs is None else axial_rhs + rhs
        axis_e = e
    values, std, fit = {}, {}, {}
    x, y = np.vstack(rows), np.concatenate(targets)
    coef, cov, rms = _least_squares(x, y)
    fit["normal"] = rms
    keep = np.isfinite(y) & np.all(np.isfinite(x), axis=1)
    spread = float(np.sum((y[keep] - y[keep].mean()) ** 2))
    r2 = 1.0 - rms ** 2 * keep.sum() / spread if spread > 0 else float("nan")
    if not offset:
        coef, cov = np.concatenate([[0.0], coef]), np.pad(cov, ((1, 0), (1, 0)))
    c0, cna, cnad = coef
    normal_names = ("chute.CN0", "chute.CN_alpha", "chute.CN_alphadot")
    covariance = {(a, b): float(cov[j, k]) for j, a in enumerate(normal_names)
                  for k, b in enumerate(normal_names)}
    if "chute.CN_alpha" in names:
        values["chute.CN_alpha"], std["chute.CN_alpha"] = cna, np.sqrt(cov[1, 1])
    if "chute.CN_alphadot" in names:
        values["chute.CN_alphadot"], std["chute.CN_alphadot"] = cnad, np.sqrt(cov[2, 2])
    if "chute.alpha_trim" in names and "chute.CN0" not in names:
        cn0 = params.chutes[0].CN0
        values["chute.alpha_trim"] = (cn0 - c0) / cna
    elif "chute.CN0" in names:
        values["chute.CN0"] = c0 + cna * params.chutes[0].alpha_trim
        std["chute.CN0"] = np.sqrt(cov[0, 0])
    if "chute.CA" in names:
        if load_a is None:
            raise EquationErrorUnavailable("chute.CA by equation error needs the capsule's "
                                           "acceleration (capsule.a_n|e|d) or velocity")
        lhs = axial_lhs + params.capsule.mass * np.sum((load_a - g) * axis_e, axis=1)
        coef, cov, rms = _least_squares(axial_rhs[:, None], lhs)
        values["chute.CA"], std["chute.CA"] = coef[0], np.sqrt(cov[0, 0])
        fit["axial"] = rms
    if "chute.CA" in values:
        covariance[("chute.CA", "chute.CA")] = float(std["chute.CA"]) ** 2
    return EquationErrorResult({k: float(v) for k, v in values.items()},
                               {k: float(v) for k, v in std.items()}, fit, covariance,
                               float(r2))


def _colocated(params) -> bool:
    """The canopies start on one riser direction with one riser length (they swing as
    one: the load's specific force is along their riser)."""
    keys = {(c.init_flyout, c.init_azimuth, c.riser_length, c.init_flyout_rate,
             c.init_azimuth_rate) for c in params.chutes}
    return len(keys) == 1


def _kinematics(test: TestData, params, g):
    """The canopies' kinematics: [(canopy, share, t, r, v, a, e, ė)], and the load's
    acceleration on the same times (or None).

    With the load's accelerometers and canopies that swing as one, the riser axis is
    the direction of the load's specific force, e = (a_L − g)/|a_L − g| (the load has
    no aerodynamics; the risers pull along e), and the canopy sits at r_L + L e, so
    a_c = a_L + L ë (rigid riser of the case's length). Else each tracked canopy's
    own position is differentiated."""
    have_acc = all(f"capsule.a_{c}" in test.signals for c in "ned")
    if have_acc and _colocated(params):
        t = test.samples("capsule.a_n")[0]
        a_load = np.column_stack([_smooth(*test.samples(f"capsule.a_{c}"), 0) for c in "ned"])
        specific = a_load - g
        e_raw = specific / np.linalg.norm(specific, axis=1)[:, None]
        e = np.column_stack([_smooth(t, e_raw[:, k], 0) for k in range(3)])
        e /= np.linalg.norm(e, axis=1)[:, None]
        edot = np.column_stack([_smooth(t, e_raw[:, k], 1) for k in range(3)])
        eddot = np.column_stack([_smooth(t, e_raw[:, k], 2) for k in range(3)])
        length = params.chutes[0].riser_length
        r_load = _load_position(test, params, t)
        v_load = _load_velocity(test, t)
        return ([(1, float(params.n_chutes), t, r_load + length * e, v_load + length * edot,
                  a_load + length * eddot, e, edot)], a_load)
    tracked = [i for i in range(1, params.n_chutes + 1)
               if all(f"chute[{i}].r_{c}" in test.signals for c in "ned")]
    if not tracked:
        raise EquationErrorUnavailable(
            "equation error needs the capsule's accelerometers (capsule.a_n|e|d, canopies "
            "swinging as one) or a canopy track (chute[1].r_n, chute[1].r_e, chute[1].r_d)")
    t = test.samples(f"chute[{tracked[0]}].r_n")[0]
    load_r = _load_position(test, params, t)
    bodies = []
    for i in tracked:
        track = [test.samples(f"chute[{i}].r_{c}") for c in "ned"]
        r = np.column_stack([np.interp(t, *_smoothed(tr, 0)) for tr in track])
        v = np.column_stack([np.interp(t, *_smoothed(tr, 1)) for tr in track])
        a = np.column_stack([np.interp(t, *_smoothed(tr, 2)) for tr in track])
        axis = r - load_r
        e = axis / np.linalg.norm(axis, axis=1)[:, None]
        bodies.append((i, params.n_chutes / len(tracked), t, r, v, a, e,
                       np.gradient(e, t, axis=0)))
    return bodies, _load_acceleration(test, t)


def _smoothed(samples, deriv):
    t, y = samples
    return t, _smooth(t, y, deriv)


def _load_velocity(test: TestData, t) -> np.ndarray:
    if all(f"capsule.v_{c}" in test.signals for c in "ned"):
        return np.column_stack([np.interp(t, *test.samples(f"capsule.v_{c}")) for c in "ned"])
    return np.column_stack([cumulative_trapezoid(
        np.interp(t, *test.samples(f"capsule.a_{c}")), t, initial=0.0) for c in "ned"])


def _least_squares(x, y):
    keep = np.all(np.isfinite(x), axis=1) & np.isfinite(y)
    x, y = x[keep], y[keep]
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    residual = y - x @ coef
    s2 = float(residual @ residual) / max(len(y) - x.shape[1], 1)
    return coef, s2 * np.linalg.pinv(x.T @ x), float(np.sqrt(np.mean(residual ** 2)))


def _start_outputs(params) -> dict:
    sim = Simulator(params)
    return dict(zip(sim.names, sim.y))


def _load_position(test: TestData, params, t) -> np.ndarray:
    if all(f"capsule.r_{c}" in test.signals for c in "ned"):
        return np.column_stack([np.interp(t, *test.samples(f"capsule.r_{c}")) for c in "ned"])
    if not all(f"capsule.v_{c}" in test.signals for c in "ned"):
        raise EquationErrorUnavailable("equation error needs the capsule's position "
                                       "(capsule.r_n|e|d) or velocity (capsule.v_n|e|d)")
    start = _start_outputs(params)
    out = []
    for c in "ned":
        tv, v = test.samples(f"capsule.v_{c}")
        r = start[f"capsule.r_{c}"] + cumulative_trapezoid(v, tv, initial=0.0)
        out.append(np.interp(t, tv, r))
    return np.column_stack(out)


def _load_acceleration(test: TestData, t):
    if all(f"capsule.a_{c}" in test.signals for c in "ned"):
        return np.column_stack([np.interp(t, *test.samples(f"capsule.a_{c}")) for c in "ned"])
    if all(f"capsule.v_{c}" in test.signals for c in "ned"):
        return np.column_stack([np.interp(t, test.samples(f"capsule.v_{c}")[0],
                                          _smooth(*test.samples(f"capsule.v_{c}"), 1))
                                for c in "ned"])
    return None


def _alphadot(params, e, edot, v, a, p):
    """The α̇ vector of the model's C_Nα̇ term at each sample (see the module text):
    the axis rate ė, or with ``angle_rate`` (not the geometric angle, whose flow
    direction does not turn) ė − ω_w × e. ``p`` is sin α·n from :func:`_flow`."""
    if (params.aero.alphadot != AlphaDot.ANGLE_RATE
            or params.aero.angle == AeroAngle.GEOMETRIC):
        return edot
    w = params.windfield
    v_rel = v - np.array([w.n, w.e, w.d])
    along = np.sum(v_rel * e, axis=1)
    turning = (along[:, None] * a - np.sum(e * a, axis=1)[:, None] * v_rel) / np.sum(
        v_rel ** 2, axis=1)[:, None]
    # the model's fade: in full to TURNING_FULL, a smoothstep to nothing at 90 deg, and
    # nothing with the air from behind (along > 0: v_rel along e)
    alpha = np.arcsin(np.minimum(np.linalg.norm(p, axis=1), 1.0))
    x = np.clip((alpha - TURNING_FULL) / (0.5 * np.pi - TURNING_FULL), 0.0, 1.0)
    share = np.where(along > 0.0, 0.0, 1.0 - x * x * (3.0 - 2.0 * x))
    return edot - share[:, None] * turning


def _flow(params, e, v, h):
    """α, p = sin α·n (n the unit normal), q and ρ at each sample (the model's
    definitions)."""
    atm = params.atmosphere
    rho = np.array([density.py_func(atm.model, hk, atm.rho0, atm.A, atm.B) for hk in h])
    w = params.windfield
    if params.aero.angle == AeroAngle.GEOMETRIC:
        cos_a = -e[:, 2]
        p = -cos_a[:, None] * e - np.array([0.0, 0.0, 1.0])
        v_rel = v
    else:
        v_rel = v - np.array([w.n, w.e, w.d])
        flow = -v_rel / np.linalg.norm(v_rel, axis=1)[:, None]
        cos_a = np.sum(flow * e, axis=1)
        p = flow - cos_a[:, None] * e
    alpha = np.arctan2(np.linalg.norm(p, axis=1), cos_a)
    q_fixed = params.aero.q_fixed
    q = np.full(len(h), q_fixed) if q_fixed > 0 else 0.5 * rho * np.sum(v_rel ** 2, axis=1)
    return alpha, p, q, rho
