"""Joint velocities and accelerations from logged angles by zero-phase filtering.

The chosen estimator: a Butterworth low-pass (order 4, cutoff f_c) run forward and
backward (``scipy.signal.sosfiltfilt``: zero phase, so no lag between the angles, their
derivatives and the torques; forward and backward together give |H|² of an order-4
filter), then central differences on the filtered angles: q̇_k = (q_{k+1} − q_{k−1}) /
(t_{k+1} − t_{k−1}) and the three-point second difference for q̈ (both second order,
for uneven steps too). Under a torque held over each period, the three-point second
difference of a double integrator is exactly the mean of the two torques around the
sample, which is what the torque alignment of :mod:`.logs` gives.

Parallel filtering: the logged torques pass the same low-pass, and so does the Coulomb
column tanh(q̇ / v_s) of the regressor, computed from a wide-band velocity (the same
filter at :data:`WIDE_FACTOR` times the cutoff). Without that, the step of the Coulomb
torque at every velocity reversal is smoothed in the filtered acceleration but sharp in
the regressor column, and the friction comes out 10-50 % wrong even from noise-free data.
The first and last :data:`EDGE_PERIODS` cutoff periods, where the filter starts up, are
dropped.

Choosing f_c: above the excitation's content, below the band where the encoders'
quantization noise dominates the acceleration (its error in q̈ grows as f_c^(5/2) and
biases the estimate towards zero); the default 10 Hz suits excitations up to about 3 Hz.
The trade-off, with the twin's numbers, is in docs/identification.md, "Filtering".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from pa_osc.errors import ConfigError

__all__ = [
    "DEFAULT_CUTOFF",
    "EDGE_PERIODS",
    "FILTER_ORDER",
    "WIDE_FACTOR",
    "Derivatives",
    "differentiate",
    "edge_samples",
    "lowpass",
    "second_difference",
    "wide_velocity",
]

DEFAULT_CUTOFF = 10.0
"""Default cutoff f_c of the zero-phase low-pass in [Hz]."""

FILTER_ORDER = 4
"""Order of the Butterworth low-pass (run twice: forward and backward)."""

EDGE_PERIODS = 3.0
"""Cutoff periods dropped at each end of a log (the filter's start-up)."""

WIDE_FACTOR = 5.0
"""The wide-band velocity's cutoff, in multiples of f_c (capped at 0.4 × the sample rate)."""


@dataclass(frozen=True)
class Derivatives:
    """Filtered joint angles and their first two time derivatives at the kept samples.

    Attributes:
        t: sample times in [s], (T,).
        q: filtered joint angles in [rad], (T, N).
        dq: joint velocities in [rad/s], (T, N).
        ddq: joint accelerations in [rad/s²], (T, N).
        keep: the indices of the kept samples in the original log, (T,).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    keep: np.ndarray


def _sample_rate(t: np.ndarray) -> float:
    steps = np.diff(t)
    if t.size < 2 or not np.all(steps > 0):
        raise ConfigError(
            "the log's times must increase strictly (a log of at least 2 samples); "
            "record the log again"
        )
    return 1.0 / float(np.median(steps))


def lowpass(t: np.ndarray, x: np.ndarray, cutoff: float) -> np.ndarray:
    """``x`` (T, …) through the zero-phase Butterworth low-pass along axis 0.

    Args:
        t: sample times in [s], (T,), strictly increasing, about uniform.
        x: the signal, time along axis 0.
        cutoff: f_c in [Hz].

    Raises:
        ConfigError: the cutoff is not below half the sample rate, or the times are
            not increasing.
    """
    rate = _sample_rate(np.asarray(t, dtype=float))
    if not 0 < cutoff < rate / 2:
        raise ConfigError(
            f"filter cutoff {cutoff:g} Hz must lie in (0, {rate / 2:g}) Hz, below half the "
            f"log's sample rate {rate:g} Hz; give another --cutoff"
        )
    sos = scipy.signal.butter(FILTER_ORDER, cutoff, fs=rate, output="sos")
    return np.asarray(scipy.signal.sosfiltfilt(sos, np.asarray(x, dtype=float), axis=0))


def edge_samples(t: np.ndarray, cutoff: float) -> int:
    """Samples dropped at each end: :data:`EDGE_PERIODS` cutoff periods."""
    return math.ceil(EDGE_PERIODS * _sample_rate(np.asarray(t, dtype=float)) / cutoff)


def second_difference(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The three-point second derivative of ``x`` (T, …) over times ``t`` (uneven allowed);
    the end values repeat their neighbours'."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    shape = (-1,) + (1,) * (x.ndim - 1)
    h1 = np.diff(t)[:-1].reshape(shape)
    h2 = np.diff(t)[1:].reshape(shape)
    out = np.empty_like(x)
    out[1:-1] = 2 * ((x[2:] - x[1:-1]) / h2 - (x[1:-1] - x[:-2]) / h1) / (h1 + h2)
    out[0], out[-1] = out[1], out[-2]
    return out


def wide_velocity(t: np.ndarray, q: np.ndarray, cutoff: float) -> np.ndarray:
    """The wide-band velocity for the Coulomb column: the low-pass at
    :data:`WIDE_FACTOR` × ``cutoff`` (at most 0.4 × the sample rate), differentiated."""
    t = np.asarray(t, dtype=float)
    wide = min(WIDE_FACTOR * cutoff, 0.4 * _sample_rate(t))
    return np.asarray(np.gradient(lowpass(t, q, wide), t, axis=0))


def differentiate(t: np.ndarray, q: np.ndarray, cutoff: float = DEFAULT_CUTOFF) -> Derivatives:
    """Filtered q, q̇ and q̈ of logged angles (see the module docstring).

    Args:
        t: sample times in [s], (T,).
        q: joint angles in [rad], (T, N) (unwrapped: no jumps of 2π).
        cutoff: f_c in [Hz].

    Raises:
        ConfigError: too few samples for the filter and its edges, or a bad cutoff.
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    edge = edge_samples(t, cutoff)
    if t.size <= 2 * edge + 3:
        raise ConfigError(
            f"the log has {t.size} samples, too few for the filter (it drops {edge} at each "
            f"end at cutoff {cutoff:g} Hz); record a longer log or raise --cutoff"
        )
    smooth = lowpass(t, q, cutoff)
    dq = np.gradient(smooth, t, axis=0)
    ddq = second_difference(t, smooth)
    keep = np.arange(edge, t.size - edge)
    return Derivatives(t[keep], smooth[keep], dq[keep], ddq[keep], keep)
