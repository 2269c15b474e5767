"""The arguments of the public functions, checked once: a wrong type, shape, a complex or
non-finite value is a :class:`~pa_osc.errors.PaOscError` naming the argument, never a
raw Pinocchio or numpy error nor a silently dropped imaginary part."""

from __future__ import annotations

from typing import Any

import numpy as np

from pa_osc.errors import ModelError, PaOscError, preview

__all__ = ["real_vector"]


def real_vector(
    value: Any,
    name: str,
    length: int,
    *,
    unit: str = "",
    error: type[PaOscError] = ModelError,
) -> np.ndarray:
    """``value`` as a fresh float array of shape ``(length,)``, all finite.

    Args:
        value: what the caller passed.
        name: the argument's name, for the message (e.g. ``"q"``).
        length: the number of entries wanted.
        unit: the entries' unit, for the message (e.g. ``"rad"``).
        error: the error class raised.
    """
    per = f" [{unit}]" if unit else ""
    wanted = f"{length} real numbers{per} (shape ({length},))"
    if isinstance(value, (str, bytes)) or np.iscomplexobj(value):
        raise error(f"{name} must be {wanted}, got {preview(value)}")
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be {wanted}, got {preview(value)}") from None
    if array.shape != (length,):
        raise error(f"{name} must be {wanted}, got shape {array.shape}: {preview(value)}")
    if not np.isfinite(array).all():
        raise error(f"{name} must be finite, got {preview(array.tolist())}")
    return array
