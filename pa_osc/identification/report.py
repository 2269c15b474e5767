"""The identification's printed report and the identified robot config's YAML text."""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
import yaml

from pa_osc.config.robot_params import LinkParams, RobotConfig
from pa_osc.identification.fit import Identification
from pa_osc.identification.physical import PhysicalFit

__all__ = ["MAX_RESIDUAL", "config_text", "fit_lines", "physical_lines", "problems"]

MAX_RESIDUAL = 0.2
"""Largest accepted residual torque RMS over the measured torque RMS of a driven joint
(0.2: the fit explains at least 96 % of that joint's torque variance)."""

_NEGATIVE_SIGMAS = 3.0
"""A friction coefficient below −3 standard deviations is negative beyond its noise."""

_UNITS = {"Izz": "kg·m²", "mx": "kg·m", "my": "kg·m", "fv": "N·m·s/rad", "fc": "N·m"}


def _unit(name: str) -> str:
    return _UNITS.get(name.split("_")[0], "")


def fit_lines(result: Identification, truth: np.ndarray | None = None) -> list[str]:
    """The fit as lines of text: residuals, condition, β̂ ± σ (and the errors vs ``truth``)."""
    n = result.base.n
    lines = [
        f"{result.samples} samples, {result.base.rank} base parameters, condition number "
        f"{result.condition:.3g}",
        "residual torque RMS per joint [N·m]: "
        + ", ".join(f"{v:.3g}" for v in result.residual_rms)
        + "  (measured RMS: "
        + ", ".join(f"{v:.3g}" for v in result.torque_rms)
        + ")",
        "base parameters (estimate ± std"
        + (", error vs truth)" if truth is not None else ")")
        + ":",
    ]
    errors = result.errors(truth) if truth is not None else None
    for k, (name, expr) in enumerate(zip(result.names, result.base.expressions(), strict=True)):
        value, std = result.estimate[k], result.std[k]
        line = f"  {name:8s} {value: .6g} ± {std:.2g} {_unit(name)}"
        if errors is not None and truth is not None:
            if np.isfinite(errors[k]):
                line += f"   error {100 * errors[k]:+.3g} %"
            else:
                line += f"   true 0, off by {value - truth[k]:.2g}"
        if " " in expr:
            line += f"   [{expr}]"
        lines.append(line)
    if n and truth is not None and errors is not None:
        finite = np.abs(errors[np.isfinite(errors)])
        rows = result.base.friction_rows
        inertial = np.setdiff1d(np.arange(result.base.rank), rows)
        worst_inertial = np.nanmax(np.abs(errors[inertial])) if inertial.size else 0.0
        worst_friction = np.nanmax(np.abs(errors[rows])) if rows.size else 0.0
        lines.append(
            f"largest error vs truth: {100 * float(np.max(finite)):.3g} % (inertial "
            f"{100 * worst_inertial:.3g} %, friction {100 * worst_friction:.3g} %)"
        )
    return lines


def _com(link: LinkParams, spec: str) -> str:
    """The COM as a robot config writes it: a number on the axis, else [x, y]."""
    if link.com_y == 0.0:
        return format(link.com, spec)
    return f"[{format(link.com, spec)}, {format(link.com_y, spec)}]"


def problems(
    result: Identification,
    fit: PhysicalFit,
    *,
    max_condition: float,
    max_residual: float = MAX_RESIDUAL,
    bound: float,
) -> list[str]:
    """Why the fit cannot be trusted (empty when it can), each naming the cause and the fix.

    The checks: the condition number of the scaled, weighted base regressor (above
    ``max_condition``: too little excitation); the residual torque RMS over the measured
    RMS of every joint that was driven (above ``max_residual``: the model does not explain
    the torques, so angles and torques do not belong together, or the filter distorts the
    motion); a friction coefficient negative beyond three standard deviations; link
    parameters that end on the bounds of the physical fit (the identified dynamics are
    those of no arm near the estimate).
    """
    out = []
    if result.condition > max_condition:
        out.append(
            f"too little excitation: the base regressor's condition number is "
            f"{result.condition:.3g}, above {max_condition:g}; record a longer, richer "
            "excitation (`pa-osc rig excite` with a longer --duration), or merge more logs"
        )
    driven = result.torque_rms > 0
    ratio = np.where(driven, result.residual_rms / np.where(driven, result.torque_rms, 1.0), 0.0)
    bad = [j for j in range(ratio.size) if driven[j] and ratio[j] > max_residual]
    if bad:
        shown = ", ".join(f"joint {j + 1} {ratio[j]:.2g}" for j in bad)
        out.append(
            f"the fit explains too little of the torque: residual RMS / measured RMS {shown} "
            f"(at most {max_residual:g}); the logged angles and torques do not fit one model "
            "(a real-time log recorded on an overloaded machine, a wrong --delay, or a "
            "--cutoff that smooths the motion away): try another --cutoff, or record the "
            "excitation again with `pa-osc rig excite`"
        )
    rows = result.base.friction_rows
    negative = [
        f"{result.names[k]} = {result.estimate[k]:.3g} ± {result.std[k]:.2g}"
        for k in rows
        if result.estimate[k] < -_NEGATIVE_SIGMAS * result.std[k]
    ]
    if negative:
        out.append(
            f"negative friction: {', '.join(negative)}; friction cannot push the joints, so "
            "inertia and friction were not told apart: record a longer excitation "
            "(`pa-osc rig excite --duration 30`), check --delay and --cutoff"
        )
    if fit.at_bound:
        out.append(
            f"link parameters on their bounds (±{bound:g} of the estimate): "
            f"{', '.join(fit.at_bound)}; no arm near the estimate has the identified "
            "dynamics: check the fit above (a bad log: record it again with `pa-osc rig "
            "excite`), or widen --bound if the estimate is that far off"
        )
    return out


def physical_lines(fit: PhysicalFit) -> list[str]:
    """The fitted link parameters and how well they match the base parameters."""
    lines = ["link parameters (mass [kg], COM [m], inertia about the COM [kg·m²]):"]
    for i, link in enumerate(fit.links, start=1):
        lines.append(
            f"  link {i}: mass {link.mass:.5g}, length {link.length:g} (kept), com "
            f"{_com(link, '.5g')}, inertia {link.inertia:.5g}"
        )
    lines.append(
        f"largest mismatch of their base parameters: {100 * fit.max_mismatch:.3g} %"
        + (f"; on a bound: {', '.join(fit.at_bound)}" if fit.at_bound else "")
    )
    return lines


def _list(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{float(v):.8g}" for v in values) + "]"


def config_text(
    estimate: RobotConfig,
    fit: PhysicalFit,
    result: Identification,
    sources: Sequence[str],
    warnings: Sequence[str] = (),
) -> str:
    """The identified robot config: the estimate's keys, the fitted links, the friction.

    Negative friction estimates (noise around zero) are written as 0. ``warnings`` (the
    :func:`problems` of a fit written with ``--force``) go into the header's comments.
    The text is read back through :meth:`RobotConfig.from_mapping` before it is returned.
    """
    viscous = np.maximum(result.viscous, 0.0)
    coulomb = np.maximum(result.coulomb, 0.0)
    rms = ", ".join(f"{v:.3g}" for v in result.residual_rms)
    description = (
        f"Identified by pa-osc rig identify from {', '.join(sources)}: residual torque RMS "
        f"{rms} N·m, condition number {result.condition:.3g}."
    )
    lines = [
        f"# Identified from {', '.join(sources)} by `pa-osc rig identify`, starting from",
        f"# {estimate.source or estimate.name} (lengths kept). Largest mismatch between these",
        f"# links' base parameters and the identified ones: {100 * fit.max_mismatch:.3g} %.",
        f"# Coulomb friction model: c · tanh(q̇ / {result.smoothing:g} rad/s).",
        *(f"# WARNING (written with --force): {w}" for w in warnings),
        f"name: {estimate.name}_identified",
        f"convention: {estimate.convention}",
        f"torque_limit: {_list(estimate.torque_limits)}      # [N·m]",
        f"reduction: {_list(estimate.reductions)}",
        f"position_limit: {estimate.position_limit:.8g}   # [rad]",
        f"velocity_limit: {estimate.velocity_limit:.8g}   # [rad/s]",
        f"width: {estimate.width:.8g}   # [m]",
        f"description: {json.dumps(description, ensure_ascii=False)}",
        "links:             # mass [kg], length [m], com [m], inertia about the COM [kg·m²]",
    ]
    for link in fit.links:
        lines.append(
            f"  - {{mass: {link.mass:.8g}, length: {link.length:.8g}, com: {_com(link, '.8g')}, "
            f"inertia: {link.inertia:.8g}}}"
        )
    lines += [
        "friction:          # per joint, base to tip",
        f"  viscous: {_list(viscous)}    # N·m·s/rad",
        f"  coulomb: {_list(coulomb)}    # N·m",
    ]
    text = "\n".join(lines) + "\n"
    RobotConfig.from_mapping(yaml.safe_load(text), source="the identified robot config")
    return text
