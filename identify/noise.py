"""Sensor noise files: per measured signal a white-noise σ, a bias and a sample rate.

A noise file is TOML, one table per signal, named by the FMU output it measures::

    ["capsule.v_e"]            # GPS velocity
    sigma = "0.1 m/s"          # white-noise standard deviation
    rate = "10 Hz"             # samples per second, from t = 0
    bias = "0.02 m/s"          # optional constant offset (default 0)

Quantities are ``"number unit"`` strings in any unit of the signal's dimension
(:func:`parafmu.model.units.read`: ``"0.3 ft/s"``, ``"0.05 m/s^2"``, ``"0.5 deg"``);
a rate in ``Hz`` or ``1/s``. A sensor samples at t = k / rate; its sample interval must be a
whole number of the case's communication steps (the model's outputs exist there).

``capsule.a_n|e|d`` are the capsule's *inertial* acceleration (the model's outputs):
an accelerometer measures the specific force a − g, so its Down reading is converted
to a_d by adding g before it goes into a test file (and a synthetic test gives a).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..model.parameters import MAX_CHUTES
from ..model.units import UnitError, read
from .data import signal_units

_KEYS = {"sigma", "rate", "bias"}


class NoiseError(ValueError):
    """A noise file is malformed; the message names the file, the signal and the key."""


@dataclass(frozen=True)
class Sensor:
    """One measured signal.

    Attributes
    ----------
    signal : str
        The FMU output measured.
    sigma : float
        White-noise standard deviation [SI unit of the signal].
    rate : float
        Sample rate [Hz].
    bias : float
        Constant offset [SI].
    """

    signal: str
    sigma: float
    rate: float
    bias: float = 0.0


def read_noise(path, n_chutes: int = MAX_CHUTES) -> list[Sensor]:
    """Read a noise file.

    Parameters
    ----------
    path : str or Path
        The TOML file (format in the module text).
    n_chutes : int
        Parachutes of the model (signal names are checked against its outputs).

    Returns
    -------
    list of Sensor

    Raises
    ------
    NoiseError
        Unreadable or no TOML; a table that is no output name; a key other than sigma,
        rate and bias; a missing sigma or rate; a quantity of the wrong unit; sigma < 0,
        rate <= 0, non-finite values. The message names the file, signal and key.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise NoiseError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise NoiseError(f"{path}: not a TOML noise file ({exc})") from None
    return parse_noise(data, str(path), n_chutes)


def parse_noise(data: dict, source: str = "noise", n_chutes: int = MAX_CHUTES) -> list[Sensor]:
    """The sensors of a noise table already read (``signal → {sigma, rate, bias}``);
    see :func:`read_noise`."""
    units = signal_units(n_chutes)
    sensors = []
    if not data:
        raise NoiseError(f"{source}: no signals (one table per signal, e.g. "
                         '["capsule.v_e"] sigma = "0.1 m/s", rate = "10 Hz")')
    for signal, table in data.items():
        where = f"{source}: [\"{signal}\"]"
        if signal not in units or signal == "time":
            raise NoiseError(f"{where}: not an output of the model (e.g. capsule.v_e, "
                             f"capsule.a_d, chute[1].r_n)")
        if not isinstance(table, dict):
            raise NoiseError(f"{where}: expected a table with sigma, rate (and bias)")
        extra = sorted(set(table) - _KEYS)
        if extra:
            raise NoiseError(f"{where} {extra[0]}: unknown key (accepted: bias, rate, sigma)")
        for key in ("sigma", "rate"):
            if key not in table:
                raise NoiseError(f"{where}: {key} is required")
        unit = units[signal]
        try:
            sigma = read(table["sigma"], unit, f"{where} sigma").value
            rate = read(table["rate"], "1/s", f"{where} rate").value
            bias = read(table["bias"], unit, f"{where} bias").value if "bias" in table else 0.0
        except UnitError as exc:
            raise NoiseError(str(exc)) from None
        if not sigma >= 0.0:
            raise NoiseError(f"{where} sigma = {table['sigma']!r}: must be >= 0")
        if not (rate > 0.0 and math.isfinite(rate)):
            raise NoiseError(f"{where} rate = {table['rate']!r}: must be > 0 Hz")
        sensors.append(Sensor(signal, sigma, rate, bias))
    return sensors


def sample_every(sensor: Sensor, step: float) -> int:
    """The number of communication steps between a sensor's samples.

    Raises
    ------
    NoiseError
        The sample interval 1/rate is not a whole number (>= 1) of ``step``.
    """
    ratio = 1.0 / (sensor.rate * step)
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-6 * ratio:
        raise NoiseError(f"[\"{sensor.signal}\"] rate = {sensor.rate:g} Hz: its sample "
                         f"interval must be a whole number of the case's step {step:g} s "
                         f"(rates 1/(k × {step:g} s): {1 / step:g}, {0.5 / step:g}, "
                         f"{1 / (3 * step):.4g} Hz, …)")
    return every
