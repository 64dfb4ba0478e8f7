"""The finite-difference steps of a rigid capsule's linearisation (:mod:`.modes`).

Each coordinate of the linear state ξ (:mod:`.coordinates`) takes the step h_j:

* the bodies' positions and velocities: 1e-5·max(1, |ξ_j|), the point capsule's rule
  (so that with every riser at the CG the rigid capsule's canopy modes are the point
  capsule's, to round-off);
* the three rotations 1e-5 rad; the body rates 1e-5·max(1, |ω_j|) rad/s;
* the inputs: the wind 1e-5·max(1, |u_j|) m/s; the external force 1e-5·W [N] and
  moment 1e-5·W·ρ_max [N m] (W = m·g the system's weight, at least 1 N; ρ_max the
  farthest attach point from the CG, at least 1 m): the model is linear in them, and
  a step of their own size keeps the difference above round-off.

A harness's leg pulls only while taut, T_k = max(0, k_l·δ_k + c_l·δ̇_k) (δ_k its
stretch): a step that slackens a leg differences across the kink, not along the
slope, and a step of 1e-5·|r_d| at 20 km altitude is 0.2 m, where a leg of 1e8 N/m
stretches 0.1 mm. With a harness each step is therefore also held to a tenth of what
keeps every leg on its side of the kink at the trim: positions to δ_min/10 (δ_min the
smallest |δ_k|), velocities to T_min/(10·c_l) (T_min the smallest taut tension),
rotations to δ_min/(10·ρ_max) and body rates to T_min/(10·c_l·ρ_max). The difference
quotient divides by the step the floating-point state really takes, (ξ_j + h) − ξ_j,
so that a small step beside a large altitude is no less exact than its rounding.
"""

from __future__ import annotations

import numpy as np

from parafmu.model.layout import FORCE_INPUT, MOMENT_INPUT

from .system import turning_to_inertial

#: The relative step of every coordinate (before a harness's limits).
RELATIVE_STEP = 1e-5
#: The share of the distance to a leg's kink a step may take.
KINK_SHARE = 0.1


def _reach(params) -> float:
    return max([1.0] + [float(np.linalg.norm(row)) for row in params.capsule.attach])


def leg_margins(trim, coords) -> tuple[float, float]:
    """(δ_min [m], T_min [N]): the smallest distance of a leg's stretch from its kink
    and the smallest taut leg tension at the trim (inf when there is none)."""
    params = trim.params
    x = turning_to_inertial(trim.state, trim.rate, params)
    r = coords.positions(x)
    R = coords.rotation_of(x)
    y = trim.outputs()
    stretches, tensions = [], []
    confluence = r[params.n_chutes + 1]
    for k in range(1, params.harness.legs + 1):
        point = r[0] + R @ np.array(params.capsule.attach[k - 1], dtype=float)
        stretches.append(abs(np.linalg.norm(confluence - point) - params.harness.leg_length))
        tension = y[f"harness.leg[{k}].tension"]
        if tension > 0.0:
            tensions.append(tension)
    return min(stretches), min(tensions, default=np.inf)


def linear_steps(trim, coords) -> tuple[np.ndarray, np.ndarray]:
    """The steps of the linear state's coordinates and of the inputs (see the module
    text)."""
    params = trim.params
    xi0 = coords.to_linear(trim.state)
    steps = RELATIVE_STEP * np.maximum(1.0, np.abs(xi0))
    steps[coords.rotation] = RELATIVE_STEP
    reach = _reach(params)
    u0 = np.asarray(trim.inputs, dtype=float)
    inputs = RELATIVE_STEP * np.maximum(1.0, np.abs(u0))
    weight = max(params.total_mass * params.environment.gravity, 1.0)
    if len(u0) > FORCE_INPUT:
        inputs[FORCE_INPUT:FORCE_INPUT + 3] = RELATIVE_STEP * weight
        inputs[MOMENT_INPUT:MOMENT_INPUT + 3] = RELATIVE_STEP * weight * reach
    if not params.has_harness:
        return steps, inputs
    stretch, tension = leg_margins(trim, coords)
    damping = params.harness.leg_damping
    velocity_limit = KINK_SHARE * tension / damping if damping > 0.0 else np.inf
    count = coords.count
    body = steps[:6 * count].reshape(count, 2, 3)
    body[:, 0] = np.minimum(body[:, 0], KINK_SHARE * stretch)
    body[:, 1] = np.minimum(body[:, 1], velocity_limit)
    steps[coords.rotation] = np.minimum(steps[coords.rotation], KINK_SHARE * stretch / reach)
    steps[coords.rates] = np.minimum(steps[coords.rates], velocity_limit / reach)
    return steps, inputs

