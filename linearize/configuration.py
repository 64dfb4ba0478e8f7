"""The canopy configuration a trim (and what is built on it) is taken in.

A canopy that inflates from ``fill_start`` ≥ 0 or is reefed (:mod:`parafmu.model.reefing`)
changes its drag area with time, and at t = 0 an inflating canopy has none: no
system of such canopies has an equilibrium at the start. A trim is therefore taken in
one stated configuration, every canopy's drag area held:

* ``stage=None`` (the default): the final configuration, every canopy full open
  (disreefed: drag area C_A·S0, the full canopy's air volumes);
* ``stage=k``: reefed stage k, each canopy with k ≤ its ``reef_stages`` K_i holding
  that stage's area ratio σ_k = ``reef<k>_ratio`` and coefficient C_A,k =
  ``reef<k>_CA`` (drag area σ_k·C_A,k·S0, the normal force on the same share, air
  volumes ∝ σ_k^{3/2}, exactly as in a run); a canopy with fewer stages (K_i < k)
  is full open. k runs from 1 to the largest K_i + 1 (K + 1: the full canopy).

The held configuration is the model's own, not a second copy of its law: each
canopy's schedule is replaced by the same schedule frozen in the stage (open from
t = 0, ``fill_start`` < 0, with one reefed stage equal to stage k that never
disreefs, or no reefed stage), so the right-hand side evaluates the very share and
area ratio a run holds in that stage.
"""

from __future__ import annotations

from parafmu.model.choices import DisreefTrigger
from parafmu.model.parameters import reef_field

#: A disreef time no trim reaches (the largest accepted, s): the stage is held.
_NEVER = 1e6


def has_schedule(params) -> bool:
    """Whether any canopy inflates from ``fill_start`` ≥ 0 or is reefed."""
    return any(c.fill_start >= 0.0 or c.reef_stages > 0 for c in params.chutes)


def stages(params) -> int:
    """The number of configurations ``stage`` can name: the largest K_i + 1."""
    return max(c.reef_stages for c in params.chutes) + 1


def configured(params, stage: int | None = None):
    """``params`` with every canopy's drag area held in one configuration.

    Parameters
    ----------
    params : Parameters
    stage : int, optional
        Reefed stage k (1 … largest ``reef_stages`` + 1); default the final, full-open
        configuration (see the module text).

    Returns
    -------
    (Parameters, str)
        The held parameters (``params`` itself when nothing changes with time and no
        stage is asked for) and the configuration in words.

    Raises
    ------
    ValueError
        ``stage`` is not a whole number in range, naming the accepted range.
    """
    last = stages(params)
    if stage is not None:
        if isinstance(stage, bool) or int(stage) != stage or not 1 <= stage <= last:
            reefed = [c.reef_stages for c in params.chutes]
            raise ValueError(
                f"stage = {stage!r}: accepted a whole number from 1 to {last} (the canopies "
                f"have {', '.join(map(str, reefed))} reefed stage(s); stage {last} is full "
                "open)")
        stage = int(stage)
    if not has_schedule(params) and stage in (None, last):
        return params, "full open (no inflation or reefing)"
    values, words = {}, []
    for i, chute in enumerate(params.chutes, start=1):
        key = f"chute[{i}]."
        values[key + "fill_start"] = -1.0
        if stage is not None and stage <= chute.reef_stages:
            ratio = getattr(chute, reef_field(stage, "ratio"))
            ca = getattr(chute, reef_field(stage, "CA"))
            values.update({key + "reef_stages": 1, key + "reef1_ratio": ratio,
                           key + "reef1_CA": ca,
                           key + "reef1_trigger": DisreefTrigger.TIME,
                           key + "reef1_disreef": _NEVER})
            words.append(f"chute[{i}] reefed stage {stage} (area ratio {ratio:g}, C_A {ca:g}, "
                         f"drag area {ratio * ca * chute.reference_area:.6g} m2)")
        else:
            values[key + "reef_stages"] = 0
            words.append(f"chute[{i}] full open (drag area "
                         f"{chute.CA * chute.reference_area:.6g} m2)")
    if stage is None or all(stage > c.reef_stages for c in params.chutes):
        text = "full open (every canopy disreefed"
        text += ", stage " + str(last) + ")" if last > 1 else ")"
    else:
        text = f"reefed stage {stage}: " + "; ".join(words)
    return params.with_values(values), text
